"""The ``mpc`` controller (receding-horizon box-FDDP) and the bound's consistency with every controller."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("crocoddyl")

import uneven  # noqa: E402
from uneven.scenario import SCHEMA, load_scenario  # noqa: E402

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
RS_MPC = EXAMPLES / "rotating-surface-mpc.toml"
JT_MPC = EXAMPLES / "jointed-toe-mpc.toml"


def test_mpc_keys_are_in_the_schema():
    keys = SCHEMA["controller (type = 'mpc')"]
    assert {"horizon", "replan_period", "iterations", "first_iterations", "x_gd", "phi_d_deg"} <= set(keys)
    assert "[s]" in keys["horizon"].doc


def test_mpc_bad_key_value_is_one_clear_error():
    with pytest.raises(uneven.errors.InputError, match="controller.iterations"):
        load_scenario(RS_MPC, ["controller.iterations=0"])


@pytest.mark.slow
@pytest.mark.parametrize("path", [RS_MPC, JT_MPC], ids=["rotating-surface", "jointed-toe"])
def test_mpc_recovers_both_builtin_scenarios(path):
    result = uneven.run(path, raise_on_failure=False)
    assert result.error is None
    assert result.summary["recovered"], result.summary["recovery_checks"]


@pytest.mark.slow
def test_mpc_respects_torque_limits_and_recovers_the_paper_controllers_largest_point():
    over = ["initial.phi_deg=90.6", "robot_options.torque_limits=[10.0,10.0,inf]"]
    assert uneven.run("rotating-surface", overrides=over, raise_on_failure=False).summary["recovered"]
    result = uneven.run(RS_MPC, overrides=over, raise_on_failure=False)
    assert result.summary["recovered"], result.summary.get("recovery_checks")
    assert np.abs(result.trajectory.tau[:, :2]).max() <= 10.0


@pytest.mark.slow
def test_every_point_a_controller_recovers_is_recoverable():
    """Consistency: a recovered run is a certificate, so ``bound`` must find the point recoverable too."""
    from uneven.ocp.bound import bound_point

    mpc = RS_MPC
    for phi in (90.4, 90.8):
        over = [f"initial.phi_deg={phi}", "robot_options.torque_limits=[10.0,10.0,inf]"]
        recovered = [
            uneven.run("rotating-surface", overrides=over, raise_on_failure=False).summary["recovered"],
            uneven.run(mpc, overrides=over, raise_on_failure=False).summary["recovered"],
        ]
        row = bound_point(load_scenario("rotating-surface", over))
        if any(recovered):
            assert row["recoverable"], (phi, recovered, row)
