"""Files a spatial run writes: ``timeseries.csv`` (named columns with units), ``run.json``, ``figure.png``.

Written atomically into DIR by the output rule of :mod:`uneven.reports.outdir`, as a planar run's.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from uneven.reports.outdir import atomic_directory
from uneven.reports.outputs import event_dict, versions, write_json

SIDES = ("left", "right")
#: the balance indicators' columns (:mod:`uneven.simulation.spatial.indicators`): (name, unit, meaning)
TOP = "support's top frame, on its plane"
INDICATOR_COLUMNS = (
    [(f"cop_top_{a}", "m", f"centre of pressure of the whole contact {a}, {TOP}") for a in "xy"]
    + [(f"zmp_top_{a}", "m", f"zero-moment point {a} of the gravito-inertial wrench, {TOP}") for a in "xy"]
    + [(f"capture_point_top_{a}", "m", f"capture point x + xdot/omega, omega = sqrt(g/z_c), {a}, {TOP}") for a in "xy"]
    + [("capture_margin", "m", "signed distance of the capture point to the support polygon (positive inside)")]
    + [
        (f"{side}_{name}", unit, f"{side} foot: {meaning} (NaN: not in contact)")
        for side in SIDES
        for name, unit, meaning in (
            ("friction_margin", "N", "mu f_z - |f_t|, margin to the friction cone"),
            ("cop_margin", "m", "signed distance of its CoP to its contact area (sole or toe line), positive inside"),
            ("wrench_cone_margin", "N", "normal force beyond the least that keeps its wrench in its wrench cone"),
        )
    ]
    + [(f"ang_mom_{a}", "kg m^2/s", f"centroidal angular momentum {a} of the robot, world axes") for a in "xyz"]
    + [(f"ang_mom_norm_{a}", "1/s", f"centroidal angular momentum {a} / (m l^2), l the leg length") for a in "xyz"]
    + [(f"base_orient_err_{a}", "rad", f"base orientation error (rotation vector) {a}, reference axes") for a in "xyz"]
)


def columns(result: Any) -> list[tuple[str, str, str]]:
    """``timeseries.csv`` columns: (name, unit, meaning)."""
    scene = result.setup.scene
    ns = scene.nq_stage
    stage = scene.coordinate_names[:ns]
    unit_q = ["m" if scene.stage.joints[i].kind == "prismatic" else "rad" for i in range(ns)]
    cols = [("t", "s", "time at the start of the control period")]
    cols += [(name, u, f"stage coordinate {name}") for name, u in zip(stage, unit_q, strict=True)]
    cols += [(f"d{name}", f"{u}/s", f"rate of {name}") for name, u in zip(stage, unit_q, strict=True)]
    cols += [(f"base_{a}", "m", f"base position {a} in the world") for a in "xyz"]
    cols += [(f"base_q{a}", "-", f"base orientation quaternion {a}") for a in "xyzw"]
    cols += [(f"base_v{a}", "m/s", f"base linear velocity {a}, base frame") for a in "xyz"]
    cols += [(f"base_w{a}", "rad/s", f"base angular velocity {a}, base frame") for a in "xyz"]
    joints = scene.joint_names
    cols += [(j, "rad", f"angle of {j}") for j in joints]
    cols += [(f"d{j}", "rad/s", f"velocity of {j}") for j in joints]
    cols += [(f"tau_{j}", "N m", f"torque of {j} applied over the period") for j in joints]
    cols += [(f"com_{a}", "m", f"robot CoM {a} in the world") for a in "xyz"]
    cols += [(f"com_top_{a}", "m", f"robot CoM {a} in the support's top frame (relative to the axis)") for a in "xyz"]
    for side in SIDES:
        cols += [(f"{side}_f{a}", "N", f"{side} foot contact force {a}, sole frame") for a in "xyz"]
        cols += [
            (f"{side}_m{a}", "N m", f"{side} foot contact moment {a} at the sole origin, sole frame") for a in "xyz"
        ]
        cols += [(f"{side}_cop_{a}", "m", f"{side} foot centre of pressure {a}, sole frame") for a in "xy"]
    cols += INDICATOR_COLUMNS
    for name in result.trajectory.drift_position:
        cols += [
            (f"drift_pos_{name}", "m|rad", f"largest position error of the {name} constraint rows (logged state)"),
            (f"drift_vel_{name}", "m/s|rad/s", f"largest velocity error of the {name} constraint rows (logged state)"),
            (
                f"step_drift_pos_{name}",
                "m|rad",
                f"largest position error of the {name} rows before the projection "
                "at the end of the period that ends at this row",
            ),
            (
                f"step_drift_vel_{name}",
                "m/s|rad/s",
                f"largest velocity error of the {name} rows before that projection",
            ),
        ]
    cols.append(("mode", "-", "contact mode during the row"))
    return cols


def values(result: Any) -> np.ndarray:
    """The numeric columns of :func:`columns` (all but ``mode``), one row per sample."""
    tr, scene = result.trajectory, result.setup.scene
    ns, b = scene.nq_stage, scene.base_q
    n = result.setup.model.n_joints
    parts = [tr.t[:, None], tr.q[:, :ns], tr.v[:, :ns], tr.q[:, b : b + 7], tr.v[:, ns : ns + 6]]
    parts += [tr.q[:, b + 7 :], tr.v[:, ns + 6 :], tr.tau.reshape(-1, n), tr.com, tr.com_in_top]
    for i in range(2):
        parts += [tr.force[:, i], tr.moment[:, i], tr.cop[:, i]]
    ind = result.indicators
    parts += [ind.cop, ind.zmp, ind.capture_point, ind.capture_margin[:, None]]
    parts += [m[:, i, None] for i in range(2) for m in (ind.friction_margin, ind.cop_margin, ind.wrench_cone_margin)]
    parts += [ind.angular_momentum, ind.normalised_angular_momentum, ind.base_orientation_error]
    for name in tr.drift_position:
        parts += [
            tr.drift_position[name][:, None],
            tr.drift_velocity[name][:, None],
            tr.step_drift_position[name][:, None],
            tr.step_drift_velocity[name][:, None],
        ]
    return np.column_stack(parts)


def write_timeseries(path: Path, result: Any) -> None:
    """One row per control period; floats with 17 significant digits."""
    names = [c[0] for c in columns(result)]
    data = values(result)
    with open(path, "w", encoding="utf-8") as f:
        f.write(",".join(names) + "\n")
        for row, mode in zip(data, result.trajectory.mode, strict=True):
            f.write(",".join(repr(float(x)) for x in row) + f",{mode}\n")


def run_record(result: Any) -> dict[str, Any]:
    """The content of ``run.json``."""
    sc, setup = result.scenario, result.setup
    robot = sc.robot
    return {
        "scenario": sc.resolved,
        "scenario_source": sc.source,
        "overrides": list(sc.overrides),
        "model": "spatial",
        "robot": {
            "name": robot.name,
            "urdf": str(robot.files.urdf),
            "mass": robot.mass,
            "locked": dict(robot.locked),
            "soles": {
                s.side: {"frame": s.frame, "rectangle": list(s.rectangle), "origin": s.origin} for s in robot.feet
            },
            "units": {"mass": "kg", "locked": "rad or m", "rectangle": "m (x_min, x_max, y_min, y_max, sole frame)"},
        },
        "scene": {
            "nq": setup.scene.model.nq,
            "nv": setup.scene.model.nv,
            "coordinates": list(setup.scene.coordinate_names),
            "stage": [{"name": j.name, "kind": j.kind, "axis": list(j.axis)} for j in setup.scene.stage.joints],
        },
        "initial": {
            "q": setup.q0.tolist(),
            "v": setup.v0.tolist(),
            "posture_residuals": setup.posture_residuals,
            "mode": setup.mode0.name,
        },
        "controller": result.build.controller_record,
        "columns": {name: {"unit": unit, "meaning": meaning} for name, unit, meaning in columns(result)},
        "versions": versions(),
        "engine": "python",
        "simulate_wall_s": result.wall_time,
        "summary": result.summary,
        "events": [event_dict(e) for e in result.trajectory.events],
    }


def figure(result: Any, path: Path) -> None:
    """Board angle(s), CoM relative to the axis, each foot's normal force and CoP within its sole, joint torques."""
    from matplotlib.figure import Figure

    tr, scene = result.trajectory, result.setup.scene
    ns = scene.nq_stage
    fig = Figure(figsize=(11, 8.5), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True)
    ax = axes[0, 0]
    rotational = [i for i in range(ns) if scene.stage.joints[i].kind == "revolute"]
    for i in rotational:
        ax.plot(tr.t, np.degrees(tr.q[:, i]), label=scene.coordinate_names[i])
    if not rotational:  # the fixed ground: each sole's pitch (heel raised: positive)
        import pinocchio as pin

        data = scene.model.createData()
        pitch = []
        for q in tr.q:
            pin.framesForwardKinematics(scene.model, data, q)
            pitch.append(
                [math.atan2(data.oMf[f].rotation[0, 2], data.oMf[f].rotation[2, 2]) for f in scene.sole_frames]
            )
        for i, side in enumerate(SIDES):
            ax.plot(tr.t, np.degrees(np.array(pitch)[:, i]), label=f"{side} sole pitch (heel up +)")
        rotational = [None]
    ax.set_ylabel("support angle / sole pitch [deg]")
    ax.set_title("(a) board or deck angle; on the ground, each sole's pitch")
    if rotational:
        ax.legend(fontsize=8)
    ax = axes[0, 1]
    for k, a in enumerate("xyz"):
        ax.plot(
            tr.t,
            tr.com_in_top[:, k] - (tr.com_in_top[0, k] if a == "z" else 0.0),
            label=f"CoM {a}" + (" - z(0)" if a == "z" else ""),
        )
    ax.set_ylabel("CoM in the support's top frame [m]")
    ax.set_title("(b) CoM relative to the axis")
    ax.legend(fontsize=8)
    ax = axes[1, 0]
    twin = ax.twinx()
    for i, side in enumerate(SIDES):
        ax.plot(tr.t, tr.force[:, i, 2], label=f"{side} f_z")
        sole = scene.robot.feet[i]
        x0, x1, y0, y1 = sole.rectangle
        cx = (tr.cop[:, i, 0] - 0.5 * (x0 + x1)) / (0.5 * (x1 - x0))
        cy = (tr.cop[:, i, 1] - 0.5 * (y0 + y1)) / (0.5 * (y1 - y0))
        twin.plot(tr.t, cx, ls="--", lw=0.9, label=f"{side} CoP x")
        twin.plot(tr.t, cy, ls=":", lw=0.9, label=f"{side} CoP y")
    twin.axhline(1.0, color="k", lw=0.5)
    twin.axhline(-1.0, color="k", lw=0.5)
    twin.set_ylabel("CoP within the sole [-1 edge .. 1 edge]")
    ax.set_ylabel("normal force [N]")
    ax.set_title("(c) each foot's normal force (solid) and CoP within its sole (dashed)")
    ax.legend(fontsize=8, loc="lower left")
    twin.legend(fontsize=7, loc="lower right")
    ax = axes[1, 1]
    for k, name in enumerate(scene.joint_names):
        ax.plot(tr.t, tr.tau[:, k], lw=0.8, label=name)
    ax.set_ylabel("joint torque [N m]")
    ax.set_title("(d) joint torques")
    ax.legend(fontsize=6, ncol=2, loc="best")
    for a in axes[1]:
        a.set_xlabel("t [s]")
    for a in axes.flat:
        for e in tr.events:
            a.axvline(e.time, color="k", ls="--", lw=0.6)
    failure = result.summary.get("failure")
    title = f"{result.scenario.name}: {result.scenario.robot.name} on {result.scenario.resolved['support']['type']}"
    if failure:
        where = f"{failure['where']}, {failure['quantity']}"
        title += f" — stopped: {failure['reason']} at t = {failure['time']:.3f} s ({where})"
    fig.suptitle(title, fontsize=10)
    fig.savefig(path, dpi=110)


