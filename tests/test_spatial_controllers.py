"""The spatial balance controllers: reduction, closed form vs QP, limits and cones, infeasibility, gains, registry."""

from __future__ import annotations

import functools
import math

import numpy as np
import pinocchio as pin
import pytest

from uneven.controllers.base import SpatialControllerType
from uneven.controllers.spatial_gains import axis_scales
from uneven.controllers.spatial_inertial_coupling import gains_of
from uneven.controllers.spatial_inertial_coupling_qp import SpatialInertialCouplingQP
from uneven.controllers.spatial_joint_pd import SpatialControlInput
from uneven.controllers.spatial_registry import DEFAULT_TYPE as SPATIAL_DEFAULT_TYPE
from uneven.controllers.spatial_registry import SPATIAL_CONTROLLER_TYPES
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


def plant_acceleration(b, tau, q=None, v=None):
    s = b.setup
    q = s.q0 if q is None else q
    v = s.v0 if v is None else v
    full = np.zeros(s.model.nv)
    full[list(s.model.actuated)] = tau
    full[: s.scene.nq_stage] += s.support.stage_force(q, v)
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
    """The reduction is the plant's dynamics: the torque gives exactly the accelerations the law chose."""
    b = built(support)
    s = b.setup
    v = s.v0 + 0.0
    out = b.controller.compute(sample(b, v=v))
    sol = plant_acceleration(b, out.tau, v=v)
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
        g = c.tasks.gains
        q, v = inp.q, inp.v
        ref = -g.kpphi * q[list(red_axis.tilts)] - g.kdphi * v[list(red_axis.tilts)]
        assert np.allclose(vdot[list(red_axis.tilts)], ref, rtol=0, atol=1e-9)


BALL_QP = pytest.mark.xfail(
    strict=True,
    raises=QPError,
    reason="known: on the ball board the closed form's CoP is outside a sole, and ProxQP reaches its iteration "
    "limit on the posture level (a QPError naming the families, not a wrong torque)",
)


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
@pytest.mark.parametrize("support", [pytest.param(s, marks=BALL_QP) if s == "ball" else s for s in SUPPORTS])
@pytest.mark.parametrize("always_qp", [False, True])
def test_qp_with_inactive_limits_is_the_closed_form(support, always_qp):
    """No torque limit, no joint range: where the closed form's wrenches are inside the cones the QP gives its
    torques to 1e-9 (by its own closed form, and through ProxQP level by level); where they are not (Talos on a
    ball board: a CoP at the sole's edge) the QP is solved."""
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
def test_saturated_qp_keeps_torques_and_wrenches_inside_at_every_period():
    """Torque limits at 25 % of Talos's (the knees need 32 % at the start): the QP saturates, and every period
    stays within limits and cones."""
    scale = 0.25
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
    assert (
        k["kpx"] == pytest.approx(3 * wn * wn)
        and k["kdx"] == pytest.approx(3 * wn)
        and k["kLx"] == pytest.approx(wn**3)
    )
    assert k["kp_posture"] == pytest.approx(wn * wn / 4) and k["kd_posture"] == pytest.approx(wn)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("support", "ctype"),
    [
        pytest.param(s, c, marks=BALL_QP) if (s, c) == ("ball", "inertial-coupling-qp") else (s, c)
        for s in SUPPORTS
        for c in sorted(SPATIAL_CONTROLLER_TYPES)
    ],
)
def test_every_controller_runs_on_every_support(support, ctype):
    b = built(support, ctype)
    # the fall criteria off: this checks that each controller runs; on the ball board and the deck the
    # inertial-coupling laws' first command already lifts or tips a foot (an outcome, reported, not tested here)
    tr = simulate_spatial(b.setup, b.controller, 0.006, 0.002, 10, falls=None)
    assert tr.complete and np.all(np.isfinite(tr.tau))


BUILTINS = ("talos-seesaw", "talos-seesaw-roll", "g1-seesaw", "icub-seesaw", "talos-toes", "talos-deck")


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="not yet: on the boards the CoM and tilt loops hold, but the momentum they leave in the joints "
    "(the torso or pelvis turning as a reaction wheel) is not brought back to rest (see the report of branch q22)",
)
@pytest.mark.parametrize("name", BUILTINS)
def test_default_controller_recovers_from_one_degree(name):
    from uneven.studies.spatial_run import run_spatial

    res = run_spatial(load_scenario(name, ["controller={}"]), raise_on_failure=False)
    assert res.summary["status"] == "recovered"
