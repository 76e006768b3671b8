"""Nothing lost: uneven never deletes or overwrites a file it did not write; file-system errors are one line.

Each test reproduces a defect of the issue "nothing lost" (user files deleted, file-system errors as
tracebacks, a failed rename leaving its temporary directory, a failed export leaving an empty file,
MuJoCo's log in the working directory, a diverged ideal run hidden by validate).
"""

from __future__ import annotations

import errno
import json
import os
from pathlib import Path

import pyarrow.parquet as pq
import pytest

import uneven.reports.outdir as outdir
import uneven.reports.outputs as outputs
import uneven.studies.sweep.store as store
from uneven.cli import main

QUICK = ["--set", "duration=0.05"]
SWEEP = ["sweep", "rotating-surface", "--param", "initial.phi_deg=90:91:2", "--set", "duration=0.05", "--workers", "1"]


def run(out: Path, *extra: str) -> int:
    return main(["run", "rotating-surface", *QUICK, "--out", str(out), "--quiet", *extra])


def tree(directory: Path) -> dict[str, bytes]:
    return {p.relative_to(directory).as_posix(): p.read_bytes() for p in sorted(directory.rglob("*")) if p.is_file()}


def hidden(parent: Path) -> list[str]:
    return sorted(p.name for p in parent.iterdir() if p.name.startswith("."))


def one_error_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("uneven: error: "), err
    assert "Traceback" not in err
    return lines[0]


# --- defect 1: user files deleted -------------------------------------------------------------
@pytest.mark.slow
def test_second_run_refuses_a_directory_with_a_user_file(tmp_path, capsys) -> None:
    out = tmp_path / "d"
    assert run(out) == 0
    (out / "notes.txt").write_text("x\n")
    before = tree(out)
    capsys.readouterr()
    assert run(out) == 2
    line = one_error_line(capsys.readouterr().err)
    count = len(before)
    assert count == 7  # the run's 5 files, its manifest and notes.txt
    assert line.startswith(f"uneven: error: --out {out}: the directory is not empty ({count} files: ")
    assert "notes.txt" in line and line.endswith("add --overwrite to replace an earlier uneven output")
    assert tree(out) == before
    # --overwrite still refuses: notes.txt was not written by uneven
    assert run(out, "--overwrite") == 2
    line = one_error_line(capsys.readouterr().err)
    assert line == (
        f"uneven: error: --out {out}: holds 1 files no uneven command wrote (notes.txt); --overwrite replaces only "
        f"files listed in {outdir.MANIFEST}; move them away or choose another directory"
    )
    assert tree(out) == before
    assert hidden(tmp_path) == []


@pytest.mark.slow
def test_overwrite_replaces_an_earlier_uneven_output_but_not_an_edited_one(tmp_path, capsys) -> None:
    out = tmp_path / "d"
    assert run(out) == 0
    manifest = json.loads((out / outdir.MANIFEST).read_text())
    assert manifest["command"] == "run"
    assert sorted(manifest["files"]) == sorted(p.name for p in out.iterdir() if p.name != outdir.MANIFEST)
    assert sorted(manifest["files"]) == ["animation.html", "figure.png", "run.json", "snapshots.png", "timeseries.csv"]
    first = (out / "run.json").read_text()
    assert run(out, "--overwrite") == 0
    assert (out / "run.json").read_text() != first  # replaced (wall time differs)
    assert hidden(tmp_path) == []
    # a file the user edited is no longer uneven's
    (out / "timeseries.csv").write_text("my edits\n")
    capsys.readouterr()
    assert run(out, "--overwrite") == 2
    assert "timeseries.csv (changed since uneven wrote it)" in one_error_line(capsys.readouterr().err)
    assert (out / "timeseries.csv").read_text() == "my edits\n"


@pytest.mark.slow
def test_empty_directory_is_used_and_a_file_is_refused(tmp_path, capsys) -> None:
    empty = tmp_path / "empty"
    empty.mkdir()
    assert run(empty) == 0 and (empty / "run.json").is_file()
    path = tmp_path / "file"
    path.write_text("mine")
    assert run(path) == 2
    assert one_error_line(capsys.readouterr().err) == (
        f"uneven: error: --out {path}: this is a file, not a directory; give a directory path (nothing was written)"
    )
    assert path.read_text() == "mine"


