"""Running sweeps: failing runs as rows, identical tables across backends, interruption and resume, files."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

import uneven.studies.sweep.runner as runner
from conftest import default_sigint
from uneven.cli import main
from uneven.studies.sweep import SweepInterrupted, SweepSpec, read_results, run_sweep
from uneven.studies.sweep.backends import SerialBackend

SCENARIO = "rotating-surface"
SHORT = ["duration=0.2"]
#: 12 runs with every status: phi 90 recovers, large tilts with low limits diverge, the rest do not settle in 0.2 s
GRID = ["initial.phi_deg=90:92.7:4", "robot_options.torque_limits[0,1]=6:30:3"]
#: 20 quick runs for the kill test (about 0.05 s each)
KILL_GRID = ["initial.phi_deg=90:90.78:20"]
KILL_SET = ["duration=0.1", "engine=python", "substeps=32"]  # runs slow enough to interrupt halfway


def grid_spec() -> SweepSpec:
    return SweepSpec.from_options(SCENARIO, GRID, SHORT)


def same(a: object, b: object) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b and type(a) is type(b)


def assert_same_table(a, b) -> None:
    assert a.schema.equals(b.schema, check_metadata=True)
    assert a.column("run_index").to_pylist() == list(range(a.num_rows))
    rows_a, rows_b = a.to_pylist(), b.to_pylist()
    assert len(rows_a) == len(rows_b)
    for ra, rb in zip(rows_a, rows_b, strict=True):
        bad = {k: (ra[k], rb[k]) for k in ra if not same(ra[k], rb[k])}
        assert not bad, f"run {ra['run_index']} differs: {bad}"


# one pytest-xdist worker builds the module-scoped fixture once for all the module's tests (--dist loadgroup)
pytestmark = pytest.mark.xdist_group("sweep_run")


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The 12-run grid, uninterrupted, in this process."""
    out = tmp_path_factory.mktemp("ref") / "sweep"
    return run_sweep(grid_spec(), out, backend=SerialBackend(), progress=False)


@pytest.mark.slow
def test_failing_runs_are_rows_with_their_reason_and_do_not_stop_the_sweep(reference) -> None:
    rows = reference.table.to_pylist()
    assert len(rows) == 12
    by_status = {s: [r for r in rows if r["status"] == s] for s in ("recovered", "not recovered", "failed")}
    assert [r["initial.phi_deg"] for r in by_status["recovered"]] == [90.0, 90.0, 90.0]
    assert len(by_status["failed"]) == 7
    for r in by_status["failed"]:
        # they fall (a physical criterion; most of them: the pivot slips) before any number becomes NaN
        assert r["failure_reason"] == "fell"
        assert r["recovered"] is False
        assert 0.0 <= r["failure_time"] < 0.2
        assert r["duration_simulated"] == r["failure_time"]
        assert r["failure_criterion"] in {
            "foot_angle",
            "com_height",
            "joint_speed",
            "torque",
            "contact_normal",
            "contact_friction",
        }
        assert r["failure_where"] in {"phi", "com", "ankle", "hip", "shoulder", "pivot"}
        assert abs(r["failure_value"]) > abs(r["failure_bound"]) or r["failure_criterion"] in {
            "foot_angle",
            "com_height",
        }
        assert "above" in r["failure_detail"] or "outside" in r["failure_detail"] or "below" in r["failure_detail"]
    for r in by_status["not recovered"] + by_status["recovered"]:
        assert r["failure_reason"] is None and r["failure_time"] is None
        assert r["duration_simulated"] == pytest.approx(0.2)
    # the last run of the grid failed and the ones before it ran: nothing stopped early
    assert rows[-1]["status"] == "failed"
    assert reference.counts == {"finished": 12, "recovered": 3, "not_recovered": 2, "failed": 7}


