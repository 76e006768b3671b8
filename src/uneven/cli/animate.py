"""``uneven animate``: a GIF or MP4 of a run directory (planar: drawn by matplotlib; spatial: its 3D viewer filmed)."""

from __future__ import annotations

import argparse
import re
from pathlib import Path
from typing import Any

from uneven.core.errors import FileSystemError, InputError
from uneven.reports.video_files import (
    CAMERAS,
    DEFAULT_FPS,
    DEFAULT_ORBIT_DEG,
    DEFAULT_SIZE,
    FORMATS,
    FPS_RANGE,
    ORBIT_RANGE,
    SIZE_RANGE,
    SPEED_RANGE,
    written_by_uneven,
)

#: options that only a spatial run's video has
SPATIAL_ONLY = ("camera", "orbit_deg", "size")


def _size(text: str) -> tuple[int, int]:
    """``WIDTHxHEIGHT`` [px], each a multiple of 16 within :data:`SIZE_RANGE`."""
    m = re.fullmatch(r"(\d{1,5})x(\d{1,5})", text)
    sides = (int(m[1]), int(m[2])) if m else None
    if sides is None or not all(SIZE_RANGE[0] <= s <= SIZE_RANGE[1] and s % 16 == 0 for s in sides):
        raise InputError(
            "--size",
            "size",
            text,
            f"WIDTHxHEIGHT in pixels, each a multiple of 16 (as H.264 wants) from {SIZE_RANGE[0]} to {SIZE_RANGE[1]}",
        )
    return sides


def _spatial(directory: Path) -> bool:
    """Whether DIR holds a spatial run: its run.json says ``"model": "spatial"`` (else the planar reader checks it)."""
    import json

    from uneven.core.files import read_input_text

    run_json = directory / "run.json"
    if not run_json.exists() and not run_json.is_symlink():
        return False  # the planar reader names what is missing
    try:
        record = json.loads(read_input_text(run_json, "run.json"))
    except (ValueError, RecursionError):
        return False  # the planar reader names the damage
    return isinstance(record, dict) and record.get("model") == "spatial"


def cmd_animate(args: argparse.Namespace) -> int:
    """Write DIR/animation.gif or .mp4 (or --out FILE)."""
    from uneven.reports import outdir
    from uneven.reports.outdir import record_in_manifest

    fps, speed = args.fps, args.speed
    if not (FPS_RANGE[0] <= fps <= FPS_RANGE[1]):
        raise InputError("--fps", "fps", fps, f"a frame rate in [{FPS_RANGE[0]}, {FPS_RANGE[1]}] frames per second")
    if not (SPEED_RANGE[0] <= speed <= SPEED_RANGE[1]):
        raise InputError(
            "--speed", "speed", speed, f"simulated seconds per second of video in [{SPEED_RANGE[0]}, {SPEED_RANGE[1]}]"
        )
    orbit_deg = DEFAULT_ORBIT_DEG if args.orbit_deg is None else args.orbit_deg
    if not (ORBIT_RANGE[0] <= orbit_deg <= ORBIT_RANGE[1]):
        turn = f"a turn in [{ORBIT_RANGE[0]:g}, {ORBIT_RANGE[1]:g}] deg"
        raise InputError("--orbit-deg", "orbit_deg", orbit_deg, turn)
    size = DEFAULT_SIZE if args.size is None else _size(args.size)
    directory = Path(args.dir)
    out = Path(args.out) if args.out else directory / f"animation.{args.format}"

    def written(path: Path) -> bool:
        if (path.parent / outdir.MANIFEST).is_file():  # an output directory: its manifest says what is uneven's
            return outdir.written_by_uneven(path)
        return written_by_uneven(path)

    outdir.check_file_target(out, args.overwrite, written, "--out")  # before any work
    spatial = _spatial(directory)
    if not spatial:
        for name in SPATIAL_ONLY:
            if getattr(args, name) is not None:
                flag = f"--{name.replace('_', '-')}"
                raise InputError(
                    flag,
                    name,
                    getattr(args, name),
                    f"an option of a spatial run's video only ({directory} holds a planar run, drawn at 832x336 px)",
                )
        from uneven.reports.animate import load_run_dir

        run = load_run_dir(directory)
    if not out.parent.is_dir():
        raise FileSystemError(str(out.parent), "write into", "no such directory")
    try:
        if spatial:
            from uneven.reports.viewer3d.video import write_spatial_video

            camera = args.camera or "fixed"
            frames = write_spatial_video(directory, out, args.format, fps, speed, camera, orbit_deg, size)
        else:
            from uneven.reports.animate import write_video

            frames = write_video(run, out, args.format, fps, speed=speed)
        record_in_manifest(out)  # in a run directory: so --overwrite may replace it with the run
    except OSError as exc:
        raise FileSystemError.from_os(exc, "write", str(out)) from None
    print(f"wrote {out}: {frames} frames at {fps:g} fps ({out.stat().st_size / 1e6:.2f} MB)")
    return 0


