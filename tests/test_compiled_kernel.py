"""The compiled engine's planar dynamics against Pinocchio (the source of truth), to 1e-12."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import random_state, random_torque
from uneven import engine
from uneven.dynamics import NB, PHI, XF, PlanarModel
from uneven.robot import Joint, Link, Robot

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
    from uneven.run import run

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


@settings(max_examples=40, deadline=None, derandomize=True)
@given(robots(), st.integers(min_value=0, max_value=2**32 - 1))
def test_random_link_tables_match_pinocchio(robot, seed):
    model = PlanarModel(robot)
    rng = np.random.default_rng(seed)
    q, v = random_state(model, rng)
    check_against_pinocchio(model, q, v, random_torque(model, rng))
