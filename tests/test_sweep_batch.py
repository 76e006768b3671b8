"""Chunked tasks, the per-worker base scenario and the thread backend: the same table whatever runs it."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from conftest import default_sigint
from uneven.cli import main
from uneven.core.errors import InputError
from uneven.scenarios.load import load_scenario
from uneven.studies.sweep import SweepInterrupted, SweepSpec, plan, read_results, run_sweep
from uneven.studies.sweep.backends import AUTO_THREADS, SerialBackend, ThreadBackend, choose, make_backend
from uneven.studies.sweep.batch import MAX_CHUNK_PERIODS, chunk_size, point_scenario, runs_natively

SCENARIO = "rotating-surface"
#: 12 runs with every status (as tests/test_sweep_run.py), on the default (compiled) engine
GRID = ["initial.phi_deg=90:92.7:4", "robot_options.torque_limits[0,1]=6:30:3"]
SHORT = ["duration=0.2"]


def grid_spec(extra: tuple[str, ...] = ()) -> SweepSpec:
    return SweepSpec.from_options(SCENARIO, GRID, [*SHORT, *extra])


def rows_json(table) -> list[str]:
    return [json.dumps(r, sort_keys=True) for r in table.to_pylist()]


def assert_identical(result, reference) -> None:
    """Byte-identical rows in the same order, the same schema, and the same results.parquet bytes."""
    assert result.table.schema.equals(reference.table.schema, check_metadata=True)
    assert rows_json(result.table) == rows_json(reference.table)
    assert result.table.column("run_index").to_pylist() == list(range(reference.table.num_rows))
    assert (result.out / "results.parquet").read_bytes() == (reference.out / "results.parquet").read_bytes()


# one pytest-xdist worker builds the module-scoped fixture once for all the module's tests (--dist loadgroup)
pytestmark = pytest.mark.xdist_group("sweep_batch")


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The 12-run grid, one point after the other in this process."""
    return run_sweep(grid_spec(), tmp_path_factory.mktemp("ref") / "sweep", backend=SerialBackend(), progress=False)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("kind", "workers", "chunk", "name"),
    [
        ("processes", 2, None, "local pool (2 processes)"),
        ("processes", 2, 5, "local pool (2 processes)"),
        ("threads", 2, None, "local threads (2)"),
        ("threads", 3, 5, "local threads (3)"),
        ("auto", 2, 12, "local threads (2)"),
    ],
)
def test_same_table_across_backends_chunks_and_workers(reference, tmp_path, kind, workers, chunk, name) -> None:
    result = run_sweep(grid_spec(), tmp_path / "s", workers=workers, backend_kind=kind, chunk=chunk, progress=False)
    assert result.backend == name
    assert result.ran == 12
    assert_identical(result, reference)


def test_point_scenario_is_load_scenario(tmp_path) -> None:
    spec = grid_spec()
    for task in plan(spec).tasks[:3]:
        assert point_scenario(task).resolved == load_scenario(SCENARIO, list(task.overrides)).resolved
    # an invalid point says what `uneven run --set` says
    bad = plan(spec).tasks[0]._replace(overrides=(*SHORT, "initial.phi_deg=abc"))
    with pytest.raises(InputError) as direct:
        load_scenario(SCENARIO, list(bad.overrides))
    with pytest.raises(InputError) as batched:
        point_scenario(bad)
    assert str(batched.value) == str(direct.value)


def test_a_changed_scenario_file_is_read_again(tmp_path) -> None:
    from importlib import resources

    path = tmp_path / "s.toml"
    text = (resources.files("uneven.scenarios") / f"{SCENARIO}.toml").read_text()
    path.write_text(text)
    task = plan(SweepSpec.from_options(str(path), ["initial.phi_deg=90:91:2"], SHORT)).tasks[1]
    assert point_scenario(task).resolved["duration"] == 0.2
    assert point_scenario(task).resolved["control_period"] == pytest.approx(0.002)
    path.write_text(text.replace("control_period = 0.002", "control_period = 0.004"))
    os.utime(path, ns=(time.time_ns(), time.time_ns() + 10**9))  # a new modification time, whatever the clock
    assert point_scenario(task).resolved["control_period"] == pytest.approx(0.004)


def test_automatic_chunk_size() -> None:
    # in-process backends, and runs that call Python every period: one point per task
    assert chunk_size(None, 1000, 2, True, True, 1500) == 1
    assert chunk_size(None, 1000, 2, False, False, 1500) == 1
    # compiled runs on processes or Ray: about 8 chunks per worker, at most MAX_CHUNK_PERIODS periods each
    assert chunk_size(None, 1000, 2, False, True, 1500) == MAX_CHUNK_PERIODS // 1500 == 50
    assert chunk_size(None, 160, 2, False, True, 1500) == 10
    assert chunk_size(None, 5, 2, False, True, 1500) == 1
    assert chunk_size(None, 1000, 2, False, True, 10**6) == 1
    assert chunk_size(7, 1000, 2, True, False, 1500) == 7


