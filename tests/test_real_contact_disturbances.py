"""Disturbances on MuJoCo's real-contact plant (``contact.model = "real"``, ``mj_step``).

Pushes go through ``xfrc_applied``; a MuJoCo step the push covers in part gets
the force times the covered fraction. The physics check frees the robot
(gravity off, MuJoCo's contacts disabled, zero torques: nothing but the push
acts horizontally), so the chain's horizontal momentum must change by exactly
the push's impulse. With MuJoCo's RK4 integrator it does to 1e-9 (measured
1e-14; RK4's error is O(h^4)); the default ``implicitfast`` is first order
(semi-implicit Euler), and its error in the momentum balance is that of the
integrator: it halves with the time step and stays orders of magnitude below
the F h an impulse rounded to whole steps would be off by. The moment arm is
checked in closed loop on contact: the wrench at the body's centre of mass
equals the point Jacobian's ``J^T f`` applied as a generalized force.

Sensor noise, delay and model error act on the controller only; they are
checked here on this plant's own loop.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from uneven.disturbances.push import Push
from uneven.scenarios.build import build
from uneven.scenarios.load import load_scenario
from uneven.simulation.plants.base import PlantState
from uneven.simulation.plants.mujoco_plant import MujocoContactPlant, step_fraction
from uneven.studies.run import make_plant, run, simulate_setup

REAL = ["plant=mujoco", "contact.model=real"]
PERIOD = 0.002


def push(i: int, link: str, fx: float, fz: float, along: float, normal: float, start: float, duration: float):
    d = f"disturbance[{i}]"
    return [
        f"{d}.type=push",
        f"{d}.link={link}",
        f"{d}.force_x={fx!r}",
        f"{d}.force_z={fz!r}",
        f"{d}.along={along!r}",
        f"{d}.normal={normal!r}",
        f"{d}.start={start!r}",
        f"{d}.duration={duration!r}",
    ]


def rows(result) -> np.ndarray:
    tr = result.trajectory
    return np.column_stack([tr.q, tr.v, tr.tau, tr.tau_command, tr.com_x, tr.com_xdot])


def test_step_fraction_is_the_covered_part_of_the_step() -> None:
    p = Push(1, (0.0, 0.0), (1.0, 0.0), 0.01013, 0.01517)
    h = 2e-4
    assert step_fraction(p, 0.0098, h) == 0.0
    assert step_fraction(p, 0.0100, h) == pytest.approx(0.35, abs=1e-12)  # [0.0100, 0.0102): from 0.01013
    assert step_fraction(p, 0.0102, h) == 1.0  # exactly, when the push covers the step
    assert step_fraction(p, 0.0150, h) == pytest.approx(0.85, abs=1e-12)  # [0.0150, 0.0152): to 0.01517
    assert step_fraction(p, 0.0152, h) == 0.0
    steps = np.arange(100) * h
    assert sum(step_fraction(p, t, h) for t in steps) * h == pytest.approx(p.stop - p.start, abs=1e-15)


def free_plant(pushes: list[str], timestep: float, integrator: str):
    """The real-contact plant of rotating-surface with the pushes; gravity off, contacts off, joints moving."""
    sc = load_scenario(
        "rotating-surface",
        [*REAL, f"contact.timestep={timestep!r}", f"contact.integrator={integrator}", *pushes],
    )
    setup = build(sc)
    plant = make_plant(sc, setup)
    plant.mj.opt.gravity[:] = 0.0
    plant.mj.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    v = setup.v0.copy()
    v[2:] = [0.3, -0.5, 1.0]
    return sc, plant, PlantState(setup.q0, v, setup.mode0)


def momentum(plant) -> np.ndarray:
    """MuJoCo's horizontal and vertical momentum of the robot [N s]: the rows of its root slides x_f, z_f of M v."""
    m, d = plant.mj, plant.data
    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    return np.array([M[m.joint(name).dofadr[0]] @ d.qvel for name in ("x_f", "z_f")])


