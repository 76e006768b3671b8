"""The spatial balance controllers: reduction, closed form vs QP, limits and cones, infeasibility, gains, registry."""

from __future__ import annotations

import functools
import math

import numpy as np
import pinocchio as pin
import pytest

from uneven.controllers.base import SpatialControllerType
from uneven.controllers.spatial_gains import axis_scales, tilt_model
from uneven.controllers.spatial_inertial_coupling import gains_of
from uneven.controllers.spatial_inertial_coupling_qp import SpatialInertialCouplingQP
from uneven.controllers.spatial_joint_pd import SpatialControlInput
from uneven.controllers.spatial_registry import DEFAULT_TYPE as SPATIAL_DEFAULT_TYPE
from uneven.controllers.spatial_registry import SPATIAL_CONTROLLER_TYPES
from uneven.controllers.spatial_tasks import com_target, com_terms, reduce
from uneven.core.errors import QPError
from uneven.model.spatial.robot import GRAVITY
from uneven.scenarios.load import load_scenario
from uneven.scenarios.spatial import build_spatial
from uneven.simulation.spatial.simulate import simulate_spatial

#: every spatial support: the built-in scenarios, and a ball board (Talos on talos-seesaw's board on a ball)
SUPPORTS = {
    "hinge": ("talos-seesaw", []),
    "hinge-roll": ("talos-seesaw-roll", []),
    "ball": (
        "talos-seesaw",
        ["support.kind='ball'", "support.tilt_deg=[1.0, 0.5]", "support.tilt_rate_deg_s=[0.0, 0.0]"],
    ),
    "rolling": ("icub-seesaw", []),
    "toes": ("talos-toes", []),
    "deck": ("talos-deck", []),
}


@functools.cache
def built(support: str, ctype: str = "inertial-coupling", extra: tuple[str, ...] = ()):
    name, overrides = SUPPORTS[support]
    return build_spatial(load_scenario(name, ["duration=0.01", f"controller={{type = {ctype!r}}}", *overrides, *extra]))


def sample(b, q=None, v=None, t=0.0):
    s = b.setup
    return SpatialControlInput(t, s.q0 if q is None else q, s.v0 if v is None else v, s.mode0, s.model)


def plant_acceleration(b, tau, q=None, v=None, stage_force=None):
    """The plant's accelerations with ``tau`` (the stage's force at the sample, or the one given)."""
    s = b.setup
    q = s.q0 if q is None else q
    v = s.v0 if v is None else v
    full = np.zeros(s.model.nv)
    full[list(s.model.actuated)] = tau
    full[: s.scene.nq_stage] += s.support.stage_force(q, v) if stage_force is None else stage_force
    return s.model.dynamics.solve(q, v, full, s.mode0.constraints, 0.0)


def test_registry_declares_spatial_models():
    assert SPATIAL_DEFAULT_TYPE in SPATIAL_CONTROLLER_TYPES
    assert {"inertial-coupling", "inertial-coupling-qp", "joint-pd"} <= set(SPATIAL_CONTROLLER_TYPES)
    for t in SPATIAL_CONTROLLER_TYPES.values():
        assert isinstance(t, SpatialControllerType)


def test_empty_controller_gets_the_default_with_automatic_gains():
    b = built("hinge")
    assert b.controller_record["type"] == SPATIAL_DEFAULT_TYPE
    assert all(b.controller_record[k] is not None and b.controller_record[k] > 0 for k in ("kpx", "kpphi", "kLx"))


@pytest.mark.slow
@pytest.mark.parametrize("support", list(SUPPORTS))
def test_the_plant_realises_the_commanded_accelerations(support):
    """The reduction is the plant's dynamics: the torque gives exactly the accelerations the law chose, with the
    stage's spring and damper the law took (those of the control period's middle)."""
    b = built(support)
    s = b.setup
    v = s.v0 + 0.0
    out = b.controller.compute(sample(b, v=v))
    sol = plant_acceleration(b, out.tau, v=v, stage_force=b.controller.last["stage_force"])
    vdot = b.controller.last["vdot"]
    assert np.all(np.isfinite(out.tau))
    assert np.abs(sol.a - vdot).max() <= 1e-9 * max(1.0, np.abs(vdot).max())
    assert np.abs(sol.force - np.asarray(b.controller.last["force"])).max() <= 1e-7 * max(1.0, np.abs(sol.force).max())