def test_earlier_output_without_manifest_is_not_replaced(tmp_path, capsys) -> None:
    """Outputs of an uneven before manifests cannot be told from user files: refused even with --overwrite."""
    out = tmp_path / "old"
    out.mkdir()
    (out / "run.json").write_text("{}")
    assert run(out, "--overwrite") == 2
    assert "holds 1 files no uneven command wrote (run.json)" in capsys.readouterr().err
    assert (out / "run.json").read_text() == "{}"


@pytest.mark.slow
def test_fresh_sweep_on_a_sweep_directory_refuses_and_keeps_results(tmp_path, capsys) -> None:
    out = tmp_path / "S"
    assert main([*SWEEP, "--out", str(out), "--quiet"]) == 0
    before = tree(out)
    capsys.readouterr()
    assert main([*SWEEP, "--out", str(out), "--quiet"]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert line.startswith(f"uneven: error: --out {out}: the directory is not empty (5 files: map.png, ")
    assert line.endswith("or --resume to complete the sweep in it")
    # `uneven run` into the sweep directory must not replace it either
    assert run(out) == 2
    assert "the directory is not empty" in one_error_line(capsys.readouterr().err)
    assert tree(out) == before
    # --overwrite starts afresh only in a directory of uneven's files
    (out / "analysis.ipynb").write_text("{}")
    assert main([*SWEEP, "--out", str(out), "--quiet", "--overwrite"]) == 2
    assert "holds 1 files no uneven command wrote (analysis.ipynb)" in capsys.readouterr().err
    assert pq.read_table(out / "results.parquet").num_rows == 2
    (out / "analysis.ipynb").unlink()
    assert main([*SWEEP, "--out", str(out), "--quiet", "--overwrite"]) == 0
    assert json.loads((out / "sweep.json").read_text())["state"] == "complete"


def test_reproduce_and_validate_refuse_before_running(tmp_path, capsys) -> None:
    out = tmp_path / "mine"
    out.mkdir()
    (out / "data.csv").write_text("1,2\n")
    assert main(["reproduce", "--out", str(out), "--quiet"]) == 2
    assert "the directory is not empty (1 files: data.csv)" in one_error_line(capsys.readouterr().err)
    assert main(["validate", "rotating-surface", *QUICK, "--out", str(out), "--quiet", "--overwrite"]) == 2
    assert "holds 1 files no uneven command wrote (data.csv)" in one_error_line(capsys.readouterr().err)
    assert tree(out) == {"data.csv": b"1,2\n"}


def test_export_mjcf_never_replaces_a_file_uneven_did_not_write(tmp_path, capsys) -> None:
    path = tmp_path / "robot.xml"
    path.write_text("<mujoco>my hand-tuned model</mujoco>")
    for extra in ([], ["--overwrite"]):
        assert main(["export-mjcf", "rotating-surface", str(path), *extra]) == 2
        line = one_error_line(capsys.readouterr().err)
        assert line.startswith(f"uneven: error: FILE {path}: the file exists")
    assert path.read_text() == "<mujoco>my hand-tuned model</mujoco>"
    mine = tmp_path / "scene.xml"
    assert main(["export-mjcf", "rotating-surface", str(mine)]) == 0
    assert main(["export-mjcf", "rotating-surface", str(mine)]) == 2
    assert "add --overwrite to replace a file uneven wrote" in capsys.readouterr().err
    assert main(["export-mjcf", "rotating-surface", str(mine), "--real-contact", "--overwrite"]) == 0
    import mujoco

    mujoco.MjModel.from_xml_path(str(mine))  # the marker comment keeps the file loadable
    assert hidden(tmp_path) == []


# --- defect 5: file-system errors are one line ----------------------------------------------------
def _parent_is_a_file(tmp_path: Path) -> Path:
    blocker = tmp_path / "blocker"
    blocker.write_text("a file")
    return blocker / "out"


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "rotating-surface", *QUICK, "--quiet", "--out"],
        ["validate", "rotating-surface", *QUICK, "--quiet", "--out"],
        [*SWEEP, "--quiet", "--out"],
        ["export-mjcf", "rotating-surface"],
    ],
    ids=["run", "validate", "sweep", "export-mjcf"],
)
def test_parent_is_a_file(tmp_path, capsys, argv) -> None:
    out = _parent_is_a_file(tmp_path)
    assert main([*argv, str(out)]) == 3
    assert one_error_line(capsys.readouterr().err) == (
        f"uneven: error: cannot create {out}: {tmp_path / 'blocker'} is a file, not a directory"
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["blocker"]


def _read_only_place() -> Path:
    """A directory even root cannot write in (sysfs), or skip."""
    sys_dir = Path("/sys")
    probe = sys_dir / "uneven-probe"
    try:
        probe.mkdir()
    except OSError:
        return sys_dir
    probe.rmdir()
    pytest.skip("/sys is writable here")


@pytest.mark.parametrize(
    "argv, action",
    [
        (["run", "rotating-surface", *QUICK, "--quiet", "--out"], "create the output directory"),
        (["validate", "rotating-surface", *QUICK, "--quiet", "--out"], "create the output directory"),
        ([*SWEEP, "--quiet", "--out"], "create the sweep directory"),
        (["export-mjcf", "rotating-surface"], "write"),
    ],
    ids=["run", "validate", "sweep", "export-mjcf"],
)
def test_read_only_directory(capsys, argv, action) -> None:
    out = _read_only_place() / "uneven-out"
    assert main([*argv, str(out)]) == 3
    line = one_error_line(capsys.readouterr().err)
    assert line.startswith(f"uneven: error: cannot {action} {out}: ")
    assert line.split(": ")[-1] in {"Operation not permitted", "Read-only file system", "Permission denied"}


def _disk_full(*args, **kwargs):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), kwargs.get("path", args[0] if args else None))


