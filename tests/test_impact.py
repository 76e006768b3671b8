"""The heel impact: impulse-momentum equations and their consequences."""

from __future__ import annotations

import numpy as np
import pytest

from uneven.model.planar import NB, PHI, XF, PlanarModel
from uneven.model.robot import load_robot
from uneven.supports import JointedToe


@pytest.fixture(params=[True, False], ids=["massless-foot", "massive-foot"])
def toe_model(request):
    return PlanarModel(load_robot("tamegaya-table2").with_foot_massless(request.param))


def pre_impact_states(model, support, rng, count=20):
    for _ in range(count):
        q = np.zeros(model.nv)
        q[PHI] = support.phi_flat
        q[NB:] = rng.uniform(-0.8, 0.8, model.n_joints)
        v = np.zeros(model.nv)
        v[PHI] = rng.uniform(0.05, 2.0)  # moving towards the ground
        v[NB:] = rng.uniform(-2.0, 2.0, model.n_joints)
        yield q, v


def test_impact_identities(toe_model, rng):
    support = JointedToe()
    for q, v in pre_impact_states(toe_model, support, rng):
        reset = support.impact(toe_model, q, v)
        vp = reset.v
        H = toe_model.mass_matrix(reset.q)
        J = np.vstack([np.eye(toe_model.nv)[XF], toe_model.foot_point_jacobian(reset.q, support.heel_in_foot())[1]])
        lam = np.array([reset.info["impulse"]["toe_x"], reset.info["impulse"]["heel_z"]])
        # the foot stops
        assert abs(vp[XF]) <= 1e-12 and abs(vp[PHI]) <= 1e-12
        # impulse-momentum balance
        assert np.linalg.norm(H @ (vp - v) - J.T @ lam) <= 1e-10
        # the impulse acts on the foot only: the joint rows of H v are unchanged
        assert np.abs((H @ vp)[NB:] - (H @ v)[NB:]).max() <= 1e-10
        # kinetic energy does not increase
        assert toe_model.kinetic_energy(reset.q, vp) <= toe_model.kinetic_energy(q, v) + 1e-15
        # the heel is pushed up by the ground
        assert lam[1] > 0.0
        # a second application changes nothing
        again = support.impact(toe_model, reset.q, vp)
        assert np.abs(again.v - vp).max() <= 1e-12
        assert np.abs(again.info["impulse"]["heel_z"]) <= 1e-10


def test_heel_touches_the_ground_exactly_at_phi_flat():
    support = JointedToe()
    model = PlanarModel(load_robot("tamegaya-table2"))
    q = np.zeros(model.nv)
    q[PHI] = support.phi_flat
    assert support.heel_height(q) == pytest.approx(0.0, abs=1e-15)
    q[PHI] -= np.radians(10.0)
    assert support.heel_height(q) > 0.0
    # the heel Jacobian's z row is the derivative of the heel height
    eps = 1e-7
    qp, qm = q.copy(), q.copy()
    qp[PHI] += eps
    qm[PHI] -= eps
    fd = (support.heel_height(qp) - support.heel_height(qm)) / (2 * eps)
    J = model.foot_point_jacobian(q, support.heel_in_foot())
    assert J[1, PHI] == pytest.approx(fd, rel=1e-8)
    assert np.abs(J[1, NB:]).max() == 0.0
