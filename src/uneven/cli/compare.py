"""``uneven compare``: the same sweep for several controllers, their basins and compare.png."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

COMPARE_EPILOG = """\
Runs `uneven sweep SCENARIO --param ... --set ... --set controller.type=T` for
every T of --controllers into DIR/runs/T/ (same backends, resume, Parquet). A
type other than the scenario's starts from a fresh [controller] table
(automatic gains); the scenario's own type keeps its table. A controller of your
own is PATH.py:NAME (relative to the current directory) or MODULE:NAME, labelled
STEM.NAME (MODULE.NAME).

DIR gets:
  runs/T/          each controller's sweep (results.parquet, sweep.json, map.png)
  results.parquet  every run, column `controller` first (units in the schema)
  basin.csv        per controller and value of the first --param: the largest
                   and smallest value of the last one that recovered, the robust
                   basin (the run of grid values from --origin up to the first
                   one that did not recover, and the largest magnitude below
                   which every grid value recovered) and the recovered fraction
  compare.json     the command, the basins and fractions, what each file holds
  compare.png      each controller's recovered boundary on one map
  bound.png        with --bound: every controller over the recoverable set
DIR must be new or empty; an interrupted comparison keeps its finished runs
and --resume completes it (there is no --overwrite: give a new DIR).
KEY is any scenario key, as for --set (see `uneven keys`).
Exit codes: 0 complete, 2 bad input or a refused DIR, 3 the file system
refused (path and reason printed), 130 Ctrl-C, 143 SIGTERM (finished runs
kept; the printed --resume command completes the comparison).
"""


def register(subparsers: Any) -> None:
    """Add ``uneven compare`` to the command's subparsers."""
    p = subparsers.add_parser(
        "compare",
        help="the same sweep for several controllers: one table, basin sizes, compare.png",
        description="Run the same sweep of SCENARIO for each controller type and compare their recovered regions.",
        epilog=COMPARE_EPILOG,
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
    p.add_argument(
        "--origin",
        type=float,
        default=0.0,
        metavar="VALUE",
        help="undisturbed value of the last --param, where the robust basin starts (default 0: no push, a level "
        "deck; 90 for initial.phi_deg on the rotating surface, 120 on the jointed toe)",
    )
    p.add_argument(
        "--replicas",
        metavar="COLUMN:K",
        help="COLUMN (a --param over a noise seed) numbers replicas of each point; a point counts when at least K "
        "of them meet the criterion",
    )
    p.add_argument("--workers", type=int, metavar="K", help="local worker processes (default: all cores)")
    p.add_argument(
        "--backend",
        default="auto",
        metavar="KIND",
        help="where runs execute, as for `uneven sweep`: auto (default), processes, threads",
    )
    p.add_argument("--chunk", type=int, metavar="N", help="points per task sent to a worker, as for `uneven sweep`")
    p.add_argument("--ray", metavar="local|auto|ADDRESS", help="run on Ray instead, as for `uneven sweep`")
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
    from uneven.studies.compare import parse_controllers, run_compare
    from uneven.studies.sweep.runner import SweepInterrupted

    controllers = parse_controllers(args.controllers)
    bound = None
    if args.bound is not None:
        from uneven.studies import reference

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
            origin=args.origin,
            replicas=args.replicas,
        )
    except SweepInterrupted as exc:
        print(f"uneven: compare {exc}; complete it with:\n  {exc.resume_command}", file=sys.stderr)
        return 128 + exc.signum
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
        from uneven.studies import reference
        from uneven.studies.sweep.params import parse_param
        from uneven.studies.sweep.store import read_results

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

    from uneven.core.files import read_input
    from uneven.reports.outdir import write_file_atomic

    record = json.loads(read_input(path, "output"))
    record["bound"] = {
        "dir": bound_dir,
        "definition": "fraction_of_recoverable: the controller's recovered grid points that the bound certifies "
        "recoverable, over all points it certifies; robust: the largest value up to which every point is "
        "recovered; outside_recoverable: recovered points the bound does not certify (its unknown band: a "
        "controller's run is no certificate); contradictions: recovered points the bound calls not recoverable "
        "(must be none)",
        "controllers": [
            {
                **r,
                "outside_recoverable": [list(p) for p in r["outside_recoverable"]],
                "contradictions": [list(p) for p in r["contradictions"]],
            }
            for r in rows
        ],
    }
    record["files"]["bound.png"] = "each controller's recovered points over the recoverable set of --bound"
    write_file_atomic(path, json.dumps(record, indent=2) + "\n")