def momentum_change(pushes: list[str], timestep: float, integrator: str, duration: float = 0.04) -> np.ndarray:
    _, plant, state = free_plant(pushes, timestep, integrator)
    tau = np.zeros(len(state.v) - 2)
    plant.reset(state, tau)
    p0 = momentum(plant)
    for k in range(int(round(duration / PERIOD))):
        state, _ = plant.advance(state, tau, k * PERIOD, PERIOD)
    return momentum(plant) - p0


#: two pushes starting and stopping inside MuJoCo steps (0.2 ms) and inside control periods
PUSHES = [
    *push(0, "body", 7.0, 0.0, 0.2, 0.05, 0.01013, 0.01507),
    *push(1, "arm", -3.0, 2.0, 0.1, -0.02, 0.0051, 0.0123),
]
IMPULSE = np.array([7.0 * 0.01507 - 3.0 * 0.0123, 2.0 * 0.0123])


@pytest.mark.parametrize("timestep", [2e-4, 1e-4])
def test_a_push_changes_the_free_robots_momentum_by_its_impulse(timestep: float) -> None:
    change = momentum_change(PUSHES, timestep, "RK4")
    assert np.abs(change - IMPULSE).max() <= 1e-9
    assert abs(IMPULSE[0]) > 1e-3  # a push the test can see


def test_rounding_the_pushs_ends_to_whole_steps_would_miss_the_impulse(monkeypatch) -> None:
    """Why the covered fraction: a push switched on or off for whole steps is off by up to F h per end."""
    import uneven.simulation.plants.mujoco_plant as mujoco_plant

    monkeypatch.setattr(mujoco_plant, "step_fraction", lambda p, t, h: float(p.start <= t + 0.5 * h < p.stop))
    error = np.abs(momentum_change(PUSHES, 2e-4, "RK4") - IMPULSE).max()
    assert 1e-5 < error <= 2 * (7.0 + 3.0 + 2.0) * 2e-4  # measured 7.9e-4 N s horizontally


def test_the_default_integrators_momentum_error_is_first_order_in_the_time_step() -> None:
    """implicitfast (semi-implicit Euler) does not conserve momentum exactly: its error halves with h.

    The push's impulse itself is exact (RK4 above, same forces); what remains is the
    integrator's error on the motion the push starts (at h = 0.2 ms: 1.3e-6 N s
    horizontally, 1.6e-4 N s vertically, measured).
    """
    errors = [np.abs(momentum_change(PUSHES, h, "implicitfast") - IMPULSE) for h in (2e-4, 1e-4, 5e-5)]
    for coarse, fine in zip(errors[:-1], errors[1:], strict=True):
        assert np.all((0.45 <= fine / coarse) & (fine / coarse <= 0.55))
    assert errors[0][0] <= 1e-2 * 7.0 * 2e-4  # horizontal: far below F h, a push's end rounded to a whole step


@pytest.mark.slow
@pytest.mark.parametrize(
    ("scenario", "controller", "fx"),
    [("rotating-surface", ["controller.type=inertial-coupling-qp"], 5.0), ("jointed-toe", [], -5.0)],
)
def test_a_push_moves_the_standing_robot_and_a_zero_push_changes_nothing(scenario, controller, fx) -> None:
    """Rocking board and step edge (the jointed toe with its own controller, its heel landing by contact)."""
    base = ["duration=0.4", *controller, *REAL]
    plain = run(scenario, base)
    zero = run(scenario, [*base, *push(0, "body", 0.0, 0.0, 0.3, 0.0, 0.1, 0.05)])
    pushed = run(scenario, [*base, *push(0, "body", fx, 0.0, 0.2, 0.0, 0.10013, 0.05)])
    again = run(scenario, [*base, *push(0, "body", fx, 0.0, 0.2, 0.0, 0.10013, 0.05)])
    assert pushed.scenario.resolved["contact"]["model"] == "real" and pushed.plant.name == "mujoco-contact"
    assert np.array_equal(rows(plain), rows(zero))
    assert np.array_equal(rows(pushed), rows(again))  # same inputs, same bits
    k = int(round(0.1 / PERIOD))
    assert np.array_equal(rows(plain)[: k + 1], rows(pushed)[: k + 1])  # nothing before the push
    assert np.abs(pushed.trajectory.q[k + 2 :] - plain.trajectory.q[k + 2 :]).max() > 1e-4
    assert [e.name for e in pushed.trajectory.events] == [e.name for e in plain.trajectory.events]


