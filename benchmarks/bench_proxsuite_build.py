"""Benchmark (not a test): the cost of ProxSuite's plain build, and the reproducibility of each build.

For each build, in its own process (``plain``: uneven's choice; ``native``: the
widest the processor has, ProxSuite's default, got by importing ProxSuite
before uneven), it runs a scenario with a QP controller ``--repeats`` times in
that process, allocating arrays of random sizes between runs so the heap
layout differs, and reports: the whole run's wall time (best and median) [s],
the CPU time per QP solve (``uneven.controllers.qp.solve``, process time) [us],
the ratio of the plain build's to the native one's, and how many distinct
trajectories the repeats gave (1: bit-reproducible) and across the two
processes per build.

Usage::

    python benchmarks/bench_proxsuite_build.py [--scenario rotating-surface] [--controller wbc-qp]
        [--duration 3.0] [--repeats 5]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

CHILD = """
import json, sys, time, hashlib
import numpy as np
if sys.argv[1] == "native":
    import proxsuite  # noqa: F401  (before uneven: ProxSuite's own choice of build)
from uneven.core import proxsuite_build, qp
from uneven.studies.run import run

scenario, controller, duration, repeats = sys.argv[2], sys.argv[3], float(sys.argv[4]), int(sys.argv[5])
solve, cpu = qp.solve, []


def timed(*args, **kwargs):
    start = time.process_time()
    out = solve(*args, **kwargs)
    cpu.append(time.process_time() - start)
    return out


qp.solve = timed
rng, keep, walls, prints = np.random.default_rng(int(sys.argv[6])), [], [], []
for _ in range(repeats):
    keep += [np.empty(int(rng.integers(1, 64))) for _ in range(int(rng.integers(1, 20)))]
    start = time.perf_counter()
    traj = run(scenario, [f"controller.type={controller}", f"duration={duration!r}"]).trajectory
    walls.append(time.perf_counter() - start)
    prints.append(hashlib.sha256(traj.q.tobytes() + traj.tau.tobytes()).hexdigest())
print(json.dumps({"build": proxsuite_build.BUILD, "walls": walls, "solve_cpu": cpu, "prints": prints}))
"""


def child(build: str, args: argparse.Namespace, seed: int) -> dict:
    argv = [build, args.scenario, args.controller, str(args.duration), str(args.repeats), str(seed)]
    out = subprocess.run([sys.executable, "-c", CHILD, *argv], capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default="rotating-surface")
    parser.add_argument("--controller", default="wbc-qp")
    parser.add_argument("--duration", type=float, default=3.0, help="simulated time per run [s]")
    parser.add_argument("--repeats", type=int, default=5, help="runs per process [-]")
    args = parser.parse_args()
    import numpy as np

    per_solve = {}
    for build in ("plain", "native"):
        results = [child(build, args, seed) for seed in (1, 2)]
        walls = np.concatenate([r["walls"] for r in results])
        cpu = np.concatenate([r["solve_cpu"] for r in results])
        per_solve[build] = cpu.mean()
        distinct = [len(set(r["prints"])) for r in results]
        across = len({p for r in results for p in r["prints"]})
        print(
            f"{build:6s} ({results[0]['build']}): run wall best {walls.min():.3f} s, median {np.median(walls):.3f} s; "
            f"QP solve CPU {1e6 * cpu.mean():.1f} us mean over {len(cpu)} solves; "
            f"distinct trajectories per process {distinct}, over both processes {across}"
        )
    print(f"QP solve CPU time, plain / native: {per_solve['plain'] / per_solve['native']:.2f}")


if __name__ == "__main__":
    main()
