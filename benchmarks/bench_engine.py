"""Benchmark (not a test): the compiled engine against the Python engine, side by side in one run.

Per run (rotating surface, 3 s, 1500 control periods), the median over
``--repeats`` interleaved repeats of the simulation wall time
(``simulate_wall_s``):

- the Python engine at today's default (16 RK4 substeps) -- the baseline;
- the compiled engine at the same settings (16 substeps);
- the compiled engine at its default (the scenario's ``substeps``, 10);
- MuJoCo's ``mj_step`` (RK4 at the same substep, 16) with the controller in
  Python (``plant = "mujoco"``), the outside reference;
- the Python engine at the new default (10 substeps), for reference;
- both engines at the default with a push on the body (``PUSH``) and on a
  moving floor (``FLOOR``).

Each as µs per control period, ms per run and the ratio to the baseline.
First, with ``--accuracy``, the integration error behind the default: the max
state deviation (q and v) of both built-in scenarios at 4, 8, 10 and 16
substeps from the 64-substep solution (compiled engine).
Then full-run sweep throughput (runs/s, every core), through the whole sweep
machinery (validation, storage, map), over the same tilt range:

- ``--python-runs`` points on the Python engine at 16 substeps (the automatic
  backend: a process pool), the baseline;
- ``--sweep-runs`` points on the compiled engine at its default, three ways:
  one point per task on a process pool with the scenario file read, parsed
  and built for every point (the path before batching, :func:`unbatched_task`);
  the batched path on a process pool (chunks of points, the base scenario
  loaded once per worker); the batched path on threads (``--backend threads``,
  the automatic choice for compiled runs);

each the median of ``--sweep-repeats`` interleaved repeats, with its ratio to
the baseline, and the worker memory (RSS) over the first and the second half
of each compiled sweep.

Usage::

    python benchmarks/bench_engine.py [--accuracy] [--per-run-only | --sweeps-only] [--repeats 3]
        [--sweep-runs 1000] [--sweep-repeats 3] [--python-runs 40] [--workers K]
    python benchmarks/bench_engine.py --gil   # the share of a sweep point's time that holds the GIL
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from collections import defaultdict
from pathlib import Path

from uneven.scenarios.load import load_scenario
from uneven.studies.run import run
from uneven.studies.sweep import Outcome, SweepSpec, Task, run_sweep
from uneven.studies.sweep.backends import default_workers

MIB = 1024 * 1024

#: a 2 N push on the body from mid-period at 1.0003 s for 0.1 s (the periods split at its start and stop)
PUSH = [
    "disturbance[0].type=push",
    "disturbance[0].link=body",
    "disturbance[0].along=0.2",
    "disturbance[0].force_x=2.0",
    "disturbance[0].start=1.0003",
    "disturbance[0].duration=0.1",
]

#: the pivot on a floor moving sinusoidally (4 mm, 1.5 Hz) from t = 0 (rheonomic x_f)
FLOOR = [
    "disturbance[0].type=support-motion",
    "disturbance[0].coordinate=x",
    "disturbance[0].shape=sine",
    "disturbance[0].amplitude=0.004",
    "disturbance[0].frequency=1.5",
]

CASES = {
    "python engine, 16 substeps (baseline)": ["engine=python", "substeps=16"],
    "compiled engine, 16 substeps": ["engine=compiled", "substeps=16"],
    "compiled engine, default substeps": ["engine=compiled"],
    "MuJoCo mj_step RK4, 16 substeps, controller in Python": ["plant=mujoco", "substeps=16"],
    "python engine, default substeps": ["engine=python"],
    "python engine, default substeps, a push": ["engine=python", *PUSH],
    "compiled engine, default substeps, a push": ["engine=compiled", *PUSH],
    "python engine, default substeps, a moving floor": ["engine=python", *FLOOR],
    "compiled engine, default substeps, a moving floor": ["engine=compiled", *FLOOR],
}


def per_run(repeats: int) -> dict[str, list[float]]:
    """Simulation wall time [s] of each case, repeats interleaved."""
    scenarios = {label: load_scenario("rotating-surface", ov) for label, ov in CASES.items()}
    for overrides in CASES.values():  # warm-up: imports, MuJoCo compilation
        run("rotating-surface", [*overrides, "duration=0.1"])
    times: dict[str, list[float]] = defaultdict(list)
    for _ in range(repeats):
        for label, sc in scenarios.items():
            times[label].append(run(sc).wall_time)
    return times


def accuracy() -> None:
    print("max state deviation from 64 RK4 substeps (q [m, rad] and v [m/s, rad/s], whole 3-s run):")
    for name in ("rotating-surface", "jointed-toe"):
        fine = run(name, ["engine=compiled", "substeps=64"]).trajectory
        parts = []
        for substeps in (4, 8, 10, 16):
            tr = run(name, ["engine=compiled", f"substeps={substeps}"]).trajectory
            dev = max(abs(tr.q - fine.q).max(), abs(tr.v - fine.v).max())
            parts.append(f"{substeps}: {dev:.1e}")
        print(f"  {name:17s} " + ", ".join(parts))
    print()


def thread_rate(threads: int, runs: int) -> float:
    """Runs/s of compiled runs (already built) in ``threads`` threads: the engine releases the GIL."""
    from concurrent.futures import ThreadPoolExecutor

    from uneven.scenarios.build import build
    from uneven.simulation.engine import simulate_compiled

    sc = load_scenario("rotating-surface", ["engine=compiled"])
    setups = [build(sc) for _ in range(threads)]

    def work(i: int) -> None:
        for _ in range(runs // threads):
            simulate_compiled(setups[i], sc.duration, sc.control_period, sc.resolved["substeps"])

    start = time.perf_counter()
    with ThreadPoolExecutor(threads) as pool:
        list(pool.map(work, range(threads)))
    return (runs // threads) * threads / (time.perf_counter() - start)


def gil_share(runs: int = 300) -> None:
    """Print the share of a compiled sweep point's time spent holding the GIL (outside the engine call).

    ``run_task`` over ``runs`` points in this thread, with ``uneven.simulation._engine.run``
    (which releases the GIL for the whole run) timed on its own.
    """
    import types

    import uneven.simulation.engine as engine
    from uneven.studies.sweep import plan, run_task

    inside = [0.0]
    real = engine._engine

    def timed(*args):  # noqa: ANN002, ANN202 - the engine call, as uneven.simulation.engine makes it
        t = time.perf_counter()
        result = real.run(*args)
        inside[0] += time.perf_counter() - t
        return result

    spec = SweepSpec.from_options("rotating-surface", [f"initial.phi_deg=89.5:90.5:{runs + 20}"], ["duration=3.0"])
    tasks = plan(spec).tasks
    engine._engine = types.SimpleNamespace(**{k: getattr(real, k) for k in dir(real) if not k.startswith("__")})
    engine._engine.run = timed
    try:
        for task in tasks[:20]:  # warm-up
            run_task(task)
        inside[0] = 0.0
        start = time.perf_counter()
        for task in tasks[20:]:
            run_task(task)
        total = time.perf_counter() - start
    finally:
        engine._engine = real
    held = total - inside[0]
    print(
        f"a compiled sweep point (run_task, rotating surface, 3 s, {runs} points in one thread): "
        f"{total / runs * 1e3:.2f} ms, of which {inside[0] / runs * 1e3:.2f} ms in the engine call (GIL released) "
        f"and {held / runs * 1e3:.2f} ms holding the GIL ({held / total * 100:.1f}%)"
    )


def unbatched_task(task: Task) -> Outcome:
    """One point as sweeps ran it before batching: read, parse and build the scenario file for this point alone."""
    from uneven.core.errors import UnevenError
    from uneven.studies.sweep.row import flatten

    start = time.perf_counter()
    try:
        result = run(load_scenario(task.scenario, list(task.overrides)), raise_on_failure=False)
        metrics = flatten(result.summary, result.error.as_dict() if result.error is not None else None)
    except UnevenError as exc:
        metrics = flatten({}, {"reason": "error", "time": 0.0, "detail": str(exc)})
    row = {"run_index": task.index, **task.values, **metrics}
    with open("/proc/self/statm", encoding="ascii") as f:
        rss = int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    return Outcome(row, os.getpid(), time.perf_counter() - start, rss, 0)


def sweep_rate(
    engine_overrides: list[str], runs: int, workers: int, out: Path, kind: str = "auto", **options
) -> tuple[float, list, str]:
    """Runs/s of a whole sweep (``run_sweep``, from validation to the map), its outcomes and its backend."""
    spec = SweepSpec.from_options(
        "rotating-surface", [f"initial.phi_deg=89.5:90.5:{runs}"], ["duration=3.0", *engine_overrides]
    )
    outcomes = []
    start = time.perf_counter()
    result = run_sweep(
        spec, out, workers=workers, backend_kind=kind, progress=False, on_outcome=outcomes.append, **options
    )
    return runs / (time.perf_counter() - start), outcomes, result.backend


def memory(outcomes: list) -> str:
    """Max RSS of each worker process over the first and the second half of a sweep."""
    half = len(outcomes) // 2
    lines = []
    for pid in sorted({o.pid for o in outcomes}):
        first = [o.rss for o in outcomes[:half] if o.pid == pid and o.rss]
        second = [o.rss for o in outcomes[half:] if o.pid == pid and o.rss]
        if first and second:
            lines.append(
                f"    process {pid}: max RSS {max(first) / MIB:.1f} MiB (first half), "
                f"{max(second) / MIB:.1f} MiB (second half)"
            )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=3, help="interleaved repeats per case (median reported)")
    parser.add_argument("--sweep-runs", type=int, default=1000, help="points of the compiled-engine sweep")
    parser.add_argument("--python-runs", type=int, default=40, help="points of the Python-engine sweep")
    parser.add_argument("--workers", type=int, default=None, help="sweep processes (default: every core)")
    parser.add_argument("--accuracy", action="store_true", help="first print the error of 4..16 substeps vs 64")
    parser.add_argument("--per-run-only", action="store_true", help="stop after the per-run table (no sweeps)")
    parser.add_argument("--sweeps-only", action="store_true", help="only the sweeps (no per-run table)")
    parser.add_argument("--gil", action="store_true", help="only the share of a sweep point holding the GIL")
    parser.add_argument("--sweep-repeats", type=int, default=3, help="interleaved repeats of each compiled sweep")
    args = parser.parse_args()
    periods = 1500
    if args.gil:
        gil_share()
        return
    if args.accuracy:
        accuracy()

    if not args.sweeps_only:
        times = per_run(args.repeats)
        base = statistics.median(times[next(iter(CASES))])
        print(
            f"per run: rotating surface, 3 s = {periods} control periods; median of {args.repeats} interleaved repeats"
        )
        print(f"{'case':56s} {'us/period':>10s} {'ms/run':>9s} {'x baseline':>11s}")
        for label in CASES:
            t = statistics.median(times[label])
            print(f"{label:56s} {t / periods * 1e6:10.1f} {t * 1e3:9.1f} {base / t:11.1f}")
    if args.per_run_only:
        return

    workers = args.workers or default_workers()
    one, many = thread_rate(1, 40), thread_rate(workers, 40)
    print(f"\ncompiled runs in threads (GIL released): 1 thread {one:.1f} runs/s, {workers} threads {many:.1f} runs/s")
    compiled = {
        "compiled, one point per task, scenario file per point": ("processes", {"chunk": 1, "task": unbatched_task}),
        "compiled, batched, processes (--backend processes)": ("processes", {}),
        "compiled, batched, threads (--backend threads, auto)": ("threads", {}),
    }
    print(f"\nfull-run sweeps (rotating surface, 3 s runs, {workers} workers, whole sweep machinery included):")
    print(f"  {'path':56s} {'runs':>5s} {'runs/s':>8s} {'x python':>9s}  backend")
    with tempfile.TemporaryDirectory() as tmp:
        py_rate, _, name = sweep_rate(["engine=python", "substeps=16"], args.python_runs, workers, Path(tmp) / "py")
        print(f"  {'python engine, 16 substeps (baseline)':56s} {args.python_runs:5d} {py_rate:8.2f} {1:9.1f}  {name}")
        rates: dict[str, list[float]] = defaultdict(list)
        memories, names = {}, {}
        for r in range(args.sweep_repeats):  # interleaved: a change of the machine's load hits every path alike
            for i, (label, (kind, options)) in enumerate(compiled.items()):
                rate, outcomes, names[label] = sweep_rate(
                    ["engine=compiled"], args.sweep_runs, workers, Path(tmp) / f"cc{i}-{r}", kind, **options
                )
                rates[label].append(rate)
                memories.setdefault(label, memory(outcomes))
        for label in compiled:
            rate = statistics.median(rates[label])
            each = ", ".join(f"{x:.1f}" for x in rates[label])
            print(f"  {label:56s} {args.sweep_runs:5d} {rate:8.1f} {rate / py_rate:9.1f}  {names[label]} ({each})")
    print(f"(compiled: median of {args.sweep_repeats} interleaved repeats, each in brackets)")
    print("worker memory over the first compiled sweep of each path:")
    for label, text in memories.items():
        print(f"  {label}:\n{text}")


if __name__ == "__main__":
    main()
