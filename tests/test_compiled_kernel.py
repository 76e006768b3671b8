"""The compiled engine's planar dynamics against Pinocchio (the source of truth), to 1e-12."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import random_state, random_torque
from uneven.model.planar import NB, PHI, XF, PlanarModel
from uneven.model.robot import Joint, Link, Robot
from uneven.simulation import engine

pytestmark = pytest.mark.skipif(engine.UNAVAILABLE is not None, reason=str(engine.UNAVAILABLE))

TOL = 1e-12


def links(model: PlanarModel) -> list[list[float]]:
    return [[k.effective_mass, k.length, k.com, k.effective_inertia, k.com_normal] for k in model.robot.links]


def rel(a: np.ndarray, b: np.ndarray) -> float:
    """Max-norm difference relative to the reference's size (absolute below 1)."""
    return float(np.abs(a - b).max() / max(1.0, np.abs(b).max()))


def check_against_pinocchio(model: PlanarModel, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> None:
    table = links(model)
    m, d = model.model, model.data
    H, nle, g = engine._engine.terms(table, q, v)
    assert rel(H, model.mass_matrix(q)) <= TOL  # crba
    assert rel(nle, pin.nonLinearEffects(m, d, q, v)) <= TOL  # rnea at zero acceleration
    assert rel(g, pin.computeGeneralizedGravity(m, d, q)) <= TOL
    a = np.random.default_rng(1).normal(size=model.nv)
    assert rel(H @ a + nle, pin.rnea(m, d, q, v, a)) <= TOL  # rnea
    c, vc, J = engine._engine.com(table, q, v)
    pc, pvc = model.com(q, v)
    assert rel(c, pc) <= TOL and rel(vc, pvc) <= TOL
    assert rel(J, pin.jacobianCenterOfMass(m, d, q)[[0, 2]]) <= TOL
    for locked in ((), (XF,), (XF, PHI)):
        vl = v.copy()
        vl[list(locked)] = 0.0
        free = [i for i in range(model.nv) if i not in locked]
        cond = np.linalg.cond(model.mass_matrix(q)[np.ix_(free, free)])
        if not cond < 1e12:  # e.g. a massless foot of zero length: no forward dynamics to compare
            continue
        ref = model.forward_dynamics(q, vl, tau, locked)  # aba (on the locked model)
        mine = engine._engine.forward_dynamics(table, q, vl, tau, list(locked))
        # backward error in Pinocchio's own equation of motion: rnea(q, v, a_mine) = tau on the free rows
        Hf = model.mass_matrix(q)
        residual = pin.rnea(m, d, q, vl, mine)[free] - tau[free]
        scale = np.abs(tau).max() + np.abs(Hf).max() * np.abs(mine).max() + np.abs(nle).max()
        assert np.abs(residual).max() <= TOL * scale
        # forward error: that of any backward-stable solve, eps x condition number
        assert np.abs(mine - ref).max() <= max(TOL, 1e-15 * cond) * max(1.0, np.abs(ref).max())
        assert np.all(mine[list(locked)] == 0.0)


def test_builtin_robots_match_pinocchio(model, rng):
    for _ in range(20):
        q, v = random_state(model, rng)
        check_against_pinocchio(model, q, v, random_torque(model, rng))


def test_builtin_robots_aba_to_1e12_in_their_scenarios():
    """At the states the paper's runs go through, aba itself (not only its residual) agrees to 1e-12."""
    from uneven.studies.run import run

    for name in ("rotating-surface", "jointed-toe"):
        result = run(name, ["engine=compiled", "duration=0.5"])
        model, traj = result.setup.model, result.trajectory
        locked = (XF,)
        for k in range(0, len(traj.t), 25):
            q, v = traj.q[k], traj.v[k]
            tau = np.concatenate([np.zeros(NB), traj.tau[k]])
            ref = model.forward_dynamics(q, v, tau, locked)
            mine = engine._engine.forward_dynamics(links(model), q, v, tau, list(locked))
            assert rel(mine, ref) <= TOL


positive = st.floats(min_value=1e-3, max_value=10.0, allow_nan=False)
length = st.floats(min_value=0.0, max_value=1.0, allow_nan=False)


@st.composite
def robots(draw):
    n = draw(st.integers(min_value=1, max_value=5))
    out = []
    for i in range(n + 1):
        massless = i == 0 and draw(st.booleans())
        normal = draw(st.floats(-0.2, 0.2))
        out.append(
            Link(
                f"l{i}",
                draw(positive),
                draw(length),
                draw(st.floats(-0.5, 1.0)),
                draw(positive) * 1e-2,
                massless,
                com_normal=normal,
            )
        )
    return Robot("random", tuple(out), tuple(Joint(f"j{i}") for i in range(n)))


@pytest.mark.slow
@settings(max_examples=40, deadline=None, derandomize=True)
@given(robots(), st.integers(min_value=0, max_value=2**32 - 1))
def test_random_link_tables_match_pinocchio(robot, seed):
    model = PlanarModel(robot)
    rng = np.random.default_rng(seed)
    q, v = random_state(model, rng)
    check_against_pinocchio(model, q, v, random_torque(model, rng))


# --- pushes: the link-point Jacobian and the integrator's J^T f -------------------------------------
def frame_jacobian(model: PlanarModel, q: np.ndarray, link: int, point: tuple[float, float]) -> np.ndarray:
    """Pinocchio's frame Jacobian (world x, z rows) of an operational frame at ``point`` on ``link``."""
    m = pin.Model(model.model)
    name = "phi" if link == 0 else model.robot.joints[link - 1].name
    placement = pin.SE3(np.eye(3), np.array([point[0], 0.0, point[1]]))
    frame = m.addFrame(pin.Frame("push_point", m.getJointId(name), placement, pin.FrameType.OP_FRAME))
    d = m.createData()
    return pin.computeFrameJacobian(m, d, q, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[[0, 2]]


def check_point_jacobians(model: PlanarModel, q: np.ndarray, rng: np.random.Generator) -> None:
    table = links(model)
    for link in range(len(model.robot.links)):
        point = (float(rng.uniform(-0.5, 1.0)), float(rng.uniform(-0.3, 0.3)))
        mine = engine._engine.link_point_jacobian(table, q, link, *point)
        ref = frame_jacobian(model, q, link, point)
        assert rel(mine, ref) <= TOL
        assert rel(mine, model.link_point_jacobian(q, link, np.array(point))) <= TOL  # the Python plant's


def test_link_point_jacobian_matches_pinocchio_on_the_builtin_robots(model, rng):
    for _ in range(20):
        q, _ = random_state(model, rng)
        check_point_jacobians(model, q, rng)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(robots(), st.integers(min_value=0, max_value=2**32 - 1))
def test_link_point_jacobian_matches_pinocchio_on_random_link_tables(robot, seed):
    model = PlanarModel(robot)
    rng = np.random.default_rng(seed)
    q, _ = random_state(model, rng)
    check_point_jacobians(model, q, rng)


times = st.floats(min_value=0.0, max_value=0.05, allow_nan=False)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(
    st.integers(min_value=0, max_value=30),
    st.sampled_from([0.001, 0.002, 0.005]),
    st.integers(min_value=1, max_value=20),
    st.lists(st.tuples(times, st.floats(min_value=1e-6, max_value=0.02)), max_size=4),
    st.booleans(),
)
def test_segments_are_the_python_segments(k, period, substeps, intervals, on_grid):
    """The compiled split of a period: the same cuts, lengths and step counts, bit for bit."""
    from uneven.disturbances.push import Push, segments

    t0 = k * period
    if on_grid:  # starts and stops on substep boundaries and period ends, the rounding-prone cases
        h = period / substeps
        intervals = [(round(a / h) * h, max(1, round(d / h)) * h) for a, d in intervals]
    pushes = tuple(Push(1, (0.1, 0.0), (1.0, 0.0), a, a + d) for a, d in intervals)
    ref = segments(t0, period, substeps, pushes)
    rows = [[1.0, 0.1, 0.0, 1.0, 0.0, p.start, p.stop] for p in pushes]
    mine = engine._engine.segments(t0, period, substeps, rows)
    assert [(length, steps, tuple(pushes[i] for i in acting)) for length, steps, acting in mine] == ref


@settings(max_examples=200, deadline=None, derandomize=True)
@given(
    st.integers(min_value=0, max_value=30),
    st.sampled_from([0.001, 0.002, 0.005]),
    st.integers(min_value=1, max_value=20),
    st.lists(times, max_size=6),
    st.booleans(),
)
def test_split_period_is_the_python_split_period(k, period, substeps, breaks, on_grid):
    """Any break times (a push, a support motion's start): the same segments, breaks at their start included."""
    from uneven.core.timeline import split_period

    t0 = k * period
    if on_grid:
        h = period / substeps
        breaks = [round(t / h) * h for t in breaks] + [t0, t0 + period, t0 + 1e-13 * h]
    mine = engine._engine.split_period(t0, period, substeps, breaks)
    ref = split_period(t0, period, substeps, breaks)
    assert [(a, b, c, d, tuple(e)) for a, b, c, d, e in mine] == [tuple(s) for s in ref]


def advance_both(model, q, v, tau, locked, t0, period, substeps, pushes, gravity=9.81):
    """One period with pushes, nothing else acting: the compiled integrator and the Pinocchio plant."""
    from uneven.simulation.plants.base import PlantState
    from uneven.simulation.plants.pinocchio_plant import PinocchioPlant
    from uneven.supports.base import Mode

    rows = [[float(p.link), *p.point, *p.force, p.start, p.stop] for p in pushes]
    mine = engine._engine.advance(links(model), q, v, tau, list(locked), t0, period, substeps, rows, gravity)
    state, _ = PinocchioPlant(model, substeps, pushes).advance(
        PlantState(q, v, Mode("m", tuple(locked))), tau[NB:], t0, period
    )
    return mine, (state.q, state.v)


def test_the_compiled_integrator_applies_pushes_as_the_pinocchio_plant(model, rng):
    from uneven.disturbances.push import Push

    n_links = len(model.robot.links)
    first = 1 if model.robot.links[0].effective_mass == 0.0 else 0
    period, substeps = 0.002, 10
    for trial in range(10):
        q, v = random_state(model, rng, lock_xf=True)
        tau = random_torque(model, rng)
        t0 = 0.004 * trial
        pushes = (
            Push(int(rng.integers(first, n_links)), (0.1, 0.02), (5.0, -3.0), t0 + 0.00037, t0 + 0.0013),
            Push(n_links - 1, (0.05, -0.01), (-2.0, 1.0), t0 - 0.001, t0 + 0.0011),
        )
        for locked in ((XF,), (XF, PHI)):
            vl = v.copy()
            vl[list(locked)] = 0.0
            (qm, vm), (qr, vr) = advance_both(model, q, vl, tau, locked, t0, period, substeps, pushes)
            assert max(rel(qm, qr), rel(vm, vr)) <= 1e-11


def test_a_push_changes_the_horizontal_momentum_by_its_impulse_on_the_compiled_integrator():
    """Gravity off, zero torques, a massive foot, nothing locked: d(H[x_f] v) = F dt, to 1e-9."""
    from uneven.disturbances.push import Push
    from uneven.model.robot import load_robot

    model = PlanarModel(load_robot("tamegaya-table1").with_foot_massless(False))
    q = np.zeros(model.nv)
    q[1] = 1.6
    q[NB:] = [-0.2, 0.4, 2.9]
    v = np.zeros(model.nv)
    v[NB:] = [0.3, -0.5, 1.0]
    force, start, duration, period = 7.0, 0.0013, 0.0314, 0.002
    pushes = [[2.0, 0.2, 0.05, force, 0.0, start, start + duration]]
    p0 = float(model.mass_matrix(q)[XF] @ v)
    zero = np.zeros(model.nv)
    for k in range(20):  # 40 ms: before, during and after the push
        q, v = engine._engine.advance(links(model), q, v, zero, [], k * period, period, 10, pushes, 0.0)
    assert float(model.mass_matrix(q)[XF] @ v) - p0 == pytest.approx(force * duration, abs=1e-9)
    assert abs(v[XF]) > 1e-3  # the contact slid
    # and the pushed run is the Pinocchio plant's with gravity off
    ref = PlanarModel(model.robot)
    ref.model.gravity.linear[:] = 0.0
    from uneven.simulation.plants.base import PlantState
    from uneven.simulation.plants.pinocchio_plant import PinocchioPlant
    from uneven.supports.base import Mode

    state = PlantState(np.array([0.0, 1.6, -0.2, 0.4, 2.9]), np.array([0.0, 0.0, 0.3, -0.5, 1.0]), Mode("free", ()))
    plant = PinocchioPlant(ref, 10, (Push(2, (0.2, 0.05), (force, 0.0), start, start + duration),))
    for k in range(20):
        state, _ = plant.advance(state, np.zeros(3), k * period, period)
    assert max(rel(q, state.q), rel(v, state.v)) <= 1e-11


# --- support motion: the rheonomic forward dynamics -------------------------------------------------
def motion_specs(rng: np.random.Generator, coordinates: tuple[int, ...]) -> tuple[list[dict], dict[int, tuple]]:
    """Random sine and ramp profiles on ``coordinates`` for the engine, and (shape, values) to evaluate them."""
    out, ref = [], {}
    for c in coordinates:
        sine = bool(rng.integers(2))
        spec = {
            "coordinate": c,
            "shape": 0 if sine else 1,
            "start": float(rng.uniform(0.0, 0.5)),
            "amplitude": float(rng.uniform(-0.1, 0.1)),
            "omega": float(rng.uniform(0.5, 20.0)),
            "phase": float(rng.uniform(-np.pi, np.pi)),
            "rate": float(rng.uniform(-1.0, 1.0)),
        }
        out.append(spec)
        ref[c] = spec
    return out, ref


def prescribed_acceleration(spec: dict, t: float) -> float:
    if t < spec["start"]:
        return 0.0
    if spec["shape"] == 1:
        return 0.0
    return -spec["amplitude"] * spec["omega"] ** 2 * np.sin(spec["omega"] * (t - spec["start"]) + spec["phase"])


def test_rheonomic_accelerations_match_pinocchio(model, rng):
    """H_FF a_F = tau_F - nle_F - H_FP a_P with Pinocchio's CRBA and RNEA (the Python plant's prescribed_dynamics)."""
    check_rheonomic(model, rng, 20)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(robots(), st.integers(min_value=0, max_value=2**32 - 1))
def test_rheonomic_accelerations_match_pinocchio_on_random_link_tables(robot, seed):
    check_rheonomic(PlanarModel(robot), np.random.default_rng(seed), 2)


def check_rheonomic(model: PlanarModel, rng: np.random.Generator, n: int) -> None:
    table = links(model)
    for _ in range(n):
        q, v = random_state(model, rng)
        tau = random_torque(model, rng)
        t = float(rng.uniform(0.0, 1.0))
        for locked, coordinates in (((XF,), (XF,)), ((XF, PHI), (PHI,)), ((XF, PHI), (XF, PHI))):
            free = [i for i in range(model.nv) if i not in locked]
            cond = np.linalg.cond(model.mass_matrix(q)[np.ix_(free, free)])
            if not cond < 1e12:
                continue
            specs, ref = motion_specs(rng, coordinates)
            a_locked = {c: prescribed_acceleration(ref[c], t) for c in coordinates}
            mine = engine._engine.accel(table, q, v, tau, list(locked), t, specs)
            expected = model.prescribed_dynamics(q, v, tau, locked, a_locked)
            # backward error in Pinocchio's own equation of motion (rnea, the prescribed accelerations included)
            residual = pin.rnea(model.model, model.data, q, v, mine)[free] - tau[free]
            scale = np.abs(tau).max() + np.abs(model.mass_matrix(q)).max() * np.abs(mine).max()
            assert np.abs(residual).max() <= TOL * (
                scale + np.abs(pin.nonLinearEffects(model.model, model.data, q, v)).max()
            )
            # forward error: that of a backward-stable solve, eps x condition number
            assert np.abs(mine - expected).max() <= max(TOL, 1e-15 * cond) * max(1.0, np.abs(expected).max())
            assert all(abs(mine[c] - a_locked[c]) <= 1e-14 * max(1.0, abs(a_locked[c])) for c in coordinates)
            assert all(mine[i] == 0.0 for i in locked if i not in coordinates)
