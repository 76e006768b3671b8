"""Dynamics on Pinocchio, cross-checked against independent computations."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from conftest import random_state, random_torque
from uneven.model.planar import NB, PHI, XF, PlanarModel
from uneven.model.robot import Joint, Link, Robot
from uneven.scenarios.keys import TOP
from uneven.simulation.plants.base import PlantState
from uneven.simulation.plants.pinocchio_plant import PinocchioPlant
from uneven.supports import RotatingSurface

SAMPLES = 20


def test_crba_equals_rnea_columns(model, rng):
    """H[:, i] = RNEA(q, 0, e_i) - RNEA(q, 0, 0) to 1e-12."""
    for _ in range(SAMPLES):
        q, _ = random_state(model, rng)
        H = model.mass_matrix(q)
        zero = np.zeros(model.nv)
        g = model.inverse_dynamics(q, zero, zero)
        cols = np.column_stack([model.inverse_dynamics(q, zero, e) - g for e in np.eye(model.nv)])
        assert np.abs(H - cols).max() <= 1e-12


def test_mass_matrix_symmetric_positive_definite(model, rng):
    for _ in range(SAMPLES):
        q, _ = random_state(model, rng)
        H = model.mass_matrix(q)
        assert np.array_equal(H, H.T)
        assert np.linalg.eigvalsh(H).min() > 0.0


def _assert_same_solution(H, rhs, a, expected):
    """Backward error of ``a`` at 1e-12 always; forward agreement at 1e-12 where H is well conditioned.

    With a massless foot and a free x_f, H is nearly singular at some postures
    (cond up to 1e13: x_f and phi then move the ankle the same way), where two
    correct solvers legitimately differ by cond(H) * eps; the backward error is
    the conditioning-free statement that ``a`` solves the system.
    """
    scale = np.abs(rhs).max() + np.abs(H).max() * np.abs(a).max()
    assert np.abs(H @ a - rhs).max() <= 1e-12 * scale
    if np.linalg.cond(H) < 1e3:
        assert np.abs(a - expected).max() <= 1e-12 * max(1.0, np.abs(expected).max())


def test_forward_dynamics_equals_solve_crba(model, rng):
    """ABA (free) and the locked-base ABA models against solve(CRBA, tau - nle)."""
    well_conditioned = 0
    for _ in range(SAMPLES):
        q, v = random_state(model, rng)
        tau = random_torque(model, rng)
        H = model.mass_matrix(q)
        nle = pin.nonLinearEffects(model.model, model.data, q, v)
        a = model.forward_dynamics(q, v, tau)
        _assert_same_solution(H, tau - nle, a, np.linalg.solve(H, tau - nle))
        for locked in ((XF,), (XF, PHI)):
            vl = v.copy()
            vl[list(locked)] = 0.0
            nle = pin.nonLinearEffects(model.model, model.data, q, vl)
            free = [i for i in range(model.nv) if i not in locked]
            Hf, rhs = H[np.ix_(free, free)], (tau - nle)[free]
            a = model.forward_dynamics(q, vl, tau, locked)
            assert np.all(a[list(locked)] == 0.0)
            _assert_same_solution(Hf, rhs, a[free], np.linalg.solve(Hf, rhs))
            well_conditioned += np.linalg.cond(Hf) < 1e3
    assert well_conditioned >= SAMPLES  # the forward comparison really ran


def test_h_f11_is_total_mass(model, rng):
    q, v = random_state(model, rng)
    expected = sum(link.effective_mass for link in model.robot.links)
    assert model.terms(q, v).H_f[0, 0] == pytest.approx(expected, rel=1e-14)
    assert model.total_mass == pytest.approx(expected, rel=1e-14)
    assert abs(model.terms(q, v).g_f[0]) <= 1e-12  # gravity has no horizontal component


def double_pendulum_terms(m1, l1, c1, I1, m2, c2, I2, q, v, grav=9.81):
    """Closed form for a compound double pendulum on a cart coordinate x_f (angles from +x, CCW)."""
    _, q1, q2 = q
    _, d1, d2 = v
    s1, s12, c1_, c12 = np.sin(q1), np.sin(q1 + q2), np.cos(q1), np.cos(q1 + q2)
    M = np.zeros((3, 3))
    M[0, 0] = m1 + m2
    M[0, 1] = M[1, 0] = -(m1 * c1 * s1 + m2 * (l1 * s1 + c2 * s12))
    M[0, 2] = M[2, 0] = -m2 * c2 * s12
    M[1, 1] = I1 + m1 * c1**2 + I2 + m2 * (l1**2 + c2**2 + 2 * l1 * c2 * np.cos(q2))
    M[1, 2] = M[2, 1] = I2 + m2 * (c2**2 + l1 * c2 * np.cos(q2))
    M[2, 2] = I2 + m2 * c2**2
    h = m2 * l1 * c2 * np.sin(q2)
    c = np.array(
        [
            -(m1 * c1 * c1_ * d1**2 + m2 * (l1 * c1_ * d1**2 + c2 * c12 * (d1 + d2) ** 2)),
            -h * (2 * d1 * d2 + d2**2),
            h * d1**2,
        ]
    )
    g = np.array([0.0, grav * (m1 * c1 * c1_ + m2 * (l1 * c1_ + c2 * c12)), grav * m2 * c2 * c12])
    return M, c, g


def test_two_link_chain_matches_closed_form_double_pendulum(rng):
    m1, l1, c1, I1, m2, l2, c2, I2 = 1.3, 0.4, 0.17, 0.021, 0.8, 0.35, 0.2, 0.013
    robot = Robot(
        name="double-pendulum",
        links=(Link("upper", m1, l1, c1, I1), Link("lower", m2, l2, c2, I2)),
        joints=(Joint("elbow"),),
    )
    model = PlanarModel(robot)
    for _ in range(SAMPLES):
        q = np.concatenate([[rng.uniform(-1, 1)], rng.uniform(-np.pi, np.pi, 2)])
        v = rng.uniform(-3, 3, 3)
        M, c, g = double_pendulum_terms(m1, l1, c1, I1, m2, c2, I2, q, v)
        terms = model.terms(q, v)
        assert np.abs(terms.H - M).max() <= 1e-12
        assert np.abs(terms.c - c).max() <= 1e-12
        assert np.abs(terms.g - g).max() <= 1e-12


def test_passive_chain_keeps_its_energy(rng):
    """tau = 0 on the rotating surface: total energy constant to 1e-6 relative over 2 s at the default substep."""
    from uneven.model.robot import load_robot

    model = PlanarModel(load_robot("tamegaya-table1"))
    plant = PinocchioPlant(model, TOP["substeps"].default)
    q = np.radians([0.0, 92.0, 5.0, -10.0, 170.0])
    q[XF] = 0.0
    v = np.array([0.0, 0.2, -0.5, 0.3, 0.1])
    state = PlantState(q, v, RotatingSurface().initial_mode())
    energy = [model.kinetic_energy(q, v) + model.potential_energy(q)]
    dt = TOP["control_period"].default
    kinetic_peak = 0.0
    for k in range(int(round(2.0 / dt))):
        state, _ = plant.advance(state, np.zeros(model.n_joints), k * dt, dt)
        kinetic_peak = max(kinetic_peak, model.kinetic_energy(state.q, state.v))
        energy.append(model.kinetic_energy(state.q, state.v) + model.potential_energy(state.q))
    energy = np.array(energy)
    assert kinetic_peak > 1.0  # the chain really fell: energy moved between forms
    assert np.abs(energy - energy[0]).max() <= 1e-6 * abs(energy[0])


def test_eq7_against_finite_difference_com_acceleration(model, rng):
    """M xdd_g = M xdd_f + h_f12 phidd + h_fl1 thdd + c_f1 (eq. 7) to 1e-6 relative.

    The reference differentiates the CoM velocity ``J_com(q) v`` along the
    motion: ``xdd_g = J_com a + d/dq(J_com v) v``, the second term by central
    differences in ``q`` (step 1e-6). Checked with the contact free (row 1 of
    eq. 1 is then zero: momentum conservation) and locked (the row carries the
    contact force, as on the rotating surface).
    """
    eps = 1e-6

    def com_velocity(q, v):
        return model.com(q, v)[1][0]

    for _ in range(SAMPLES):
        for locked in ((), (XF,)):
            q, v = random_state(model, rng, lock_xf=bool(locked))
            a = model.forward_dynamics(q, v, random_torque(model, rng), locked)
            T = model.terms(q, v)
            M = T.H_f[0, 0]
            xdd_eq7 = (M * a[XF] + T.H_f[0, 1] * a[PHI] + T.H_fl[0] @ a[NB:] + T.c_f[0]) / M
            xdd_fd = com_velocity(q, a) + (com_velocity(q + eps * v, v) - com_velocity(q - eps * v, v)) / (2 * eps)
            assert abs(xdd_eq7 - xdd_fd) <= 1e-6 * max(1.0, abs(xdd_fd))
