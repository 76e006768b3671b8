"""``uneven bound``: the recoverable set over a parameter grid (registered by :func:`uneven.cli.build_parser`)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

EPILOG = """\
Same grid, --set, backends, --resume and Parquet as `uneven sweep` (see its
--help). For every point: box-FDDP on Crocoddyl from the scenario's initial
state to balance (CoM over the contact, foot at its target, joints at rest)
under the scenario's torque limits and joint ranges, the foot's passive
coordinate unactuated; horizons 0.8 s then 1.6 s, initial guesses "hold"
(initial state, gravity torques) then the run of the scenario's own
controller. A point is recoverable only when uneven's simulator, running the
solution's policy (feed-forward torques plus the time-varying feedback gains,
held over each control period), recovers in the scenario's strict sense.
This is an inner estimate: a failed search does not prove a point
unrecoverable.

DIR gets results.parquet (the sweep's columns for the verification run, plus
recoverable, solver_status, solver_iterations, solver_cost, solver_gap,
solver_guess, solver_horizon [s], attempts, verification), sweep.json and
bound.png (the recoverable region and its boundary). Needs the `ocp` extra:
pip install 'uneven[ocp]'.
"""


def register(subparsers: Any) -> None:
    """Add the ``bound`` subcommand."""
    p = subparsers.add_parser(
        "bound",
        help="recoverable set by optimal control (Crocoddyl box-FDDP), verified in simulation: bound.png",
        description="Recoverable set: for every point of a parameter grid, search a recovering trajectory "
        "with box-FDDP and verify its policy in uneven's simulator; rows into DIR/results.parquet, "
        "the recoverable region into DIR/bound.png.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("scenario", help="built-in scenario name (see `uneven list`) or path to a scenario TOML file")
    p.add_argument(
        "--param", action="append", required=True, metavar="KEY=START:STOP:COUNT", help="swept key and its grid"
    )
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="fixed override for every point")
    p.add_argument("--out", required=True, metavar="DIR", help="new or empty directory (the earlier one with --resume)")
    p.add_argument(
        "--metric", metavar="NAME", help="results column drawn under the boundary (default max_abs_x_g_error)"
    )
    p.add_argument("--workers", type=int, metavar="K", help="local worker processes (default: all cores)")
    p.add_argument(
        "--ray",
        metavar="local|auto|ADDRESS",
        help="run on Ray instead (needs the `ray` extra): local starts and stops a private cluster here; auto or "
        "HOST:PORT attaches to a running one (its token from RAY_AUTH_TOKEN)",
    )
    p.add_argument("--resume", action="store_true", help="complete the bound in DIR, skipping finished points")
    p.add_argument(
        "--against",
        action="append",
        metavar="LABEL=DIR",
        help="a sweep of the same grid with some controller: its basin as a fraction of the recoverable set, "
        "drawn on bound.png (repeatable)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_bound)


def cmd_bound(args: argparse.Namespace) -> int:
    """Run the bound and print the recoverable extent."""
    from uneven.ocp import require_crocoddyl

    require_crocoddyl()
    from uneven.studies import reference
    from uneven.studies.bound import BOUND_COLUMNS, bound_task
    from uneven.studies.sweep.plot import largest_recovered
    from uneven.studies.sweep.runner import SweepInterrupted, run_sweep
    from uneven.studies.sweep.spec import SweepSpec

    against = reference.parse_against(args.against)
    spec = SweepSpec.from_options(args.scenario, args.param, args.set)
    try:
        result = run_sweep(
            spec,
            args.out,
            workers=args.workers,
            ray=args.ray,
            resume=args.resume,
            metric=args.metric,
            progress=not args.quiet,
            task=bound_task,
            extra_columns=BOUND_COLUMNS,
            command="bound",
            map_name="bound.png",
        )
    except SweepInterrupted as exc:
        print(f"uneven: bound {exc}; complete it with:\n  {exc.resume_command}", file=sys.stderr)
        return 130
    c = result.counts
    print(
        f"bound over {c['finished']} points ({result.ran} solved now on {result.backend}, {result.wall_time:.1f} s): "
        f"{c['recovered']} recoverable (verified), {c['finished'] - c['recovered']} not shown recoverable"
    )
    if len(spec.params) == 2:
        x, y = spec.columns
        print(f"largest recoverable {y}, per {x} (inner estimate):")
        for xv, yv in largest_recovered(result.table, spec):
            print(f"  {xv:10.4g}: {'none' if yv is None else f'{yv:.4g}'}")
    elif len(spec.params) == 1:
        col = result.table.column(spec.columns[0]).to_pylist()
        ok = [v for v, s in zip(col, result.table.column("status").to_pylist(), strict=True) if s == "recovered"]
        print(f"largest recoverable {spec.columns[0]} (inner estimate): {max(ok) if ok else 'none'}")
    if against and len(spec.params) <= 2:
        others = reference.load(against)
        rows = reference.compare(result.table, others, spec.columns)
        reference.print_table(rows)
        reference.draw(result.table, others, spec.columns, spec.scenario, result.out / "bound.png")
    print(f"wrote {result.out}/: results.parquet, sweep.json" + (", bound.png" if result.map_path else ""))
    return 0
