"""``uneven import-urdf`` and ``uneven real-robots``: URDF humanoids (see :mod:`uneven.model.urdf`).

``import-urdf`` writes a URDF's planar chain as a robot file; ``real-robots``
runs the built-in real-robot scenarios (:data:`REAL_ROBOT_SCENARIOS`) and
prints one summary line each. :func:`register` adds both to ``uneven``'s parser.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from uneven.core.errors import InputError


def parse_locks(items: list[str] | None) -> dict[str, float]:
    """``JOINT=RAD`` options to a mapping [rad, or m for a prismatic joint]."""
    out: dict[str, float] = {}
    for item in items or []:
        name, sep, raw = item.partition("=")
        try:
            value = float(raw)
        except ValueError:
            value = math.nan
        if not sep or not name.strip() or not math.isfinite(value):
            raise InputError(f"--lock {item}", "--lock", item, "JOINT=VALUE with a finite VALUE [rad]")
        out[name.strip()] = value
    return out


def cmd_import_urdf(args: argparse.Namespace) -> int:
    """Reduce a URDF to a planar chain and write it as a robot TOML."""
    from uneven.core import config as cfg
    from uneven.core.textsafe import one_line
    from uneven.model.urdf import AXIS_TOL, check_robot_target, reduce_urdf, resolve_urdf, robot_toml, write_robot_file

    joints = [j.strip() for j in args.joints.split(",") if j.strip()]
    cfg.text("--name", "--name", args.name)
    out = Path(args.out)
    check_robot_target(out, overwrite=args.overwrite)  # every refusal before the work
    path = resolve_urdf(args.urdf)
    axis_tol = AXIS_TOL if args.axis_tol is None else args.axis_tol
    if not (math.isfinite(axis_tol) and axis_tol >= 0.0):
        raise InputError("--axis-tol", "--axis-tol", axis_tol, "a finite angle >= 0 [rad]")
    red = reduce_urdf(path, args.contact, joints, args.name, parse_locks(args.lock), axis_tol=axis_tol)
    write_robot_file(robot_toml(red, args.urdf), out, overwrite=args.overwrite)
    r = red.robot
    print(
        f"wrote {out}: robot {one_line(r.name)}, {r.n_joints} joints ({', '.join(joints)}) on {args.contact}, "
        f"{r.total_mass:.6g} kg, foot flat at phi = {math.degrees(r.foot_flat_phi):.6g} deg"
    )
    worst = max(red.misalignment, default=0.0)
    print(
        f"every kept joint turns about the sagittal normal (y of {args.contact}; largest misalignment "
        f"{worst:.3g} rad, accepted up to {red.axis_tol:g} rad): the chain is exact for planar motion with the other "
        f"{len(red.locked)} joints held{'' if worst == 0.0 else ', up to terms of the order of the misalignment'}"
    )
    for link, members in zip(r.links, red.lumped, strict=True):
        print(f"  {link.name:24s} {link.mass:10.5f} kg  lumps {len(members)} bodies")
    return 0


#: built-in scenarios whose robot is a URDF from example-robot-data
REAL_ROBOT_SCENARIOS = ("talos-rotating-surface", "romeo-rotating-surface")


def real_robot_row(result: Any) -> dict[str, Any]:
    """One scenario's outcome: robot, mass [kg], recovered, final errors [m, deg], peak torque / limit [-]."""
    sc, s = result.scenario, result.summary
    robot = sc.robot
    ratios = [
        j["peak_abs_tau"] / joint.torque_limit
        for j, joint in zip(s["joints"].values(), robot.joints, strict=True)
        if joint.torque_limit is not None
    ]
    return {
        "scenario": sc.name,
        "robot": robot.name,
        "mass_kg": robot.total_mass,
        "recovered": bool(s["recovered"]),
        "final_x_g_error_m": s["final"]["x_g_error"],
        "final_phi_error_deg": math.degrees(s["final"]["phi_error"]),
        "final_max_joint_speed_rad_s": s["final"]["max_abs_joint_velocity"],
        "max_peak_torque_over_limit": max(ratios) if ratios else None,
        "settling_time_s": s["settling_time"],
        "failure": s["failure"],
    }


