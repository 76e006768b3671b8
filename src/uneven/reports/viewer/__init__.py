"""``animation.html``: a self-contained interactive viewer of one or more runs.

The page is one HTML file with its data inline (compact JSON) and plain
JavaScript; it loads nothing (no network, no external scripts or fonts). All
geometry is computed here, in Python, from Pinocchio's kinematics
(:meth:`uneven.model.planar.PlanarModel.chain_points`): the page only draws it.

It shows the robot to scale with one colour per link and a legend, the
support (contact point, the sole and heel of a jointed toe, the ground; the
step or the rocking board of a real-contact run, :mod:`uneven.reports.scene`), the
CoM and its target, the contact mode and the events; play/pause, speed, a time
slider and keyboard steps (space, arrows, Home/End); and the time-series panels
of ``figure.png`` (CoM, foot angle, joint velocities, torques) with a cursor
linked to the slider. Several runs (e.g. ideal and real contact) are overlaid.

Query string: ``?t=SECONDS`` opens paused at that time, ``?play=1`` starts
playing, ``?speed=X`` sets the playback speed. The page exposes
``window.unevenViewer`` (``setTime``, ``setFrame``, ``play``, ``pause``,
``state``, ``toPixel``) for scripted use and for the browser test.

Units in the data: time [s], positions [m] (rounded to 0.1 mm), foot angle
[deg], joint velocities [rad/s], torques [N m], CoM in the panel [mm].
"""

from __future__ import annotations

import math
import re
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from uneven.core import textsafe
from uneven.reports.scene import scene_of
from uneven.simulation.metrics import com_target, targets

#: at most this many frames are embedded per run (uniformly decimated beyond)
MAX_FRAMES = 3000
#: rounding of embedded positions [m]
POSITION_DECIMALS = 4
#: significant digits of embedded time series
SERIES_DIGITS = 5
#: the data placeholder in the template
PLACEHOLDER = "/*__UNEVEN_DATA__*/null"


def _round_sig(values: np.ndarray, digits: int = SERIES_DIGITS) -> list[float | None]:
    """Values rounded to ``digits`` significant digits; non-finite values become ``None``."""
    out: list[float | None] = []
    for x in np.asarray(values, dtype=float).ravel():
        if not math.isfinite(x):
            out.append(None)
        elif x == 0.0:
            out.append(0.0)
        else:
            out.append(float(f"{x:.{digits - 1}e}"))
    return out


def _round_pos(values: np.ndarray) -> list[float | None]:
    return [round(float(x), POSITION_DECIMALS) if math.isfinite(x) else None for x in np.ravel(values)]


def frame_indices(n_rows: int, event_rows: list[int], max_frames: int = MAX_FRAMES) -> np.ndarray:
    """Rows to embed: every row, or a uniform decimation to ``max_frames`` plus the rows at each event."""
    if n_rows <= max_frames:
        return np.arange(n_rows)
    step = math.ceil(n_rows / max_frames)
    rows = set(range(0, n_rows, step)) | {n_rows - 1}
    for r in event_rows:
        rows |= {max(r - 1, 0), min(r, n_rows - 1)}
    return np.array(sorted(rows))


