"""One run of a sweep: rebuild the scenario, simulate, flatten the outcome into one table row.

Columns (units in brackets; also in the parquet schema metadata and ``sweep.json``):

- ``run_index`` [-], then one column per swept parameter [unit of its key];
- ``status``: ``recovered`` | ``not recovered`` | ``failed`` (see
  :data:`uneven.simulation.metrics.DEFINITIONS`); ``recovered`` [bool];
- ``failure_reason`` (``fell``: a physical failure criterion of ``[failure]``;
  ``diverged``: a number became NaN or infinite; ``singular_coupling``,
  ``joint_limit``, ``qp_failed``, ``posture``, ``error``), ``failure_time`` [s],
  ``failure_quantity``, ``failure_where``, ``failure_detail``; for ``fell`` also
  ``failure_criterion`` (``foot_angle``, ``com_height``, ``joint_speed``,
  ``torque``), ``failure_value`` and ``failure_bound`` [rad, m, rad/s or N m];
  null when the run completed;
- ``duration_simulated`` [s], ``max_abs_x_g_error`` [m],
  ``settling_time_<signal>`` [s] (null: never settled),
  ``final_<error>`` [m or rad], ``final_max_abs_joint_velocity`` [rad/s];
- per joint: ``peak_abs_tau_<joint>``, ``steady_torque_<joint>``,
  ``torque_change_last_<joint>`` [N m], ``saturation_time_<joint>`` [s].

A spatial scenario's table (:func:`spatial_columns`) has, instead of the
``x_g`` and per-joint columns, ``final_com_top_x|y|z`` [m],
``final_max_abs_joint_velocity`` [rad/s], ``final_max_abs_stage_rate``,
``max_abs_tilt`` [rad] and ``max_drift_position|velocity`` [m or rad, per s],
and the balance indicators' extremes (:data:`SPATIAL_INDICATORS`).

A failed run's metrics are over the part simulated before it stopped. Wall
time is not in the table (it differs between machines and backends); workers
report it, with their memory, beside the row.
"""

from __future__ import annotations

import os
import re
import resource
import time
from typing import Any, NamedTuple

from uneven.core.errors import PostureError, SimulationError, UnevenError
from uneven.scenarios.schema import Scenario
from uneven.simulation.metrics import DEFINITIONS, definitions, targets
from uneven.studies.sweep.spec import Task

#: per-joint metrics: name -> (unit, meaning)
JOINT_METRICS = {
    "peak_abs_tau": ("N m", "peak |applied torque|"),
    "steady_torque": ("N m", DEFINITIONS["steady_torque"]),
    "torque_change_last": ("N m", DEFINITIONS["torque_change_last"]),
    "saturation_time": ("s", DEFINITIONS["saturation_time"]),
}


class Column(NamedTuple):
    """A column of the results table.

    Attributes:
        name: column name.
        kind: ``int``, ``float``, ``bool`` or ``str``.
        unit: unit, ``-`` if none.
        meaning: one line on what it holds.
    """

    name: str
    kind: str
    unit: str
    meaning: str


class Outcome(NamedTuple):
    """What a worker returns: the table row and facts about the worker (not in the table).

    Attributes:
        row: column name -> value.
        pid: worker process id.
        wall_time: time to build and run the scenario [s].
        rss: resident memory of the worker after the run [bytes] (None if unknown).
        peak_rss: peak resident memory of the worker so far [bytes].
    """

    row: dict[str, Any]
    pid: int
    wall_time: float
    rss: int | None
    peak_rss: int


#: the standing checks of "recovered" as columns (null for a run that stopped)
STANDING_COLUMNS = {
    "com_height": ("-", "|z_g(end) / z_g(0) - 1|, the CoM height's change"),
    "joint_limit": ("rad", "the limit margin's deficit of the joint nearest a range limit (0: clear)"),
    "posture": ("rad", "largest |theta_i - nominal_i| at the end"),
}


def _common(
    params: list[str],
    recovered: str,
    criteria: str,
    *,
    where: str = "coordinate, joint or foot concerned",
    value_unit: str = "SI",
    controller_keys: Any = None,
) -> list[Column]:
    """The columns every sweep's table starts with: the run's index, the swept keys, the outcome and its failure."""
    cols = [Column("run_index", "int", "-", "position of the run in the sweep's deterministic order")]
    cols += [Column(p, "float", _key_unit(p, controller_keys), "swept scenario key (as --set)") for p in params]
    return cols + [
        Column("status", "str", "-", "recovered | not recovered | failed (stopped early); recovered: " + recovered),
        Column("recovered", "bool", "-", recovered),
        Column(
            "failure_reason",
            "str",
            "-",
            "fell | diverged | singular_coupling | joint_limit | qp_failed | posture | error; null: completed",
        ),
        Column("failure_time", "float", "s", "simulated time at which the run stopped"),
        Column("failure_quantity", "str", "-", "what went wrong (state, torque, joint angle, ...)"),
        Column("failure_where", "str", "-", where),
        Column("failure_detail", "str", "-", "one sentence on the failure"),
        Column("failure_criterion", "str", "-", f"fell: {criteria}"),
        Column("failure_value", "float", value_unit, "fell: the value that broke the bound (SI)"),
        Column("failure_bound", "float", value_unit, "fell: the bound it broke (SI)"),
        Column("duration_simulated", "float", "s", "simulated time reached"),
    ]