@pytest.mark.slow
def test_full_disk_during_a_run_keeps_the_earlier_output_and_no_temp_dir(tmp_path, capsys, monkeypatch) -> None:
    out = tmp_path / "d"
    assert run(out) == 0
    before = tree(out)

    def full(path, traj, *extra):
        Path(path).write_bytes(b"partial")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))

    monkeypatch.setattr(outputs, "write_timeseries", full)
    capsys.readouterr()
    assert run(out, "--overwrite") == 3
    assert one_error_line(capsys.readouterr().err) == (
        f"uneven: error: cannot write {out / 'timeseries.csv'}: No space left on device"
    )
    assert tree(out) == before
    assert hidden(tmp_path) == []


@pytest.mark.slow
def test_failed_final_rename_leaves_no_temporary_directory(tmp_path, capsys, monkeypatch) -> None:
    out = tmp_path / "d"
    assert run(out) == 0
    before = tree(out)
    real = os.rename

    def rename(src, dst):
        if Path(src).name.startswith(".d.tmp-"):
            raise OSError(errno.EIO, os.strerror(errno.EIO), str(src), None, str(dst))
        return real(src, dst)

    monkeypatch.setattr(outdir.os, "rename", rename)
    capsys.readouterr()
    assert run(out, "--overwrite") == 3
    assert one_error_line(capsys.readouterr().err) == (
        f"uneven: error: cannot move the finished output into place at {out}: Input/output error"
    )
    assert tree(out) == before  # the earlier output was moved aside and is back
    assert hidden(tmp_path) == []


def test_failed_export_leaves_no_empty_file(tmp_path, capsys, monkeypatch) -> None:
    path = tmp_path / "scene.xml"

    def full(fd, *args, **kwargs):
        os.close(fd)
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(outdir.os, "fdopen", full)
    assert main(["export-mjcf", "rotating-surface", str(path)]) == 3
    assert one_error_line(capsys.readouterr().err) == f"uneven: error: cannot write {path}: No space left on device"
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_full_disk_during_a_sweep_is_one_line_and_keeps_the_journal(tmp_path, capsys, monkeypatch) -> None:
    out = tmp_path / "S"
    monkeypatch.setattr(store, "_write_parquet", _disk_full)
    assert main([*SWEEP, "--out", str(out), "--quiet"]) == 3
    line = one_error_line(capsys.readouterr().err)
    assert line == f"uneven: error: cannot write the sweep in {out / 'results.parquet'}: No space left on device"
    monkeypatch.undo()
    assert store.read_results(out).num_rows == 2  # the rows are in the journal
    assert main([*SWEEP, "--out", str(out), "--quiet", "--resume"]) == 0
    assert "(0 run now" in capsys.readouterr().out