def run_data(result: Any, label: str | None = None) -> dict[str, Any]:
    """The viewer's data for one :class:`~uneven.studies.run.RunResult` (JSON-able).

    Args:
        result: the run.
        label: legend label of the run (default: its plant and support model).
    """
    sc, traj, model = result.scenario, result.trajectory, result.setup.model
    resolved = sc.resolved
    joint_names = [j.name for j in sc.robot.joints]
    link_names = [link.name for link in sc.robot.links]
    event_rows = [int(np.searchsorted(traj.t, e.time)) for e in traj.events]
    rows = frame_indices(len(traj.t), event_rows)
    q = traj.q[rows]
    scene = scene_of(resolved, traj.t, traj.q[:, 0], getattr(result, "plant", None))
    lift = scene.lift[rows]
    points = [_round_pos(model.chain_points(qk) + np.array([0.0, dz])) for qk, dz in zip(q, lift, strict=True)]
    com_z = [model.com(qk, np.zeros_like(qk))[0][1] + dz for qk, dz in zip(q, lift, strict=True)]
    heel = getattr(result.setup.support, "heel_in_foot", None)
    soles = None
    if heel is not None:
        h = heel()
        soles = []
        for qk, pts in zip(q, points, strict=True):
            c, s = math.cos(qk[1]), math.sin(qk[1])
            soles.append(_round_pos(np.array(pts[:2]) + np.array([c * h[0] - s * h[1], s * h[0] + c * h[1]])))
    tg = targets(resolved["controller"], joint_names)
    x_target = np.broadcast_to(com_target(traj, tg), traj.t.shape)[rows]
    modes = sorted(set(traj.mode), key=traj.mode.index)
    contact = resolved.get("contact", {})
    panels = [
        {
            "title": "(a) CoM position x_g",
            "unit": "mm",
            "lines": [{"label": "x_g", "values": _round_sig(traj.com_x[rows] * 1e3)}],
            "target": {"label": "target x_gd", "values": _round_sig(x_target * 1e3)},
        },
        {
            "title": "(b) foot angle phi",
            "unit": "deg",
            "lines": [{"label": "phi", "values": _round_sig(np.degrees(traj.phi[rows]))}],
            "target": None
            if tg["phi_d"] is None
            else {"label": "target phi_d", "values": _round_sig(np.full(len(rows), math.degrees(tg["phi_d"])))},
        },
        {
            "title": "(c) joint velocities",
            "unit": "rad/s",
            "lines": [
                {"label": name, "values": _round_sig(traj.theta_dot[rows, i])} for i, name in enumerate(joint_names)
            ],
            "target": None,
        },
        {
            "title": "(d) joint torques",
            "unit": "N m",
            "lines": [{"label": name, "values": _round_sig(traj.tau[rows, i])} for i, name in enumerate(joint_names)],
            "target": None,
            "robust": True,
        },
    ]
    return {
        "label": label or f"{resolved['plant']} plant, {contact.get('model', 'ideal')} support",
        "scenario": sc.name,
        "description": resolved.get("description", ""),
        "robot": sc.robot.name,
        "support": resolved["support"]["type"],
        "controller": resolved["controller"]["type"],
        "plant": resolved["plant"],
        "contact_model": contact.get("model", "ideal"),
        "overrides": list(sc.overrides),
        "links": link_names,
        "joints": joint_names,
        "control_period": sc.control_period,
        "complete": bool(traj.complete),
        "failure": traj.failure,
        "t": _round_sig(traj.t[rows], 9),
        "points": points,
        "com": [
            [round(float(x), POSITION_DECIMALS), round(float(z), POSITION_DECIMALS)]
            for x, z in zip(traj.com_x[rows], com_z, strict=True)
        ],
        "com_target": _round_pos(x_target),
        "soles": soles,
        "ground": [_round_pos(line) for line in scene.ground],
        "board": None if scene.board is None else [_round_pos(scene.board[r]) for r in rows],
        "modes": modes,
        "mode": [modes.index(traj.mode[r]) for r in rows],
        "events": [
            {"time": e.time, "name": e.name, "mode_before": e.mode_before, "mode_after": e.mode_after}
            for e in traj.events
        ],
        "panels": panels,
    }


def document(runs: list[dict[str, Any]], title: str) -> str:
    """The HTML page for the given :func:`run_data` entries (the first one drives the panels)."""
    template = resources.files("uneven.reports.viewer").joinpath("viewer.html").read_text(encoding="utf-8")
    payload = textsafe.script_json({"title": title, "runs": runs})  # no < > & or line separator raw in <script>
    if PLACEHOLDER not in template:
        raise RuntimeError("viewer.html has no data placeholder")  # a packaging defect, not a user error
    fill = {PLACEHOLDER: payload, "__UNEVEN_TITLE__": textsafe.html_text(title)}
    # one pass over the template: a placeholder's text inside a name is never substituted again
    return re.sub("|".join(re.escape(k) for k in fill), lambda m: fill[m[0]], template)


def title_of(result: Any) -> str:
    """What ran: scenario, controller, plant (and contact model) and every override."""
    from uneven.reports.labels import run_title

    return run_title(result.scenario.resolved, result.scenario.overrides)


def write_animation(
    results: list[Any] | Any, path: Path, labels: list[str] | None = None, title: str | None = None
) -> None:
    """Write ``animation.html`` for one run or several overlaid runs (default title: the first run's)."""
    results = results if isinstance(results, list) else [results]
    labels = labels or [None] * len(results)
    runs = [run_data(r, label) for r, label in zip(results, labels, strict=True)]
    Path(path).write_text(document(runs, title or title_of(results[0])), encoding="utf-8")
