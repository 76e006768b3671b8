"""``uneven sweep``: the subcommand, registered by :func:`uneven.cli.build_parser` through :func:`register`."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from uneven.cli.common import add_engine_option, engine_overrides
from uneven.core.errors import InputError
from uneven.studies.sweep.backends import AUTO_THREADS

EPILOG = """\
KEY is any scenario key, as for --set (see `uneven keys`); a per-joint list key
selects entries by index and sets each of them to the swept value, the others
keeping the scenario's: --param 'robot_options.torque_limits[0,1]=5:40:8'.
Grids combine as a product; run_index follows the --param order, the last one
varying fastest. --random N --seed S draws each KEY uniformly in START:STOP.

DIR gets results.parquet (one row per run; units in the schema metadata),
sweep.json (spec, scenario, versions, columns and units) and map.png. Rows are
stored as runs finish (each file written to a temporary name, then renamed), so
an interrupted or killed sweep keeps its finished rows; --resume completes it.
One process writes DIR at a time (it holds DIR/sweep.lock): a second sweep on
it is refused. A new sweep refuses a DIR that holds files; --overwrite replaces
an earlier uneven output (never a file no uneven command wrote).
The table is the same whatever --backend, --workers and --chunk: each row
depends only on its point. A task is a chunk of points; an interruption keeps
the rows of every chunk that finished.
Exit codes: 0 complete (failed runs are rows, not errors), 2 bad input or a
refused DIR, 3 the file system refused (path and reason printed; the rows
stored until then are kept), 130 Ctrl-C, 143 SIGTERM (rows kept; --resume
completes the sweep). Progress: a bar on a terminal, else a line every 10 s
or 10%.
"""


def register(subparsers: Any) -> None:
    """Add the ``sweep`` subcommand."""
    p = subparsers.add_parser(
        "sweep",
        help="run a scenario over a parameter grid or random sample: results.parquet, map.png",
        description="Robustness map: run SCENARIO for every point of a parameter grid (or random sample) "
        "and write one row per run into DIR/results.parquet, plus DIR/map.png.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("scenario", help="built-in scenario name (see `uneven list`) or path to a scenario TOML file")
    p.add_argument(
        "--param",
        action="append",
        required=True,
        metavar="KEY=START:STOP:COUNT",
        help="swept key and its range (COUNT values, grid); KEY=START:STOP with --random",
    )
    p.add_argument("--random", type=int, metavar="N", help="draw N random points instead of a grid")
    p.add_argument("--seed", type=int, metavar="S", help="seed of --random (required with it)")
    p.add_argument(
        "--max-runs",
        type=int,
        metavar="N",
        help="size guard: refuse a sweep of more than N runs (default 100000)",
    )
    p.add_argument(
        "--set", action="append", metavar="KEY=VALUE", help="fixed override for every run, as in `uneven run`"
    )
    p.add_argument(
        "--out", required=True, metavar="DIR", help="sweep directory (new or empty; the earlier one with --resume)"
    )
    p.add_argument(
        "--metric",
        metavar="NAME",
        help="results column drawn in map.png (default max_abs_x_g_error), or status: the outcome "
        "(recovered, not recovered, fell, other failures)",
    )
    p.add_argument(
        "--workers",
        type=int,
        metavar="K",
        help="local worker processes or threads (default: all cores; 1: in this process)",
    )
    p.add_argument(
        "--backend",
        default="auto",
        metavar="KIND",
        help="where runs execute: auto (default: threads when the runs are wholly compiled -- the engine "
        f"releases the GIL -- on at most {AUTO_THREADS} workers, else processes), processes, threads",
    )
    p.add_argument(
        "--chunk",
        type=int,
        metavar="N",
        help="points per task sent to a worker (default: automatic; 1 for in-process backends and the Python "
        "engine, else up to 75000 control periods of runs per task)",
    )
    p.add_argument(
        "--ray",
        metavar="local|auto|ADDRESS",
        help="run on Ray instead (needs the `ray` extra): local starts and stops a private cluster here; auto or "
        "HOST:PORT attaches to a running one (its token from RAY_AUTH_TOKEN)",
    )
    p.add_argument("--resume", action="store_true", help="complete the sweep in DIR, skipping finished runs")
    add_engine_option(p, " of every run")
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="start afresh in DIR, replacing an earlier uneven output (refused if DIR holds other files)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress (a bar on a terminal, else periodic lines)")
    p.set_defaults(func=cmd_sweep)


def cmd_sweep(args: argparse.Namespace) -> int:
    """Run a sweep and print where its results are."""
    from uneven.studies.sweep.plot import largest_recovered
    from uneven.studies.sweep.runner import SweepInterrupted, run_sweep
    from uneven.studies.sweep.spec import SweepSpec

    if args.resume and args.overwrite:
        expected = "one of --resume (complete DIR) or --overwrite (start afresh), not both"
        raise InputError("--overwrite", "--resume", True, expected)
    overrides = list(args.set or []) + engine_overrides(args)
    spec = SweepSpec.from_options(args.scenario, args.param, overrides, args.random, args.seed, args.max_runs)
    try:
        result = run_sweep(
            spec,
            args.out,
            workers=args.workers,
            ray=args.ray,
            backend_kind=args.backend,
            chunk=args.chunk,
            resume=args.resume,
            overwrite=args.overwrite,
            metric=args.metric,
            progress=not args.quiet,
        )
    except SweepInterrupted as exc:
        print(f"uneven: sweep {exc}; complete it with:\n  {exc.resume_command}", file=sys.stderr)
        return 128 + exc.signum
    c = result.counts
    print(
        f"sweep of {c['finished']} runs ({result.ran} run now on {result.backend}, {result.wall_time:.1f} s): "
        f"{c['recovered']} recovered, {c['not_recovered']} not recovered, {c['failed']} failed"
    )
    if len(spec.params) == 2 and spec.kind == "grid":
        x, y = spec.columns
        print(f"largest {y} that recovered, per {x}:")
        for xv, yv in largest_recovered(result.table, spec):
            print(f"  {xv:10.4g}: {'none' if yv is None else f'{yv:.4g}'}")
    files = "results.parquet, sweep.json" + (
        ", map.png" if result.map_path else " (map.png needs one or two parameters)"
    )
    print(f"wrote {result.out}/: {files}")
    return 0