@pytest.mark.parametrize("support", list(SUPPORTS))
def test_the_tilt_and_com_references_are_met(support):
    b = built(support)
    c = b.controller
    inp = sample(b)
    c.compute(inp)
    vdot = c.last["vdot"]
    red_axis = c.tasks.axis
    if red_axis.tilts:
        refs = c.tasks.levels(inp, reduce(c.tasks.model, b.setup.support, red_axis, inp.q, inp.v, inp.mode, 0.0))[3]
        tilts = list(red_axis.tilts)
        K = np.asarray(c.tasks.gains.tilt_feedback)
        # the LQR feedback on (tilt, rate, CoM across the axis, its rate, momentum / (M g)), computed here
        red = refs["reduction"]
        x, xdot, Jg, _ = com_terms(c.tasks.model, inp.q, inp.v)
        n = red_axis.lever
        target = com_target(red_axis, c.tasks.model, inp.q)
        p_s = (red.N @ red.Y).T @ (red.M @ inp.v)
        state = np.concatenate(
            [inp.q[tilts], inp.v[tilts], n @ (x[:2] - target), n @ xdot[:2], p_s / (b.setup.model.robot_mass * GRAVITY)]
        )
        u = -K @ state
        assert np.allclose(vdot[tilts], u[: len(tilts)], rtol=0, atol=1e-9)
        # the CoM across the axis: J_g vdot + Jdot v is the feedback's CoM acceleration
        dg = com_terms(c.tasks.model, inp.q, inp.v)[3]
        assert np.allclose(n @ (Jg[:2] @ vdot + dg[:2]), u[len(tilts) :], rtol=0, atol=1e-9)


def closed_form_in_cones(b) -> bool:
    """Whether the closed form's foot wrenches at the initial state are inside the cones."""
    from uneven.simulation.spatial.wrench import foot_wrenches

    s = b.setup
    out = b.controller.compute(sample(b))
    sol = plant_acceleration(b, out.tau)
    feet = foot_wrenches(s.scene, s.mode0, sol.force)
    return all(
        w.contact != "flat" or in_cone(w.force, w.moment, s.scene.robot.feet[i], s.support.mu, tol=-1e-9)
        for i, w in enumerate(feet)
    )


@pytest.mark.slow
@pytest.mark.parametrize("support", list(SUPPORTS))
@pytest.mark.parametrize("always_qp", [False, True])
def test_qp_with_inactive_limits_is_the_closed_form(support, always_qp):
    """No torque limit, no joint range: where the closed form's wrenches are inside the cones the QP gives its
    torques to 1e-9 (by its own closed form, and through ProxQP level by level); where they are not, the QP is
    solved (with the LQR tilt law every support's first command is inside them, the ball board's too)."""
    b = built(support)
    s = b.setup
    qpc = SpatialInertialCouplingQP(gains_of(b.controller_record), s, 0.002, math.inf, False, always_qp=always_qp)
    a = b.controller.compute(sample(b)).tau
    c = qpc.compute(sample(b)).tau
    inside = closed_form_in_cones(b)
    assert qpc.last["qp"] == (always_qp or not inside)
    if inside:
        assert np.abs(a - c).max() <= 1e-9 * np.abs(a).max()


def in_cone(force, moment, sole, mu, tol=1e-6):
    fx, fy, fz = force
    mx, my, _ = moment
    x0, x1, y0, y1 = sole.rectangle
    return (
        fz >= -tol
        and abs(fx) <= mu * fz / math.sqrt(2) + tol
        and abs(fy) <= mu * fz / math.sqrt(2) + tol
        and x0 * fz - tol <= -my <= x1 * fz + tol
        and y0 * fz - tol <= mx <= y1 * fz + tol
    )


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    raises=QPError,
    reason="known: with the LQR tilt law the first command needs 13.8 % of Talos's torques (mostly gravity), so "
    "only limits below that bind, and there ProxQP stops at its iteration limit on a lower level at t = 0 "
    "(torso at 12 and 12.5 %, posture at 13 %, at 0.008 s for 13.5 %): the QP's conditioning when limits bind",
)
def test_saturated_qp_keeps_torques_and_wrenches_inside_at_every_period():
    """Torque limits at 12 % of Talos's (the knees need 13.8 % at the start): the QP saturates, and every period
    stays within limits and cones."""
    scale = 0.12
    b = built("hinge", "inertial-coupling-qp", (f"controller.torque_limit_scale={scale}",))
    s = b.setup
    limit = scale * np.asarray(s.model.model.effortLimit)[list(s.model.actuated)]
    saturated = 0
    tr = simulate_spatial(s, b.controller, 0.02, 0.002, 10, falls=None)
    for k in range(len(tr.t)):
        assert np.all(np.abs(tr.tau_command[k]) <= limit + 1e-6)
        saturated += int(np.any(np.abs(tr.tau_command[k]) >= limit - 1e-2))  # at a limit to 10 mN m
        for foot in range(2):
            assert in_cone(tr.force[k, foot], tr.moment[k, foot], s.scene.robot.feet[foot], s.support.mu)
    assert saturated >= 3  # the limits were active: the test checks a saturated run


