"""Video animations (GIF, MP4) of a run, from a :class:`~uneven.studies.run.RunResult` or a run directory.

``uneven animate DIR --format gif|mp4 [--fps N]`` reads ``DIR/run.json`` and
``DIR/timeseries.csv`` (as written by ``uneven run``), rebuilds the robot's
Pinocchio model from the link table in ``run.json`` and draws, frame by
frame with matplotlib: the robot to scale (one colour per link), the support
(contact point, sole and heel of a jointed toe, the ground), the CoM and its
target, and two panels (CoM position, foot angle) with a moving cursor.
Playback is real time at ``fps`` frames per second [1/s]: frame ``k`` shows the
last logged sample at or before ``k / fps`` seconds.

GIF is written with Pillow, MP4 (H.264) with the ffmpeg executable shipped by
``imageio-ffmpeg``. The contact's horizontal position ``x_f`` is not a column of
``timeseries.csv``; it is recovered exactly from ``x_g`` (the CoM moves one to
one with a translation of the contact), so real-contact runs whose foot slides
are drawn where they were.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import tempfile
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uneven.core import textsafe
from uneven.core.errors import InputError, UnevenError
from uneven.reports.labels import run_title
from uneven.reports.video_files import DEFAULT_FPS, FORMATS, FPS_RANGE, MARKER, written_by_uneven  # noqa: F401 (part of this API)
from uneven.simulation.metrics import targets

#: a video holds at most this many frames (raise it with shorter runs or a lower --fps)
MAX_FRAMES = 20_000


@dataclass(frozen=True)
class RecordedRun:
    """What an animation needs from a run.

    Attributes:
        title: what ran (scenario, controller, plant, overrides).
        link_names: names of the links, foot first.
        t: sample times [s] (N).
        points: world ``(x, z)`` of the contact, every joint and the tip [m] (N, n + 2, 2).
        com: CoM ``(x, z)`` [m] (N, 2).
        com_target: CoM target ``x_gd`` of each sample [m] (N).
        phi: foot angle [rad] (N).
        phi_target: foot-angle target [rad] or ``None``.
        heel: heel ``(x, z)`` [m] (N, 2) of a jointed toe, else ``None``.
        mode: contact mode name of each sample.
        events: ``(time [s], name)`` of each event.
    """

    title: str
    link_names: tuple[str, ...]
    t: np.ndarray
    points: np.ndarray
    com: np.ndarray
    com_target: np.ndarray
    phi: np.ndarray
    phi_target: float | None
    heel: np.ndarray | None
    mode: tuple[str, ...]
    events: tuple[tuple[float, str], ...]


def _record(model: Any, support: Any, resolved: dict, overrides: list[str], t, q, com_x, mode, foot_locked, events):
    joint_names = [j.name for j in model.robot.joints]
    tg = targets(resolved["controller"], joint_names)
    heel_in_foot = getattr(support, "heel_in_foot", None)
    points, com, heel = [], [], []
    for qk in q:
        pts = model.chain_points(qk)
        points.append(pts)
        com.append(model.com(qk, np.zeros_like(qk))[0])
        if heel_in_foot is not None:
            c, s = math.cos(qk[1]), math.sin(qk[1])
            h = heel_in_foot()
            heel.append(pts[0] + np.array([c * h[0] - s * h[1], s * h[0] + c * h[1]]))
    x_target = np.full(len(t), float(tg["x_gd"]))
    if tg.get("x_gd_landed") is not None:
        x_target = np.where(foot_locked, tg["x_gd_landed"], x_target)
    return RecordedRun(
        title=run_title(resolved, overrides),
        link_names=tuple(link.name for link in model.robot.links),
        t=np.asarray(t, dtype=float),
        points=np.array(points),
        com=np.array(com),
        com_target=x_target,
        phi=np.asarray(q)[:, 1],
        phi_target=tg["phi_d"],
        heel=np.array(heel) if heel else None,
        mode=tuple(mode),
        events=tuple(events),
    )


def from_result(result: Any) -> RecordedRun:
    """The :class:`RecordedRun` of a :class:`~uneven.studies.run.RunResult`."""
    sc, traj = result.scenario, result.trajectory
    events = [(e.time, e.name) for e in traj.events]
    return _record(
        result.setup.model,
        result.setup.support,
        sc.resolved,
        list(sc.overrides),
        traj.t,
        traj.q,
        traj.com_x,
        traj.mode,
        traj.foot_locked,
        events,
    )


#: numeric fields of a link and a joint in run.json's robot table
LINK_NUMBERS = ("mass", "length", "com", "inertia", "com_normal")
JOINT_NUMBERS = ("lower", "upper", "torque_limit", "offset", "sign")


def _damaged(path: Path, problem: str) -> InputError:
    """One line naming a damaged output file and what is damaged in it."""
    return InputError(
        str(path), path.name, "<damaged>", f"a {path.name} as `uneven run` writes it: {problem} (rerun the scenario)"
    )


def _field(path: Path, table: Any, key: str, kind: type | tuple[type, ...], where: str = "") -> Any:
    """``table[key]`` of the expected ``kind``, or a :func:`_damaged` error naming the key."""
    if not isinstance(table, dict) or key not in table:
        raise _damaged(path, f"key {where}{key} is missing")
    value = table[key]
    if (
        not isinstance(value, kind)
        or isinstance(value, bool)
        and bool not in (kind if isinstance(kind, tuple) else (kind,))
    ):
        raise _damaged(path, f"key {where}{key} is {textsafe.short(repr(value), 40)}, not a {_kind_name(kind)}")
    return value


def _kind_name(kind: type | tuple[type, ...]) -> str:
    kinds = kind if isinstance(kind, tuple) else (kind,)
    return " or ".join(
        {dict: "table", list: "list", str: "string", int: "number", float: "number"}.get(k, k.__name__) for k in kinds
    )


def load_run_dir(directory: Path) -> RecordedRun:
    """Read a run directory written by ``uneven run`` (``run.json`` and ``timeseries.csv``), validated as input.

    Both files are read with :func:`uneven.core.files.read_input` (bounded regular
    files); every key and column used is checked, so an edited or truncated
    file is one line naming the file and what is damaged.

    Raises:
        InputError: when the directory, a file, a key or a column is missing, unreadable or damaged.
    """
    from uneven.core.files import read_input_text
    from uneven.model.planar import PlanarModel
    from uneven.model.robot import Joint, Link, Robot
    from uneven.supports.registry import make_support

    directory = Path(directory)
    run_json, csv_path = directory / "run.json", directory / "timeseries.csv"
    for path in (run_json, csv_path):
        if not path.exists() and not path.is_symlink():
            raise InputError(
                str(directory), "DIR", str(directory), f"a run directory written by `uneven run` (no {path.name} in it)"
            )
    text = read_input_text(run_json, "run.json")
    try:
        record = json.loads(text)
    except ValueError as exc:
        raise _damaged(run_json, f"not JSON ({textsafe.short(exc, 80)})") from None
    except RecursionError:
        raise _damaged(run_json, "nested too deep") from None
    resolved = _field(run_json, record, "scenario", dict)
    robot_data = _field(run_json, record, "robot", dict)
    links = _field(run_json, robot_data, "links", list, "robot.")
    joints = _field(run_json, robot_data, "joints", list, "robot.")
    for part, items, numeric in (("links", links, LINK_NUMBERS), ("joints", joints, JOINT_NUMBERS)):
        for i, item in enumerate(items):
            if not isinstance(item, dict):
                raise _damaged(run_json, f"robot.{part}[{i}] is not a table")
            for name in numeric:
                v = item.get(name)
                if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)):
                    raise _damaged(run_json, f"robot.{part}[{i}].{name} is {textsafe.short(repr(v), 30)}, not a number")
    try:
        robot = Robot(
            name=_field(run_json, robot_data, "name", str, "robot."),
            links=tuple(Link(**link) for link in links),
            joints=tuple(Joint(**joint) for joint in joints),
            source=str(run_json),
        )
    except InputError as exc:
        raise _damaged(run_json, f"its robot is not valid ({exc.key}: {exc.expected})") from None
    except TypeError as exc:  # a link or joint with missing or unknown fields
        raise _damaged(run_json, f"its robot's links or joints are edited ({textsafe.short(exc, 80)})") from None
    overrides = record.get("overrides", [])
    events_in = record.get("events", [])
    if not isinstance(overrides, list) or not all(isinstance(o, str) for o in overrides):
        raise _damaged(run_json, "key overrides is not a list of strings")
    if not isinstance(events_in, list):
        raise _damaged(run_json, "key events is not a list")
    events = []
    for i, e in enumerate(events_in):
        time_ = _field(run_json, e, "time", (int, float), f"events[{i}].")
        events.append((float(time_), textsafe.one_line(str(_field(run_json, e, "type", str, f"events[{i}].")))))
    for key, kind in (("name", str), ("plant", str), ("support", dict), ("controller", dict)):
        _field(run_json, resolved, key, kind, "scenario.")
    try:
        support = make_support(resolved["support"])
    except (UnevenError, KeyError, TypeError, ValueError) as exc:
        raise _damaged(run_json, f"scenario.support is not a support table ({textsafe.short(exc, 80)})") from None
    x_gd = resolved["controller"].get("x_gd")
    if isinstance(x_gd, bool) or not isinstance(x_gd, (int, float)) or not math.isfinite(x_gd):
        raise _damaged(run_json, "scenario.controller.x_gd is missing or not a finite number")
    for key in ("phi_d_deg", "x_gd_landed", "th2_d_deg"):
        v = resolved["controller"].get(key)
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)):
            raise _damaged(run_json, f"scenario.controller.{key} is not a finite number")
    knee = resolved["controller"].get("knee")
    if knee is not None and (
        knee not in [j.name for j in robot.joints] or resolved["controller"].get("th2_d_deg") is None
    ):
        raise _damaged(run_json, "scenario.controller.knee is not a joint of its robot (or th2_d_deg is missing)")

    n = len(robot.joints)
    rows = list(csv.DictReader(io.StringIO(read_input_text(csv_path, "timeseries.csv"), newline="")))
    names = ["t", "x_g", "phi"] + [f"theta{i + 1}" for i in range(n)]
    columns = np.empty((len(rows), len(names)))
    mode = []
    for k, r in enumerate(rows, start=2):
        for j, name in enumerate(names):
            cell = r.get(name)
            try:
                value = float(cell) if isinstance(cell, str) and len(cell) < 64 else math.nan
            except ValueError:
                value = math.nan
            if cell is None:
                raise _damaged(csv_path, f"column {name} is missing (row {k})")
            if not math.isfinite(value):
                raise _damaged(
                    csv_path, f"row {k}, column {name}: {textsafe.short(repr(cell), 30)} is not a finite number"
                )
            columns[k - 2, j] = value
        m = r.get("mode")
        if not isinstance(m, str):
            raise _damaged(csv_path, f"column mode is missing (row {k})")
        mode.append(textsafe.one_line(m[:64]))
    if len(rows) == 0:
        raise InputError(str(csv_path), "timeseries.csv", "no rows", "at least one sample")
    t, com_x, phi, theta = columns[:, 0], columns[:, 1], columns[:, 2], columns[:, 3:]
    if np.any(np.diff(t) <= 0.0):
        k = int(np.argmax(np.diff(t) <= 0.0)) + 3
        raise _damaged(csv_path, f"row {k}: column t does not increase")
    model = PlanarModel(robot)
    q = np.column_stack([np.zeros(len(t)), phi, theta])
    # x_g is x_f plus the CoM offset from the contact: recover x_f from the logged x_g
    zero = np.zeros(model.nv)
    q[:, 0] = [x - model.com(qk, zero)[0][0] for x, qk in zip(com_x, q, strict=True)]
    locked = support.flat_mode().name if hasattr(support, "flat_mode") else None
    foot_locked = np.array([m == locked for m in mode])
    return _record(model, support, resolved, list(overrides), t, q, com_x, mode, foot_locked, events)


def frame_times(start: float, end: float, fps: float, speed: float = 1.0) -> np.ndarray:
    """Simulated time shown in each frame [s]: ``start + k * speed / fps`` up to ``end``.

    Args:
        start: first sample's time [s].
        end: last sample's time [s].
        fps: frames per second of the video [1/s].
        speed: simulated seconds per second of video [-] (1: real time).

    Raises:
        InputError: more than :data:`MAX_FRAMES` frames.
    """
    n = int(math.floor((end - start) * fps / speed + 1e-9)) + 1
    if n > MAX_FRAMES:
        raise InputError("--fps", "fps", fps, f"at most {MAX_FRAMES} frames ({n} asked: lower --fps or raise --speed)")
    return start + np.arange(n) * speed / fps


def frame_rows(t: np.ndarray, fps: float, speed: float = 1.0) -> np.ndarray:
    """Row shown in each frame: the last sample at or before its :func:`frame_times` time [s]."""
    times = frame_times(float(t[0]), float(t[-1]), fps, speed)
    return np.clip(np.searchsorted(t, times + 1e-9, side="right") - 1, 0, len(t) - 1)


def write_video(
    run: RecordedRun, path: Path, fmt: str = "gif", fps: float = DEFAULT_FPS, dpi: int = 80, speed: float = 1.0
) -> int:
    """Write the animation; return the number of frames.

    The static parts are drawn once; each frame redraws only what moves
    (matplotlib blitting on the Agg canvas). The file is written by
    :func:`encode_video`.
    """
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    rows = frame_rows(run.t, fps, speed)
    # 832 x 336 px at 80 dpi: multiples of 16, as H.264 encoders want; no pyplot, no global backend
    fig = Figure(figsize=(10.4, 4.2), dpi=dpi, layout="constrained")
    FigureCanvasAgg(fig)
    ax, ax_x, ax_phi = fig.subplots(1, 3, gridspec_kw={"width_ratios": [1.15, 1, 1]})
    colours = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    pts_all = run.points.reshape(-1, 2)
    xs = np.concatenate([pts_all[:, 0], run.com_target] + ([run.heel[:, 0]] if run.heel is not None else []))
    lo_x, hi_x = float(np.nanmin(xs)), float(np.nanmax(xs))
    lo_z, hi_z = min(0.0, float(np.nanmin(pts_all[:, 1]))), float(np.nanmax(pts_all[:, 1]))
    pad = 0.1 * max(hi_x - lo_x, hi_z - lo_z, 0.05)
    # at least as wide as 0.8 x the height, leaving room for the legend beside a tall robot
    half_width = 0.5 * max(hi_x - lo_x + 2 * pad, 0.8 * (hi_z - lo_z + 2 * pad))
    mid_x = 0.5 * (lo_x + hi_x)
    ax.set_xlim(mid_x - half_width, mid_x + half_width)
    ax.set_ylim(lo_z - pad, hi_z + pad)
    ax.set_aspect("equal")
    ax.axhline(0.0, color="0.5", lw=1.2)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    links = [
        ax.plot([], [], "-", lw=4, color=colours[i % len(colours)], solid_capstyle="round", label=name)[0]
        for i, name in enumerate(run.link_names)
    ]
    joints = ax.plot([], [], "o", color="k", ms=3.5)[0]
    sole = ax.fill([0, 0, 0], [0, 0, 0], color=colours[0], alpha=0.3, lw=0)[0] if run.heel is not None else None
    contact = ax.plot([], [], "^", color="0.3", ms=9)[0]
    com = ax.plot([], [], "x", color="C3", ms=9, mew=2.5, label="CoM")[0]
    target = ax.axvline(run.com_target[0], color="C3", ls="--", lw=0.9, label="CoM target")
    ax.legend(loc="upper right", fontsize=7, framealpha=0.8)
    label = ax.text(0.0, 1.01, "", transform=ax.transAxes, ha="left", va="bottom", fontsize=8, family="monospace")
    t = run.t
    ax_x.plot(t, run.com[:, 0] * 1e3, color="C0", label="x_g")
    ax_x.plot(t, run.com_target * 1e3, color="C3", ls="--", lw=0.9, label="target")
    ax_x.set_ylabel("CoM x_g [mm]")
    ax_phi.plot(t, np.degrees(run.phi), color="C1", label="phi")
    if run.phi_target is not None:
        ax_phi.axhline(math.degrees(run.phi_target), color="C3", ls="--", lw=0.9, label="target")
    ax_phi.set_ylabel("foot angle phi [deg]")
    cursors = []
    for a in (ax_x, ax_phi):
        a.set_xlabel("t [s]")
        a.grid(True, alpha=0.3)
        for time, _ in run.events:
            a.axvline(time, color="0.4", ls=":", lw=0.9)
        a.legend(loc="best", fontsize=7)
        cursors.append(a.axvline(t[0], color="k", lw=1))
    fig.suptitle(textsafe.figure_text(run.title), fontsize=10)
    moving = [*links, joints, contact, com, target, label, *cursors] + ([sole] if sole is not None else [])

    def update(r: int) -> None:
        pts = run.points[r]
        for i, line in enumerate(links):
            line.set_data(pts[i : i + 2, 0], pts[i : i + 2, 1])
        joints.set_data(pts[1:-1, 0], pts[1:-1, 1])
        contact.set_data([pts[0, 0]], [pts[0, 1] - 0.01 * (hi_z - lo_z)])
        com.set_data([run.com[r, 0]], [run.com[r, 1]])
        target.set_xdata([run.com_target[r]] * 2)
        if sole is not None:
            sole.set_xy(np.array([pts[0], run.heel[r], pts[1]]))
        past = [name for time, name in run.events if time <= t[r] + 1e-12]
        label.set_text(
            textsafe.figure_text(f"t = {t[r]:5.3f} s  mode {run.mode[r]}" + (f", after {past[-1]}" if past else ""))
        )
        for c in cursors:
            c.set_xdata([t[r]] * 2)

    canvas = fig.canvas
    update(rows[0])
    canvas.draw()  # lay out once with everything in place
    fig.set_layout_engine("none")
    for artist in moving:
        artist.set_animated(True)
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)

    def frames():
        for r in rows:
            canvas.restore_region(background)
            update(r)
            for artist in moving:
                artist.axes.draw_artist(artist)
            yield np.asarray(canvas.buffer_rgba())[..., :3].copy()

    return encode_video(frames(), path, fmt, fps)


def encode_video(frames: Iterable[np.ndarray], path: Path, fmt: str, fps: float) -> int:
    """Write RGB frames (each ``(height, width, 3)`` of ``uint8``, all the same size) as a GIF or MP4.

    GIF with Pillow (an adaptive palette per frame), MP4 (H.264, yuv420p) with the
    ffmpeg of ``imageio-ffmpeg``, frames streamed to it; both carry :data:`MARKER`.
    The file is written beside ``path`` under a temporary name and renamed when
    complete, so a failure leaves no partial file. Returns the number of frames.
    """
    path = Path(path)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.tmp-", suffix=f".{fmt}", dir=path.parent)
    os.close(fd)
    count = 0
    try:
        if fmt == "gif":
            from PIL import Image

            images = [Image.fromarray(f).convert("P", palette=Image.Palette.ADAPTIVE) for f in frames]
            count = len(images)
            duration = round(1000.0 / fps)  # [ms] per frame
            images[0].save(
                tmp_name,
                format="GIF",
                save_all=True,
                append_images=images[1:],
                duration=duration,
                loop=0,
                comment=MARKER.encode(),
            )
        else:
            import imageio_ffmpeg

            writer = None
            try:
                for f in frames:
                    if writer is None:
                        height, width = f.shape[:2]
                        writer = imageio_ffmpeg.write_frames(
                            tmp_name,
                            (width, height),
                            fps=fps,
                            codec="libx264",
                            pix_fmt_out="yuv420p",
                            macro_block_size=16,
                            output_params=["-metadata", f"comment={MARKER}"],
                        )
                        writer.send(None)
                    writer.send(np.ascontiguousarray(f))
                    count += 1
            finally:
                if writer is not None:
                    writer.close()  # also when a frame failed: ffmpeg is ended, the partial file removed below
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp_name, 0o666 & ~umask)
        os.replace(tmp_name, path)
    finally:
        if os.path.exists(tmp_name):
            os.unlink(tmp_name)
    return count


# --- the command ----------------------------------------------------------------