@pytest.mark.slow
def test_a_push_that_topples_the_robot_is_a_fall_with_when_where_and_why() -> None:
    base = ["duration=1.0", "controller.type=inertial-coupling-qp", *REAL]
    survived = run("rotating-surface", [*base, *push(0, "body", 5.0, 0.0, 0.3, 0.0, 0.10013, 0.05)])
    assert survived.error is None and survived.summary.get("failure") is None
    hard = push(0, "body", 40.0, 0.0, 0.3, 0.0, 0.10013, 0.1)
    # the plain law keeps computing torques and the robot falls (CoM height, 0.218 s); the QP, whose constraints
    # (joint ranges, the pivot's force in its cone) cannot all hold any more, stops first with qp_failed (0.12 s)
    plain = ["duration=1.0", "controller.type=inertial-coupling", *REAL]
    for overrides, reason in ((plain, "fell"), (base, "qp_failed")):
        stopped = run("rotating-surface", [*overrides, *hard], raise_on_failure=False)
        failure = stopped.summary["failure"]
        assert stopped.error is not None and failure["reason"] == reason
        # a fall is the recorded state; a failed QP leaves the last sample whose command it computed, one period before
        last = stopped.trajectory.t[-1] + (PERIOD if reason == "qp_failed" else 0.0)
        assert 0.10013 < failure["time"] < 0.5 and failure["time"] == pytest.approx(last)
        assert failure["where"] and failure["quantity"] and failure["detail"]
        assert f"t = {failure['time']:.6f} s" in str(stopped.error)
    assert failure["where"] == "inertial-coupling-qp level CoM" and "PRIMAL_INFEASIBLE" in failure["detail"]


NOISE = [
    "disturbance[0].type=sensor-noise",
    "disturbance[0].std_phi_deg=0.05",
    "disturbance[0].std_theta_deg=0.02",
    "disturbance[0].std_dphi_deg_s=0.5",
    "disturbance[0].std_com_x=1e-4",
]


@pytest.mark.slow
def test_sensor_noise_on_real_contact_same_seed_same_run() -> None:
    base = ["duration=0.3", "controller.type=inertial-coupling-qp", *REAL]
    plain = run("rotating-surface", base)
    zero = run("rotating-surface", [*base, "disturbance[0].type=sensor-noise"])
    a = run("rotating-surface", [*base, *NOISE])
    b = run("rotating-surface", [*base, *NOISE])
    c = run("rotating-surface", [*base, *NOISE, "disturbance[0].seed=1"])
    assert a.plant.name == "mujoco-contact"
    assert np.array_equal(rows(plain), rows(zero))
    assert np.array_equal(rows(a), rows(b))
    assert np.array_equal(np.array(a.setup.controller.errors), np.array(b.setup.controller.errors))
    assert not np.array_equal(rows(a), rows(c)) and not np.array_equal(rows(a), rows(plain))
    # what the controller saw minus the truth is the seeded draws (phi column), not a change of the plant
    err = np.array(a.setup.controller.errors)
    z = np.random.default_rng(0).standard_normal((len(err), 2 * 3 + 4))
    assert np.abs(err[:, 2] - z[:, 0] * np.radians(0.05)).max() <= 1e-15


class Recorder:
    """Records every ControlInput an inner controller gets."""

    def __init__(self, inner) -> None:
        self.inner, self.name, self.seen = inner, inner.name, []

    def compute(self, inp):
        self.seen.append(inp)
        return self.inner.compute(inp)


@pytest.mark.parametrize("periods", [1, 3])
def test_a_delay_on_real_contact_shows_the_controller_the_state_k_periods_old(periods: int) -> None:
    sc = load_scenario(
        "rotating-surface",
        ["duration=0.2", "controller.type=inertial-coupling-qp", *REAL, "disturbance[0].type=delay"]
        + [f"disturbance[0].periods={periods}"],
    )
    setup = build(sc)
    recorder = Recorder(setup.controller.inner)
    setup.controller.inner = recorder
    plant = make_plant(sc, setup)
    assert plant.name == "mujoco-contact"
    tr = simulate_setup(sc, setup, plant)
    seen_q = np.array([inp.q for inp in recorder.seen])
    shifted = np.maximum(np.arange(len(tr.t)) - periods, 0)
    assert len(seen_q) == len(tr.t) and np.array_equal(seen_q, tr.q[shifted])
    assert not np.array_equal(seen_q[periods + 1 :], tr.q[periods + 1 :])