def test_an_infeasible_qp_names_the_constraint_family_and_returns_no_nan():
    b = built("hinge", "inertial-coupling-qp", ("controller.torque_limit_scale=0.01",))
    with pytest.raises(QPError) as info:
        b.controller.compute(sample(b))
    assert "torque limits" in str(info.value)
    assert "cannot hold" in str(info.value)


def rigid_tilt_inertia(b) -> float:
    """Robot and board, frozen, about the hinge (the world y through the origin): the composite rigid-body
    inertia of the whole scene at its CoM (``pin.ccrba``) moved to the axis [kg m^2]."""
    m = b.setup.model
    q = b.setup.q0
    pin.ccrba(m.model, m.data, q, np.zeros(m.nv))
    Ig = m.data.Ig
    c = pin.centerOfMass(m.model, m.data, q)
    a = np.array([0.0, 1.0, 0.0])
    return float(a @ Ig.inertia @ a + Ig.mass * np.linalg.norm(np.cross(a, c)) ** 2)


def test_automatic_gains_follow_the_rule():
    b = built("hinge")
    sc = axis_scales(b.setup)
    J = rigid_tilt_inertia(b)
    assert sc.inertia == pytest.approx(J, rel=1e-9)
    lam = math.sqrt(sc.mass * GRAVITY * sc.height / J)
    wn = min(2.0 * lam, 0.1 / 0.002)
    k = b.controller_record
    assert k["natural_frequency"] == pytest.approx(wn, rel=1e-12)
    assert k["kpphi"] == pytest.approx(wn * wn) and k["kdphi"] == pytest.approx(2 * wn)
    wc = min(wn, math.sqrt(GRAVITY / sc.height))  # the CoM no faster than the pendulum of its height
    assert wc < wn  # Talos: 3.3 against 6.1 rad/s, the cap is what sets the CoM gains here
    assert k["kpx"] == pytest.approx(wc * wc) and k["kdx"] == pytest.approx(2 * wc) and k["kLx"] == pytest.approx(wn**3)
    assert k["kp_posture"] == pytest.approx(wn * wn / 4) and k["kd_posture"] == pytest.approx(wn)


def test_the_tilt_model_is_the_hinge_and_its_feedback_stabilises_it():
    """The linear model of Talos on talos-seesaw's hinge: the passive stiffness is the spring (2500 N m/rad,
    less the 2-kg board's own gravity), the damper 150 N m s/rad, the inertia that of the frozen robot and board
    about the axis; the LQR feedback recorded in run.json is the one of that model, and it is stable."""
    b = built("hinge")
    tm = tilt_model(b.setup)
    board = b.setup.support
    assert tm.stiffness[0, 0] == pytest.approx(2500.0 - board.mass * GRAVITY * (board.height - 0.01), rel=1e-6)
    assert tm.damping[0, 0] == pytest.approx(150.0, rel=1e-9)
    assert tm.inertia[0, 0] == pytest.approx(rigid_tilt_inertia(b), rel=1e-9)
    assert tm.lean[0, 0] == pytest.approx(axis_scales(b.setup).height, rel=1e-3)  # x = h sigma, frozen
    assert np.allclose(np.asarray(b.controller_record["tilt_feedback"]), tm.K, rtol=1e-12, atol=0)
    assert np.linalg.eigvals(tm.A - tm.B @ tm.K).real.max() < -1.0


