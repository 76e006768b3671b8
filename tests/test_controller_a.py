"""Controller A (paper eq. 12, 14-16) against the equations it is derived from."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import random_state
from uneven.controllers import ControlInput, InertialCouplingController, InertialCouplingGains
from uneven.core.errors import SingularCouplingError
from uneven.model.planar import NB, PHI, XF, PlanarModel
from uneven.model.robot import Joint, Link, Robot, load_robot
from uneven.supports import RotatingSurface

MODE = RotatingSurface().initial_mode()


def gains(damper: str = "unprojected", rank_tol: float = 1e-6) -> InertialCouplingGains:
    return InertialCouplingGains(1500.0, 200.0, 900.0, 450.0, (1.0, 2.0, 3.0), 0.01, np.radians(90.0), damper, rank_tol)


def sample(model: PlanarModel, rng) -> ControlInput:
    q, v = random_state(model, rng, lock_xf=True)
    q[XF] = 0.0
    q[PHI] = np.radians(90.0) + rng.uniform(-0.2, 0.2)
    com, vcom = model.com(q, v)
    return ControlInput(0.0, q, v, MODE, model.terms(q, v), float(com[0]), float(vcom[0]))


@pytest.fixture
def table1():
    return PlanarModel(load_robot("tamegaya-table1"))


def test_projected_damper_gives_the_commanded_base_accelerations(table1, rng):
    """phidd = phidd_ref and M xdd_g = h_f11 xdd_gref + h_f12 phidd_ref in the plant (1e-9)."""
    controller = InertialCouplingController(gains("projected"))
    for _ in range(20):
        inp = sample(table1, rng)
        out = controller.compute(inp)
        a = table1.forward_dynamics(inp.q, inp.v, np.concatenate([np.zeros(NB), out.tau]), MODE.locked)
        T = inp.terms
        M = T.H_f[0, 0]
        xdd_g = (T.H_f[0, 1] * a[PHI] + T.H_fl[0] @ a[NB:] + T.c_f[0]) / M  # eq. 7, x_f locked
        xdd_gref, phidd_ref = out.base_ref
        assert abs(a[PHI] - phidd_ref) <= 1e-9 * max(1.0, abs(phidd_ref))
        lhs, rhs = M * xdd_g, M * xdd_gref + T.H_f[0, 1] * phidd_ref
        assert abs(lhs - rhs) <= 1e-9 * max(1.0, abs(rhs))
        assert np.abs(a[NB:] - out.thdd_ref).max() <= 1e-9 * max(1.0, np.abs(out.thdd_ref).max())


def test_unprojected_damper_disturbs_the_base_by_the_damper_term(table1, rng):
    """With the paper's damper, H_fl (thdd - thdd_projected) = -H_fl K thdot: the base feels the damper."""
    proj = InertialCouplingController(gains("projected"))
    unproj = InertialCouplingController(gains("unprojected"))
    inp = sample(table1, rng)
    diff = unproj.compute(inp).thdd_ref - proj.compute(inp).thdd_ref
    H_fl = inp.terms.H_fl
    expected = -H_fl @ (np.diag(gains().kdtheta) @ inp.v[NB:])
    assert np.abs(H_fl @ diff - expected).max() <= 1e-10 * max(1.0, np.abs(expected).max())
    assert np.abs(expected).max() > 1e-3


@pytest.mark.parametrize("damper", ["unprojected", "projected"])
def test_eq16_is_eq14_substituted_into_the_joint_rows_of_eq8(table1, rng, damper):
    """tau equals the paper's expanded eq. 16 (with the corrected damping term of docs/method.md) to 1e-12."""
    g = gains(damper)
    controller = InertialCouplingController(g)
    for _ in range(20):
        inp = sample(table1, rng)
        out = controller.compute(inp)
        T = inp.terms
        P = np.linalg.pinv(T.H_fl)
        Ht = np.diag([-T.H_f[0, 0], T.H_f[1, 1]])
        H_lg = np.column_stack([np.zeros(table1.n_joints), T.H_fl[1]])
        K = np.diag(g.kdtheta)
        damping = K @ inp.v[NB:]
        if damper == "projected":
            damping = (np.eye(table1.n_joints) - P @ T.H_fl) @ damping
        nu = out.base_ref
        expected = (
            (H_lg - T.H_l @ P @ Ht) @ nu + (T.c_l - T.H_l @ P @ T.c_f) + (T.g_l - T.H_l @ P @ T.g_f) - T.H_l @ damping
        )
        assert np.abs(out.tau - expected).max() <= 1e-12 * max(1.0, np.abs(expected).max())


def test_base_reference_is_eq12(table1, rng):
    controller = InertialCouplingController(gains())
    inp = sample(table1, rng)
    xdd, phidd = controller.base_reference(inp)
    assert xdd == pytest.approx(1500.0 * (0.01 - inp.com_x) - 200.0 * inp.com_xdot, rel=1e-15)
    assert phidd == pytest.approx(900.0 * (np.radians(90.0) - inp.q[PHI]) - 450.0 * inp.v[PHI], rel=1e-15)


def two_joint_robot() -> Robot:
    return Robot(
        name="two-joint",
        links=(
            Link("foot", 0.5, 0.05, 0.02, 1e-3),
            Link("leg", 1.0, 0.3, 0.15, 0.01),
            Link("body", 2.0, 0.3, 0.15, 0.02),
        ),
        joints=(Joint("ankle"), Joint("hip")),
    )


def test_singular_coupling_inertia_raises_not_nan():
    """With two joints H_fl is square; where det(H_fl) = 0 the controller raises SingularCouplingError."""
    model = PlanarModel(two_joint_robot())
    g = InertialCouplingGains(1500.0, 200.0, 900.0, 450.0, (1.0, 1.0), 0.0, np.radians(90.0))
    controller = InertialCouplingController(g)

    def det(th2: float) -> float:
        q = np.array([0.0, np.radians(90.0), 1.0, th2])
        return float(np.linalg.det(model.terms(q, np.zeros(4)).H_fl))

    grid = np.linspace(-np.pi, np.pi, 721)
    values = np.array([det(x) for x in grid])
    k = int(np.flatnonzero(np.sign(values[:-1]) != np.sign(values[1:]))[0])
    from scipy.optimize import brentq

    th2 = brentq(det, grid[k], grid[k + 1], xtol=1e-15)
    q = np.array([0.0, np.radians(90.0), 1.0, th2])
    v = np.zeros(4)
    com, vcom = model.com(q, v)
    inp = ControlInput(1.25, q, v, MODE, model.terms(q, v), float(com[0]), float(vcom[0]))
    with pytest.raises(SingularCouplingError) as info:
        controller.compute(inp)
    assert info.value.time == 1.25
    assert info.value.where == "H_fl"
    assert "smallest singular value" in info.value.detail
    # away from the singularity the same controller returns finite torques
    q[3] = th2 + 0.3
    inp = ControlInput(0.0, q, v, MODE, model.terms(q, v), float(com[0]), float(vcom[0]))
    assert np.all(np.isfinite(controller.compute(inp).tau))
