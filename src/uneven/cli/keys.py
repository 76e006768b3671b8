"""``uneven keys``: every scenario key with its unit and default (the key registry).

The built-in controllers and the installed entry points of group
``uneven.controllers`` are always listed; a controller file or module
(``PATH.py:NAME``, ``MODULE:NAME``) is listed with ``--controller SPEC``, which
prints only the named controllers' keys.
"""

from __future__ import annotations

import argparse
from typing import Any

CONTROLLER_HELP = (
    "print only the keys of this controller: a built-in type, an entry point, PATH.py:NAME (relative to the "
    "current directory) or MODULE:NAME; repeatable"
)


def cmd_keys(args: argparse.Namespace) -> int:
    """Print every scenario key with its unit and default (or only the named controllers' keys)."""
    from uneven.controllers.registry import CONTROLLER_TYPES, controller_type, registered
    from uneven.core.errors import InputError
    from uneven.core.fields import FieldProblem
    from uneven.scenarios.keys import SCHEMA

    if args.controller:
        for spec in args.controller:
            try:
                t = controller_type(spec)
            except FieldProblem as exc:
                raise InputError("uneven keys", "--controller", spec, exc.expected) from None
            _section(f"controller (type = {t.name!r})", t.keys, t.summary)
        return 0
    plugins: dict[str, Any] = {}
    for name in registered():
        if name not in CONTROLLER_TYPES:  # an installed entry point
            try:
                plugins[name] = controller_type(name)
            except FieldProblem as exc:
                plugins[name] = exc.expected
    last_controller = max(i for i, s in enumerate(SCHEMA) if s.startswith("controller ("))
    for i, (section, fields) in enumerate(SCHEMA.items()):
        _section(section or "top level", fields)
        if i == last_controller:
            for name, t in plugins.items():
                if isinstance(t, str):
                    print(f"[controller (type = {name!r})] (entry point) cannot be loaded: it should be {t}")
                else:
                    _section(f"controller (type = {name!r})", t.keys, f"entry point: {t.summary}")
    print("[initial.solve] (optional)")
    print("  free               joint names whose initial angles are solved")
    print("  com_x              CoM x position to meet [m]")
    print("  link_angles_deg    table: link name -> absolute angle from +x to meet [deg]")
    return 0


def _section(title: str, fields: Any, summary: str | None = None) -> None:
    from uneven.core.fields import REQUIRED

    print(f"[{title}]" + (f" {summary}" if summary else ""))
    for key, f in fields.items():
        if f.default is REQUIRED:
            default = " (required)"
        elif f.default is None:
            default = ""  # the doc says where the default comes from
        else:
            default = f" (default {f.default!r})"
        print(f"  {key:18s} {f.doc}{default}")


def register(sub: Any) -> None:
    """Add ``uneven keys`` to the command's subparsers."""
    p = sub.add_parser(
        "keys",
        help="show every scenario key, its unit and default",
        description="Every scenario key with its unit and default: the built-in controllers' and those of the "
        "installed entry points (group uneven.controllers); a controller of your own with --controller SPEC.",
    )
    p.add_argument("--controller", action="append", metavar="SPEC", help=CONTROLLER_HELP)
    p.set_defaults(func=cmd_keys)
