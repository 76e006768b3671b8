"""Cost per control period of each spatial controller on Talos (talos-seesaw: 14 joints, a hinge board).

Usage::

    python benchmarks/bench_spatial_controllers.py [--repeats 30] [--torque-limit-scale 0.25]

One call of ``compute`` is one control period's controller cost on the Python engine (the compiled engine
calls the same Python controller back once per period). The controllers are timed interleaved (one call of
each in turn, ``--repeats`` rounds) at the initial state of talos-seesaw (1 deg tilt) and the median per
controller is printed. ``inertial-coupling-qp`` is timed twice: with Talos's torque limits as the scenario
has them (the closed form is inside every constraint: no QP solve), and with the limits scaled by
``--torque-limit-scale`` so that they bind (one ProxQP problem per level). The machine's load average is
printed first: the numbers scale with it.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from uneven.controllers.spatial_joint_pd import SpatialControlInput  # noqa: E402
from uneven.scenarios.load import load_scenario  # noqa: E402
from uneven.scenarios.spatial import build_spatial  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--torque-limit-scale", type=float, default=0.25)
    args = parser.parse_args()
    print(f"load average: {os.getloadavg()}")
    cases = {
        "joint-pd": [],
        "inertial-coupling": [],
        "inertial-coupling-qp": [],
        f"inertial-coupling-qp (limits x {args.torque_limit_scale:g}, binding)": [
            f"controller.torque_limit_scale={args.torque_limit_scale}"
        ],
    }
    built = {}
    for label, extra in cases.items():
        ctype = label.split(" ")[0]
        b = build_spatial(load_scenario("talos-seesaw", ["duration=0.01", f"controller={{type = {ctype!r}}}", *extra]))
        s = b.setup
        built[label] = (b.controller, SpatialControlInput(0.0, s.q0, s.v0, s.mode0, s.model))
    times: dict[str, list[float]] = {k: [] for k in built}
    for _ in range(args.repeats):
        for label, (ctrl, inp) in built.items():
            start = time.perf_counter()
            ctrl.compute(inp)
            times[label].append(time.perf_counter() - start)
    for label, ts in times.items():
        extra = ""
        last = getattr(built[label][0], "last", {})
        if "qp" in last:
            extra = " (QP solved)" if last["qp"] else " (closed form inside the limits)"
        print(f"{label:55s} median {1e3 * statistics.median(ts):8.3f} ms per period{extra}")


if __name__ == "__main__":
    main()