def register(sub: Any) -> None:
    """Add ``uneven animate`` to the command's subparsers."""
    p = sub.add_parser(
        "animate",
        help="make a GIF or MP4 animation of a run directory",
        description="Animate a run directory written by `uneven run`. A planar run: the robot to scale with its "
        "support, CoM and CoM target, and the CoM and foot-angle histories with a moving cursor (matplotlib). "
        "A spatial run: its viewer3d.html filmed frame by frame by headless Chromium (installed separately: "
        "apt-get install chromium), from the viewer's camera or one orbiting the robot. Plays --speed simulated "
        "seconds per second at --fps frames per second. Writes DIR/animation.gif or DIR/animation.mp4 (listed in "
        "DIR's manifest) unless --out says otherwise; replaces an existing file only with --overwrite, and only "
        "one uneven animate wrote.",
    )
    p.add_argument(
        "dir", metavar="DIR", help="run directory (has run.json and timeseries.csv; a spatial run also viewer3d.html)"
    )
    p.add_argument("--format", choices=FORMATS, default="gif", help="gif (Pillow) or mp4 (H.264, imageio-ffmpeg)")
    p.add_argument(
        "--fps",
        type=float,
        default=DEFAULT_FPS,
        help=f"frames per second of the video [1/s], {FPS_RANGE[0]}..{FPS_RANGE[1]} (default {DEFAULT_FPS})",
    )
    p.add_argument(
        "--speed",
        type=float,
        default=1.0,
        help=f"simulated seconds per second of video [-], {SPEED_RANGE[0]:g}..{SPEED_RANGE[1]:g} "
        "(default 1: real time; 0.25: four times slower)",
    )
    p.add_argument(
        "--camera",
        choices=CAMERAS,
        default=None,
        help="spatial run only: fixed (the viewer's camera) or orbit (turning about the vertical through the "
        "robot, --orbit-deg over the video) (default fixed)",
    )
    p.add_argument(
        "--orbit-deg",
        type=float,
        default=None,
        help=f"spatial run only: the orbiting camera's turn over the whole video [deg], "
        f"{ORBIT_RANGE[0]:g}..{ORBIT_RANGE[1]:g} (default {DEFAULT_ORBIT_DEG:g})",
    )
    p.add_argument(
        "--size",
        metavar="WxH",
        default=None,
        help=f"spatial run only: frame size [px], each side a multiple of 16 in {SIZE_RANGE[0]}..{SIZE_RANGE[1]} "
        f"(default {DEFAULT_SIZE[0]}x{DEFAULT_SIZE[1]}; a planar run's frames are 832x336)",
    )
    p.add_argument("--out", metavar="FILE", help="output file (default DIR/animation.FORMAT)")
    p.add_argument(
        "--overwrite", action="store_true", help="replace the output file if it exists and uneven animate wrote it"
    )
    p.set_defaults(func=cmd_animate)
