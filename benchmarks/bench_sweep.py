"""Benchmark (not a test): 2000 short sweep runs; throughput and worker memory.

Runs the rotating-surface scenario over ``initial.phi_deg = 90 .. 91`` (2000
grid points) with ``duration = 0.05 s`` (25 control periods, 16 RK4 substeps
each), through the full sweep machinery (validation, row journal, parquet
consolidation), and reports:

- runs per second of a sweep in this process (``--workers 1``), of the local
  process pool and of local threads (every core; ``--backend processes`` and
  ``--backend threads``) and, if ``RAY_ADDRESS`` is set, of the Ray cluster, as
  ratios to the baseline measured first in the same invocation: ``run_task``
  called in a plain loop in this process (no sweep machinery) over
  ``--baseline`` runs spread over the same range. "overall" counts everything from the call to the end
  (validating every point, starting workers, storage, map.png); "steady"
  counts completions from the 10th percentile run to the last;
- the resident memory (RSS) of each worker after every run: the maximum over
  the first 1000 runs against the maximum over the last 1000, per worker, and
  each worker's peak RSS (``ru_maxrss``) at the end of each half.

Usage::

    python benchmarks/bench_sweep.py [--runs 2000] [--duration 0.05] [--baseline 300] [--workers K]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from collections import defaultdict
from pathlib import Path

from uneven.studies.sweep import SweepSpec, plan, run_sweep, run_task
from uneven.studies.sweep.backends import SerialBackend, default_workers

MIB = 1024 * 1024


def spec_for(runs: int, duration: float) -> SweepSpec:
    return SweepSpec.from_options("rotating-surface", [f"initial.phi_deg=90:91:{runs}"], [f"duration={duration}"])


def baseline_rate(spec: SweepSpec, count: int) -> float:
    """Runs per second of ``run_task`` called in this process, without any sweep machinery."""
    tasks = plan(spec).tasks[:count]  # spread over the whole tilt range, like every sweep below
    run_task(tasks[0])  # warm imports
    start = time.perf_counter()
    for task in tasks:
        run_task(task)
    return count / (time.perf_counter() - start)


def measured_sweep(spec: SweepSpec, out: Path, **backend) -> tuple[float, float, list]:
    """Overall rate (validation, worker start-up, storage and map included) and steady rate (runs 10 % .. 100 %)."""
    outcomes, stamps = [], []

    def record(outcome) -> None:
        outcomes.append(outcome)
        stamps.append(time.perf_counter())

    start = time.perf_counter()
    result = run_sweep(spec, out, progress=False, on_outcome=record, **backend)
    wall = time.perf_counter() - start
    assert result.counts["finished"] == len(outcomes), result.counts
    k = len(stamps) // 10
    steady = (len(stamps) - 1 - k) / (stamps[-1] - stamps[k])
    return len(outcomes) / wall, steady, outcomes


def memory_report(outcomes: list, half: int) -> list[str]:
    first: dict[int, list] = defaultdict(list)
    last: dict[int, list] = defaultdict(list)
    for k, o in enumerate(outcomes):
        (first if k < half else last)[o.pid].append(o)
    lines = []
    for pid in sorted(set(first) | set(last)):
        a, b = first.get(pid, []), last.get(pid, [])
        if not a or not b:
            lines.append(f"  worker {pid}: ran only in one half ({len(a)} / {len(b)} runs)")
            continue
        rss_a, rss_b = max(o.rss for o in a), max(o.rss for o in b)
        peak_a, peak_b = a[-1].peak_rss, b[-1].peak_rss
        lines.append(
            f"  worker {pid}: {len(a)} + {len(b)} runs; max RSS first half {rss_a / MIB:.1f} MiB, "
            f"last half {rss_b / MIB:.1f} MiB (ratio {rss_b / rss_a:.3f}); peak RSS {peak_a / MIB:.1f} -> "
            f"{peak_b / MIB:.1f} MiB (ratio {peak_b / peak_a:.3f})"
        )
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=2000)
    parser.add_argument("--duration", type=float, default=0.05, help="simulated time per run [s]")
    parser.add_argument("--baseline", type=int, default=300, help="runs for the single-process baseline")
    parser.add_argument("--workers", type=int, default=default_workers())
    args = parser.parse_args()
    spec = spec_for(args.runs, args.duration)
    print(f"{args.runs} runs of rotating-surface, duration {args.duration} s each; {default_workers()} cores")

    base = baseline_rate(spec_for(args.baseline, args.duration), args.baseline)  # same tilts as the serial sweep
    print(f"baseline: single process, run_task only: {base:.1f} runs/s (over {args.baseline} runs) = 1.00")

    with tempfile.TemporaryDirectory() as tmp:

        def report(label: str, rate: float, steady: float, workers: int) -> None:
            print(
                f"{label}: {rate:.1f} runs/s overall = {rate / base:.2f} x baseline; steady {steady:.1f} runs/s "
                f"= {steady / base:.2f} x baseline ({steady / base / workers:.2f} per worker)"
            )

        serial = measured_sweep(spec_for(args.baseline, args.duration), Path(tmp) / "serial", backend=SerialBackend())
        report(f"sweep --workers 1 (in process, {args.baseline} runs)", *serial[:2], 1)
        for kind in ("processes", "threads"):
            rate, steady, outcomes = measured_sweep(spec, Path(tmp) / kind, workers=args.workers, backend_kind=kind)
            report(f"sweep --workers {args.workers} --backend {kind}", rate, steady, args.workers)
            print(
                f"worker memory, first {args.runs // 2} vs last {args.runs - args.runs // 2} runs (completion order):"
            )
            print("\n".join(memory_report(outcomes, args.runs // 2)))
        if "RAY_ADDRESS" in os.environ:
            rate, steady, outcomes = measured_sweep(spec, Path(tmp) / "ray", ray=os.environ["RAY_ADDRESS"])
            report(f"sweep --ray {os.environ['RAY_ADDRESS']}", rate, steady, args.workers)
            print("\n".join(memory_report(outcomes, args.runs // 2)))


if __name__ == "__main__":
    main()