def write_run(result: Any, out: Path, overwrite: bool = False) -> None:
    """Write ``timeseries.csv``, ``run.json``, ``figure.png`` and ``viewer3d.html`` into ``out`` atomically."""
    from uneven.reports.viewer3d import write_viewer3d
    from uneven.reports.viewer3d.spatial import spatial_scene, spatial_title

    with atomic_directory(out, overwrite=overwrite, command="run") as tmp:
        write_timeseries(tmp / "timeseries.csv", result)
        write_json(tmp / "run.json", run_record(result))
        figure(result, tmp / "figure.png")
        write_viewer3d(spatial_scene(result), tmp / "viewer3d.html", spatial_title(result))


def format_summary(result: Any, out: Path | None) -> str:
    """One screen on a finished spatial run."""
    sc, s, tr = result.scenario, result.summary, result.trajectory
    r = sc.resolved
    lines = [
        f"scenario {sc.name}: robot {sc.robot.name} ({result.setup.model.n_joints} joints, {sc.robot.mass:.3f} kg), "
        f"support {r['support']['type']}, controller {r['controller']['type']}, model spatial",
        f"simulated {s['duration_simulated']:.3f} s: {len(tr.t)} samples every {r['control_period']:g} s, "
        f"{r['substeps']} RK4 substeps, python engine, {result.wall_time:.3f} s wall",
    ]
    if "final" in s:
        stage = ", ".join(
            f"{k} = {math.degrees(v) if 'tilt' in k or k.startswith('deck_r') or k.startswith('deck_p') else v:+.4g}"
            + (" deg" if ("tilt" in k or k in ("deck_roll", "deck_pitch")) else " m")
            for k, v in s["final"]["stage"].items()
        )
        lines.append(
            f"final: {stage or 'fixed ground'}; CoM in top frame {np.round(s['final']['com_in_top'], 5).tolist()} m; "
            f"max |dq| = {s['final']['max_abs_joint_velocity']:.2e} rad/s"
        )
        for name, d in s["max_drift"].items():
            lines.append(
                f"drift {name}: position {d['position']:.2e} "
                f"(before projection {d['position_before_projection']:.2e}), "
                f"velocity {d['velocity']:.2e} (before {d['velocity_before_projection']:.2e}) [m or rad, /s]"
            )
    ind = s.get("indicators")
    if ind and ind.get("min_capture_margin"):
        margin = ind["min_capture_margin"]["value"]
        am = ind["max_normalised_angular_momentum"]["value"]
        err = ind["max_base_orientation_error"]["value"]
        lines.append(
            f"indicators: capture point at least {margin:+.4f} m inside the support polygon (negative: outside), "
            f"normalised angular momentum at most {am:.2e} /s, base orientation error at most {err:.2e} rad"
        )
    for e in tr.events:
        lines.append(f"event: {e.name} at t = {e.time:.9f} s ({e.mode_before} -> {e.mode_after})")
    if s.get("failure"):
        f = s["failure"]
        lines.append(f"stopped: {f['reason']} at t = {f['time']:.6f} s: {f['quantity']} at {f['where']}: {f['detail']}")
    lines.append(f"status: {s['status']}")
    if out is not None:
        lines.append(f"wrote {out}/: timeseries.csv, run.json, figure.png, viewer3d.html")
    return "\n".join(lines)