#: the balance indicators of a spatial sweep's table: (column, unit, meaning, summary key, extreme over the feet)
SPATIAL_INDICATORS = (
    ("min_capture_margin", "m", "least signed distance of the capture point to the support polygon", None),
    ("min_friction_margin", "N", "least mu f_z - |f_t| over the feet in contact", min),
    ("min_cop_margin", "m", "least signed distance of a foot's CoP to its contact area", min),
    ("min_wrench_cone_margin", "N", "least margin of a foot's wrench to its contact wrench cone", min),
    ("max_normalised_angular_momentum", "1/s", "largest |L_G| / (m l^2), l the leg length", None),
    ("max_base_orientation_error", "rad", "largest base orientation error (angle)", None),
)


def spatial_columns(base: Scenario, params: list[str]) -> list[Column]:
    """The columns of a sweep of a spatial scenario (``model = "spatial"``; :mod:`uneven.studies.spatial_run`)."""
    from uneven.studies.spatial_run import REST_SPEED

    recovered = (
        f"completed, and at the end every joint speed and every stage rate at most {REST_SPEED:g} rad/s (or m/s)"
    )
    criteria = "normal_force | friction | cop | com_height | joint_speed | torque"
    cols = _common(params, recovered, criteria)
    cols += [
        Column(f"final_com_top_{a}", "float", "m", f"CoM {a} in the support's top frame at the end") for a in "xyz"
    ]
    cols += [
        Column("final_max_abs_joint_velocity", "float", "rad/s", "max |joint velocity| at the end"),
        Column("final_max_abs_stage_rate", "float", "rad/s or m/s", "max |stage rate| at the end"),
        Column("max_abs_tilt", "float", "rad", "max |board or deck tilt| over the run"),
        Column("max_drift_position", "float", "m or rad", "largest constraint position error, logged states"),
        Column("max_drift_velocity", "float", "m/s or rad/s", "largest constraint velocity error, logged states"),
    ]
    cols += [Column(name, "float", unit, meaning) for name, unit, meaning, _ in SPATIAL_INDICATORS]
    return cols


def flatten_spatial(summary: dict[str, Any], failure: dict[str, Any] | None) -> dict[str, Any]:
    """The metric columns of one spatial run (its summary nests the stage and the drift per constraint)."""
    flat = {k: v for k, v in summary.items() if k not in ("final", "max_drift", "max_abs_tilt", "indicators")}
    row = flatten(flat, failure)
    for k in ("max_abs_x_g_error",):
        row.pop(k, None)
    final = summary.get("final", {})
    for a, value in zip("xyz", final.get("com_in_top", [None] * 3), strict=True):
        row[f"final_com_top_{a}"] = value
    row["final_max_abs_joint_velocity"] = final.get("max_abs_joint_velocity")
    row["final_max_abs_stage_rate"] = final.get("max_abs_stage_rate")
    row["max_abs_tilt"] = summary.get("max_abs_tilt")
    drift = summary.get("max_drift", {})
    row["max_drift_position"] = max((d["position"] for d in drift.values()), default=None)
    row["max_drift_velocity"] = max((d["velocity"] for d in drift.values()), default=None)
    indicators = summary.get("indicators", {})
    for name, _, _, over_feet in SPATIAL_INDICATORS:
        entry = indicators.get(name)
        if over_feet is not None and entry is not None:
            values = [e["value"] for e in entry.values() if e is not None]
            row[name] = over_feet(values) if values else None
        else:
            row[name] = entry["value"] if entry is not None else None
    return row


def columns(base: Scenario, params: list[str]) -> list[Column]:
    """Every column of a sweep's table, in order, for runs of ``base`` (units from the scenario keys)."""
    if base.resolved.get("model") == "spatial":
        return spatial_columns(base, params)
    joint_names = [j.name for j in base.robot.joints]
    tg = targets(base.resolved["controller"], joint_names)
    recovered = definitions(base.resolved["recovery"])["recovered"]
    from uneven.controllers.registry import controller_type

    own = controller_type(base.resolved["controller"]["type"]).keys  # a plug-in's keys are in no static table
    cols = _common(
        params,
        recovered,
        "foot_angle | com_height | joint_speed | torque | contact_normal | contact_friction",
        where="coordinate or joint concerned",
        value_unit="rad, m, rad/s, N m or N",
        controller_keys=own,
    )
    cols += [
        Column("max_abs_x_g_error", "float", "m", "max |x_g - x_gd| over the run"),
        Column("settling_time_x_g", "float", "s", DEFINITIONS["settling_time"] + " for x_g"),
    ]
    if tg["phi_d"] is not None:
        cols.append(Column("settling_time_phi", "float", "s", DEFINITIONS["settling_time"] + " for phi"))
    if tg["knee"] is not None:
        cols.append(Column("settling_time_knee", "float", "s", DEFINITIONS["settling_time"] + " for the knee"))
    cols.append(Column("final_x_g_error", "float", "m", "x_g - x_gd at the end"))
    if tg["phi_d"] is not None:
        cols.append(Column("final_phi_error", "float", "rad", "phi - phi_d at the end"))
    else:
        cols.append(Column("final_phi_change", "float", "rad", "phi(end) - phi(0)"))
    if tg["knee"] is not None:
        cols.append(Column("final_knee_error", "float", "rad", "knee angle minus its target at the end"))
    cols.append(Column("final_max_abs_joint_velocity", "float", "rad/s", "max |joint velocity| at the end"))
    cols += [
        Column(f"recovery_{name}", "float", unit, f"summary.recovery_checks.{name}.value: {meaning}")
        for name, (unit, meaning) in STANDING_COLUMNS.items()
    ]
    for metric, (unit, meaning) in JOINT_METRICS.items():
        cols += [Column(f"{metric}_{name}", "float", unit, f"{meaning} ({name})") for name in joint_names]
    return cols


