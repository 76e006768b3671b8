"""Sweep maps coloured by outcome (``--metric status``) and ``uneven compare`` over controllers that cannot run."""

from __future__ import annotations

import json

import numpy as np
import pyarrow as pa
import pytest

from uneven.cli import main
from uneven.controllers.registry import CONTROLLER_TYPES
from uneven.core.errors import InputError
from uneven.studies.compare import parse_controllers
from uneven.studies.sweep.plot import OUTCOMES, outcome_class


def test_outcome_classes_follow_status_and_reason():
    status = np.array(["recovered", "not recovered", "failed", "failed", "failed"])
    reason = np.array(["", "", "fell", "diverged", "joint_limit"])
    assert outcome_class(status, reason).tolist() == [0, 1, 2, 3, 3]
    assert [label for label, _ in OUTCOMES][:3] == ["recovered", "not recovered", "fell"]


@pytest.mark.slow
def test_status_map_colours_each_cell_by_its_outcome(tmp_path, monkeypatch):
    """A 2 x 2 push sweep (impulse x height): the drawn cell classes are the table's outcomes, cell by cell."""
    import matplotlib.axes
    import pyarrow.parquet as pq

    drawn = {}
    real = matplotlib.axes.Axes.pcolormesh

    def spy(self, *args, **kwargs):
        mesh = real(self, *args, **kwargs)
        drawn["x"], drawn["y"], drawn["c"] = args[0], args[1], np.ma.getdata(args[2])
        return mesh

    monkeypatch.setattr(matplotlib.axes.Axes, "pcolormesh", spy)
    out = tmp_path / "sw"
    argv = [
        "sweep",
        "push-recovery",
        "--param",
        "disturbance[0].along=0:0.145:2",
        "--param",
        "disturbance[0].impulse_x=0.1:1.2:2",
        "--set",
        "duration=1.0",
        "--metric",
        "status",
        "--workers",
        "1",
        "--quiet",
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    table = pq.read_table(out / "results.parquet")
    assert (out / "map.png").stat().st_size > 0
    along = np.array(table.column("disturbance[0].along").to_pylist())
    impulse = np.array(table.column("disturbance[0].impulse_x").to_pylist())
    status = np.array(table.column("status").to_pylist())
    reason = np.array([r or "" for r in table.column("failure_reason").to_pylist()])
    # a small push is survived, a large one high on the body is not: both classes are on this map
    assert status[(impulse == 1.2) & (along == 0.145)].tolist() == ["failed"]
    expected = outcome_class(status, reason)
    assert len(set(expected.tolist())) >= 2
    xs, ys = np.unique(along), np.unique(impulse)
    for a, i, e in zip(along, impulse, expected, strict=True):
        assert drawn["c"][np.searchsorted(ys, i), np.searchsorted(xs, a)] == e
    assert json.loads((out / "sweep.json").read_text())["metric"] == "status"


def test_a_metric_that_is_no_column_is_refused_naming_status(tmp_path, capsys):
    argv = ["sweep", "rotating-surface", "--param", "initial.phi_deg=90:91:2", "--metric", "nope", "--out"]
    assert main([*argv, str(tmp_path / "x")]) == 2
    assert "status or a numeric result column" in capsys.readouterr().err


def test_all_is_every_registered_controller():
    assert parse_controllers("all") == list(CONTROLLER_TYPES)


@pytest.mark.slow
def test_compare_says_which_controller_cannot_run_and_runs_the_others(tmp_path, capsys):
    out = tmp_path / "cmp"
    argv = [
        "compare",
        "push-recovery",
        "--controllers",
        "com-knee,inertial-coupling-qp",
        "--param",
        "disturbance[0].impulse_x=0.1:0.2:2",
        "--set",
        "duration=0.6",
        "--workers",
        "1",
        "--quiet",
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "cannot run: com-knee: --set controller.type=com-knee: key 'controller.knee'" in printed
    info = json.loads((out / "compare.json").read_text())
    assert list(info["cannot_run"]) == ["com-knee"] and "a joint of robot" in info["cannot_run"]["com-knee"]
    assert info["controllers"] == ["com-knee", "inertial-coupling-qp"]
    assert list(info["recovered_fraction"]) == ["inertial-coupling-qp"]
    assert not (out / "runs" / "com-knee").exists()
    import pyarrow.parquet as pq

    table: pa.Table = pq.read_table(out / "results.parquet")
    assert set(table.column("controller").to_pylist()) == {"inertial-coupling-qp"} and table.num_rows == 2


def test_compare_where_no_controller_can_run_is_one_error(tmp_path, capsys):
    argv = ["compare", "push-recovery", "--controllers", "com-knee", "--param", "disturbance[0].impulse_x=0:1:2"]
    assert main([*argv, "--out", str(tmp_path / "c")]) == 2
    assert "controller.knee" in capsys.readouterr().err
    assert not (tmp_path / "c").exists()


@pytest.mark.parametrize("text", ["all,pid", "pid"])
def test_bad_controller_lists_are_refused(text, capsys):
    with pytest.raises(InputError) as exc:
        parse_controllers(text)
    assert "all, or distinct controller types" in str(exc.value)


def test_a_zero_impulse_is_no_push_so_impulse_sweeps_can_start_at_zero():
    """``impulse_x = 0`` (no force, no duration) is valid and changes nothing, bit for bit."""
    import uneven

    pushed = uneven.run("push-recovery", overrides=["duration=0.3", "disturbance[0].impulse_x=0"])
    table = pushed.scenario.resolved["disturbance"][0]
    assert table["impulse_x"] == 0.0 and table["force_x"] == 0.0 and table["duration"] == 0.002
    plain = uneven.run("push-recovery", overrides=["duration=0.3", "disturbance=[]"])
    assert plain.scenario.resolved["disturbance"] == []
    assert np.array_equal(pushed.trajectory.q, plain.trajectory.q)
    assert np.array_equal(pushed.trajectory.tau, plain.trajectory.tau)


def test_compare_counting_completed_runs_gives_the_stayed_up_region(tmp_path, capsys):
    """A deck tilting to the end: no run is at rest at its end, but the small tilt is survived and counted."""
    import pyarrow.parquet as pq

    out = tmp_path / "deck"
    argv = [
        "compare",
        "tilting-deck",
        "--controllers",
        "com-knee",
        "--param",
        "disturbance[0].amplitude=1:30:2",
        "--set",
        "duration=1.6",
        "--set",
        "disturbance[0].frequency=2.0",
        "--set",
        "robot_options.torque_limits=[3.0,3.0,3.0]",
        "--criterion",
        "completed",
        "--workers",
        "1",
        "--quiet",
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    table = pq.read_table(out / "results.parquet")
    status = dict(
        zip(table.column("disturbance[0].amplitude").to_pylist(), table.column("status").to_pylist(), strict=True)
    )
    assert status == {1.0: "not recovered", 30.0: "failed"}
    info = json.loads((out / "compare.json").read_text())
    assert info["completed_fraction"] == {"com-knee": 0.5}
    assert info["basin"] == [
        {
            "controller": "com-knee",
            "largest_completed disturbance[0].amplitude": 1.0,
            "smallest_completed disturbance[0].amplitude": 1.0,
            "robust_largest_completed disturbance[0].amplitude": 1.0,
            "robust_smallest_completed disturbance[0].amplitude": 1.0,
            "robust_magnitude_completed disturbance[0].amplitude": 1.0,
            "completed_fraction": 0.5,
            "runs": 2,
        }
    ]
    assert "--criterion completed" in info["command"]
    assert "completed fraction of the grid: com-knee 0.500" in printed
