"""Ctrl-C, SIGTERM and kill -9 lose nothing already written and leave nothing partial presented as complete.

Also: one writer per sweep directory (a lock the operating system releases when its holder dies), and
``sweep.json`` does not keep saying "running" once a read or ``--resume`` sees that its writer is gone.
"""

from __future__ import annotations

import fcntl
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from conftest import default_sigint
from uneven.cli import main
from uneven.reports.outdir import LOCK, MANIFEST
from uneven.studies.sweep import SweepSpec, read_results, run_sweep
from uneven.studies.sweep.backends import SerialBackend

SCENARIO = "rotating-surface"
GRID = ["initial.phi_deg=90:90.78:40"]
SET = ["duration=0.1"]
SWEEP_ARGV = ["sweep", SCENARIO, "--param", GRID[0], "--set", SET[0], "--quiet"]

# Runs `uneven` in a child whose writer of `target` announces itself on stdout and then waits, so a
# signal arrives at a known point: in the middle of writing an output directory.
HOLD = textwrap.dedent(
    """
    import sys, time
    import {module} as m
    real = m.{function}
    def held(*args, **kwargs):
        real(*args, **kwargs)
        print("writing", flush=True)
        time.sleep(60)
    m.{function} = held
    from uneven.cli import main
    sys.exit(main(sys.argv[1:]))
    """
)


def held_process(argv: list[str], module: str, function: str) -> subprocess.Popen:
    code = HOLD.format(module=module, function=function)
    return subprocess.Popen(
        [sys.executable, "-c", code, *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=default_sigint,
    )


def wait_for_line(proc: subprocess.Popen, text: str, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if text in line:
            return
        if not line and proc.poll() is not None:
            raise AssertionError(proc.communicate())
    raise AssertionError(f"no {text!r} in time")


def tree(directory: Path) -> dict[str, bytes]:
    return {p.relative_to(directory).as_posix(): p.read_bytes() for p in sorted(directory.rglob("*")) if p.is_file()}


def hidden(parent: Path) -> list[str]:
    return sorted(p.name for p in parent.iterdir() if p.name.startswith("."))


EXPECTED = {signal.SIGINT: 130, signal.SIGTERM: 143, signal.SIGKILL: -signal.SIGKILL}


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL], ids=lambda s: s.name)
def test_run_interrupted_while_writing_keeps_the_earlier_output(tmp_path, sig) -> None:
    out = tmp_path / "d"
    argv = ["run", SCENARIO, "--set", "duration=0.05", "--out", str(out), "--quiet"]
    assert main(argv) == 0
    before = tree(out)
    proc = held_process([*argv, "--overwrite"], "uneven.reports.outputs", "write_timeseries")
    wait_for_line(proc, "writing")
    os.kill(proc.pid, sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == EXPECTED[sig], err
    if sig != signal.SIGKILL:
        name = "Ctrl-C" if sig == signal.SIGINT else "SIGTERM"
        assert err.strip() == f"uneven: interrupted ({name}); no output was written"
        assert hidden(tmp_path) == []
    else:  # kill -9 cannot be caught: its temporary directory stays until the next uneven writes there
        assert len(hidden(tmp_path)) == 1 and hidden(tmp_path)[0].startswith(".d.tmp-")
    assert tree(out) == before  # the earlier output, whole; nothing half-written in its place
    if sig == signal.SIGKILL:
        assert main([*argv, "--overwrite"]) == 0
        assert hidden(tmp_path) == []


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=lambda s: s.name)
def test_validate_interrupted_while_writing_leaves_no_output(tmp_path, sig) -> None:
    out = tmp_path / "v"
    argv = ["validate", SCENARIO, "--set", "duration=0.05", "--out", str(out), "--quiet"]
    proc = held_process(argv, "uneven.studies.validate", "plot")
    wait_for_line(proc, "writing")
    os.kill(proc.pid, sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == EXPECTED[sig], err
    assert not out.exists()  # validation.json was written into the temporary directory only
    if sig == signal.SIGTERM:
        assert hidden(tmp_path) == []
    assert main(argv) == 0  # and the next validate cleans what kill -9 left
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v"]
    assert sorted(p.name for p in out.iterdir()) == ["animation.html", MANIFEST, "validation.json", "validation.png"]


# --- sweeps -------------------------------------------------------------------------------------
def sweep_process(out: Path, workers: int) -> subprocess.Popen:
    argv = [sys.executable, "-m", "uneven.cli", *SWEEP_ARGV, "--out", str(out), "--workers", str(workers)]
    return subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)


def wait_for_rows(out: Path, count: int, proc: subprocess.Popen, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        journal = out / "rows.jsonl"
        if journal.exists() and journal.read_bytes().count(b"\n") >= count:
            return
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.02)
    raise AssertionError("the sweep wrote no rows in time")


