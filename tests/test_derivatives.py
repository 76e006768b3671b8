"""Every derivative-like quantity against central finite differences (one generic, seeded checker)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import random_state
from uneven.model.planar import NB, PHI, PlanarModel
from uneven.model.robot import Joint, Link, Robot
from uneven.supports import JointedToe

SAMPLES = 10


def fd_jacobian(f, x: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    """Central-difference Jacobian of ``f`` at ``x`` (columns: d f / d x_i)."""
    cols = []
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = eps
        cols.append((np.atleast_1d(f(x + e)) - np.atleast_1d(f(x - e))) / (2 * eps))
    return np.column_stack(cols)


def assert_jacobian(f, x, J, rtol=1e-6):
    fd = fd_jacobian(f, x)
    scale = max(1.0, np.abs(fd).max())
    assert np.abs(np.atleast_2d(J) - fd).max() <= rtol * scale


def test_com_velocity_is_the_derivative_of_com_position(model, rng):
    for _ in range(SAMPLES):
        q, v = random_state(model, rng)
        vcom = model.com(q, v)[1]
        # d/dt com(q + t v) at t = 0
        fd = fd_jacobian(lambda t, q=q, v=v: model.com(q + t[0] * v, v)[0], np.zeros(1))[:, 0]
        assert np.abs(vcom - fd).max() <= 1e-6 * max(1.0, np.abs(fd).max())


def test_heel_jacobian_is_the_derivative_of_the_heel_position(model, rng):
    toe = JointedToe()
    heel = toe.heel_in_foot()

    def heel_position(q):
        pts = model.chain_points(q)
        angle = q[PHI]
        rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
        return pts[0] + rot @ heel

    for _ in range(SAMPLES):
        q, _ = random_state(model, rng)
        assert_jacobian(heel_position, q, model.foot_point_jacobian(q, heel))


def test_kinetic_energy_gradient_is_mass_matrix_times_velocity(model, rng):
    """The gradient of the kinetic energy T = v' H v / 2 in v is H v."""
    for _ in range(SAMPLES):
        q, v = random_state(model, rng)
        H = model.mass_matrix(q)
        assert_jacobian(lambda w, q=q: model.kinetic_energy(q, w), v, (H @ v)[None, :])


def test_gravity_is_the_gradient_of_potential_energy(model, rng):
    for _ in range(SAMPLES):
        q, v = random_state(model, rng)
        assert_jacobian(lambda x: model.potential_energy(x), q, model.terms(q, v).g[None, :])


def test_link_angles_and_heel_height_derivatives():
    toe = JointedToe()
    model = PlanarModel(
        Robot(
            name="r",
            links=(Link("foot", 0.3, 0.07, 0.06, 3e-4), Link("leg", 1.0, 0.3, 0.1, 1e-2)),
            joints=(Joint("a"),),
        )
    )
    q = np.array([0.0, 1.9, 0.4])
    expected = np.array([[0.0, 1.0, 0.0], [0.0, 1.0, 1.0]])
    assert_jacobian(model.link_angles, q, expected)
    assert_jacobian(toe.heel_height, q, model.foot_point_jacobian(q, toe.heel_in_foot())[1][None, :])


positive = st.floats(min_value=1e-3, max_value=10.0, allow_nan=False)
length = st.floats(min_value=0.0, max_value=1.0, allow_nan=False)


@st.composite
def robots(draw):
    n = draw(st.integers(min_value=1, max_value=5))
    links = []
    for i in range(n + 1):
        ell = draw(length)
        links.append(Link(f"l{i}", draw(positive), ell, draw(st.floats(-0.5, 1.0)), draw(positive) * 1e-2))
    return Robot(name="random", links=tuple(links), joints=tuple(Joint(f"j{i}") for i in range(n)))


@settings(max_examples=40, deadline=None, derandomize=True)
@given(robots(), st.integers(min_value=0, max_value=2**32 - 1))
def test_any_valid_link_table_gives_consistent_dynamics(robot, seed):
    """Property: for any valid table, H is SPD, h_f11 is the total mass, and RNEA(q, v, ABA(tau)) = tau."""
    model = PlanarModel(robot)
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, model.nv)
    v = rng.uniform(-1, 1, model.nv)
    tau = np.concatenate([np.zeros(NB), rng.uniform(-1, 1, model.n_joints)])
    H = model.mass_matrix(q)
    assert np.linalg.eigvalsh(H).min() > 0
    assert abs(H[0, 0] - sum(link.mass for link in robot.links)) <= 1e-12 * H[0, 0]
    a = model.forward_dynamics(q, v, tau)
    back = model.inverse_dynamics(q, v, a)
    assert np.abs(back - tau).max() <= 1e-8 * max(1.0, np.abs(H).max() * np.abs(a).max())
