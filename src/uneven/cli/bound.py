"""``uneven bound``: the recoverable set over a parameter grid (registered by :func:`uneven.cli.build_parser`)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

EPILOG = """\
Same grid, --set, backends, --resume and Parquet as `uneven sweep` (see its
--help). For every point: the balance problem from the scenario's initial
state to balance (CoM over the contact, foot at its target, joints at rest)
under the scenario's torque limits and joint ranges, the foot's passive
coordinate unactuated, and the contact's friction cone (F_z >= 0,
|F_x| <= mu F_z, mu = failure.mu), knots at the control period. Solved
by box-FDDP (the cone a barrier cost) and, where its converged solution does
not certify, by CSQP (mim-solvers; the cone and the torque limits as
constraints) from it; --solver box-fddp or csqp alone. Seeds, in order: the
solution at the next easier tilt (continuation, 0.25 deg steps from upright;
the hold at the first step), the run of the scenario's own controller (a seed
only), then a 1.6-s horizon from the best 0.8-s solution. A point is
recoverable only when a converged solution's policy (feed-forward torques plus
the feedback gains) recovers in uneven's closed loop in the scenario's strict
sense with the contact force in the cone at every sample: its own
certificate. Every other point is "unknown" (no sound outer argument holds
on this problem: docs/method.md).

DIR gets results.parquet (the sweep's columns for the recorded verification
run, plus bound, recoverable, solver, solver_status, solver_iterations,
solver_cost, solver_gap, solver_violation [N], seed, solver_horizon [s],
attempts, verification, min_contact_fz [N], max_friction_ratio, cpu_s [s]),
sweep.json and bound.png. Needs the `ocp` extra: pip install 'uneven[ocp]'.
"""


def register(subparsers: Any) -> None:
    """Add the ``bound`` subcommand."""
    p = subparsers.add_parser(
        "bound",
        help="recoverable set by optimal control (CSQP / box-FDDP on Crocoddyl), each point certified in "
        "simulation: bound.png",
        description="Recoverable set: for every point of a parameter grid, a certificate of its own (an "
        "optimal-control solution whose policy recovers in uneven's closed loop), an outer argument, or "
        "unknown; rows into DIR/results.parquet, the three regions into DIR/bound.png.",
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
    p.add_argument(
        "--solver",
        choices=("box-fddp+csqp", "box-fddp", "csqp"),
        default="box-fddp+csqp",
        help="box-FDDP, then CSQP from its solution where that does not certify (default); or either alone",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_bound)


def cmd_bound(args: argparse.Namespace) -> int:
    """Run the bound and print the certified set, the outer estimate and the unknown band."""
    import functools

    from uneven.ocp import require_crocoddyl

    require_crocoddyl()
    if "csqp" in args.solver:
        from uneven.ocp.solve import require_mim_solvers

        require_mim_solvers()
    from uneven.studies import reference
    from uneven.studies.bound import BOUND_COLUMNS, bound_task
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
            task=functools.partial(bound_task, solver=args.solver),
            extra_columns=BOUND_COLUMNS,
            command="bound",
            map_name="bound.png",
        )
    except SweepInterrupted as exc:
        print(f"uneven: bound {exc}; complete it with:\n  {exc.resume_command}", file=sys.stderr)
        return 130
    table = result.table
    verdicts = reference.verdicts(table, spec.columns)
    counts = {v: sum(1 for x in verdicts.values() if x == v) for v in reference.VERDICTS}
    cpu = [c for c in table.column("cpu_s").to_pylist() if c is not None] if "cpu_s" in table.column_names else []
    print(
        f"bound over {len(verdicts)} points ({result.ran} solved now on {result.backend}, {result.wall_time:.1f} s wall"
        + (f", CPU per point mean {sum(cpu) / len(cpu):.1f} s, max {max(cpu):.1f} s" if cpu else "")
        + f"): {counts['recoverable']} recoverable (certified), {counts['not recoverable']} not recoverable "
        f"(outer estimate), {counts['unknown']} unknown"
    )
    if len(spec.params) == 1:
        for verdict in reference.VERDICTS:
            pts = sorted(p[0] for p, v in verdicts.items() if v == verdict)
            print(f"  {verdict:16s} {reference.ranges(pts)}")
    if against and len(spec.params) <= 2:
        others = reference.load(against)
        rows = reference.compare(table, others, spec.columns)
        reference.print_table(rows)
        reference.draw(table, others, spec.columns, spec.scenario, result.out / "bound.png")
    elif len(spec.params) == 1:
        reference.draw(table, {}, spec.columns, spec.scenario, result.out / "bound.png")
    print(f"wrote {result.out}/: results.parquet, sweep.json" + (", bound.png" if result.map_path else ""))
    return 0