def test_automatic_backend_follows_the_engine() -> None:
    compiled = plan(grid_spec()).tasks[0]
    python = plan(grid_spec(("engine=python",))).tasks[0]
    qp = plan(grid_spec(("controller.type=inertial-coupling-qp",))).tasks[0]
    assert runs_natively(compiled)
    assert not runs_natively(python)
    assert not runs_natively(qp)  # a controller in Python holds the GIL every period
    assert choose("auto", 2, True) == "threads"
    assert choose("auto", AUTO_THREADS + 1, True) == "processes"  # beyond a few threads the GIL sets the pace
    assert choose("auto", 2, False) == "processes"
    assert choose("threads", 8, False) == "threads" and choose("processes", 2, True) == "processes"
    assert choose("threads", 1, True) == "serial"
    serial = make_backend(1, None, "threads", True)
    assert isinstance(serial, SerialBackend)
    threads = make_backend(2, None, "auto", True)
    assert isinstance(threads, ThreadBackend)
    threads.close()
    pool = make_backend(2, None, "auto", False)
    assert pool.name == "local pool (2 processes)"
    pool.close()


@pytest.mark.slow
def test_python_engine_sweep_runs_on_processes_by_default(tmp_path) -> None:
    spec = SweepSpec.from_options(SCENARIO, ["initial.phi_deg=90:90.5:3"], ["duration=0.02", "engine=python"])
    result = run_sweep(spec, tmp_path / "s", workers=2, progress=False)
    assert result.backend == "local pool (2 processes)"
    serial = run_sweep(spec, tmp_path / "serial", backend=SerialBackend(), progress=False)
    assert rows_json(result.table) == rows_json(serial.table)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["processes", "threads"])
def test_interrupt_keeps_whole_chunks_then_resume_is_identical(reference, tmp_path, kind) -> None:
    out = tmp_path / "s"
    seen: list[int] = []

    def stop_after_first_chunk(outcome) -> None:
        seen.append(outcome.row["run_index"])
        if len(seen) == 3:
            raise KeyboardInterrupt

    with pytest.raises(SweepInterrupted) as exc:
        run_sweep(
            grid_spec(), out, workers=2, backend_kind=kind, chunk=3, progress=False, on_outcome=stop_after_first_chunk
        )
    assert exc.value.finished == 3 and exc.value.total == 12  # the chunk was stored whole before it was reported
    assert json.loads((out / "sweep.json").read_text())["state"] == "interrupted"
    kept = read_results(out).column("run_index").to_pylist()
    assert kept == sorted(seen) and len(kept) == 3 and kept[2] - kept[0] == 2  # consecutive points: one chunk
    # resumed with another backend and chunk size: the uninterrupted table
    other = "threads" if kind == "processes" else "processes"
    resumed = run_sweep(grid_spec(), out, workers=2, backend_kind=other, chunk=4, resume=True, progress=False)
    assert resumed.ran == 9
    assert_identical(resumed, reference)


def test_an_error_in_a_thread_stops_the_sweep_and_is_raised(tmp_path) -> None:
    backend = ThreadBackend(2)

    def boom(x: int) -> int:
        if x == 3:
            raise ZeroDivisionError("bug in a task")
        time.sleep(0.01)
        return x

    with pytest.raises(ZeroDivisionError, match="bug in a task"):
        list(backend.map_unordered(boom, range(100)))
    backend.close(cancel=True)
    assert sorted(ThreadBackend(3).map_unordered(lambda x: x * x, range(10))) == [x * x for x in range(10)]


@pytest.mark.slow
def test_cli_rejects_bad_backend_and_chunk(tmp_path, capsys) -> None:
    argv = ["sweep", SCENARIO, "--param", "initial.phi_deg=90:91:2", "--set", "duration=0.02", "--quiet"]
    assert main([*argv, "--out", str(tmp_path / "a"), "--backend", "fibers"]) == 2
    assert capsys.readouterr().err.strip() == (
        "uneven: error: --backend: key 'KIND': value 'fibers' is invalid: auto | processes | threads"
    )
    assert main([*argv, "--out", str(tmp_path / "b"), "--chunk", "0"]) == 2
    assert "--chunk: key 'N': value 0 is invalid: a whole number of points per task >= 1" in capsys.readouterr().err
    assert main([*argv, "--out", str(tmp_path / "c"), "--backend", "threads", "--ray", "auto"]) == 2
    assert "not with --ray" in capsys.readouterr().err
    assert not any((tmp_path / d).exists() for d in "abc")  # refused before anything was written
    assert main([*argv, "--out", str(tmp_path / "d"), "--backend", "threads", "--workers", "2", "--chunk", "2"]) == 0
    assert "sweep of 2 runs (2 run now on local threads (2)" in capsys.readouterr().out


