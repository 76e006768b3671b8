"""Files a run writes: ``timeseries.csv``, ``run.json``, figures; all into DIR atomically.

Everything is written into a temporary directory beside DIR and moved into
place only when complete, so a failure leaves DIR as it was; DIR is replaced
only by the rule of :mod:`uneven.reports.outdir` (never a file ``uneven`` did not write).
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

from uneven.core.timeline import EventRecord
from uneven.reports.labels import ROBOT_UNITS, columns, disturbance_columns  # noqa: F401 (the table's columns)
from uneven.reports.outdir import atomic_directory
from uneven.simulation.metrics import definitions
from uneven.simulation.simulate import Trajectory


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
    """Versions of uneven, Python and the numerical dependencies, and ProxSuite's compiled build in use."""
    from uneven.core import proxsuite_build

    out = {"python": platform.python_version()}
    for dist in ("uneven", "pin", "numpy", "scipy", "matplotlib", "proxsuite", "qpsolvers", *extra):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "not installed"
    out["proxsuite_build"] = proxsuite_build.BUILD or "not loaded"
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
    """The content of ``run.json`` for a :class:`~uneven.studies.run.RunResult`."""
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
        out: the output directory (see :func:`uneven.reports.outdir.atomic_directory` for when it may be replaced).
        overwrite: replace an earlier ``uneven`` output in ``out`` (``--overwrite``).
    """
    from uneven.reports import plots, viewer

    with atomic_directory(out, overwrite=overwrite, command="run") as tmp:
        write_timeseries(tmp / "timeseries.csv", result.trajectory, disturbance_columns(result))
        write_json(tmp / "run.json", run_record(result))
        plots.figure(result, tmp / "figure.png")
        viewer.write_animation(result, tmp / "animation.html")
        plots.snapshots(result, tmp / "snapshots.png")
