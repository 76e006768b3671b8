"""Benchmark (not a test): the ``mpc`` controller's cost per control period.

Runs examples/rotating-surface-mpc.toml (ankle and hip limited to 10 N m,
initial tilt 90.6 deg, ``--duration`` seconds) and, as the baseline measured
in the same invocation, the built-in rotating-surface scenario with the
paper's controller on the same point. It times every ``compute`` call of each
controller (time.perf_counter around the call, inside uneven's simulator) and
reports, per control period: the mean, median and maximum compute time [ms],
the mean over the periods that re-solve (every ``replan_period``) and the
others (policy only), the box-FDDP iterations per solve, and the ratio of the
mean to the paper controller's. Whether each run recovered is printed too.

Usage::

    python benchmarks/bench_mpc.py [--duration 3.0] [--phi 90.6] [--limit 10]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from uneven.errors import SimulationError
from uneven.metrics import summarize
from uneven.run import make_plant
from uneven.scenario import build, load_scenario
from uneven.simulate import simulate

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "rotating-surface-mpc.toml"


def timed_run(scenario: str | Path, overrides: list[str]) -> tuple[np.ndarray, object, dict]:
    """Run once in uneven's simulator with every compute call timed; the times [s], the controller, the summary."""
    sc = load_scenario(scenario, overrides)
    setup = build(sc)
    controller = setup.controller
    times: list[float] = []

    class Timed:
        name = controller.name

        def compute(self, inp):  # noqa: ANN001, ANN202
            start = time.perf_counter()
            out = controller.compute(inp)
            times.append(time.perf_counter() - start)
            return out

    try:
        traj = simulate(
            setup.model,
            Timed(),
            make_plant(sc, setup),
            setup.q0,
            setup.v0,
            setup.mode0,
            sc.duration,
            sc.control_period,
            setup.limits,
            None,
            setup.falls,
        )
    except SimulationError as exc:
        traj = exc.trajectory
    summary = summarize(
        traj,
        sc.resolved["controller"],
        [j.name for j in sc.robot.joints],
        sc.resolved["robot_options"]["torque_limits"],
        sc.resolved["recovery"],
    )
    return np.array(times), controller, summary


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=3.0, help="simulated time of each run [s]")
    ap.add_argument("--phi", type=float, default=90.6, help="initial foot angle [deg]")
    ap.add_argument("--limit", type=float, default=10.0, help="ankle and hip torque limit [N m]")
    args = ap.parse_args()
    over = [f"initial.phi_deg={args.phi}", f"robot_options.torque_limits=[{args.limit},{args.limit},inf]"]
    over.append(f"duration={args.duration}")
    base, _, base_summary = timed_run("rotating-surface", over)
    t, mpc, summary = timed_run(EXAMPLE, over)
    every = mpc.every
    solve = t[::every]
    policy = np.delete(t, np.arange(0, len(t), every))
    ms = 1e3
    print(
        f"{len(t)} control periods of {mpc.settings.control_period * ms:g} ms; horizon {mpc.settings.horizon} s, "
        f"re-solve every {every} periods, {mpc.settings.iterations} iterations per solve"
    )
    print(
        f"paper controller (baseline): mean {base.mean() * ms:.4f} ms per period; recovered {base_summary['recovered']}"
    )
    print(
        f"mpc: mean {t.mean() * ms:.2f} ms, median {np.median(t) * ms:.2f} ms, max {t.max() * ms:.1f} ms per period "
        f"(the first is the cold start, {mpc.settings.first_iterations} iterations at most)"
    )
    print(f"mpc: re-solving periods {solve[1:].mean() * ms:.2f} ms, policy-only periods {policy.mean() * ms:.3f} ms")
    print(f"mpc: box-FDDP iterations per solve: mean {np.mean(mpc.iterations_run[1:]):.2f}")
    print(
        f"ratio mpc / paper controller (mean per period): {t.mean() / base.mean():.0f}x; "
        f"recovered {summary['recovered']}"
    )


if __name__ == "__main__":
    main()