# --- defect 4: validate reports a stopped ideal run; nothing outside --out ------------------------
@pytest.mark.slow
@pytest.mark.parametrize(
    "extra, reason",
    # at 95 deg the ideal pivot's force leaves the friction cone at once (t = 0); without the criteria and the 10 N m
    # torque limits the computed torques grow until the state is NaN (0.061 s)
    [
        ([], "fell"),
        (["--set", "failure.enabled=false", "--set", "robot_options.torque_limits=[inf,inf,inf]"], "diverged"),
    ],
    ids=["fall-detected", "diverged"],
)
def test_validate_reports_a_stopped_ideal_run_and_writes_nothing_outside_out(
    tmp_path, capsys, monkeypatch, extra, reason
) -> None:
    monkeypatch.chdir(tmp_path)
    code = main(["validate", "rotating-surface", "--set", "initial.phi_deg=95", *extra, "--out", "v", "--quiet"])
    assert code == 1
    printed = capsys.readouterr().out
    data = json.loads((tmp_path / "v" / "validation.json").read_text())
    stop = data["stopped"]["ideal"]
    assert stop["reason"] == reason and 0.0 <= stop["time"] < 0.1
    line = f"ideal: THE SIMULATION STOPPED at t = {stop['time']:.4f} s of 3 s ({reason}: {stop['detail']})"
    assert line in printed.splitlines() and line in data["verdict"]
    assert f"ideal       : stopped at t = {stop['time']:.4f} s: x_g error" in printed
    assert data["versions"]["ideal"]["completed"] is False
    if reason == "diverged":  # MuJoCo warned ("simulation is unstable"): quoted, not put in MUJOCO_LOG.TXT
        assert "The simulation is unstable" in data["stopped"]["real_contact"]["detail"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v"]


@pytest.mark.slow
def test_validate_of_a_run_that_completes_exits_0(tmp_path, capsys) -> None:
    assert main(["validate", "rotating-surface", *QUICK, "--out", str(tmp_path / "v"), "--quiet"]) == 0
    data = json.loads((tmp_path / "v" / "validation.json").read_text())
    assert data["stopped"] == {}
    names = sorted(p.name for p in (tmp_path / "v").iterdir())
    assert names == ["animation.html", outdir.MANIFEST, "validation.json", "validation.png"]


@pytest.mark.slow
def test_a_symbolic_link_as_out_is_refused(tmp_path, capsys) -> None:
    real = tmp_path / "real"
    assert run(real) == 0
    link = tmp_path / "link"
    link.symlink_to(real)
    before = tree(real)
    assert run(link, "--overwrite") == 2
    assert one_error_line(capsys.readouterr().err).startswith(f"uneven: error: --out {link}: this is a symbolic link")
    assert tree(real) == before and link.is_symlink()


def test_full_disk_when_a_sweep_starts_is_one_line(tmp_path, capsys, monkeypatch) -> None:
    out = tmp_path / "S"
    monkeypatch.setattr(store, "write_json", _disk_full)
    assert main([*SWEEP, "--out", str(out), "--quiet"]) == 3
    line = one_error_line(capsys.readouterr().err)
    assert line.startswith("uneven: error: cannot write the sweep in ") and line.endswith(": No space left on device")
    monkeypatch.undo()
    assert outdir.sweep_locked(out) is None  # the lock was released


def test_exit_codes_are_documented_in_help_and_docs(capsys) -> None:
    # the exit-code table moved from the README to the outputs page of the documentation
    readme = (Path(__file__).resolve().parents[1] / "docs" / "guide" / "outputs.md").read_text()
    for argv in (["--help"], ["run", "--help"], ["validate", "--help"], ["export-mjcf", "--help"], ["sweep", "--help"]):
        with pytest.raises(SystemExit):
            main(argv)
        text = " ".join(capsys.readouterr().out.split())
        assert "3 the file system refused" in text, argv
        assert "143 SIGTERM" in text, argv
    for code in ("| 0 |", "| 1 |", "| 2 |", "| 3 |", "| 130, 143 |"):
        assert code in readme


@pytest.mark.slow
def test_animation_in_a_run_directory_joins_its_manifest(tmp_path, capsys) -> None:
    out = tmp_path / "d"
    assert run(out) == 0
    assert main(["animate", str(out), "--fps", "5"]) == 0
    listed = json.loads((out / outdir.MANIFEST).read_text())["files"]
    assert "animation.gif" in listed and outdir.written_by_uneven(out / "animation.gif")
    assert main(["animate", str(out), "--fps", "5", "--overwrite"]) == 0
    assert run(out, "--overwrite") == 0  # the animation was uneven's: the run directory may be replaced
    # a user's file in a run directory is not replaced, even with --overwrite
    (out / "talk.gif").write_bytes(b"GIF89a mine")
    capsys.readouterr()
    assert main(["animate", str(out), "--out", str(out / "talk.gif"), "--overwrite"]) == 2
    assert "was not written by uneven, or was edited since" in one_error_line(capsys.readouterr().err)
    assert (out / "talk.gif").read_bytes() == b"GIF89a mine"