def test_joint_limit_failure_is_recorded_with_its_reason(tmp_path) -> None:
    spec = SweepSpec.from_options(
        SCENARIO, ["robot_options.angle_upper_deg[1]=0.2:60.2:2"], ["duration=0.2", "initial.phi_deg=90.5"]
    )
    result = run_sweep(spec, tmp_path / "s", backend=SerialBackend(), progress=False)
    first, second = result.table.to_pylist()
    assert first["status"] == "failed"
    assert first["failure_reason"] == "joint_limit"
    assert first["failure_where"] == "hip"
    assert first["failure_detail"] == "0.353 deg outside [-inf, 0.2] deg"
    assert second["status"] == "not recovered" and second["failure_reason"] is None
    assert (tmp_path / "s" / "map.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_files_carry_units_spec_and_state(reference) -> None:
    out = reference.out
    table = pq.read_table(out / "results.parquet")
    assert_same_table(table, reference.table)
    assert table.schema.field("max_abs_x_g_error").metadata[b"unit"] == b"m"
    assert table.schema.field("initial.phi_deg").metadata[b"unit"] == b"deg"
    assert table.schema.field("robot_options.torque_limits[0,1]").metadata[b"unit"] == b"N m"
    assert table.schema.field("saturation_time_hip").metadata[b"unit"] == b"s"
    units = json.loads(table.schema.metadata[b"uneven.units"])
    assert units["settling_time_phi"] == "s" and units["final_phi_error"] == "rad"
    info = json.loads((out / "sweep.json").read_text())
    assert info["state"] == "complete"
    assert info["runs"] == {"total": 12, "finished": 12, "recovered": 3, "not_recovered": 2, "failed": 7}
    assert info["spec"] == {"scenario": SCENARIO, "params": GRID, "set": SHORT, "sampling": {"kind": "grid"}}
    assert info["columns"]["peak_abs_tau_ankle"]["unit"] == "N m"
    assert info["scenario"]["resolved"]["duration"] == 0.2
    assert info["versions"]["pyarrow"] != "not installed"
    assert not (out / "rows.jsonl").exists()
    assert sorted(p.name for p in out.iterdir()) == [
        "map.png",
        "results.parquet",
        "sweep.json",
        "sweep.lock",
        "uneven-manifest.json",
    ]


@pytest.mark.slow
def test_same_table_from_one_and_two_workers(reference, tmp_path) -> None:
    two = run_sweep(grid_spec(), tmp_path / "two", workers=2, backend_kind="processes", progress=False)
    assert two.backend == "local pool (2 processes)"
    assert_same_table(two.table, reference.table)
    assert_same_table(pq.read_table(tmp_path / "two" / "results.parquet"), reference.table)


@pytest.mark.ray
@pytest.mark.skipif(
    "RAY_ADDRESS" not in os.environ and not os.environ.get("CI"),
    reason="needs a running Ray cluster: set RAY_ADDRESS (scripts/test.sh starts one)",
)
def test_same_table_on_a_ray_cluster(reference, tmp_path) -> None:
    # in CI the cluster is part of the test command: its absence is a failure, not a skip
    assert "RAY_ADDRESS" in os.environ, "CI must run scripts/test.sh, which starts a local Ray head"
    result = run_sweep(grid_spec(), tmp_path / "ray", ray=os.environ["RAY_ADDRESS"], progress=False)
    assert result.backend.startswith("Ray cluster at ")
    assert_same_table(result.table, reference.table)


@pytest.mark.slow
def test_interrupt_at_a_deterministic_point_then_resume(reference, tmp_path) -> None:
    out = tmp_path / "s"
    seen = []

    def stop_after_five(outcome) -> None:
        seen.append(outcome.row["run_index"])
        if len(seen) == 5:
            raise KeyboardInterrupt

    with pytest.raises(SweepInterrupted) as exc:
        run_sweep(grid_spec(), out, workers=2, progress=False, on_outcome=stop_after_five)
    assert (exc.value.finished, exc.value.total) == (5, 12)
    assert exc.value.resume_command.endswith(f"--out {out} --workers 2 --resume")
    assert json.loads((out / "sweep.json").read_text())["state"] == "interrupted"
    kept = read_results(out)
    assert sorted(kept.column("run_index").to_pylist()) == sorted(seen)
    assert pq.read_table(out / "results.parquet").num_rows == 5
    resumed = run_sweep(grid_spec(), out, workers=2, resume=True, progress=False)
    assert resumed.ran == 7
    assert_same_table(resumed.table, reference.table)
    assert json.loads((out / "sweep.json").read_text())["state"] == "complete"
    again = run_sweep(grid_spec(), out, workers=2, resume=True, progress=False)
    assert again.ran == 0
    assert_same_table(again.table, reference.table)


@pytest.mark.slow
def test_cli_ctrl_c_keeps_rows_and_says_how_to_resume(reference, tmp_path, monkeypatch, capsys) -> None:
    out = tmp_path / "s"
    argv = [
        "sweep",
        SCENARIO,
        "--param",
        GRID[0],
        "--param",
        GRID[1],
        "--set",
        SHORT[0],
        "--out",
        str(out),
        "--workers",
        "1",
    ]
    real = runner.run_task
    calls = []

    def ctrl_c_in_fourth_run(task):
        calls.append(task.index)
        if len(calls) == 4:
            raise KeyboardInterrupt  # as if Ctrl-C arrived during the fourth run
        return real(task)

    monkeypatch.setattr(runner, "run_task", ctrl_c_in_fourth_run)
    assert main([*argv, "--quiet"]) == 130
    err = capsys.readouterr().err
    assert f"uneven: sweep interrupted: 3 of 12 runs finished and kept in {out}; complete it with:" in err
    assert f"--set duration=0.2 --out {out} --workers 1 --resume" in err  # how it ran, kept
    monkeypatch.setattr(runner, "run_task", real)
    assert main([*argv, "--quiet", "--resume"]) == 0
    printed = capsys.readouterr().out
    assert "sweep of 12 runs (9 run now on this process" in printed
    assert "3 recovered, 2 not recovered, 7 failed" in printed
    assert_same_table(read_results(out), reference.table)
    # a different sweep cannot resume into this directory
    other = [a.replace("90:92.7:4", "90:92.7:5") for a in argv]
    assert main([*other, "--quiet", "--resume"]) == 2
    assert "--resume: key 'spec'" in capsys.readouterr().err


def _sweep_process(out: Path, workers: int, params: list[str], overrides: list[str]) -> subprocess.Popen:
    argv = [
        sys.executable,
        "-m",
        "uneven.cli",
        "sweep",
        SCENARIO,
        "--out",
        str(out),
        "--workers",
        str(workers),
        "--quiet",
    ]
    for p in params:
        argv += ["--param", p]
    for o in overrides:
        argv += ["--set", o]
    return subprocess.Popen(
        argv,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=default_sigint,
    )


def _wait_for_rows(out: Path, count: int, proc: subprocess.Popen, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    journal = out / "rows.jsonl"
    while time.monotonic() < deadline:
        if journal.exists() and journal.read_bytes().count(b"\n") >= count:
            return
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.02)
    raise AssertionError("the sweep wrote no rows in time")


def _group_gone(pgid: int, timeout: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.05)
    return False


@pytest.mark.slow
def test_sigkill_halfway_then_resume_gives_the_uninterrupted_table(tmp_path) -> None:
    spec = SweepSpec.from_options(SCENARIO, KILL_GRID, KILL_SET)
    whole = run_sweep(spec, tmp_path / "whole", backend=SerialBackend(), progress=False)
    out = tmp_path / "killed"
    proc = _sweep_process(out, 1, KILL_GRID, KILL_SET)
    _wait_for_rows(out, 5, proc)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    assert proc.returncode == -signal.SIGKILL
    assert json.loads((out / "sweep.json").read_text())["state"] == "running"  # as the killed process left it
    kept = read_results(out)  # readable after kill -9
    finished = kept.num_rows
    assert 5 <= finished < 20, finished
    if (out / "results.parquet").exists():
        assert pq.read_table(out / "results.parquet").num_rows <= finished
    # the read saw the journal and the free lock: the writer is dead, and the counts are the rows kept
    info = json.loads((out / "sweep.json").read_text())
    assert info["state"] == "killed"
    assert info["runs"]["finished"] == finished
    reference = {r["run_index"]: r for r in whole.table.to_pylist()}
    for r in kept.to_pylist():
        assert all(same(r[k], reference[r["run_index"]][k]) for k in r)
    resumed = run_sweep(spec, out, workers=1, resume=True, progress=False)
    assert resumed.ran == 20 - finished
    assert_same_table(resumed.table, whole.table)
    assert_same_table(pq.read_table(out / "results.parquet"), whole.table)


@pytest.mark.slow
def test_real_ctrl_c_on_a_pool_stops_the_workers_and_keeps_rows(tmp_path) -> None:
    out = tmp_path / "s"
    proc = _sweep_process(out, 2, KILL_GRID, KILL_SET)
    _wait_for_rows(out, 3, proc)
    os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C reaches the whole foreground process group
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    assert "complete it with:" in err and "--resume" in err
    assert _group_gone(proc.pid), "worker processes survived Ctrl-C"
    info = json.loads((out / "sweep.json").read_text())
    assert info["state"] == "interrupted"
    assert read_results(out).num_rows == info["runs"]["finished"] >= 3
    assert pq.read_table(out / "results.parquet").num_rows == info["runs"]["finished"]


@pytest.mark.slow
def test_maps_for_one_and_two_parameters_grid_and_random(reference, tmp_path) -> None:
    png = b"\x89PNG\r\n\x1a\n"
    assert reference.map_path == reference.out / "map.png"
    assert reference.map_path.read_bytes()[:8] == png
    spec = SweepSpec.from_options(
        SCENARIO, ["initial.phi_deg=90:92.5", "controller.kpx=1000:2000"], ["duration=0.05"], 6, 3
    )
    result = run_sweep(spec, tmp_path / "random", backend=SerialBackend(), progress=False, metric="peak_abs_tau_hip")
    assert result.map_path.read_bytes()[:8] == png
    three = SweepSpec.from_options(
        SCENARIO,
        ["initial.phi_deg=90:90.1:2", "controller.kpx=1000:1000:1", "controller.kdx=200:200:1"],
        ["duration=0.02"],
    )
    result = run_sweep(three, tmp_path / "three", backend=SerialBackend(), progress=False)
    assert result.map_path is None and not (tmp_path / "three" / "map.png").exists()
