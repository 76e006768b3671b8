"""The ``mpc`` controller (receding-horizon box-FDDP) and the bound's consistency with every controller."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("crocoddyl")

import uneven  # noqa: E402
from uneven.scenarios.keys import SCHEMA
from uneven.scenarios.load import load_scenario

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
RS_MPC = EXAMPLES / "rotating-surface-mpc.toml"
JT_MPC = EXAMPLES / "jointed-toe-mpc.toml"


def test_mpc_keys_are_in_the_schema():
    keys = SCHEMA["controller (type = 'mpc')"]
    assert {"horizon", "replan_period", "iterations", "first_iterations", "x_gd", "phi_d_deg"} <= set(keys)
    assert "[s]" in keys["horizon"].doc


def test_mpc_bad_key_value_is_one_clear_error():
    with pytest.raises(uneven.core.errors.InputError, match="controller.iterations"):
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
def test_every_point_a_controller_recovers_is_certified_or_unknown():
    """Consistency: a point some controller recovers is never called not recoverable by ``bound``.

    A controller's run is no certificate (the bound certifies a point only by its own solution), so such a
    point may be unknown; at 90.5 deg (the paper's controller recovers it at 10 N m) the bound certifies it.
    """
    from uneven.controllers.registry import CONTROLLER_TYPES
    from uneven.studies.bound import bound_point

    over = ["initial.phi_deg=90.5", "robot_options.torque_limits=[10.0,10.0,inf]"]
    recovered = {
        name: uneven.run(
            "rotating-surface", overrides=[*over, f"controller.type={name}"], raise_on_failure=False
        ).summary["recovered"]
        for name in CONTROLLER_TYPES
        if name not in ("mpc", "com-knee")
    }
    recovered["mpc"] = uneven.run(RS_MPC, overrides=over, raise_on_failure=False).summary["recovered"]
    row = bound_point(load_scenario("rotating-surface", over))
    assert any(recovered.values()), recovered  # the check is not vacuous
    assert row["bound"] != "not recoverable"
    assert row["bound"] == "recoverable", row


def _rss_mb() -> float:
    """This process's resident set size [MB] (Linux /proc)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    pytest.skip("no VmRSS in /proc/self/status")


#: the deck tilting toe side down (A = -10 deg) meets mpc's raised heel at 1.50 s; 0.4 s on the tilting deck after
DECK = ["controller.type=mpc", "disturbance[0].amplitude=-10", "duration=1.9"]


@pytest.mark.slow
def test_mpc_runs_on_a_tilting_deck_following_the_locked_foot_with_flat_memory(monkeypatch):
    """The locked foot angle moves every period: mpc follows it with one problem per mode, memory flat.

    Before, each new foot angle built a new problem (about 38 MB) kept for good: 1.7 GB within 90 ms
    of the heel strike. The bound here, 10 MB between the two halves of the flat-foot phase, is what
    a quarter of one such problem would exceed.
    """
    from uneven.ocp import mpc

    seen, last = [], []
    compute = mpc.MpcController.compute

    def recording(self, inp):
        out = compute(self, inp)
        if 1 in inp.mode.locked:
            # the foot angle the active problem's goal was built at, not the problem: holding it would keep
            # every rebuilt problem alive
            seen.append((inp.t, float(inp.q[1]), _rss_mb(), self._active.built[1], len(self._problems)))
            last[:] = [self._active]
        return out

    monkeypatch.setattr(mpc.MpcController, "compute", recording)
    result = uneven.run("tilting-deck", overrides=DECK, raise_on_failure=False)
    assert result.error is None
    assert result.summary["completed"]
    assert len(seen) > 150, "the heel did not land on the deck: the test would not exercise a moving lock"
    phis = np.array([s[1] for s in seen])
    assert np.ptp(phis) > np.radians(5.0)  # the locked foot angle moved
    # the model sits at the measured foot angle of its last solve; the goal was rebuilt (warm) a few times
    assert len({s[3] for s in seen}) >= 5
    assert max(s[4] for s in seen) <= 2  # toe and flat: one problem per mode
    p = last[0]
    assert abs(p.chain.lock_values[1] - p.built[1]) <= mpc.LOCK_REBUILD
    rss = [s[2] for s in seen]
    half = len(rss) // 2
    assert rss[-1] - rss[half] < 10.0, (rss[0], rss[half], rss[-1])


@pytest.mark.xfail(
    strict=True,
    reason="open: since the contact model (the pivot on sliding coordinates) the in-place placement differs from a fresh build; not yet investigated",  # noqa: E501
)
def test_move_locks_gives_the_model_built_at_the_new_value():
    """Setting the fixed placement in place equals a fresh build at that value, to the last bit."""
    import crocoddyl

    from uneven.model.planar import PlanarModel, build_pinocchio_model
    from uneven.model.robot import load_robot
    from uneven.ocp import mpc

    model = PlanarModel(load_robot("tamegaya-table2"))
    q = np.array([0.0, np.radians(120.0), -0.3, 0.2, 0.1])
    fresh_q = q.copy()
    fresh_q[1] += np.radians(3.0)

    class Mode:
        locked = frozenset({0, 1})

    from uneven.ocp.chain import ModeChain

    chain = ModeChain(model, Mode(), q)
    p = mpc._ModeProblem.__new__(mpc._ModeProblem)
    p.chain = chain
    p.move_locks(fresh_q)
    ref = build_pinocchio_model(model.robot, fixed={0: 0.0, 1: float(fresh_q[1])})
    for j in range(ref.njoints):
        assert np.array_equal(chain.pin_model.jointPlacements[j].homogeneous, ref.jointPlacements[j].homogeneous)
    assert chain.lock_values == {0: 0.0, 1: float(fresh_q[1])}
    data, ref_data = chain.pin_model.createData(), ref.createData()
    import pinocchio as pin

    x = np.array([-0.3, 0.2, 0.1])
    assert np.array_equal(pin.centerOfMass(chain.pin_model, data, x), pin.centerOfMass(ref, ref_data, x))
    assert isinstance(chain.state, crocoddyl.StateMultibody)
    assert chain.state.pinocchio.jointPlacements[1] == ref.jointPlacements[1]


@pytest.mark.xfail(
    strict=True,
    reason="open (issue 20 item 5): on the deck mpc asks the toe to pull (-4.6 N at 0.01 s), the contact barrier does not hold it yet",  # noqa: E501
)
@pytest.mark.slow
def test_mpc_untilted_deck_is_unchanged_by_following_the_locks(monkeypatch):
    """On the level deck nothing moves: following the locks is a no-op, the run is the same bit for bit.

    A foot target beyond flat (125 deg) puts the heel down at about 0.1 s, so most of the run is in the
    mode that locks the foot angle.
    """
    from uneven.ocp import mpc

    over = ["controller.type=mpc", "disturbance[0].amplitude=0", "controller.phi_d_deg=125", "duration=1.0"]
    followed = uneven.run("tilting-deck", overrides=over, raise_on_failure=False)
    monkeypatch.setattr(mpc.MpcController, "_follow_locks", lambda self, p, inp: p)
    held = uneven.run("tilting-deck", overrides=over, raise_on_failure=False)
    assert followed.error is None and held.error is None
    assert np.mean(followed.trajectory.foot_locked) > 0.5
    assert np.array_equal(followed.trajectory.q, held.trajectory.q)
    assert np.array_equal(followed.trajectory.tau, held.trajectory.tau)