#: 300 runs of 3 s on the compiled engine: a few seconds on threads, long enough to interrupt halfway
LONG_GRID = ["initial.phi_deg=89.5:90.5:300"]
LONG_SET = ["duration=1.0"]  # 300 compiled runs of about 10 ms: the signal lands while most are still to run


@pytest.fixture(scope="module")
def whole_long(tmp_path_factory):
    """The uninterrupted table of the long grid, once for the module (threads: the sweep is the same on each)."""
    spec = SweepSpec.from_options(SCENARIO, LONG_GRID, LONG_SET)
    return run_sweep(spec, tmp_path_factory.mktemp("whole") / "s", workers=2, backend_kind="threads", progress=False)


def _sweep_process(out: Path, extra: list[str]) -> subprocess.Popen:
    argv = [sys.executable, "-m", "uneven.cli", "sweep", SCENARIO, "--out", str(out), "--quiet"]
    argv += ["--param", LONG_GRID[0], "--set", LONG_SET[0], *extra]
    return subprocess.Popen(
        argv,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=default_sigint,
    )


def _wait_for_rows(out: Path, count: int, proc: subprocess.Popen, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        journal = out / "rows.jsonl"
        if journal.exists() and journal.read_bytes().count(b"\n") >= count:
            return
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.01)
    raise AssertionError("the sweep wrote no rows in time")


@pytest.mark.slow
@pytest.mark.parametrize(
    ("sig", "extra"),
    [
        (signal.SIGINT, ["--backend", "threads", "--workers", "2"]),
        (signal.SIGTERM, ["--backend", "processes", "--workers", "2", "--chunk", "7"]),
        (signal.SIGKILL, ["--backend", "processes", "--workers", "2", "--chunk", "7"]),
    ],
    ids=["ctrl-c-threads", "sigterm-chunked-processes", "kill-9-chunked-processes"],
)
@pytest.mark.xdist_group("long-grid")  # one worker computes the whole table for the three signals
def test_signal_halfway_then_resume_completes_an_identical_table(tmp_path, whole_long, sig, extra) -> None:
    spec = SweepSpec.from_options(SCENARIO, LONG_GRID, LONG_SET)
    whole = whole_long
    out = tmp_path / "s"
    proc = _sweep_process(out, extra)
    _wait_for_rows(out, 14, proc)
    os.killpg(proc.pid, sig)
    _, err = proc.communicate(timeout=60)
    info = json.loads((out / "sweep.json").read_text())
    if sig == signal.SIGKILL:
        assert proc.returncode == -signal.SIGKILL
        assert info["state"] == "running"
        kept = read_results(out)
        assert json.loads((out / "sweep.json").read_text())["state"] == "killed"
    else:
        assert proc.returncode == 128 + sig, err
        assert "complete it with:" in err and "--resume" in err
        assert info["state"] == "interrupted"
        kept = read_results(out)
        assert pq.read_table(out / "results.parquet").num_rows == info["runs"]["finished"] == kept.num_rows
    finished = kept.num_rows
    assert 14 <= finished < 300, finished
    if "--chunk" in extra:  # whole chunks of 7 consecutive points
        indices = sorted(kept.column("run_index").to_pylist())
        starts = sorted({i // 7 for i in indices})
        assert indices == [i for s in starts for i in range(7 * s, min(7 * s + 7, 300))]
    reference = {r["run_index"]: json.dumps(r, sort_keys=True) for r in whole.table.to_pylist()}
    assert all(json.dumps(r, sort_keys=True) == reference[r["run_index"]] for r in kept.to_pylist())
    resumed = run_sweep(spec, out, workers=2, resume=True, progress=False)
    assert resumed.ran == 300 - finished
    assert_identical(resumed, whole)


@pytest.mark.slow
def test_progress_lines_count_chunks(tmp_path, capsys) -> None:
    run_sweep(grid_spec(), tmp_path / "s", workers=2, backend_kind="processes", chunk=5, progress=True)
    lines = [line for line in capsys.readouterr().err.splitlines() if line.startswith("sweep rotating-surface")]
    assert lines, "no progress lines"
    assert all(line.startswith("sweep rotating-surface [local pool (2 processes)]: ") for line in lines)
    counts = [int(line.split(": ")[1].split("/")[0]) for line in lines]
    assert counts == sorted(counts) and set(counts) <= {5, 10, 12}  # whole chunks of 5, then the last 2
    assert lines[-1].split(": ")[1].startswith("12/12 runs (100%)")
