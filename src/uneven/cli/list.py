"""``uneven list``: the built-in robots and scenarios."""

from __future__ import annotations

import argparse
from typing import Any

from uneven.core.errors import UnevenError


def cmd_list(args: argparse.Namespace) -> int:
    """Print the built-in robots and scenarios."""
    from uneven.model.robot import builtin_robots, load_robot
    from uneven.scenarios.files import builtin_scenarios
    from uneven.scenarios.load import load_scenario

    print("robots:")
    for name in builtin_robots():
        robot = load_robot(name)
        print(f"  {name:22s} {robot.description}")
    print("scenarios:")
    for name in builtin_scenarios():
        try:
            description = load_scenario(name).resolved["description"]
        except UnevenError as exc:  # e.g. a URDF robot without example-robot-data installed
            description = f"(unavailable here: {exc})"
        print(f"  {name:22s} {description}")
    return 0


def register(sub: Any) -> None:
    """Add ``uneven list`` to the command's subparsers."""
    p = sub.add_parser("list", help="show the built-in robots and scenarios")
    p.set_defaults(func=cmd_list)
