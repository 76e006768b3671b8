"""``uneven animate``: a GIF or MP4 of a run directory."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from uneven.core.errors import FileSystemError, InputError
from uneven.reports.video_files import DEFAULT_FPS, FORMATS, FPS_RANGE, written_by_uneven


def cmd_animate(args: argparse.Namespace) -> int:
    """Write DIR/animation.gif or .mp4 (or --out FILE)."""
    from uneven.reports import outdir
    from uneven.reports.animate import load_run_dir, write_video
    from uneven.reports.outdir import record_in_manifest

    fps = args.fps
    if not (FPS_RANGE[0] <= fps <= FPS_RANGE[1]):
        raise InputError("--fps", "fps", fps, f"a frame rate in [{FPS_RANGE[0]}, {FPS_RANGE[1]}] frames per second")
    out = Path(args.out) if args.out else Path(args.dir) / f"animation.{args.format}"

    def written(path: Path) -> bool:
        if (path.parent / outdir.MANIFEST).is_file():  # an output directory: its manifest says what is uneven's
            return outdir.written_by_uneven(path)
        return written_by_uneven(path)

    outdir.check_file_target(out, args.overwrite, written, "--out")  # before any work
    run = load_run_dir(Path(args.dir))
    if not out.parent.is_dir():
        raise FileSystemError(str(out.parent), "write into", "no such directory")
    try:
        frames = write_video(run, out, args.format, fps)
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
        description="Animate a run directory written by `uneven run`: the robot to scale with its support, CoM and "
        "CoM target, and the CoM and foot-angle histories with a moving cursor. Real time at --fps frames per "
        "second. Writes DIR/animation.gif or DIR/animation.mp4 (listed in DIR's manifest) unless --out says "
        "otherwise; replaces an existing file only with --overwrite, and only one uneven animate wrote.",
    )
    p.add_argument("dir", metavar="DIR", help="run directory (has run.json and timeseries.csv)")
    p.add_argument("--format", choices=FORMATS, default="gif", help="gif (Pillow) or mp4 (H.264, imageio-ffmpeg)")
    p.add_argument(
        "--fps",
        type=float,
        default=DEFAULT_FPS,
        help=f"frames per second of the video [1/s], {FPS_RANGE[0]}..{FPS_RANGE[1]} (default {DEFAULT_FPS})",
    )
    p.add_argument("--out", metavar="FILE", help="output file (default DIR/animation.FORMAT)")
    p.add_argument(
        "--overwrite", action="store_true", help="replace the output file if it exists and uneven animate wrote it"
    )
    p.set_defaults(func=cmd_animate)
