"""The ``uneven`` command: the parser of every subcommand (one module each) and the entry point.

Exit codes: see :data:`~uneven.cli.common.EXIT_CODES` (also in ``uneven --help``).
Importing this module imports no numerical library: each subcommand imports
what it needs when it runs.
"""

from __future__ import annotations

import argparse
import signal
import sys

from uneven.cli import animate, bound, compare, keys, mujoco, reproduce, run, sweep, urdf
from uneven.cli import list as list_cmd
from uneven.cli.common import EXIT_CODES, UNITS_HELP, Parser, one_line, package_version
from uneven.core.errors import FileSystemError, SimulationError, UnevenError
from uneven.core.interrupts import signal_number, sigterm_as_interrupt

#: the subcommands, in the order ``uneven --help`` lists them
SUBCOMMANDS = (list_cmd, keys, run, reproduce, mujoco, sweep, compare, animate, urdf, bound)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand."""
    parser = Parser(
        prog="uneven",
        description="Humanoid balance on uneven ground: simulate, control (inertial coupling), compare, map.",
        epilog=UNITS_HELP + EXIT_CODES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"uneven {package_version()}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in SUBCOMMANDS:
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``uneven`` command; returns the exit code (:data:`EXIT_CODES`)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with sigterm_as_interrupt():
            return int(args.func(args) or 0)
    except SimulationError as exc:
        print(f"uneven: simulation stopped: {exc}", file=sys.stderr)
        print(
            f"  reason: {exc.reason}\n  time: {exc.time:.6f} s\n  quantity: {exc.quantity}\n"
            f"  where: {exc.where}\n  detail: {exc.detail}",
            file=sys.stderr,
        )
        print("  no output was written", file=sys.stderr)
        return 1
    except FileSystemError as exc:
        print(f"uneven: error: {one_line(str(exc))}", file=sys.stderr)
        return 3
    except UnevenError as exc:  # bad input: file, key, value, name, posture; refused output path
        print(f"uneven: error: {one_line(str(exc))}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into e.g. `head`
        sys.stderr.close()
        return 0
    except OSError as exc:  # any other file-system refusal: one line with the path and the reason
        print(f"uneven: error: {FileSystemError.from_os(exc, 'write or read')}", file=sys.stderr)
        return 3
    except KeyboardInterrupt as exc:
        signum = signal_number(exc)
        name = "Ctrl-C" if signum == signal.SIGINT else signal.Signals(signum).name
        print(f"uneven: interrupted ({name}); no output was written", file=sys.stderr)
        return 128 + signum
