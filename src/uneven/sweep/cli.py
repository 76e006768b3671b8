"""``uneven sweep``: the subcommand, registered by :func:`uneven.cli.build_parser` through :func:`register`."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from uneven.cli_options import add_engine_option, engine_overrides
from uneven.errors import InputError
from uneven.sweep.backends import AUTO_THREADS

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
    p.add_argument("--ray", metavar="auto|ADDRESS", help="run on a Ray cluster instead (needs the `ray` extra)")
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
    from uneven.sweep.plot import largest_recovered
    from uneven.sweep.runner import SweepInterrupted, run_sweep
    from uneven.sweep.spec import SweepSpec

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


COMPARE_EPILOG = """\
Runs `uneven sweep SCENARIO --param ... --set ... --set controller.type=T` for
every T of --controllers into DIR/runs/T/ (same backends, resume, Parquet), then
writes DIR/results.parquet (every run, column `controller` first), DIR/basin.csv
(per controller and value of the first --param: the largest and smallest value
of the last one that recovered, and the recovered fraction), DIR/compare.json
and DIR/compare.png (each controller's recovered boundary on one map). A type
other than the scenario's starts from a fresh [controller] table (automatic
gains); the scenario's own type keeps its table. Exit codes as `uneven sweep`.
"""


def register_compare(subparsers: Any) -> None:
    """Add the ``compare`` subcommand."""
    p = subparsers.add_parser(
        "compare",
        help="the same sweep for several controllers: one table, basin sizes, compare.png",
        description="Run the same sweep of SCENARIO for each controller type and compare their recovered regions.",
        epilog=COMPARE_EPILOG + "\n" + EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("scenario", help="built-in scenario name (see `uneven list`) or path to a scenario TOML file")
    p.add_argument(
        "--controllers",
        required=True,
        metavar="A,B,...|all",
        help="controller types to compare (see `uneven keys`), or all: every registered type (one that cannot run "
        "the scenario is reported, not run)",
    )
    p.add_argument(
        "--param", action="append", required=True, metavar="KEY=START:STOP:COUNT", help="swept key (one or two)"
    )
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="fixed override for every run")
    p.add_argument("--out", required=True, metavar="DIR", help="comparison directory (new or empty, or with --resume)")
    p.add_argument("--metric", metavar="NAME", help="results column drawn in each runs/T/map.png")
    p.add_argument(
        "--criterion",
        choices=("recovered", "completed"),
        default="recovered",
        help="what the basin counts: recovered runs (default) or completed ones (stayed up to the end, for "
        "disturbances that last the whole run)",
    )
    p.add_argument("--workers", type=int, metavar="K", help="local worker processes (default: all cores)")
    p.add_argument(
        "--backend",
        default="auto",
        metavar="KIND",
        help="where runs execute, as for `uneven sweep`: auto (default), processes, threads",
    )
    p.add_argument("--chunk", type=int, metavar="N", help="points per task sent to a worker, as for `uneven sweep`")
    p.add_argument("--ray", metavar="auto|ADDRESS", help="run on a Ray cluster instead")
    p.add_argument("--resume", action="store_true", help="complete the comparison in DIR")
    p.add_argument(
        "--bound",
        metavar="DIR",
        help="an `uneven bound` of the same grid: each controller's basin as a fraction of the recoverable set, "
        "and bound.png with every controller over it (the ocp extra's reference)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=cmd_compare)


def cmd_compare(args: argparse.Namespace) -> int:
    """Run a comparison and print its basin table."""
    from uneven.sweep.compare import parse_controllers, run_compare
    from uneven.sweep.runner import SweepInterrupted

    controllers = parse_controllers(args.controllers)
    bound = None
    if args.bound is not None:
        from uneven.ocp import reference

        bound = reference.parse_against([f"bound={args.bound}"])["bound"]  # checked before any run
    try:
        result = run_compare(
            args.scenario,
            controllers,
            args.param,
            args.set,
            args.out,
            workers=args.workers,
            ray=args.ray,
            backend_kind=args.backend,
            chunk=args.chunk,
            resume=args.resume,
            metric=args.metric,
            progress=not args.quiet,
            criterion=args.criterion,
        )
    except SweepInterrupted as exc:
        print(f"uneven: compare {exc}; complete it with the same command and --resume", file=sys.stderr)
        return 130
    for c, why in result.cannot_run.items():
        print(f"cannot run: {c}: {why}")
    keys = list(result.basin[0])
    print("  ".join(keys))
    for row in result.basin:
        print(
            "  ".join(
                "none" if row[k] is None else (f"{row[k]:.4g}" if isinstance(row[k], float) else str(row[k]))
                for k in keys
            )
        )
    print(f"{args.criterion} fraction of the grid: " + ", ".join(f"{c} {f:.3f}" for c, f in result.fractions.items()))
    extra = ""
    if bound is not None:
        from uneven.ocp import reference
        from uneven.sweep.params import parse_param
        from uneven.sweep.store import read_results

        columns = [parse_param(text, False).column for text in args.param]
        others = {c: sweep.table for c, sweep in result.sweeps.items()}
        rows = reference.compare(read_results(bound), others, columns)
        reference.print_table(rows)
        reference.draw(read_results(bound), others, columns, args.scenario, result.out / "bound.png")
        _record_bound(result.out / "compare.json", str(args.bound), rows)
        extra = ", bound.png"
    print(f"wrote {result.out}/: results.parquet, basin.csv, compare.json, compare.png{extra}, runs/<controller>/")
    return 0


def _record_bound(path: Path, bound_dir: str, rows: list[dict]) -> None:
    """Add each controller's share of the recoverable set to ``compare.json`` (rewritten atomically)."""
    import json

    from uneven.outdir import write_file_atomic

    record = json.loads(path.read_text(encoding="utf-8"))
    record["bound"] = {
        "dir": bound_dir,
        "definition": "fraction_of_recoverable: the controller's recovered grid points that the bound shows "
        "recoverable, over all points it shows recoverable (an inner estimate); outside_recoverable: recovered "
        "points the bound did not show recoverable (each a certificate the bound missed)",
        "controllers": [{**r, "outside_recoverable": [list(p) for p in r["outside_recoverable"]]} for r in rows],
    }
    record["files"]["bound.png"] = "each controller's recovered points over the recoverable set of --bound"
    write_file_atomic(path, json.dumps(record, indent=2) + "\n")
