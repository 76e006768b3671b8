"""``uneven run``: one scenario, its outputs and a one-screen summary."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from uneven.cli.common import (
    EXIT_CODES,
    OUTPUT_RULE,
    UNITS_HELP,
    add_engine_option,
    add_output_options,
    engine_overrides,
    progress_bar,
)


def format_summary(result: Any, out: Path | None) -> str:
    """One screen on a finished run."""
    from uneven.scenarios.schema import Scenario

    sc: Scenario = result.scenario
    r, s = sc.resolved, result.summary
    traj = result.trajectory
    lines = [
        f"scenario {sc.name}: robot {sc.robot.name} ({sc.robot.n_joints} joints), support {r['support']['type']}, "
        f"controller {r['controller']['type']}, plant {r['plant']}",
        f"simulated {s['duration_simulated']:.3f} s: {len(traj.t)} samples every {sc.control_period:g} s, "
        f"{r['substeps']} RK4 substeps, {r['engine']} engine, {result.wall_time:.3f} s wall",
    ]
    fin = s["final"]
    parts = [f"x_g - x_gd = {fin['x_g_error']:+.3e} m"] if "x_g_error" in fin else []
    if "phi_error" in fin:
        parts.append(f"phi - phi_d = {math.degrees(fin['phi_error']):+.3e} deg")
    if "phi_change" in fin:
        parts.append(f"phi change = {math.degrees(fin['phi_change']):+.6f} deg")
    if "knee_error" in fin:
        parts.append(f"knee = {math.degrees(fin['knee_error']):+.3e} deg")
    if "max_abs_joint_velocity" in fin:
        parts.append(f"max |dtheta| = {fin['max_abs_joint_velocity']:.2e} rad/s")
    lines.append("final: " + (", ".join(parts) or "no sample"))
    settle = ", ".join(f"{k} {'never' if v is None else f'{v:.3f} s'}" for k, v in s["settling_time"].items())
    lines.append(f"settling time: {settle}")
    for event in traj.events:
        extra = ""
        if "impulse" in event.info:
            extra = " impulse " + ", ".join(f"{k} {v:.4g}" for k, v in event.info["impulse"].items()) + " N s"
        lines.append(
            f"event: {event.name} at t = {event.time:.9f} s ({event.mode_before} -> {event.mode_after}){extra}"
        )
    header = ("peak |tau| [N m]", "steady tau [N m]", f"change last {r['recovery']['window']:g} s", "saturated [s]")
    lines.append(f"{'joint':10s} {header[0]:>17s} {header[1]:>17s} {header[2]:>18s} {header[3]:>14s}")
    for name, j in s.get("joints", {}).items():
        lines.append(
            f"{name:10s} {_num(j['peak_abs_tau'])} {_num(j['steady_torque'])} {j['torque_change_last']:18.2e} "
            f"{j['saturation_time']:14.3f}"
        )
    if s.get("failure"):
        f = s["failure"]
        lines.append(f"stopped: {f['reason']} at t = {f['time']:.6f} s: {f['quantity']} at {f['where']}: {f['detail']}")
    lines.append(f"recovered: {'yes' if s['recovered'] else 'no'}")
    if out is not None:
        lines.append(f"wrote {out}/: timeseries.csv, run.json, figure.png, snapshots.png, animation.html")
    return "\n".join(lines)


def _num(x: float) -> str:
    """A torque in a 17-character column: fixed point, or exponent form when too large for it."""
    return f"{x:17.4f}" if abs(x) < 1e9 else f"{x:17.4e}"


def cmd_run(args: argparse.Namespace) -> int:
    """Run a scenario and write its outputs."""
    from uneven.reports import outdir, outputs
    from uneven.scenarios.load import load_scenario
    from uneven.studies.run import run

    overrides = list(args.set or [])
    if args.plant:
        overrides.append(f"plant={args.plant}")
    overrides += engine_overrides(args)
    scenario = load_scenario(args.scenario, overrides)
    out = Path(args.out)
    outdir.check_target(out, args.overwrite)  # refuse before simulating, not after
    progress, close = progress_bar(scenario.name, args.quiet)
    try:
        result = run(scenario, progress=progress, raise_on_failure=False)
    finally:
        close()
    if result.error is not None and len(result.trajectory.t) == 0:
        raise result.error  # stopped at the first sample: nothing to write
    # a run that stopped is written too: its rows up to the stop, and why
    if scenario.resolved.get("model") == "spatial":
        from uneven.reports import spatial_outputs

        spatial_outputs.write_run(result, out, overwrite=args.overwrite)
        print(spatial_outputs.format_summary(result, out))
    else:
        outputs.write_run(result, out, overwrite=args.overwrite)
        print(format_summary(result, out))
    if result.error is not None:
        print(f"uneven: simulation stopped ({result.error.reason}): {result.error}", file=sys.stderr)
        return 1
    return 0


def register(sub: Any) -> None:
    """Add ``uneven run`` to the command's subparsers."""
    p = sub.add_parser(
        "run",
        help="run a scenario and write timeseries.csv, run.json, figure.png, snapshots.png, animation.html",
        description="Run a scenario (built-in name or path to a TOML file) and write its outputs into DIR. "
        "DIR is replaced only when everything was written; on any failure it is left as it was. " + OUTPUT_RULE + ".",
        epilog=UNITS_HELP
        + EXIT_CODES
        + "timeseries.csv: t [s], x_g [m], dx_g [m/s], phi [rad], dphi [rad/s], theta1..N [rad], "
        "dtheta1..N [rad/s], tau1..N [N m], mode, tau_cmd1..N [N m]; with sensor noise, delay or model error "
        "also meas_err_* (what the controller used minus the truth, units in run.json)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("scenario", help="built-in scenario name (see `uneven list`) or path to a scenario TOML file")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="override a scenario key, e.g. --set controller.kpx=1000 --set initial.phi_deg=91 (see `uneven keys`)",
    )
    p.add_argument(
        "--plant", choices=["pinocchio", "mujoco"], help="engine that integrates the robot (same as --set plant=...)"
    )
    add_engine_option(p)
    add_output_options(p)
    p.set_defaults(func=cmd_run)
