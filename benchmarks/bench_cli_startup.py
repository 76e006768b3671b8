"""Benchmark (not a test): how fast the ``uneven`` command starts.

Each command runs ``--repeats`` times in a fresh interpreter, interleaved; the
median wall time and median CPU time (user + system of the child) are reported,
next to a baseline measured in the same run: ``python -c pass`` (the
interpreter's own start-up) and ``python -c "import numpy"``. Targets: ``--version``
and ``--help`` under 0.3 s, ``keys`` under 0.5 s.

Usage::

    python benchmarks/bench_cli_startup.py [--repeats 10]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time

COMMANDS = {
    "python -c pass (baseline)": ["-c", "pass"],
    "python -c 'import numpy' (baseline)": ["-c", "import numpy"],
    "uneven --version": ["-m", "uneven.cli", "--version"],
    "uneven --help": ["-m", "uneven.cli", "--help"],
    "uneven keys": ["-m", "uneven.cli", "keys"],
}


def once(args: list[str]) -> tuple[float, float]:
    """Wall and CPU seconds of one child process."""
    before = os.times()
    start = time.perf_counter()
    subprocess.run([sys.executable, *args], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False)
    wall = time.perf_counter() - start
    after = os.times()
    return wall, (after.children_user - before.children_user) + (after.children_system - before.children_system)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=10, help="runs of each command (interleaved)")
    args = parser.parse_args()
    times: dict[str, list[tuple[float, float]]] = {name: [] for name in COMMANDS}
    for _ in range(args.repeats):
        for name, argv in COMMANDS.items():
            times[name].append(once(argv))
    base = statistics.median(w for w, _ in times["python -c pass (baseline)"])
    print(f"{'command':40s} {'wall median [s]':>16s} {'CPU median [s]':>15s} {'wall / python':>14s}")
    for name, samples in times.items():
        wall = statistics.median(w for w, _ in samples)
        cpu = statistics.median(c for _, c in samples)
        print(f"{name:40s} {wall:16.3f} {cpu:15.3f} {wall / base:14.1f}")


if __name__ == "__main__":
    main()
