"""Benchmark (not a test): the ``mpc`` controller's cost per control period.

Runs examples/rotating-surface-mpc.toml (ankle and hip limited to 10 N m,
initial tilt 90.6 deg, ``--duration`` seconds) and, as the baseline measured
in the same invocation, the built-in rotating-surface scenario with the
paper's controller on the same point. It times every ``compute`` call of each
controller (time.perf_counter around the call, inside uneven's simulator) and
reports, per control period, the wall-clock and the CPU time (process time:
robust to other load on a shared machine) of ``compute`` [ms]: the mean, the
mean over the periods that re-solve (every ``replan_period``) and the others
(policy only), the cold start; the box-FDDP iterations per solve; and the
ratio of the mean to the paper controller's.

Usage::

    python benchmarks/bench_mpc.py [--duration 3.0] [--phi 90.6] [--limit 10]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from uneven.core.errors import SimulationError
from uneven.scenarios.build import build
from uneven.scenarios.load import load_scenario
from uneven.simulation.engine import simulate_compiled
from uneven.simulation.metrics import summarize
from uneven.studies.run import make_plant, simulate_setup

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "rotating-surface-mpc.toml"


def timed_run(
    scenario: str | Path, overrides: list[str], engine: str = "compiled"
) -> tuple[np.ndarray, np.ndarray, object, dict]:
    """One run in uneven's closed loop (``engine``), every compute call timed: wall and CPU [s], controller, summary.

    On the compiled engine the controller is called from C++ once per control period.
    """
    sc = load_scenario(scenario, overrides)
    setup = build(sc)
    controller = setup.controller
    times: list[float] = []
    cpu: list[float] = []

    class Timed:
        name = controller.name

        def compute(self, inp):  # noqa: ANN001, ANN202
            start, start_cpu = time.perf_counter(), time.process_time()
            out = controller.compute(inp)
            times.append(time.perf_counter() - start)
            cpu.append(time.process_time() - start_cpu)
            return out

    try:
        if engine == "compiled":
            traj = simulate_compiled(setup, sc.duration, sc.control_period, sc.resolved["substeps"], controller=Timed())
        else:
            traj = simulate_setup(sc, setup, make_plant(sc, setup), controller=Timed())
    except SimulationError as exc:
        traj = exc.trajectory
    summary = summarize(
        traj,
        sc.resolved["controller"],
        [j.name for j in sc.robot.joints],
        sc.resolved["robot_options"]["torque_limits"],
        sc.resolved["recovery"],
    )
    return np.array(times), np.array(cpu), controller, summary


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=3.0, help="simulated time of each run [s]")
    ap.add_argument("--phi", type=float, default=90.6, help="initial foot angle [deg]")
    ap.add_argument("--limit", type=float, default=10.0, help="ankle and hip torque limit [N m]")
    ap.add_argument("--engine", choices=("compiled", "python"), default="compiled", help="closed loop to time on")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="extra override of the mpc run")
    args = ap.parse_args()
    over = [f"initial.phi_deg={args.phi}", f"robot_options.torque_limits=[{args.limit},{args.limit},inf]"]
    over.append(f"duration={args.duration}")
    base, base_cpu, _, base_summary = timed_run("rotating-surface", over, args.engine)
    t, t_cpu, mpc, summary = timed_run(EXAMPLE, [*over, *args.set], args.engine)
    every = mpc.every * mpc.settings.knot_periods
    ms = 1e3
    print(
        f"{args.engine} engine; {len(t)} control periods of {mpc.settings.control_period * ms:g} ms; horizon "
        f"{mpc.settings.horizon} s in knots of {mpc.settings.knot_periods} periods, "
        f"re-solve every {every} periods, {mpc.settings.iterations} iterations per solve"
    )
    for label, w in (("wall", t), ("CPU", t_cpu)):
        solve, policy = w[every::every], np.delete(w, np.arange(0, len(w), every))
        print(
            f"mpc {label} time per period: mean {w.mean() * ms:.2f} ms (re-solving periods {solve.mean() * ms:.2f} ms, "
            f"policy-only {policy.mean() * ms:.3f} ms, cold start {w[0] * ms:.0f} ms)"
        )
    print(f"paper controller (baseline) per period: wall {base.mean() * ms:.4f} ms, CPU {base_cpu.mean() * ms:.4f} ms")
    print(f"mpc: box-FDDP iterations per solve: mean {np.mean(mpc.iterations_run[1:]):.2f}")
    print(
        f"ratio mpc / paper controller, mean per period: wall {t.mean() / base.mean():.0f}x, "
        f"CPU {t_cpu.mean() / base_cpu.mean():.0f}x"
    )
    state = {True: "recovered", False: "not (yet) recovered"}
    print(
        f"at {args.duration:g} s: paper controller {state[base_summary['recovered']]}, "
        f"mpc {state[summary['recovered']]}"
    )


if __name__ == "__main__":
    main()
