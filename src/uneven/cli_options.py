"""Command-line options shared by several subcommands."""

from __future__ import annotations

import argparse


def add_engine_option(p: argparse.ArgumentParser, what: str = "") -> None:
    """``--engine compiled|python`` (same as ``--set engine=...``)."""
    p.add_argument(
        "--engine",
        choices=["compiled", "python"],
        help=f"closed-loop engine{what}: compiled (C++) or python (reference); default compiled where it is "
        "built (same as --set engine=...)",
    )


def engine_overrides(args: argparse.Namespace) -> list[str]:
    """The ``--set`` form of ``--engine``, if given."""
    return [f"engine={args.engine}"] if getattr(args, "engine", None) else []