@pytest.mark.slow
@pytest.mark.parametrize(
    ("support", "ctype"),
    [(s, c) for s in SUPPORTS for c in sorted(SPATIAL_CONTROLLER_TYPES)],
)
def test_every_controller_runs_on_every_support(support, ctype):
    b = built(support, ctype)
    # the fall criteria off: this checks that each controller runs; on the ball board and the deck the
    # inertial-coupling laws' first command already lifts or tips a foot (an outcome, reported, not tested here)
    tr = simulate_spatial(b.setup, b.controller, 0.006, 0.002, 10, falls=None)
    assert tr.complete and np.all(np.isfinite(tr.tau))


#: the built-ins the default controller brings back to rest, and the shortest duration (a few tenths of a second
#: past the measured time from which the strict criteria hold to the end: 1.45 s, 2.57 s, 2.13 s)
RECOVERING = {"talos-seesaw": 2.0, "talos-seesaw-roll": 3.0, "g1-seesaw": 2.6}
NOT_YET = {
    "icub-seesaw": "known: on the rolling seesaw iCub balances its 3 s but the tilt decays slowly (1 deg to "
    "0.25 deg at 3 s, far slower than the LQR's model poles) and the joints still move at 0.043 rad/s",
    "talos-toes": "known: on the toe lines the CoM loop holds the CoM 6.6 cm behind the toes by the reaction "
    "(21 N m s of centroidal momentum by 0.32 s) instead of letting the heels drop; the left foot slips at 0.326 s",
}


def strictly_recovered(res) -> None:
    """The run's status is recovered, and the summary's figures say why (the bounds checked here too)."""
    s = res.summary
    assert s["status"] == "recovered", s.get("failure") or s["final"]
    f = s["final"]
    assert f["tilt_error"] <= math.radians(0.1) and f["com_offset"] <= 1e-3
    assert f["max_abs_joint_velocity"] <= 1e-2 and f["max_abs_stage_rate"] <= 1e-2


@pytest.mark.slow
@pytest.mark.parametrize("name", list(RECOVERING))
def test_default_controller_recovers_from_one_degree(name):
    """Empty [controller]: board level, CoM over the axis, joints at rest, no failure criterion crossed."""
    from uneven.studies.spatial_run import run_spatial

    res = run_spatial(load_scenario(name, ["controller={}", f"duration={RECOVERING[name]}"]), raise_on_failure=False)
    strictly_recovered(res)


@pytest.mark.slow
@pytest.mark.parametrize(
    "name", [pytest.param(n, marks=pytest.mark.xfail(strict=True, reason=why)) for n, why in NOT_YET.items()]
)
def test_default_controller_on_the_other_builtins(name):
    """The same on the scenario's own duration (iCub 3 s, about 30 s of CPU; the toes stop at 0.326 s)."""
    from uneven.studies.spatial_run import run_spatial

    strictly_recovered(run_spatial(load_scenario(name, ["controller={}"]), raise_on_failure=False))


@pytest.mark.slow
def test_default_controller_balances_on_the_moving_deck():
    """talos-deck moves for the whole run (a 0.5-Hz pitch and surge), so rest is out of reach: the default
    controller keeps every failure criterion (CoP in the soles, no lift, no slip) through the deck's largest
    pitch (1 deg at 0.5 s) and back, the CoM within 2 cm of the feet's midpoint (its 3-s run completes too)."""
    from uneven.studies.spatial_run import run_spatial

    res = run_spatial(load_scenario("talos-deck", ["controller={}", "duration=1.0"]), raise_on_failure=False)
    assert res.summary["completed"], res.summary["failure"]
    assert res.summary["final"]["com_offset"] <= 0.02
    assert np.abs(res.trajectory.cop[:, :, 0]).max() <= 0.06  # the soles reach 0.096 m (toe) and -0.107 m (heel)


