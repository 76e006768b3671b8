"""Recovery means standing: the strict "recovered" rejects a crouched, folded or limit-bound end state.

A constructed run holds the robot at rest, CoM over the pivot, foot on target and torques steady, so that
every check of the old definition passes; its end posture alone decides. The paper's two scenarios recover.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from uneven.model.planar import NB, PHI, PlanarModel
from uneven.model.planar_posture import solve_posture
from uneven.model.robot import load_robot
from uneven.simulation.metrics import RECOVERY_DEFAULTS, Standing, standing_of, summarize
from uneven.simulation.simulate import JointLimits, Trajectory
from uneven.studies.run import run

CONTROLLER = {"x_gd": 0.0, "phi_d_deg": 90.0}
NAMES = ["ankle", "hip", "shoulder"]


def held(model: PlanarModel, q_end: np.ndarray, q_start: np.ndarray, seconds: float = 1.0) -> Trajectory:
    """A run that starts at q_start and then rests at q_end (constant torque), the CoM logged from the model."""
    period = 0.01
    rows = int(round(seconds / period)) + 1
    q = np.tile(q_end, (rows, 1))
    q[0] = q_start
    v = np.zeros_like(q)
    com = np.array([model.com(qk, vk)[0][0] for qk, vk in zip(q, v, strict=True)])
    tau = np.tile(model.terms(q_end, np.zeros(model.nv)).g[NB:], (rows, 1))
    return Trajectory(
        t=np.arange(rows) * period,
        q=q,
        v=v,
        tau=tau,
        tau_command=tau,
        com_x=com,
        com_xdot=np.zeros(rows),
        mode=["pivot"] * rows,
        foot_locked=np.zeros(rows, dtype=bool),
        events=[],
        coordinate_names=model.coordinate_names,
        period=period,
    )


def balanced(model: PlanarModel, theta: list[float], free: str) -> np.ndarray:
    """Foot at 90 deg, the joints at ``theta`` [deg] with joint ``free`` solved to put the CoM over the pivot."""
    q = np.zeros(model.nv)
    q[PHI] = math.pi / 2
    q[NB:] = np.radians(theta)
    return solve_posture(model, q, {"free": [free], "com_x": 0.0}, where="test")


def outcome(model, traj, nominal, limits):
    return summarize(traj, CONTROLLER, NAMES, [np.inf] * 3, None, standing_of(model, traj, nominal, limits))


@pytest.fixture(scope="module")
def model() -> PlanarModel:
    return PlanarModel(load_robot("tamegaya-table1"))


def test_upright_at_rest_recovers(model):
    q0 = balanced(model, [0.0, 0.0, 180.0], "ankle")
    traj = held(model, q0, q0)
    out = outcome(model, traj, q0[NB:], JointLimits.from_model(model))
    assert out["recovered"], out["recovery_checks"]
    assert set(out["recovery_checks"]) >= {"com_height", "joint_limit", "posture"}


def test_a_folded_crouch_is_rejected_though_every_old_check_passes(model):
    q0 = balanced(model, [0.0, 0.0, 180.0], "ankle")
    folded = balanced(model, [0.0, 80.0, 180.0], "ankle")  # the hip folded 80 deg, the CoM back over the pivot
    traj = held(model, folded, q0)
    out = outcome(model, traj, q0[NB:], JointLimits.from_model(model))
    checks = out["recovery_checks"]
    assert all(checks[k]["ok"] for k in ("x_g_error", "phi_error", "joint_speed", "torque_change"))
    assert not out["recovered"]
    assert not checks["com_height"]["ok"] and checks["com_height"]["value"] > RECOVERY_DEFAULTS["com_height_fraction"]
    assert not checks["posture"]["ok"] and checks["posture"]["value"] > math.radians(60.0)


def test_a_joint_resting_on_its_range_limit_is_rejected(model):
    q0 = balanced(model, [0.0, 0.0, 180.0], "ankle")
    hip = q0[NB + 1]
    limits = JointLimits(torque=(None,) * 3, lower=(None, hip - math.radians(10.0), None), upper=(None, hip, None))
    out = outcome(model, held(model, q0, q0), q0[NB:], limits)
    check = out["recovery_checks"]["joint_limit"]
    assert not out["recovered"] and not check["ok"]
    assert check["value"] == pytest.approx(math.radians(RECOVERY_DEFAULTS["limit_margin_deg"]), rel=1e-12)


def test_the_bounds_are_scenario_keys(model):
    q0 = balanced(model, [0.0, 0.0, 180.0], "ankle")
    folded = balanced(model, [0.0, 80.0, 180.0], "ankle")
    traj = held(model, folded, q0)
    loose = {**RECOVERY_DEFAULTS, "com_height_fraction": 1.0, "posture_tolerance_deg": 180.0}
    st = standing_of(model, traj, q0[NB:], JointLimits.from_model(model))
    assert isinstance(st, Standing)
    assert summarize(traj, CONTROLLER, NAMES, [np.inf] * 3, loose, st)["recovered"]


@pytest.mark.parametrize("name", ["rotating-surface", "jointed-toe"])
def test_the_paper_scenarios_recover_standing(name):
    result = run(name, ["engine=compiled"])
    checks = result.summary["recovery_checks"]
    assert result.summary["recovered"], checks
    assert {"com_height", "joint_limit", "posture"} <= set(checks)
    assert all(c["ok"] for c in checks.values())
