"""uneven animate: GIF and MP4 of a run directory; refusals; the same geometry as the run itself."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

import uneven
from uneven.cli import main
from uneven.reports import animate
from uneven.reports.outputs import write_run

# one pytest-xdist worker builds the module-scoped fixture once for all the module's tests (--dist loadgroup)
pytestmark = pytest.mark.xdist_group("animate")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    result = uneven.run("jointed-toe", overrides=["duration=0.9"])  # the heel lands at 0.796 s
    d = tmp_path_factory.mktemp("jt") / "run"
    write_run(result, d)
    return result, d


@pytest.mark.slow
def test_run_directory_gives_the_geometry_of_the_run(run_dir):
    result, d = run_dir
    from_dir, direct = animate.load_run_dir(d), animate.from_result(result)
    assert np.abs(from_dir.points - direct.points).max() <= 1e-12
    assert np.abs(from_dir.heel - direct.heel).max() <= 1e-12
    assert np.abs(from_dir.com - direct.com).max() <= 1e-12
    assert from_dir.mode == direct.mode and from_dir.events == direct.events
    assert from_dir.title == direct.title == "jointed-toe: controller com-knee, plant pinocchio, --set duration=0.9"


@pytest.mark.slow
def test_contact_position_is_recovered_from_x_g(tmp_path):
    """A run whose contact is not at the origin (a shifted start) is drawn where it was."""
    result = uneven.run("rotating-surface", overrides=["duration=0.1"])
    result.trajectory.q[:, 0] = 0.25  # as if the contact had slid 25 cm
    result.trajectory.com_x[:] = [result.setup.model.com(q, q * 0)[0][0] for q in result.trajectory.q]
    write_run(result, tmp_path / "r")
    pts = animate.load_run_dir(tmp_path / "r").points
    assert np.abs(pts[:, 0, 0] - 0.25).max() <= 1e-12


@pytest.mark.slow
def test_gif_frames_follow_the_clock(run_dir, capsys):
    _, d = run_dir
    out = d / "x.gif"
    assert main(["animate", str(d), "--fps", "10", "--out", str(out)]) == 0
    assert capsys.readouterr().out.startswith(f"wrote {out}: 10 frames at 10 fps")
    with Image.open(out) as im:
        assert im.n_frames == 10  # t = 0, 0.1, ..., 0.9 s
        assert im.size == (832, 336)
        im.seek(0)
        first = np.asarray(im.convert("RGB")).astype(int)
        im.seek(9)
        last = np.asarray(im.convert("RGB")).astype(int)
    assert (np.abs(first - last).sum(axis=2) > 0).sum() > 500  # the robot and the cursors moved


@pytest.mark.slow
def test_mp4_is_h264_with_every_frame(run_dir):
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    _, d = run_dir
    out = d / "x.mp4"
    assert main(["animate", str(d), "--format", "mp4", "--fps", "20", "--out", str(out)]) == 0
    assert out.read_bytes()[4:8] == b"ftyp"
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = next(reader)
    assert tuple(meta["size"]) == (832, 336) and meta["fps"] == pytest.approx(20)
    assert sum(1 for _ in reader) == 19  # t = 0, 0.05, ..., 0.9 s


@pytest.mark.slow
def test_refuses_to_replace_a_file_without_overwrite_or_not_written_by_uneven(run_dir, capsys):
    _, d = run_dir
    mine = d.parent / "notes.gif"
    mine.write_text("mine")
    for extra in ([], ["--overwrite"]):
        assert main(["animate", str(d), "--fps", "5", "--out", str(mine), *extra]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("uneven: error:") and str(mine) in err
        assert mine.read_text() == "mine"
    out = d.parent / "ours.gif"
    assert main(["animate", str(d), "--fps", "5", "--out", str(out)]) == 0
    assert main(["animate", str(d), "--fps", "5", "--out", str(out)]) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert main(["animate", str(d), "--fps", "4", "--out", str(out), "--overwrite"]) == 0
    with Image.open(out) as im:
        assert im.n_frames == 4 and animate.MARKER.encode() in im.info["comment"]


@pytest.mark.slow
def test_the_run_directory_stays_all_uneven(run_dir):
    """The animation is listed in the run's manifest, so --overwrite of the run still works."""
    from uneven.reports.outdir import foreign_files

    _, d = run_dir
    assert main(["animate", str(d), "--fps", "5"]) == 0
    assert (d / "animation.gif").is_file()
    assert foreign_files(d) == []
    assert main(["animate", str(d), "--fps", "5", "--format", "mp4"]) == 0
    assert foreign_files(d) == [] and animate.written_by_uneven(d / "animation.mp4")


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["--fps", "0"], "a frame rate in [1, 120] frames per second"),
        (["--fps", "500"], "a frame rate in [1, 120] frames per second"),
    ],
)
def test_bad_fps_is_one_line(run_dir, capsys, args, expected):
    _, d = run_dir
    assert main(["animate", str(d), *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and expected in err


def test_not_a_run_directory(tmp_path, capsys):
    assert main(["animate", str(tmp_path / "missing")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "a run directory written by `uneven run` (no run.json in it)" in err
    assert not list(tmp_path.iterdir())


@pytest.mark.slow
def test_a_failed_write_leaves_no_file(run_dir, monkeypatch):
    _, d = run_dir
    before = sorted(p.name for p in d.iterdir())

    def broken(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(Image.Image, "save", broken)
    with pytest.raises(OSError):
        animate.write_video(animate.load_run_dir(d), d / "y.gif", "gif", 5)
    assert sorted(p.name for p in d.iterdir()) == before


@pytest.mark.slow
def test_speed_plays_simulated_seconds_per_second_of_video(run_dir, capsys):
    _, d = run_dir
    out = d / "fast.gif"
    assert main(["animate", str(d), "--fps", "5", "--speed", "3", "--out", str(out)]) == 0
    assert capsys.readouterr().out.startswith(f"wrote {out}: 2 frames at 5 fps")  # t = 0 and 0.6 s of 0.9 s
    with Image.open(out) as im:
        assert im.n_frames == 2


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (
            ["--camera", "orbit"],
            "--camera: key 'camera': value 'orbit' is invalid: an option of a spatial run's video only "
            "({d} holds a planar run, drawn at 832x336 px)",
        ),
        (
            ["--size", "640x479"],
            "--size: key 'size': value '640x479' is invalid: WIDTHxHEIGHT in pixels, each a multiple of 16 "
            "(as H.264 wants) from 160 to 3840",
        ),
        (
            ["--speed", "0"],
            "--speed: key 'speed': value 0.0 is invalid: simulated seconds per second of video in [0.01, 100.0]",
        ),
        (
            ["--orbit-deg", "1e9"],
            "--orbit-deg: key 'orbit_deg': value 1000000000.0 is invalid: a turn in [-3600, 3600] deg",
        ),
    ],
)
def test_video_options_are_checked(run_dir, capsys, extra, message):
    _, d = run_dir
    assert main(["animate", str(d), "--out", str(d / "never.gif"), *extra]) == 2
    assert capsys.readouterr().err == f"uneven: error: {message.format(d=d)}\n"
    assert not (d / "never.gif").exists()
