"""Each contact failure criterion of a spatial run, triggered by a constructed case, stops at the right sample."""

from __future__ import annotations

import math

import numpy as np
import pytest

from spatial_cases import talos
from uneven.controllers.spatial_joint_pd import SpatialJointPD, automatic_gains
from uneven.core.errors import SimulationError
from uneven.simulation.spatial.falls import SpatialFallCriteria
from uneven.simulation.spatial.setup import prepare
from uneven.simulation.spatial.simulate import SpatialPush, simulate_spatial
from uneven.supports.spatial.deck import Deck, Motion
from uneven.supports.spatial.toes import Toes


def _criteria(setup, mu: float = 1.0) -> SpatialFallCriteria:
    n = setup.model.n_joints
    return SpatialFallCriteria(mu, 0.5, 50.0, tuple([1e4] * n), tuple(setup.model.joint_names))


def _run(setup, duration: float, mu: float = 1.0, pushes=()):
    controller = SpatialJointPD(automatic_gains(setup.model, setup.q0, setup.mode0))
    with pytest.raises(SimulationError) as info:
        simulate_spatial(setup, controller, duration, 0.002, 10, falls=_criteria(setup, mu), pushes=pushes)
    return info.value


def test_a_push_lifting_a_foot_stops_the_run_when_it_starts_with_normal_force():
    """An upward push of 0.75 x the weight on the left sole from t = 0.01 s (more than that foot carries): at that
    sample its normal force is negative (the foot would lift; a force on the welded foot goes straight into its
    contact), and the run stops there with reason fell, criterion normal_force, the previous sample positive."""
    setup = prepare(talos(), Toes(heel=(0.0, 0.0)))
    weight = talos().mass * 9.81
    push = SpatialPush("left_sole", (0.0, 0.0, 0.75 * weight), 0.01, 0.05)
    err = _run(setup, 0.05, pushes=(push,))
    f = err.as_dict()
    assert (f["reason"], f["criterion"], f["where"]) == ("fell", "normal_force", "left foot")
    assert f["time"] == pytest.approx(0.01, abs=1e-12)
    assert f["value"] == pytest.approx(0.5 * weight - 0.75 * weight, rel=1e-6) and f["bound"] == 0.0
    traj = err.trajectory
    assert len(traj.t) == 6 and traj.force[-1, 0, 2] == f["value"] and traj.force[-2, 0, 2] > 0.0


@pytest.mark.slow
def test_a_surging_deck_with_low_friction_slips_at_the_first_sample_beyond_the_cone():
    """The deck surges 5 cm at 1 Hz from rest acceleration; with mu = 0.05 the feet slip when the tangential
    force first exceeds mu f_z: the run stops at that sample (the one before was inside the cone)."""
    setup = prepare(talos(), Deck({"x": Motion("sine", 0.05, 1.0, 0.0)}))
    err = _run(setup, 0.2, mu=0.05)
    f = err.as_dict()
    assert (f["criterion"], f["where"]) == ("friction", "left foot")
    traj = err.trajectory
    ft = np.hypot(traj.force[:, 0, 0], traj.force[:, 0, 1])
    assert ft[-1] == pytest.approx(f["value"]) and ft[-1] > 0.05 * traj.force[-1, 0, 2]
    assert np.all(np.hypot(traj.force[:-1, :, 0], traj.force[:-1, :, 1]) <= 0.05 * traj.force[:-1, :, 2])
    assert f["bound"] == pytest.approx(0.05 * traj.force[-1, 0, 2])
    assert f["time"] > 0.0


@pytest.mark.slow
def test_a_deck_tilting_under_the_robot_moves_the_centre_of_pressure_off_the_soles():
    """The deck pitches up at 40 deg/s; the joint PD holds the posture relative to the feet, the CoM leaves the
    region over the soles and the CoP reaches a sole's edge: the run stops at the first sample outside."""
    setup = prepare(talos(), Deck({"pitch": Motion("ramp", rate=math.radians(40.0))}))
    err = _run(setup, 0.4)
    f = err.as_dict()
    assert f["criterion"] == "cop"
    traj = err.trajectory
    side = 0 if f["where"] == "left foot" else 1
    x0, x1, _, _ = talos().feet[side].rectangle
    assert f["value"] == traj.cop[-1, side, 0] and f["bound"] in (x0, x1)
    assert not x0 <= f["value"] <= x1
    assert np.all((x0 <= traj.cop[:-1, :, 0]) & (traj.cop[:-1, :, 0] <= x1))
