"""Figures of a run: time histories (paper Fig. 3 / Fig. 6), snapshots (Fig. 4 / Fig. 7), animations, the viewer.

Python API, all from a :class:`~uneven.run.RunResult`::

    import uneven
    from uneven import plots

    result = uneven.run("jointed-toe")
    plots.figure(result, "figure.png")          # four panels; returns the matplotlib Figure
    plots.snapshots(result, "snapshots.png")    # stick figures at even times and at every event
    plots.animation(result, "run.gif")          # GIF or MP4 (by the suffix), real time at fps [1/s]
    plots.viewer(result, "animation.html")      # the interactive, self-contained viewer

``path`` may be omitted for the two figures (the Figure is returned for further
editing). Titles say what ran: scenario, controller, plant and every
``--set`` override. Angles are drawn in degrees, x_g in mm, everything else SI.
No pyplot: figures are :class:`matplotlib.figure.Figure` objects rendered by
Agg, so importing this module does not change the user's matplotlib backend.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from uneven.metrics import com_target, targets
from uneven.scene import scene_of
from uneven.simulate import Trajectory

#: the torque panel's range ignores the first TRANSIENT_FRACTION of the run [-] and samples outside
#: ROBUST_PERCENTILES [%] when the full range is more than twice that, so an initial spike does not squash it
TRANSIENT_FRACTION = 0.03
ROBUST_PERCENTILES = (0.5, 99.5)


def run_title(resolved: dict[str, Any], overrides: list[str] | tuple[str, ...]) -> str:
    """``scenario: controller C, plant P[ (real contact)][, --set K=V ...]``."""
    plant = resolved["plant"]
    if plant == "mujoco":
        plant += f" ({resolved.get('contact', {}).get('model', 'ideal')} contact)"
    text = f"{resolved['name']}: controller {resolved['controller']['type']}, plant {plant}"
    return text + "".join(f", --set {o}" for o in overrides)


def link_colours(n: int) -> list[str]:
    """One distinct colour per link (matplotlib's default cycle, then tab20)."""
    cycle = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    extra = [matplotlib.colors.to_hex(c) for c in matplotlib.colormaps["tab20"].colors]
    palette = cycle + [c for c in extra if c not in cycle]
    return [palette[i % len(palette)] for i in range(n)]


def _mark_events(ax: Any, traj: Trajectory) -> None:
    for k, event in enumerate(traj.events):
        ax.axvline(event.time, color="0.4", ls="--", lw=0.8, label=event.name.replace("_", " ") if k == 0 else None)


def robust_limits(t: np.ndarray, values: np.ndarray) -> tuple[float, float, bool]:
    """Y limits that fit the values after the initial transient; whether some values lie outside them."""
    values = np.asarray(values, dtype=float).reshape(len(t), -1)
    keep = t >= t[0] + TRANSIENT_FRACTION * (t[-1] - t[0])
    body = values[keep] if keep.sum() >= 10 else values
    body = body[np.isfinite(body)]
    if body.size == 0:
        return -1.0, 1.0, False
    lo, hi = np.percentile(body, ROBUST_PERCENTILES)
    span = max(hi - lo, 1e-9 * max(1.0, abs(hi)), 1e-6)
    lo, hi = lo - 0.12 * span, hi + 0.12 * span
    finite = values[np.isfinite(values)]
    # clip only when the full range would squash the rest: more than twice the robust range
    clipped = bool(finite.size and finite.max() - finite.min() > 2.0 * (hi - lo))
    if not clipped:
        lo, hi = float(finite.min()), float(finite.max())
        pad = 0.05 * max(hi - lo, 1e-6)
        lo, hi = lo - pad, hi + pad
    return float(lo), float(hi), clipped


def time_histories(
    traj: Trajectory,
    joint_names: list[str],
    title: str,
    path: Path | str | None = None,
    target: dict[str, Any] | None = None,
    torque_limits: list[float | None] | None = None,
    phi_flat: float | None = None,
) -> Figure:
    """Four panels: (a) CoM x [mm], (b) foot angle [deg], (c) joint velocities [rad/s], (d) torques [N m].

    Args:
        traj: the run's rows.
        joint_names: one name per joint.
        title: figure title (what ran).
        path: PNG file to write, or ``None``.
        target: the controller's targets (:func:`uneven.metrics.targets`), drawn dashed.
        torque_limits: per-joint torque limits [N m] (``None`` or inf: none), drawn dotted.
        phi_flat: foot angle with the heel down [rad] (jointed toe), drawn dotted.
    """
    fig = Figure(figsize=(10, 6.8), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True)
    t = traj.t
    ax = axes[0, 0]
    ax.plot(t, traj.com_x * 1e3, color="C0", label="$x_g$")
    if target is not None:
        x_t = np.broadcast_to(com_target(traj, target), t.shape)
        ax.plot(t, x_t * 1e3, color="C3", ls="--", lw=1, label="target $x_{gd}$")
    ax.set_ylabel("CoM position $x_g$ [mm]")
    ax.set_title("(a) CoM position")
    ax = axes[0, 1]
    ax.plot(t, np.degrees(traj.phi), color="C1", label=r"$\phi$")
    if target is not None and target.get("phi_d") is not None:
        ax.axhline(math.degrees(target["phi_d"]), color="C3", ls="--", lw=1, label=r"target $\phi_d$")
    if phi_flat is not None:
        ax.axhline(math.degrees(phi_flat), color="0.3", ls=":", lw=1, label=r"heel down $\phi_{flat}$")
    ax.set_ylabel(r"foot angle $\phi$ [deg]")
    ax.set_title("(b) foot angle")
    ax = axes[1, 0]
    for i, name in enumerate(joint_names):
        ax.plot(t, traj.theta_dot[:, i], label=name)
    ax.set_ylabel(r"joint velocity $\dot\theta$ [rad/s]")
    ax.set_title("(c) joint velocities")
    ax = axes[1, 1]
    for i, name in enumerate(joint_names):
        ax.plot(t, traj.tau[:, i], label=name)
    lo, hi, clipped = robust_limits(t, traj.tau) if len(t) > 1 else (-1.0, 1.0, False)
    title_d = "(d) joint torques"
    if clipped:
        ax.set_ylim(lo, hi)
        tau = np.nan_to_num(traj.tau, nan=0.0)
        excess = np.maximum(tau - hi, lo - tau)  # how far each sample lies outside the drawn range
        k, j = np.unravel_index(int(np.argmax(excess)), excess.shape)
        title_d += f"; clipped: {tau[k, j]:+.3g} N m ({joint_names[j]}, t = {t[k]:.3f} s)"
    for lim in torque_limits or []:
        if lim is not None and math.isfinite(lim):
            for sign in (1, -1):
                ax.axhline(sign * lim, color="0.3", ls=":", lw=1)
    ax.set_ylabel(r"torque $\tau$ [N m]")
    ax.set_title(title_d, fontsize=10 if clipped else None)
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
        _mark_events(ax, traj)
        ax.legend(loc="best", fontsize=8)
    for ax in axes[1]:
        ax.set_xlabel("time [s]")
    if not traj.complete and traj.failure:
        title += f"\nstopped at t = {traj.failure['time']:.4f} s: {traj.failure['reason']} ({traj.failure['detail']})"
    fig.suptitle(title)
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig


def snapshot_rows(t: np.ndarray, event_times: list[float], count: int = 7) -> list[int]:
    """Rows to draw: ``count`` evenly spaced times, the nearest one replaced by the first row after each event."""
    rows = list(np.linspace(0, len(t) - 1, count).round().astype(int))
    for time in event_times:
        r = int(min(np.searchsorted(t, time, side="left"), len(t) - 1))
        nearest = int(np.argmin([abs(x - r) for x in rows[1:-1]])) + 1 if len(rows) > 2 else None
        if r in rows:
            continue
        if nearest is not None and r not in (rows[0], rows[-1]):
            rows[nearest] = r
        else:
            rows.append(r)
    return sorted(set(rows))


def snapshot_figure(
    model: Any,
    traj: Trajectory,
    title: str,
    path: Path | str | None = None,
    count: int = 7,
    heel_in_foot: np.ndarray | None = None,
    resolved: dict[str, Any] | None = None,
    plant: Any = None,
    rows: list[int] | None = None,
) -> Figure:
    """The robot to scale as stick figures at chosen rows (default :func:`snapshot_rows`), side by side.

    Links get distinct colours (legend below); the support is drawn: the ground,
    the contact, the sole and heel of a jointed toe, the board or step of a
    real-contact run. Every panel has the same scale and a width that fits the
    robot's horizontal extent over the run.
    """
    rows = rows if rows is not None else snapshot_rows(traj.t, [e.time for e in traj.events], count)
    scene = scene_of(resolved or {}, traj.t, traj.q[:, 0], plant)
    frames = [model.chain_points(traj.q[k]) + np.array([0.0, scene.lift[k]]) for k in rows]
    allpts = np.vstack(frames)
    lo_z = min(0.0, float(allpts[:, 1].min()))
    if scene.board is not None:
        lo_z = min(lo_z, float(scene.board[rows][..., 1].min()))
    lo_z -= 0.03
    hi_z = float(allpts[:, 1].max()) + 0.03
    span_x = max(float(np.ptp(allpts[:, 0])) + 0.12, 0.45 * (hi_z - lo_z))
    center = float(np.mean([allpts[:, 0].min(), allpts[:, 0].max()]))
    width_in = 1.0 + len(rows) * max(1.3, 3.3 * span_x / (hi_z - lo_z))
    fig = Figure(figsize=(width_in, 4.6), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(rows), sharey=True))
    colours = link_colours(len(model.robot.links))
    event_rows = {int(min(np.searchsorted(traj.t, e.time), len(traj.t) - 1)): e.name for e in traj.events}
    com_t = None
    if resolved is not None:
        tg = targets(resolved["controller"], [j.name for j in model.robot.joints])
        com_t = np.broadcast_to(com_target(traj, tg), traj.t.shape)
    for ax, k, pts in zip(axes, rows, frames, strict=True):
        for line in scene.ground:
            ax.plot(line[:, 0], line[:, 1], color="0.45", lw=1.2)
        if scene.board is not None:
            ax.fill(scene.board[k][:, 0], scene.board[k][:, 1], color="#a0703c", alpha=0.8, lw=0)
        if heel_in_foot is not None:
            angle = traj.phi[k]
            rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
            heel = pts[0] + rot @ heel_in_foot
            sole = np.array([pts[0], heel, pts[1]])
            ax.fill(sole[:, 0], sole[:, 1], color=colours[0], alpha=0.3, lw=0)
            ax.plot(*heel, "o", color="0.2", ms=2.5)
        for i in range(len(pts) - 1):
            ax.plot(
                pts[i : i + 2, 0],
                pts[i : i + 2, 1],
                "-",
                color=colours[i],
                lw=3,
                solid_capstyle="round",
                label=model.robot.links[i].name,
            )
        ax.plot(pts[1:-1, 0], pts[1:-1, 1], "o", color="k", ms=3)
        ax.plot(pts[0, 0], pts[0, 1] - 0.012, "^", color="0.3", ms=7)
        ax.plot(traj.com_x[k], _com_z(model, traj.q[k]) + scene.lift[k], "x", color="C3", ms=7, mew=2, label="CoM")
        if com_t is not None:
            ax.axvline(com_t[k], color="C3", lw=0.8, ls="--", label="CoM target")
        ax.set_xlim(center - span_x / 2, center + span_x / 2)
        ax.set_ylim(lo_z, hi_z)
        ax.set_aspect("equal")
        ax.xaxis.set_major_locator(MaxNLocator(nbins=3))
        label = f"t = {traj.t[k]:.3f} s\n{traj.mode[k]}"
        if k in event_rows:
            label += f" ({event_rows[k].replace('_', ' ')})"
        ax.set_title(label, fontsize=9, color="C3" if k in event_rows else "k")
        ax.set_xlabel("x [m]")
    axes[0].set_ylabel("z [m]")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=len(labels), fontsize=8)
    fig.suptitle(title)
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig


