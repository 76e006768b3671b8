"""``uneven import-urdf``: a URDF humanoid to a planar robot file (see :mod:`uneven.urdf`).

:func:`register` adds the subcommand to ``uneven``'s parser.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from uneven.errors import InputError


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
    from uneven.urdf import reduce_urdf, resolve_urdf, robot_toml, write_robot_file

    joints = [j.strip() for j in args.joints.split(",") if j.strip()]
    path = resolve_urdf(args.urdf)
    red = reduce_urdf(path, args.contact, joints, args.name, parse_locks(args.lock))
    out = Path(args.out)
    write_robot_file(robot_toml(red, args.urdf), out, overwrite=args.overwrite)
    r = red.robot
    print(
        f"wrote {out}: robot {r.name}, {r.n_joints} joints ({', '.join(joints)}) on {args.contact}, "
        f"{r.total_mass:.6g} kg, foot flat at phi = {math.degrees(r.foot_flat_phi):.6g} deg"
    )
    print(
        f"every kept joint turns about the sagittal normal (y of {args.contact}): the chain is exact for planar "
        f"motion with the other {len(red.locked)} joints held"
    )
    for link, members in zip(r.links, red.lumped, strict=True):
        print(f"  {link.name:24s} {link.mass:10.5f} kg  lumps {len(members)} bodies")
    return 0


def register(sub: Any) -> None:
    """Add ``import-urdf`` to the subcommand parser ``sub``."""
    p = sub.add_parser(
        "import-urdf",
        help="reduce a URDF humanoid to an exact planar chain on one contact point; write a robot TOML",
        description="Load URDF with Pinocchio, keep joints J1..JN (foot upward) of a chain standing on the "
        "origin of FRAME, lock every other joint at zero (or --lock) and lump every body into the chain link "
        "it is attached to. Kept joints must turn about FRAME's y axis (normal to the sagittal x-z plane); "
        "then the chain is exact for planar motion. The robot file is written atomically and never replaces "
        "a file that uneven did not write.",
        epilog="units: lengths [m], masses [kg], inertias [kg m^2], --lock values [rad] (or [m] for a prismatic "
        "joint); the file's angles are in degrees (keys ending in _deg).",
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
    p.set_defaults(func=cmd_import_urdf)
