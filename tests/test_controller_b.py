"""Controller B (paper eq. 17-19, eq. 18 corrected) on the jointed toe."""

from __future__ import annotations

import numpy as np
import pytest

from uneven.controllers import ComKneeController, ComKneeGains, ControlInput
from uneven.model.planar import NB, PHI, PlanarModel
from uneven.model.robot import load_robot
from uneven.supports import JointedToe


def gains(sign: str = "corrected") -> ComKneeGains:
    return ComKneeGains(60.0, 20.0, 100.0, 60.0, (5.0, 5.0), 0.0, 0.0, knee=1, sign=sign)


@pytest.fixture
def setting():
    model = PlanarModel(load_robot("tamegaya-table2"))
    support = JointedToe()
    return model, support, {"toe": support.initial_mode(model), "flat": support.flat_mode()}


def sample(model, mode, rng):
    q = np.zeros(model.nv)
    q[PHI] = np.radians(rng.uniform(108.0, 120.0)) if "toe" in mode.name else JointedToe().phi_flat
    q[NB:] = np.radians([-30.0, 10.0, 0.0]) + rng.uniform(-0.2, 0.2, 3)
    v = np.zeros(model.nv)
    v[NB:] = rng.uniform(-1.0, 1.0, 3)
    if PHI not in mode.locked:
        v[PHI] = rng.uniform(-1.0, 1.0)
    com, vcom = model.com(q, v)
    return ControlInput(0.0, q, v, mode, model.terms(q, v), float(com[0]), float(vcom[0]))


@pytest.mark.parametrize("mode_name", ["toe", "flat"])
def test_plant_joint_accelerations_equal_the_references(setting, rng, mode_name):
    """Exact inverse dynamics: before and after the lock the joints get thdd_ref (1e-9)."""
    model, _, modes = setting
    mode = modes[mode_name]
    controller = ComKneeController(gains(), model.n_joints)
    for _ in range(20):
        inp = sample(model, mode, rng)
        out = controller.compute(inp)
        a = model.forward_dynamics(inp.q, inp.v, np.concatenate([np.zeros(NB), out.tau]), mode.locked)
        assert np.abs(a[NB:] - out.thdd_ref).max() <= 1e-9 * max(1.0, np.abs(out.thdd_ref).max())


def test_knee_reference_is_eq17(setting, rng):
    model, _, modes = setting
    inp = sample(model, modes["toe"], rng)
    out = ComKneeController(gains(), model.n_joints).compute(inp)
    assert out.thdd_ref[1] == pytest.approx(100.0 * (0.0 - inp.q[NB + 1]) - 60.0 * inp.v[NB + 1], rel=1e-14)


@pytest.mark.parametrize("sign", ["corrected", "paper"])
def test_com_acceleration_with_the_foot_locked(setting, rng, sign):
    """With phidd = 0 (foot locked), eq. 7 gives the CoM's response to eq. 18 without the damper.

    Corrected form: xdd_g = xdd_gref exactly (negative feedback). Printed form:
    the knee and bias terms cancel and M xdd_g = -xdd_gref: the CoM is pushed
    away from its target (positive feedback, gain -kpx/M on the error).
    """
    model, _, modes = setting
    mode = modes["flat"]
    controller = ComKneeController(gains(sign), model.n_joints)
    inp = sample(model, mode, rng)
    inp = inp._replace(v=np.zeros(model.nv))  # no damper term, no velocity terms
    inp = inp._replace(terms=model.terms(inp.q, inp.v), com_xdot=0.0)
    out = controller.compute(inp)
    a = model.forward_dynamics(inp.q, inp.v, np.concatenate([np.zeros(NB), out.tau]), mode.locked)
    T = inp.terms
    M = T.H_f[0, 0]
    xdd_g = (T.H_fl[0] @ a[NB:] + T.c_f[0]) / M
    xdd_gref = out.base_ref[0]
    assert abs(xdd_gref) > 1e-3
    if sign == "corrected":
        assert xdd_g == pytest.approx(xdd_gref, rel=1e-9)
    else:
        # printed eq. 18: M xdd_g = -xdd_gref, wrong sign (and scale): positive feedback
        assert xdd_g == pytest.approx(-xdd_gref / M, rel=1e-9)


def test_printed_sign_makes_the_com_diverge():
    """Run the scenario with the printed eq. 18: the CoM runs away from the toe instead of returning."""
    import uneven

    paper = uneven.run("jointed-toe", overrides=["controller.sign=paper"], raise_on_failure=False)
    corrected = uneven.run("jointed-toe")
    assert not paper.summary["recovered"]
    assert corrected.summary["recovered"]
    x_paper = np.abs(paper.trajectory.com_x)
    assert x_paper.max() > 0.1  # [m]: the robot falls (the run may stop on divergence)
    assert np.abs(corrected.trajectory.com_x).max() < 0.01
    # the error grows monotonically (from the first 0.1 s, through the landing) until the CoM is 0.1 m away
    start = np.searchsorted(paper.trajectory.t, 0.1)
    stop = int(np.argmax(x_paper > 0.1))
    assert stop - start > 50
    assert np.all(np.diff(x_paper[start:stop]) > 0)


def test_landed_target_applies_only_once_the_foot_is_locked(setting, rng):
    """x_gd_landed (not in the paper) replaces x_gd in eq. 19 in the flat mode only."""
    import dataclasses

    model, _, modes = setting
    base = gains()
    landed = dataclasses.replace(base, x_gd_landed=-0.01)
    for mode_name, expected_target in (("toe", base.x_gd), ("flat", -0.01)):
        inp = sample(model, modes[mode_name], rng)
        out = ComKneeController(landed, model.n_joints).compute(inp)
        xdd_gref = 60.0 * (expected_target - inp.com_x) - 20.0 * inp.com_xdot
        assert out.base_ref[0] == pytest.approx(xdd_gref, rel=1e-14)


def test_vanishing_h_gl_raises_singular_coupling(setting, rng):
    """|h_gl| / |h_fl1| <= 1 always, so rank_tol = 2 must trip the check; 1e-6 must not at a normal posture."""
    import dataclasses

    from uneven.core.errors import SingularCouplingError

    model, _, modes = setting
    inp = sample(model, modes["toe"], rng)
    assert np.all(np.isfinite(ComKneeController(gains(), model.n_joints).compute(inp).tau))
    with pytest.raises(SingularCouplingError) as info:
        ComKneeController(dataclasses.replace(gains(), rank_tol=2.0), model.n_joints).compute(inp)
    assert info.value.where == "h_gl = H_fl[0, CoM joints]"
    assert "|h_gl| =" in info.value.detail


def test_landed_target_scenario_settles_on_the_new_target():
    import uneven

    result = uneven.run("jointed-toe", overrides=["controller.x_gd_landed=-0.01"])
    tr = result.trajectory
    assert len(tr.events) == 1
    assert abs(tr.com_x[-1] - (-0.01)) < 1e-4
    assert result.summary["recovered"]
    assert abs(result.summary["final"]["x_g_error"]) < 1e-4
    # before the landing the target was still x_gd = 0: the early motion equals the default run's
    default = uneven.run("jointed-toe", overrides=["duration=0.5"])
    assert np.abs(tr.com_x[: len(default.trajectory.t)] - default.trajectory.com_x).max() == 0.0