def _com_z(model: Any, q: np.ndarray) -> float:
    return float(model.com(q, np.zeros_like(q))[0][1])


# --- the API over a RunResult ------------------------------------------------------
def figure(result: Any, path: Path | str | None = None) -> Figure:
    """Time histories of a :class:`~uneven.run.RunResult`, with targets, events and what ran in the title."""
    sc = result.scenario
    joint_names = [j.name for j in sc.robot.joints]
    support = result.setup.support
    return time_histories(
        result.trajectory,
        joint_names,
        run_title(sc.resolved, sc.overrides),
        path,
        target=targets(sc.resolved["controller"], joint_names),
        torque_limits=[j.torque_limit for j in sc.robot.joints],
        phi_flat=getattr(support, "phi_flat", None),
    )


def snapshots(result: Any, path: Path | str | None = None, count: int = 7, times: list[float] | None = None) -> Figure:
    """Snapshots of a :class:`~uneven.run.RunResult`: ``count`` even times and each event, or the given ``times`` [s].

    A time given in ``times`` shows the last sample at or before it.
    """
    sc = result.scenario
    heel = getattr(result.setup.support, "heel_in_foot", None)
    t = result.trajectory.t
    rows = None
    if times is not None:
        rows = sorted({int(np.clip(np.searchsorted(t, x + 1e-12, side="right") - 1, 0, len(t) - 1)) for x in times})
    return snapshot_figure(
        result.setup.model,
        result.trajectory,
        run_title(sc.resolved, sc.overrides),
        path,
        count=count,
        heel_in_foot=heel() if heel else None,
        resolved=sc.resolved,
        plant=result.plant,
        rows=rows,
    )


def animation(result: Any, path: Path | str, fps: float = 25.0) -> int:
    """GIF (``.gif``) or MP4 (``.mp4``) animation of a run in real time at ``fps`` [1/s]; returns the frame count."""
    from uneven.animate import from_result, write_video

    path = Path(path)
    fmt = path.suffix.lower().lstrip(".")
    if fmt not in ("gif", "mp4"):
        raise ValueError(f"animation path {path}: the suffix must be .gif or .mp4")
    return write_video(from_result(result), path, fmt, fps)


def viewer(result: Any, path: Path | str) -> None:
    """The interactive viewer ``animation.html`` of a run (see :mod:`uneven.viewer`)."""
    from uneven.viewer import write_animation

    write_animation(result, Path(path))