def humanoid_urdf(thigh: float = 0.42, shank: float = 0.44, hip: float = 0.1, chest: float = 24.0) -> str:
    """A humanoid none of the built-ins is: box links, a pelvis, a ``torso_joint`` pitching a heavy chest, two
    6-joint legs (longer shanks than thighs), box feet with a ``*_sole`` frame 6 cm under the ankle."""

    def link(name: str, mass: float, size: tuple, com: tuple = (0.0, 0.0, 0.0)) -> str:
        a, b_, c = size
        i = (mass * (b_ * b_ + c * c) / 12, mass * (a * a + c * c) / 12, mass * (a * a + b_ * b_) / 12)
        return (
            f'<link name="{name}"><inertial><origin xyz="{com[0]} {com[1]} {com[2]}"/><mass value="{mass}"/>'
            f'<inertia ixx="{i[0]}" iyy="{i[1]}" izz="{i[2]}" ixy="0" ixz="0" iyz="0"/></inertial></link>'
        )

    def joint(name: str, parent: str, child: str, xyz: tuple, axis: str, lo: float = -2.5) -> str:
        return (
            f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}"/><axis xyz="{axis}"/>'
            f'<limit lower="{lo}" upper="2.5" effort="400" velocity="20"/></joint>'
        )

    parts = [
        link("pelvis", 9.0, (0.2, 0.25, 0.12)),
        link("chest", chest, (0.25, 0.35, 0.5), (0.0, 0.0, 0.25)),
        joint("torso_joint", "pelvis", "chest", (0.0, 0.0, 0.08), "0 1 0"),
    ]
    for s, y in (("left", hip), ("right", -hip)):
        parts += [
            link(f"{s}_hip1", 0.8, (0.06, 0.06, 0.06)),
            link(f"{s}_hip2", 0.8, (0.06, 0.06, 0.06)),
            link(f"{s}_thigh", 5.5, (0.1, 0.1, thigh), (0.0, 0.0, -thigh / 2)),
            link(f"{s}_shank", 3.5, (0.08, 0.08, shank), (0.0, 0.0, -shank / 2)),
            link(f"{s}_ankle", 0.4, (0.05, 0.05, 0.05)),
            link(f"{s}_foot", 1.1, (0.22, 0.11, 0.04), (0.03, 0.0, -0.04)),
            f'<link name="{s}_sole"/>',
            joint(f"{s}_hip_yaw", "pelvis", f"{s}_hip1", (0.0, y, -0.06), "0 0 1"),
            joint(f"{s}_hip_roll", f"{s}_hip1", f"{s}_hip2", (0.0, 0.0, 0.0), "1 0 0"),
            joint(f"{s}_hip_pitch", f"{s}_hip2", f"{s}_thigh", (0.0, 0.0, 0.0), "0 1 0"),
            joint(f"{s}_knee", f"{s}_thigh", f"{s}_shank", (0.0, 0.0, -thigh), "0 1 0", lo=0.0),
            joint(f"{s}_ankle_pitch", f"{s}_shank", f"{s}_ankle", (0.0, 0.0, -shank), "0 1 0"),
            joint(f"{s}_ankle_roll", f"{s}_ankle", f"{s}_foot", (0.0, 0.0, 0.0), "1 0 0"),
            f'<joint name="{s}_sole_joint" type="fixed"><parent link="{s}_foot"/><child link="{s}_sole"/>'
            '<origin xyz="0 0 -0.06"/></joint>',
        ]
    return '<?xml version="1.0"?><robot name="stilts">' + "".join(parts) + "</robot>"


@pytest.mark.slow
def test_default_controller_recovers_a_robot_of_its_own_from_one_degree(tmp_path):
    """A 63-kg robot with a 24-kg chest on 0.86-m legs (Talos: 0.9 m of CoM height, no such chest), knees bent,
    on a 1500 N m/rad hinge tilted 1 deg, with an empty [controller]: it recovers in the strict sense (measured
    from 1.49 s on; tilt 4.3e-5 rad, CoM 2.0e-5 m from the axis at 3 s)."""
    from uneven.studies.spatial_run import run_spatial

    (tmp_path / "stilts.urdf").write_text(humanoid_urdf())
    bent = {"hip_pitch": -0.3, "knee": 0.6, "ankle_pitch": -0.3}
    posture = ", ".join(f"{s}_{j} = {v}" for s in ("left", "right") for j, v in bent.items())
    sole = "[-0.08, 0.14, -0.055, 0.055]"
    path = tmp_path / "stilts.toml"
    path.write_text(
        f"""name = "stilts-seesaw"
model = "spatial"
duration = 2.0
control_period = 0.002
substeps = 10

[robot]
urdf = "stilts.urdf"
feet = {{ left = "left_sole", right = "right_sole" }}
soles = {{ left_sole = {sole}, right_sole = {sole} }}
posture = {{ {posture} }}

[support]
type = "board"
kind = "hinge"
tilt_deg = 1.0
stiffness = 1500.0
damping = 100.0

[controller]
"""
    )
    res = run_spatial(load_scenario(str(path), []), raise_on_failure=False)
    assert res.build.controller_record["type"] == SPATIAL_DEFAULT_TYPE
    strictly_recovered(res)
