"""Limits in the model (issue 5, item 1): torque saturation and joint angle ranges, from robot file and scenario."""

from __future__ import annotations

import math

import numpy as np
import pytest

import uneven
from uneven.core.errors import InputError, LimitViolationError
from uneven.scenarios.load import load_scenario
from uneven.simulation.plants.base import PlantState
from uneven.studies.run import make_plant

SHORT = ["duration=0.2"]
PERIOD = 0.002
HIP = 1


def run(*overrides: str) -> uneven.RunResult:
    return uneven.run(load_scenario("rotating-surface", [*SHORT, *overrides]), raise_on_failure=False)


def test_torque_limit_saturates_the_applied_torque_and_records_the_time() -> None:
    free = run()
    limited = run("robot_options.torque_limits=[inf, 5.5, inf]")
    cmd, tau = limited.trajectory.tau_command, limited.trajectory.tau
    assert limited.error is None
    # the unlimited run asks for more than 5.5 N m at the hip at t = 0 only (peak 5.58 N m)
    assert abs(free.trajectory.tau[0, HIP]) > 5.5
    np.testing.assert_array_equal(tau, np.clip(cmd, [-np.inf, -5.5, -np.inf], [np.inf, 5.5, np.inf]))
    assert tau[0, HIP] == math.copysign(5.5, cmd[0, HIP])
    over = np.abs(cmd[:-1, HIP]) > 5.5
    assert over.sum() >= 1
    hip = limited.summary["joints"]["hip"]
    assert hip["saturation_time"] == pytest.approx(over.sum() * PERIOD, abs=1e-12)
    assert hip["peak_abs_tau"] == pytest.approx(5.5, abs=1e-12)
    assert limited.summary["joints"]["ankle"]["saturation_time"] == 0.0
    assert free.summary["joints"]["hip"]["saturation_time"] == 0.0


def test_plant_integrates_the_saturated_torque() -> None:
    limited = run("robot_options.torque_limits=[inf, 5.5, inf]")
    setup, traj = limited.setup, limited.trajectory
    plant = make_plant(limited.scenario, setup)
    state = PlantState(traj.q[0].copy(), traj.v[0].copy(), setup.mode0)
    applied, _ = plant.advance(state, traj.tau[0], 0.0, PERIOD)
    np.testing.assert_allclose(applied.q, traj.q[1], rtol=0, atol=1e-13)
    np.testing.assert_allclose(applied.v, traj.v[1], rtol=0, atol=1e-12)
    commanded, _ = plant.advance(state, traj.tau_command[0], 0.0, PERIOD)
    assert np.abs(commanded.v - traj.v[1]).max() > 1e-6


def test_leaving_an_angle_range_fails_the_run_with_its_reason() -> None:
    result = run("robot_options.angle_upper_deg=[inf, 0.2, inf]")
    assert isinstance(result.error, LimitViolationError)
    failure = result.summary["failure"]
    assert failure["reason"] == "joint_limit"
    assert failure["where"] == "hip"
    assert failure["quantity"] == "joint angle"
    assert failure["detail"].endswith("outside [-inf, 0.2] deg")
    assert 0.0 < failure["time"] < 0.2
    assert result.summary["recovered"] is False
    assert result.summary["completed"] is False
    # the partial trajectory stops before the violating sample; every logged hip angle is in range
    assert result.trajectory.t[-1] < failure["time"]
    assert np.degrees(result.trajectory.theta[:, HIP]).max() <= 0.2
    with pytest.raises(LimitViolationError, match="joint angle at hip"):
        uneven.run(load_scenario("rotating-surface", [*SHORT, "robot_options.angle_upper_deg=[inf, 0.2, inf]"]))


def test_lower_angle_limit_fails_too() -> None:
    result = run("robot_options.angle_lower_deg=[-0.01, -inf, -inf]")
    assert result.summary["failure"]["reason"] == "joint_limit"
    assert result.summary["failure"]["where"] == "ankle"


ROBOT = """\
name = "limited"
[[links]]
name = "foot"
mass = 0.616
length = 0.0092
com = 0.0281
inertia = 0.000518
[[links]]
name = "leg"
mass = 1.498
length = 0.2
com = 0.1001
inertia = 0.00258
[[links]]
name = "body"
mass = 3.386
length = 0.145
com = 0.1001
inertia = 0.009723
[[links]]
name = "arm"
mass = 1.575
length = 0.217
com = 0.0529
inertia = 0.006609
[[joints]]
name = "ankle"
[[joints]]
name = "hip"
torque_limit = 5.5
upper_deg = 30.0
[[joints]]
name = "shoulder"
"""


def test_robot_file_limits_apply_and_the_scenario_overrides_them(tmp_path) -> None:
    robot = tmp_path / "limited.toml"
    robot.write_text(ROBOT)
    from_file = load_scenario("rotating-surface", [*SHORT, f"robot={robot}"])
    opts = from_file.resolved["robot_options"]
    assert opts["torque_limits"] == [math.inf, 5.5, math.inf]
    assert opts["angle_upper_deg"] == pytest.approx([math.inf, 30.0, math.inf])
    assert opts["angle_lower_deg"] == [-math.inf, -math.inf, -math.inf]
    result = uneven.run(from_file, raise_on_failure=False)
    assert result.summary["joints"]["hip"]["peak_abs_tau"] == pytest.approx(5.5, abs=1e-12)
    assert result.summary["joints"]["hip"]["saturation_time"] > 0.0

    overridden = load_scenario(
        "rotating-surface", [*SHORT, f"robot={robot}", "robot_options.torque_limits=[inf, inf, inf]"]
    )
    assert overridden.robot.joints[HIP].torque_limit is None
    result = uneven.run(overridden, raise_on_failure=False)
    assert result.summary["joints"]["hip"]["saturation_time"] == 0.0
    assert result.summary["joints"]["hip"]["peak_abs_tau"] > 5.5


def test_bad_limits_are_rejected_with_the_key() -> None:
    with pytest.raises(InputError) as exc:
        load_scenario("rotating-surface", ["robot_options.torque_limits=[0, 1, 1]"])
    assert str(exc.value) == (
        "--set robot_options.torque_limits=[0, 1, 1]: key 'robot_options.torque_limits[0]': "
        "value 0 is invalid: a number (inf allowed) > 0"
    )
    with pytest.raises(InputError) as exc:
        load_scenario(
            "rotating-surface",
            ["robot_options.angle_lower_deg=[10, -inf, -inf]", "robot_options.angle_upper_deg=[5, inf, inf]"],
        )
    assert exc.value.key == "robot_options.angle_upper_deg[0]"
    assert exc.value.expected == "greater than angle_lower_deg[0] (10)"