@pytest.mark.slow
def test_model_error_on_real_contact_scales_the_controllers_robot_not_the_scene() -> None:
    error = [
        "disturbance[0].type=model-error",
        "disturbance[0].mass_scale=[1.0, 1.02, 0.98, 1.01]",
        "disturbance[0].com_offset=[0.0, 0.002, -0.003, 0.0]",
    ]
    base = ["duration=0.3", "controller.type=inertial-coupling-qp", *REAL]
    sc = load_scenario("rotating-surface", [*base, *error])
    setup = build(sc)
    plant = make_plant(sc, setup)
    body = sc.robot.links[1]
    assert plant.mj.body(body.name).mass[0] == pytest.approx(body.mass, rel=1e-12)  # MuJoCo's scene: the true robot
    assert setup.controller.model.robot.links[1].mass == pytest.approx(1.02 * body.mass, rel=1e-12)
    plain = run("rotating-surface", base)
    wrong = run("rotating-surface", [*base, *error])
    assert wrong.error is None and not np.array_equal(rows(plain), rows(wrong))
    assert np.array_equal(rows(wrong), rows(run("rotating-surface", [*base, *error])))


class JacobianPushes(MujocoContactPlant):
    """The same plant with the pushes as the generalized force ``J(q)^T f`` of the point (``mj_jac``)."""

    _added: np.ndarray | None = None
    _left: np.ndarray | None = None

    def apply_pushes(self, t: float) -> None:
        m, d = self.mj, self.data
        if self._left is not None and np.array_equal(d.qfrc_applied, self._left):
            d.qfrc_applied -= self._added  # the previous step's pushes (advance resets it every period)
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        added = np.zeros(m.nv)
        for p, body in zip(self.pushes, self._push_bodies, strict=True):
            point = d.xpos[body] + d.xmat[body].reshape(3, 3) @ np.array([p.point[0], 0.0, p.point[1]])
            jacp = np.zeros((3, m.nv))
            mujoco.mj_jac(m, d, jacp, None, point, body)
            added += jacp.T @ (step_fraction(p, t, self.timestep) * np.array([p.force[0], 0.0, p.force[1]]))
        d.qfrc_applied += added
        self._added, self._left = added, d.qfrc_applied.copy()


@pytest.mark.slow
def test_the_wrench_at_the_body_com_is_the_points_jacobian_force_in_closed_loop_on_contact() -> None:
    """xfrc_applied (force at xipos plus the moment (p - xipos) x f) against J(p)^T f, standing on the board.

    Both are the same generalized force at the step's configuration, so the runs
    (controller, contact, gravity, two pushes with normal offsets, ends inside
    steps) agree to rounding: measured 2e-14 in q. (With MuJoCo's RK4 they differ by
    O(h) within each step, where the body turns under a fixed moment.)
    """
    pushes = [
        *push(0, "body", 5.0, -3.0, 0.1, 0.04, 0.10013, 0.05),
        *push(1, "arm", -2.0, 0.0, 0.15, -0.03, 0.0511, 0.0833),
    ]
    sc = load_scenario("rotating-surface", ["duration=0.3", "controller.type=inertial-coupling-qp", *REAL, *pushes])
    runs = []
    for cls in (MujocoContactPlant, JacobianPushes):
        setup = build(sc)
        plant = cls(setup.model, sc.resolved["support"], sc.resolved["contact"], setup.pushes)
        runs.append(simulate_setup(sc, setup, plant))
    a, b = runs
    assert len(a.t) == len(b.t) == 151
    assert np.abs(a.q - b.q).max() <= 1e-10 and np.abs(a.v - b.v).max() <= 1e-9
    plain = run("rotating-surface", ["duration=0.3", "controller.type=inertial-coupling-qp", *REAL]).trajectory
    assert np.abs(a.q - plain.q).max() > 1e-2  # the pushes act