def _key_unit(column: str, controller_keys: Any = None) -> str:
    from uneven.scenarios.keys import SCHEMA

    key = re.sub(r"\[[0-9, ]+\]", "", column)  # disturbance[0].std_phi_deg, torque_limits[0]
    section, _, leaf = key.rpartition(".")
    sections = {**SCHEMA, "controller (this sweep's type)": controller_keys or {}}
    for prefix, fields in sections.items():
        if prefix.split(" ")[0] == section and leaf in fields:
            doc = fields[leaf].doc
            if "[" in doc:
                return doc[doc.rindex("[") + 1 : doc.rindex("]")]
    if key.endswith("_deg"):
        return "deg"
    return "see `uneven keys`"


def flatten(summary: dict[str, Any], failure: dict[str, Any] | None) -> dict[str, Any]:
    """The metric columns of one run, from :func:`uneven.simulation.metrics.summarize` and the failure."""
    failure = failure or {}
    if failure:
        status = "failed"
    else:
        status = "recovered" if summary.get("recovered") else "not recovered"
    row: dict[str, Any] = {
        "status": status,
        "recovered": bool(summary.get("recovered", False)),
        "failure_reason": failure.get("reason"),
        "failure_time": failure.get("time"),
        "failure_quantity": failure.get("quantity"),
        "failure_where": failure.get("where"),
        "failure_detail": failure.get("detail"),
        "failure_criterion": failure.get("criterion"),
        "failure_value": failure.get("value"),
        "failure_bound": failure.get("bound"),
        "duration_simulated": summary.get("duration_simulated", 0.0),
        "max_abs_x_g_error": summary.get("max_abs_x_g_error"),
    }
    for signal, value in summary.get("settling_time", {}).items():
        row[f"settling_time_{signal}"] = value
    for name, value in summary.get("final", {}).items():
        row[f"final_{name}"] = value
    for joint, metrics in summary.get("joints", {}).items():
        for metric, value in metrics.items():
            row[f"{metric}_{joint}"] = value
    checks = summary.get("recovery_checks", {}) if not failure else {}
    for name in STANDING_COLUMNS:
        row[f"recovery_{name}"] = checks[name]["value"] if name in checks else None
    return row


def run_task(task: Task) -> Outcome:
    """Run one point: ``uneven.run(load_scenario(scenario, overrides), raise_on_failure=False)``.

    The scenario comes from the worker's base scenario plus the point's own
    overrides (:func:`uneven.studies.sweep.batch.point_scenario`): the same scenario,
    without reading the file again.

    A run that stops (a fall, divergence, singular coupling, joint limit) or whose
    initial posture cannot be solved is a ``failed`` row with its reason; it
    does not raise. Any other error (a bug) propagates and stops the sweep.
    """
    from uneven.studies.run import run
    from uneven.studies.sweep.batch import point_scenario

    start = time.perf_counter()
    try:
        result = run(point_scenario(task), raise_on_failure=False)
        failure = result.error.as_dict() if result.error is not None else None
        spatial = result.scenario.resolved.get("model") == "spatial"
        metrics = (flatten_spatial if spatial else flatten)(result.summary, failure)
    except PostureError as exc:
        metrics = flatten(
            {},
            {
                "reason": "posture",
                "time": 0.0,
                "quantity": "initial posture",
                "where": "initial.solve",
                "detail": str(exc),
            },
        )
    except SimulationError as exc:  # raised while building, before the loop
        metrics = flatten({}, exc.as_dict())
    except UnevenError as exc:
        metrics = flatten(
            {}, {"reason": "error", "time": 0.0, "quantity": type(exc).__name__, "where": "", "detail": str(exc)}
        )
    wall = time.perf_counter() - start
    row = {"run_index": task.index, **task.values, **metrics}
    return Outcome(row, os.getpid(), wall, _rss(), resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024)


def _rss() -> int | None:
    try:
        with open("/proc/self/statm", encoding="ascii") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError):
        return None