def cmd_real_robots(args: argparse.Namespace) -> int:
    """Run the real-robot scenarios into DIR/<scenario>/; print a summary; write DIR/summary.json."""
    from uneven.cli.common import progress_bar
    from uneven.cli.run import format_summary
    from uneven.reports import outputs
    from uneven.studies.run import run

    out = Path(args.out)
    rows = []
    with outputs.atomic_directory(out) as tmp:
        for name in REAL_ROBOT_SCENARIOS:
            progress, close = progress_bar(name, args.quiet)
            try:
                result = run(name, progress=progress, raise_on_failure=False)  # a failed run is a row
            finally:
                close()
            outputs.write_run(result, tmp / name)
            print(format_summary(result, out / name))
            print()
            rows.append(real_robot_row(result))
        outputs.write_json(tmp / "summary.json", {"scenarios": rows})
    print(
        f"{'scenario':24s} {'robot':16s} {'mass [kg]':>9s} {'x_g err [m]':>12s} {'phi err [deg]':>13s} "
        f"{'peak/limit':>10s}  recovered"
    )
    for r in rows:
        ratio = "-" if r["max_peak_torque_over_limit"] is None else f"{r['max_peak_torque_over_limit']:.3f}"
        print(
            f"{r['scenario']:24s} {r['robot']:16s} {r['mass_kg']:9.3f} {r['final_x_g_error_m']:+12.2e} "
            f"{r['final_phi_error_deg']:+13.2e} {ratio:>10s}  {'yes' if r['recovered'] else 'no'}"
        )
    held = sum(r["recovered"] for r in rows)
    print(f"\n{held} of {len(rows)} real-robot scenarios recovered; details in {out}/summary.json")
    return 0 if held == len(rows) else 1


def register(sub: Any) -> None:
    """Add ``import-urdf`` and ``real-robots`` to the subcommand parser ``sub``."""
    from uneven.cli.common import EXIT_CODES

    p = sub.add_parser(
        "import-urdf",
        help="reduce a URDF humanoid to an exact planar chain on one contact point; write a robot TOML",
        description="Load URDF with Pinocchio, keep joints J1..JN (foot upward) of a chain standing on the "
        "origin of FRAME, lock every other joint at zero (or --lock) and lump every body into the chain link "
        "it is attached to. Kept joints must turn about FRAME's y axis (normal to the sagittal x-z plane); "
        "then the chain is exact for planar motion. The robot file is written atomically and never replaces "
        "a file that uneven did not write.",
        epilog="units: lengths [m], masses [kg], inertias [kg m^2], --lock values [rad] (or [m] for a prismatic "
        "joint); the file's angles are in degrees (keys ending in _deg).\n" + EXIT_CODES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("urdf", metavar="URDF", help="URDF file, or example-robot-data:NAME (e.g. example-robot-data:talos)")
    p.add_argument("--contact", required=True, metavar="FRAME", help="link or frame whose origin is the contact point")
    p.add_argument(
        "--joints", required=True, metavar="J1,...,JN", help="kept joints, comma-separated, from the foot upward"
    )
    p.add_argument("--name", required=True, help="the robot's name")
    p.add_argument("--out", required=True, metavar="ROBOT.toml", help="robot file to write (must not exist)")
    p.add_argument(
        "--lock", action="append", metavar="JOINT=RAD", help="lock JOINT at RAD [rad] instead of 0 (repeatable)"
    )
    p.add_argument("--overwrite", action="store_true", help="replace ROBOT.toml if uneven import-urdf wrote it earlier")
    p.add_argument(
        "--axis-tol",
        type=float,
        default=None,
        metavar="RAD",
        help="largest angle between a kept joint's axis and FRAME's y [rad] (default 1e-4: accepts "
        "the rounding of printed angles, e.g. iCub's rpy = 3.14159; the measured misalignment goes into the file)",
    )
    p.set_defaults(func=cmd_import_urdf)

    p = sub.add_parser(
        "real-robots",
        help="run the URDF robots' scenarios (Talos, Romeo on the rotating surface) and summarise them",
        description="Run " + ", ".join(REAL_ROBOT_SCENARIOS) + " into DIR/<scenario>/ (timeseries.csv, run.json, "
        "figure.png, snapshots.png) and print one line each; DIR/summary.json holds the same. Needs the robots "
        "extra (pip install 'uneven[robots]'). Exit 1 if one did not recover.",
        epilog=EXIT_CODES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_real_robots)
