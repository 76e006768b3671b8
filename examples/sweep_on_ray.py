"""A sweep on a Ray cluster, or on this machine's cores when there is none.

The largest initial tilt the paper's controller recovers from, over a grid of tilts::

    python examples/sweep_on_ray.py --out out/ray-sweep                      # RAY_ADDRESS's cluster, else local
    python examples/sweep_on_ray.py --out out/ray-sweep --ray 10.0.0.5:6379  # a given cluster

With ``--ray`` or ``RAY_ADDRESS`` set, the points run on that cluster (the ``ray`` extra:
``pip install 'uneven[ray]'``; ``uneven`` must be importable on every node); otherwise
on local worker processes or threads. The table is the same, row for row, either way.
The same sweep from the command line: ``uneven sweep rotating-surface --param
'initial.phi_deg=90.2:91.4:7' --set duration=3.0 [--ray ADDRESS] --out DIR``.
"""

from __future__ import annotations

import argparse
import os

from uneven.sweep import SweepSpec, run_sweep


def main(argv: list[str] | None = None) -> int:
    """Run the sweep, print the backend, the counts and the largest recovered tilt."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/ray-sweep", help="sweep directory (new or empty)")
    parser.add_argument("--ray", metavar="ADDRESS", help="Ray cluster (default: RAY_ADDRESS, else no cluster)")
    parser.add_argument("--workers", type=int, default=2, help="local workers when there is no cluster")
    parser.add_argument("--points", type=int, default=7, help="tilts from 90.2 to 91.4 deg")
    parser.add_argument("--duration", type=float, default=3.0, help="simulated time of each run [s]")
    args = parser.parse_args(argv)

    address = args.ray or os.environ.get("RAY_ADDRESS")
    spec = SweepSpec.from_options(
        "rotating-surface", [f"initial.phi_deg=90.2:91.4:{args.points}"], [f"duration={args.duration}"]
    )
    if address:
        result = run_sweep(spec, args.out, ray=address, progress=False)
    else:
        result = run_sweep(spec, args.out, workers=args.workers, progress=False)
    rows = result.table.to_pylist()
    recovered = [row["initial.phi_deg"] for row in rows if row["status"] == "recovered"]
    print(f"ran on: {'Ray' if address else 'this machine'} ({result.backend})")
    counts = result.counts
    print(
        f"{len(rows)} runs: {counts['recovered']} recovered, {counts['not_recovered']} not recovered, "
        f"{counts['failed']} failed"
    )
    print(f"largest recovered initial tilt: {max(recovered):.1f} deg" if recovered else "no run recovered")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
