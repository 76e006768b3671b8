"""Files a run writes: ``timeseries.csv``, ``run.json``, figures; all into DIR atomically.

Everything is written into a temporary directory beside DIR and moved into
place only when complete, so a failure leaves DIR as it was; DIR is replaced
only by the rule of :mod:`uneven.outdir` (never a file ``uneven`` did not write).
"""

from __future__ import annotations

import dataclasses
import json
import math
import platform
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from uneven.integrate import EventRecord
from uneven.metrics import definitions
from uneven.outdir import atomic_directory
from uneven.simulate import Trajectory

#: units of the robot table's fields in ``run.json``
ROBOT_UNITS = {
    "mass": "kg",
    "length": "m",
    "com": "m",
    "com_normal": "m",
    "inertia": "kg m^2",
    "offset": "rad",
    "sign": "-",
    "lower": "rad",
    "upper": "rad",
    "torque_limit": "N m",
}


def columns(n: int, extra: list[tuple[str, str, str]] | None = None) -> list[tuple[str, str, str]]:
    """``timeseries.csv`` columns: (name, unit, meaning); ``extra`` (a disturbance's) go last."""
    cols = [
        ("t", "s", "time at the start of the control period"),
        ("x_g", "m", "CoM horizontal position"),
        ("dx_g", "m/s", "CoM horizontal velocity"),
        ("phi", "rad", "foot angle from +x (contact -> ankle)"),
        ("dphi", "rad/s", "foot angular velocity"),
    ]
    cols += [(f"theta{i + 1}", "rad", f"angle of joint {i + 1}, relative") for i in range(n)]
    cols += [(f"dtheta{i + 1}", "rad/s", f"velocity of joint {i + 1}") for i in range(n)]
    cols += [(f"tau{i + 1}", "N m", f"torque of joint {i + 1} applied over the period") for i in range(n)]
    cols += [("mode", "-", "contact mode during the row (support-specific)")]
    cols += [(f"tau_cmd{i + 1}", "N m", f"torque of joint {i + 1} commanded (before saturation)") for i in range(n)]
    return cols + list(extra or [])


def disturbance_columns(result: Any) -> tuple[list[tuple[str, str, str]], np.ndarray | None]:
    """The columns a run's disturbances add (measured minus true; push forces; support motion), and their values."""
    from uneven.disturbances import push
    from uneven.disturbances.measured import MeasuredController, error_columns

    traj = result.trajectory
    k, n = len(traj.t), traj.tau.shape[1]
    cols: list[tuple[str, str, str]] = []
    values: list[np.ndarray] = []
    controller = result.setup.controller
    if isinstance(controller, MeasuredController) and controller.logs_errors:
        cols += error_columns(n)
        values.append(np.array(controller.errors[:k]).reshape(k, 4 + 2 * n))
    pushes = getattr(result.setup, "pushes", None)
    if pushes:
        cols += push.COLUMNS
        values.append(push.applied(pushes, traj.t))
    motion = getattr(result.setup, "support_motion", None)
    if motion is not None:
        more, vals = motion.columns(traj.t)
        cols += more
        values.append(vals)
    return cols, (np.column_stack(values) if values else None)


def write_timeseries(
    path: Path, traj: Trajectory, extra: tuple[list[tuple[str, str, str]], np.ndarray | None] = ([], None)
) -> None:
    """One row per control period; floats with 17 significant digits; ``extra``: more columns and their values."""
    n = traj.tau.shape[1]
    names = [c[0] for c in columns(n, extra[0])]
    more = extra[1] if extra[1] is not None else np.zeros((len(traj.t), 0))
    numeric = np.column_stack(
        [traj.t, traj.com_x, traj.com_xdot, traj.q[:, 1], traj.v[:, 1], traj.theta, traj.theta_dot, traj.tau]
    )
    with open(path, "w", encoding="utf-8") as f:
        f.write(",".join(names) + "\n")
        for row, mode, cmd, add in zip(numeric, traj.mode, traj.tau_command, more, strict=True):
            f.write(
                ",".join(repr(float(x)) for x in row)
                + f",{mode},"
                + ",".join(repr(float(x)) for x in [*cmd, *add])
                + "\n"
            )


def event_dict(event: EventRecord) -> dict[str, Any]:
    """An event for ``run.json`` (SI units)."""
    return {
        "time": event.time,
        "type": event.name,
        "mode_before": event.mode_before,
        "mode_after": event.mode_after,
        "state_before": {"q": event.q_before.tolist(), "v": event.v_before.tolist()},
        "state_after": {"q": event.q_after.tolist(), "v": event.v_after.tolist()},
        **event.info,
    }


def versions(extra: tuple[str, ...] = ()) -> dict[str, str]:
    """Versions of uneven, Python and the numerical dependencies."""
    out = {"python": platform.python_version()}
    for dist in ("uneven", "pin", "numpy", "scipy", "matplotlib", *extra):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out


def jsonable(obj: Any) -> Any:
    """Replace non-finite floats by strings ("inf", "-inf", "nan") so the JSON is standard."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return str(obj)
    if isinstance(obj, dict):
        return {k: jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.generic):
        return jsonable(obj.item())
    return obj


def write_json(path: Path, data: dict[str, Any]) -> None:
    """Standard JSON (no NaN/Infinity tokens), indented."""
    with open(path, "w", encoding="utf-8") as f:
        json.dump(jsonable(data), f, indent=2, allow_nan=False)
        f.write("\n")


def run_record(result: Any) -> dict[str, Any]:
    """The content of ``run.json`` for a :class:`~uneven.run.RunResult`."""
    sc = result.scenario
    joint_names = [j.name for j in sc.robot.joints]
    extra = ("mujoco",) if sc.resolved["plant"] == "mujoco" else ()
    return {
        "scenario": sc.resolved,
        "scenario_source": sc.source,
        "overrides": list(sc.overrides),
        "robot": {
            "name": sc.robot.name,
            "links": [dataclasses.asdict(link) for link in sc.robot.links],
            "joints": [dataclasses.asdict(j) for j in sc.robot.joints],
            "units": ROBOT_UNITS,
        },
        "columns": {
            name: {"unit": unit, "meaning": meaning}
            for name, unit, meaning in columns(len(joint_names), disturbance_columns(result)[0])
        },
        "joints": joint_names,
        "versions": versions(extra),
        "wall_time_s": result.wall_time,
        "engine": sc.resolved.get("engine", "python"),
        "simulate_wall_s": result.wall_time,
        "summary": {**result.summary, "definitions": definitions(sc.resolved["recovery"])},
        "events": [event_dict(e) for e in result.trajectory.events],
    }


def write_run(result: Any, out: Path, overwrite: bool = False) -> None:
    """Write a run's CSV, ``run.json``, figures and ``animation.html`` into ``out`` atomically.

    Args:
        result: the run.
        out: the output directory (see :func:`uneven.outdir.atomic_directory` for when it may be replaced).
        overwrite: replace an earlier ``uneven`` output in ``out`` (``--overwrite``).
    """
    from uneven import plots, viewer

    with atomic_directory(out, overwrite=overwrite, command="run") as tmp:
        write_timeseries(tmp / "timeseries.csv", result.trajectory, disturbance_columns(result))
        write_json(tmp / "run.json", run_record(result))
        plots.figure(result, tmp / "figure.png")
        viewer.write_animation(result, tmp / "animation.html")
        plots.snapshots(result, tmp / "snapshots.png")
