"""The ``mpc`` controller (receding-horizon box-FDDP) and the bound's consistency with every controller."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("crocoddyl")

import uneven  # noqa: E402
from uneven.scenario import SCHEMA, load_scenario  # noqa: E402


def mpc_scenario(tmp_path: Path, name: str, controller: str) -> Path:
    """A built-in scenario with its [controller] table replaced by ``controller`` (TOML lines)."""
    text = (resources.files("uneven.scenarios") / f"{name}.toml").read_text()
    head, rest = text.split("[controller]", 1)
    tail = rest[rest.index("\n[initial]") :]
    head = head.replace('robot = "tamegaya', 'robot = "tamegaya')  # built-in robots: names, not paths
    path = tmp_path / f"{name}-mpc.toml"
    path.write_text(head + "[controller]\n" + controller + "\n" + tail)
    return path


def test_mpc_keys_are_in_the_schema():
    keys = SCHEMA["controller (type = 'mpc')"]
    assert {"horizon", "replan_period", "iterations", "first_iterations", "x_gd", "phi_d_deg"} <= set(keys)
    assert "[s]" in keys["horizon"].doc


def test_mpc_bad_key_value_is_one_clear_error(tmp_path):
    path = mpc_scenario(tmp_path, "rotating-surface", 'type = "mpc"\nphi_d_deg = 90.0')
    with pytest.raises(uneven.errors.InputError, match="controller.iterations"):
        load_scenario(path, ["controller.iterations=0"])


@pytest.mark.slow
@pytest.mark.parametrize(
    ("name", "controller"),
    [("rotating-surface", 'type = "mpc"\nphi_d_deg = 90.0'), ("jointed-toe", 'type = "mpc"')],
)
def test_mpc_recovers_both_builtin_scenarios(tmp_path, name, controller):
    result = uneven.run(mpc_scenario(tmp_path, name, controller), raise_on_failure=False)
    assert result.error is None
    assert result.summary["recovered"], result.summary["recovery_checks"]


@pytest.mark.slow
def test_mpc_respects_torque_limits_and_recovers_the_paper_controllers_largest_point(tmp_path):
    over = ["initial.phi_deg=90.6", "robot_options.torque_limits=[10.0,10.0,inf]"]
    assert uneven.run("rotating-surface", overrides=over, raise_on_failure=False).summary["recovered"]
    path = mpc_scenario(tmp_path, "rotating-surface", 'type = "mpc"\nphi_d_deg = 90.0')
    result = uneven.run(path, overrides=over, raise_on_failure=False)
    assert result.summary["recovered"], result.summary.get("recovery_checks")
    assert np.abs(result.trajectory.tau[:, :2]).max() <= 10.0


@pytest.mark.slow
def test_every_point_a_controller_recovers_is_recoverable(tmp_path):
    """Consistency: a recovered run is a certificate, so ``bound`` must find the point recoverable too."""
    from uneven.ocp.bound import bound_point

    mpc = mpc_scenario(tmp_path, "rotating-surface", 'type = "mpc"\nphi_d_deg = 90.0')
    for phi in (90.4, 90.8):
        over = [f"initial.phi_deg={phi}", "robot_options.torque_limits=[10.0,10.0,inf]"]
        recovered = [
            uneven.run("rotating-surface", overrides=over, raise_on_failure=False).summary["recovered"],
            uneven.run(mpc, overrides=over, raise_on_failure=False).summary["recovered"],
        ]
        row = bound_point(load_scenario("rotating-surface", over))
        if any(recovered):
            assert row["recoverable"], (phi, recovered, row)