# one pytest-xdist worker builds the module-scoped fixture once for all the module's tests (--dist loadgroup)
pytestmark = pytest.mark.xdist_group("interrupts")


@pytest.fixture(scope="module")
def whole(tmp_path_factory):
    spec = SweepSpec.from_options(SCENARIO, GRID, SET)
    return run_sweep(spec, tmp_path_factory.mktemp("whole") / "s", backend=SerialBackend(), progress=False)


def same_rows(a, b) -> None:
    assert a.schema.equals(b.schema, check_metadata=True)
    ra, rb = a.to_pylist(), b.to_pylist()
    assert len(ra) == len(rb)
    for x, y in zip(ra, rb, strict=True):
        assert json.dumps(x, sort_keys=True) == json.dumps(y, sort_keys=True)


@pytest.mark.slow
def test_second_writer_is_refused_while_the_lock_is_held(tmp_path, capsys, whole) -> None:
    out = tmp_path / "s"
    spec = SweepSpec.from_options(SCENARIO, ["initial.phi_deg=90:90.78:3"], SET)
    run_sweep(spec, out, backend=SerialBackend(), progress=False)
    before = tree(out)
    fd = os.open(out / LOCK, os.O_RDWR)  # another process writing: it holds the lock
    fcntl.flock(fd, fcntl.LOCK_EX)
    os.ftruncate(fd, 0)
    os.pwrite(fd, b"4242\n", 0)
    try:
        argv = ["sweep", SCENARIO, "--param", "initial.phi_deg=90:90.78:3", "--set", SET[0], "--quiet"]
        assert main([*argv, "--out", str(out), "--resume"]) == 2
        err = capsys.readouterr().err.strip()
        assert err == (
            f"uneven: error: --out {out}: another uneven sweep (process 4242) is writing this directory now; "
            "one writer at a time: wait for it to finish or stop it, then add --resume to complete the sweep"
        )
        for extra in (["--overwrite"], []):
            assert main([*argv, "--out", str(out), *extra]) == 2
            assert "a sweep (process 4242) is writing this directory now" in capsys.readouterr().err
        assert main(["run", SCENARIO, "--set", "duration=0.01", "--out", str(out), "--overwrite", "--quiet"]) == 2
        assert "a sweep (process 4242) is writing this directory now" in capsys.readouterr().err
    finally:
        os.close(fd)
    after = tree(out)
    assert after.pop(LOCK) == b"4242\n"  # (what the test wrote)
    before.pop(LOCK)
    assert after == before


@pytest.mark.slow
def test_resume_on_a_running_sweep_is_refused_then_kill_9_then_resume(tmp_path, capsys, whole) -> None:
    out = tmp_path / "s"
    proc = sweep_process(out, 1)
    try:
        wait_for_rows(out, 5, proc)
        assert main([*SWEEP_ARGV, "--out", str(out), "--resume", "--workers", "1"]) == 2
        assert f"another uneven sweep (process {proc.pid}) is writing this directory now" in capsys.readouterr().err
        info = json.loads((out / "sweep.json").read_text())
        assert info["state"] == "running"
        read_results(out)  # a read while the writer lives changes nothing
        assert json.loads((out / "sweep.json").read_text())["state"] == "running"
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    kept = read_results(out)
    info = json.loads((out / "sweep.json").read_text())
    assert info["state"] == "killed" and info["runs"]["finished"] == kept.num_rows
    assert main([*SWEEP_ARGV, "--out", str(out), "--resume", "--workers", "1"]) == 0
    same_rows(pq.read_table(out / "results.parquet"), whole.table)
    info = json.loads((out / "sweep.json").read_text())
    assert info["state"] == "complete" and info["runs"]["finished"] == 40


@pytest.mark.slow
def test_sigterm_on_a_pool_keeps_rows_stops_workers_and_resume_completes(tmp_path, whole) -> None:
    out = tmp_path / "s"
    proc = sweep_process(out, 2)
    wait_for_rows(out, 3, proc)
    os.kill(proc.pid, signal.SIGTERM)  # as `kill PID` or a batch scheduler's time limit
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert "uneven: sweep interrupted: " in err and "--resume" in err
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:  # the workers went with it
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.05)
    else:
        raise AssertionError("worker processes survived SIGTERM")
    info = json.loads((out / "sweep.json").read_text())
    assert info["state"] == "interrupted"
    assert pq.read_table(out / "results.parquet").num_rows == info["runs"]["finished"] >= 3
    assert main([*SWEEP_ARGV, "--out", str(out), "--resume", "--workers", "2"]) == 0
    same_rows(read_results(out), whole.table)
