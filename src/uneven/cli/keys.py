"""``uneven keys``: every scenario key with its unit and default (the key registry)."""

from __future__ import annotations

import argparse
from typing import Any


def cmd_keys(args: argparse.Namespace) -> int:
    """Print every scenario key with its unit and default."""
    from uneven.core.fields import REQUIRED
    from uneven.scenarios.keys import SCHEMA

    for section, fields in SCHEMA.items():
        print(f"[{section or 'top level'}]")
        for key, f in fields.items():
            if f.default is REQUIRED:
                default = " (required)"
            elif f.default is None:
                default = ""  # the doc says where the default comes from
            else:
                default = f" (default {f.default!r})"
            print(f"  {key:18s} {f.doc}{default}")
    print("[initial.solve] (optional)")
    print("  free               joint names whose initial angles are solved")
    print("  com_x              CoM x position to meet [m]")
    print("  link_angles_deg    table: link name -> absolute angle from +x to meet [deg]")
    return 0


def register(sub: Any) -> None:
    """Add ``uneven keys`` to the command's subparsers."""
    p = sub.add_parser("keys", help="show every scenario key, its unit and default")
    p.set_defaults(func=cmd_keys)
