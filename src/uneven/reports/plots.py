"""Figures of a run: time histories (paper Fig. 3 / Fig. 6), snapshots (Fig. 4 / Fig. 7), animations, the viewer.

Python API, all from a :class:`~uneven.studies.run.RunResult`::

    import uneven
    from uneven.reports import plots

    result = uneven.run("jointed-toe")
    plots.figure(result, "figure.png")          # four panels; returns the matplotlib Figure
    plots.snapshots(result, "snapshots.png")    # stick figures at even times and at every event
    plots.animation(result, "run.gif")          # GIF or MP4 (by the suffix), real time at fps [1/s]
    plots.viewer(result, "animation.html")      # the interactive, self-contained viewer

``path`` may be omitted for the two figures (the Figure is returned for further
editing). With ``[[disturbance]]`` tables the time histories show them: every
push interval shaded on every panel, and a panel per kind of disturbance below
the four — the applied push force [N], the support's motion (floor
displacement [mm], deck tilt [deg]) and the measured-minus-true state where
noise, delay or model error act (:class:`DisturbanceTraces`). Titles say what ran: scenario, controller, plant and every
``--set`` override. Angles are drawn in degrees, x_g in mm, everything else SI.
No pyplot: figures are :class:`matplotlib.figure.Figure` objects rendered by
Agg, so importing this module does not change the user's matplotlib backend.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from uneven.core import textsafe
from uneven.reports.labels import disturbance_columns, run_title  # noqa: F401 (run_title: part of this API)
from uneven.reports.scene import scene_of
from uneven.simulation.metrics import com_target, targets
from uneven.simulation.simulate import Trajectory

#: the torque panel's range ignores the first TRANSIENT_FRACTION of the run [-] and samples outside
#: ROBUST_PERCENTILES [%] when the full range is more than twice that, so an initial spike does not squash it
TRANSIENT_FRACTION = 0.03
ROBUST_PERCENTILES = (0.5, 99.5)

#: how a push interval is shaded on every time panel
PUSH_SPAN = {"color": "tab:red", "alpha": 0.18, "lw": 0}

#: support-motion columns drawn in the support panel: column -> (label, unit drawn, factor from SI)
SUPPORT_SERIES = {
    "support_x": ("floor displacement $s_x$", "mm", 1e3),
    "support_tilt": ("deck tilt $s_{tilt}$", "deg", 180.0 / math.pi),
}

#: measured-minus-true columns drawn (positions; velocities stay in timeseries.csv): column -> (label, unit, factor)
ERROR_SERIES = {"meas_err_phi": (r"$\phi$", "deg", 180.0 / math.pi), "meas_err_x_g": ("$x_g$", "mm", 1e3)}


@dataclass(frozen=True)
class DisturbanceTraces:
    """What a run's disturbances did, as drawn below the four panels.

    Attributes:
        pushes: ``(start [s], stop [s], f_x [N], f_z [N])`` per push.
        force: summed push force at each row, ``(rows, 2)`` [N], or ``None`` without pushes.
        support: ``timeseries.csv`` support-motion columns at each row (SI: m, rad), by column name.
        errors: measured-minus-true columns at each row (SI: m, rad), by column name; those not identically 0.
    """

    pushes: tuple[tuple[float, float, float, float], ...] = ()
    force: np.ndarray | None = None
    support: dict[str, np.ndarray] = field(default_factory=dict)
    errors: dict[str, np.ndarray] = field(default_factory=dict)

    def panels(self) -> list[str]:
        """The extra panels, in order: ``push``, ``support``, ``errors`` (only those with something to draw)."""
        return [
            name
            for name, has in (
                ("push", self.force is not None),
                ("support", bool(self.support)),
                ("errors", bool(self.errors)),
            )
            if has
        ]


def disturbance_traces(result: Any) -> DisturbanceTraces | None:
    """The :class:`DisturbanceTraces` of a :class:`~uneven.studies.run.RunResult`, or ``None`` if nothing disturbs it.

    The columns are those ``timeseries.csv`` gets (:func:`uneven.reports.outputs.disturbance_columns`), so the
    figure shows exactly what the table holds.
    """
    cols, values = disturbance_columns(result)
    pushes = tuple(
        (p.start, p.stop, float(p.force[0]), float(p.force[1])) for p in (getattr(result.setup, "pushes", None) or ())
    )
    if values is None and not pushes:
        return None
    by_name = {c[0]: values[:, i] for i, c in enumerate(cols)} if values is not None else {}
    force = np.column_stack([by_name["push_force_x"], by_name["push_force_z"]]) if "push_force_x" in by_name else None
    n = result.trajectory.tau.shape[1]
    error_names = ["meas_err_phi", *(f"meas_err_theta{i + 1}" for i in range(n)), "meas_err_x_g"]
    return DisturbanceTraces(
        pushes=pushes,
        force=force,
        support={k: by_name[k] for k in SUPPORT_SERIES if k in by_name},
        # a controller wrapped only for other disturbances (a push) measures the truth: nothing to draw
        errors={k: by_name[k] for k in error_names if k in by_name and np.any(by_name[k] != 0.0)},
    )


def link_colours(n: int) -> list[str]:
    """One distinct colour per link (matplotlib's default cycle, then tab20)."""
    cycle = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    extra = [matplotlib.colors.to_hex(c) for c in matplotlib.colormaps["tab20"].colors]
    palette = cycle + [c for c in extra if c not in cycle]
    return [palette[i % len(palette)] for i in range(n)]


def _mark_events(ax: Any, traj: Trajectory) -> None:
    """A dashed line at every event; each kind of event named once in the legend."""
    named = set()
    for event in traj.events:
        label = event.name.replace("_", " ") if event.name not in named else None
        named.add(event.name)
        ax.axvline(event.time, color="0.4", ls="--", lw=0.8, label=label)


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
    disturbance: DisturbanceTraces | None = None,
) -> Figure:
    """Four panels: (a) CoM x [mm], (b) foot angle [deg], (c) joint velocities [rad/s], (d) torques [N m].

    With ``disturbance``, every push interval is shaded on every panel and panels follow for the push
    force [N], the support motion (displacement [mm], tilt [deg]) and the measured-minus-true state
    (angles [deg], CoM [mm]), as far as the run has them.

    Args:
        traj: the run's rows.
        joint_names: one name per joint.
        title: figure title (what ran).
        path: PNG file to write, or ``None``.
        target: the controller's targets (:func:`uneven.simulation.metrics.targets`), drawn dashed.
        torque_limits: per-joint torque limits [N m] (``None`` or inf: none), drawn dotted.
        phi_flat: foot angle with the heel down [rad] (jointed toe), drawn dotted.
        disturbance: what the disturbances did (:func:`disturbance_traces`), or ``None``.
    """
    extra = disturbance.panels() if disturbance is not None else []
    rows = 2 + (len(extra) + 1) // 2
    fig = Figure(figsize=(10, 6.8 + 3.0 * (rows - 2)), layout="constrained")
    grid = fig.subplots(rows, 2, sharex=True)
    axes = grid[:2]
    t = traj.t
    ax = axes[0, 0]
    ax.plot(t, traj.com_x * 1e3, color="C0", label="$x_g$")
    moving = disturbance.support if disturbance is not None else {}
    if target is not None:
        x_t = np.broadcast_to(com_target(traj, target), t.shape)
        label = "target $x_{gd}$"
        if "support_x" in moving:  # the controller's target is relative to the moving floor
            x_t, label = x_t + moving["support_x"], "target $x_{gd} + s_x$ (on the moving floor)"
        ax.plot(t, x_t * 1e3, color="C3", ls="--", lw=1, label=label)
    ax.set_ylabel("CoM position $x_g$ [mm]")
    ax.set_title("(a) CoM position")
    ax = axes[0, 1]
    ax.plot(t, np.degrees(traj.phi), color="C1", label=r"$\phi$")
    if target is not None and target.get("phi_d") is not None:
        ax.axhline(math.degrees(target["phi_d"]), color="C3", ls="--", lw=1, label=r"target $\phi_d$")
    if phi_flat is not None and "support_tilt" in moving:
        flat = np.degrees(phi_flat + moving["support_tilt"])
        ax.plot(t, flat, color="0.3", ls=":", lw=1, label=r"heel down on the deck $\phi_{flat} + s_{tilt}$")
    elif phi_flat is not None:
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
    drawn = list(axes.flat)
    twins: dict[int, list[Any]] = {}
    for k, name in enumerate(extra):
        ax = grid[2 + k // 2, k % 2]
        twins[id(ax)] = _DISTURBANCE_PANELS[name](ax, t, disturbance, joint_names, f"({'efgh'[k]})")
        drawn.append(ax)
    if len(extra) % 2:
        grid[-1, 1].set_visible(False)
    for ax in drawn:
        ax.grid(True, alpha=0.3)
        _mark_events(ax, traj)
        if disturbance is not None:
            _shade_pushes(ax, disturbance.pushes, first=ax is drawn[0])
        _legend(ax, twins.get(id(ax), []))
    for ax in [grid[-1, 0], grid[-1, 1] if len(extra) % 2 == 0 else grid[-2, 1]]:
        ax.set_xlabel("time [s]")
        ax.xaxis.set_tick_params(labelbottom=True)
    title = textsafe.figure_text(title)  # what ran comes from inputs: shown literally
    if not traj.complete and traj.failure:
        stop = f"stopped at t = {traj.failure['time']:.4f} s: {traj.failure['reason']} ({traj.failure['detail']})"
        title += "\n" + textsafe.figure_text(stop)
    fig.suptitle(title)
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig


def _shade_pushes(ax: Any, pushes: tuple[tuple[float, float, float, float], ...], first: bool) -> None:
    """Shade each push interval and mark its start (a push of one period is narrow); label it on ``first``."""
    for start, stop, fx, fz in pushes:
        label = f"push ({fx:g}, {fz:g}) N, {start:g}-{stop:g} s" if first else None
        ax.axvspan(start, stop, **PUSH_SPAN, label=label)
        ax.axvline(start, color=PUSH_SPAN["color"], lw=0.8, alpha=0.7)


def _legend(ax: Any, twins: list[Any]) -> None:
    """One legend for a panel and its twin axes."""
    handles, labels = [], []
    for a in (ax, *twins):
        h, lab = a.get_legend_handles_labels()
        handles += h
        labels += lab
    if handles:
        ax.legend(handles, labels, loc="best", fontsize=8)


def _push_panel(ax: Any, t: np.ndarray, d: DisturbanceTraces, joint_names: list[str], letter: str) -> list[Any]:
    ax.step(t, d.force[:, 0], where="post", color="tab:red", label="$f_x$")
    if np.any(d.force[:, 1]):
        ax.step(t, d.force[:, 1], where="post", color="tab:purple", label="$f_z$")
    ax.set_ylabel("push force [N]")
    ax.set_title(f"{letter} push force (at each sample; shaded: while it acts)")
    return []


def _support_panel(ax: Any, t: np.ndarray, d: DisturbanceTraces, joint_names: list[str], letter: str) -> list[Any]:
    units = []
    target = ax
    for k, (name, values) in enumerate(d.support.items()):
        label, unit, factor = SUPPORT_SERIES[name]
        if units and unit not in units:
            target = ax.twinx()
        units.append(unit)
        target.plot(t, values * factor, color=f"C{4 + k}", label=label)
        target.set_ylabel(f"{label} [{unit}]")
    ax.set_title(f"{letter} support motion")
    return [target] if target is not ax else []


def _error_panel(ax: Any, t: np.ndarray, d: DisturbanceTraces, joint_names: list[str], letter: str) -> list[Any]:
    twin = None
    for k, (name, values) in enumerate(d.errors.items()):
        if name.startswith("meas_err_theta"):
            i = int(name.removeprefix("meas_err_theta")) - 1
            label, unit, factor = rf"$\theta$ {joint_names[i]}", "deg", 180.0 / math.pi
        else:
            label, unit, factor = ERROR_SERIES[name]
        target = ax
        if unit == "mm":
            twin = twin or ax.twinx()
            target = twin
            target.set_ylabel("CoM $x_g$ error [mm] (dashed)")
        target.plot(t, values * factor, lw=0.8, ls="--" if unit == "mm" else "-", color=f"C{k}", label=label)
    ax.set_ylabel("angle error [deg]")
    ax.set_title(f"{letter} measured minus true")
    return [twin] if twin is not None else []


_DISTURBANCE_PANELS = {"push": _push_panel, "support": _support_panel, "errors": _error_panel}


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
        label = f"t = {traj.t[k]:.3f} s\n{textsafe.figure_text(traj.mode[k])}"
        if k in event_rows:
            label += f" ({textsafe.figure_text(event_rows[k].replace('_', ' '))})"
        ax.set_title(label, fontsize=9, color="C3" if k in event_rows else "k")
        ax.set_xlabel("x [m]")
    axes[0].set_ylabel("z [m]")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=len(labels), fontsize=8)
    fig.suptitle(textsafe.figure_text(title))
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig


def _com_z(model: Any, q: np.ndarray) -> float:
    return float(model.com(q, np.zeros_like(q))[0][1])


# --- the API over a RunResult ------------------------------------------------------
def figure(result: Any, path: Path | str | None = None) -> Figure:
    """Time histories of a :class:`~uneven.studies.run.RunResult`, with targets, events and what ran in the title."""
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
        disturbance=disturbance_traces(result),
    )


def snapshots(result: Any, path: Path | str | None = None, count: int = 7, times: list[float] | None = None) -> Figure:
    """Snapshots of a :class:`~uneven.studies.run.RunResult`: ``count`` even times and each event, or ``times`` [s].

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
    from uneven.reports.animate import from_result, write_video

    path = Path(path)
    fmt = path.suffix.lower().lstrip(".")
    if fmt not in ("gif", "mp4"):
        raise ValueError(f"animation path {path}: the suffix must be .gif or .mp4")
    return write_video(from_result(result), path, fmt, fps)


def viewer(result: Any, path: Path | str) -> None:
    """The interactive viewer ``animation.html`` of a run (see :mod:`uneven.reports.viewer`)."""
    from uneven.reports.viewer import write_animation

    write_animation(result, Path(path))
