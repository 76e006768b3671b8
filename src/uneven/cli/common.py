"""What every subcommand shares: exit codes, the output rule, the parser class, progress bars, shared options."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import Any, NoReturn

UNITS_HELP = """\
units: SI throughout (m, s, kg, N m, rad) in files written and in the Python API;
scenario keys ending in _deg are degrees, _deg_s degrees per second.
"""


#: exit codes of every subcommand
EXIT_CODES = """\
exit codes: 0 done; 1 a simulation stopped before the end (fell, diverged, ...;
run: its rows up to the stop are written and run.json says when, where and why;
validate: both versions written, the verdict says which stopped, when and why;
reproduce: a claim of the paper does not hold); 2 bad input or a refused output
path (file, key, value, name; --out holding other files); 3 the file system
refused (parent is a file, read-only, disk full: the path and the reason are
printed; nothing partial is left); 130 Ctrl-C, 143 SIGTERM (nothing partial is
left; a sweep keeps its finished rows and --resume completes it).
"""


OUTPUT_RULE = (
    "uneven never deletes or overwrites a file it did not write: DIR must be new or empty, or hold an "
    "earlier uneven output and --overwrite be given (files not listed in DIR/uneven-manifest.json are never replaced)"
)


def progress_bar(total_label: str, quiet: bool) -> tuple[Callable[[int, int], None] | None, Callable[[], None]]:
    """Progress over the control periods of a run on stderr (see :mod:`uneven.core.progress`), and its closer."""
    if quiet:
        return None, lambda: None
    from uneven.core.progress import progress

    bar: dict[str, Any] = {}

    def update(k: int, n: int) -> None:
        if "bar" not in bar:
            bar["bar"] = progress(total_label, n + 1, "period")
        bar["bar"].update(1)

    def close() -> None:
        if "bar" in bar:
            bar["bar"].close()

    return update, close


def package_version() -> str:
    """The package version, e.g. ``0.1.0`` (:data:`uneven.core.version.VERSION`, the same as ``pyproject.toml``'s)."""
    from uneven.core.version import VERSION

    return VERSION


class Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one ``uneven: error:`` line (exit code 2), like every input error."""

    def error(self, message: str) -> NoReturn:
        """Print the problem and where to read the usage on one line, and exit with code 2."""
        sub = self.prog.removeprefix("uneven").strip()
        where = f"{sub}: " if sub else ""
        self.exit(2, f"uneven: error: {one_line(where + message)} (see `{self.prog} --help`)\n")


def add_output_options(p: argparse.ArgumentParser, what: str = "an earlier uneven output in DIR") -> None:
    """``--overwrite`` and ``--quiet``, shared by the subcommands that write outputs."""
    p.add_argument(
        "--overwrite",
        action="store_true",
        help=f"replace {what} (refused if it holds any file no uneven command wrote)",
    )
    p.add_argument(
        "--quiet", action="store_true", help="no progress (a bar on a terminal, else a line every 10 s or 10%%)"
    )


def one_line(text: str) -> str:
    """``text`` with every control character (a newline in a ``--set`` value, say) escaped, so it is one line.

    The one rule for terminal lines: :func:`uneven.core.textsafe.one_line`.
    """
    from uneven.core.textsafe import one_line as escaped

    return escaped(text)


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
