"""Cost of the spatial path on Talos: one constrained-dynamics evaluation, and a talos-seesaw run.

Usage::

    python benchmarks/bench_spatial.py            # per-evaluation costs (a few seconds)
    python benchmarks/bench_spatial.py --run 3    # also a talos-seesaw run of 3 s on the Python engine

Prints, for Talos whole (32 joints) and with arms, grippers and head locked (14 joints) on a hinge board:
the median time of ``SceneDynamics.solve`` (CRBA, RNEA, kinematics, both soles' rows, the KKT solve), of
``pin.constraintDynamics`` on the same two 6D contacts, of the projection, and of one RK4 period
(10 substeps, 40 evaluations and one projection) with either; then the run's wall time against the
simulated time. The machine's load average is printed first: the numbers scale with it.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402

from uneven.model.spatial.presets import TALOS_SOLE  # noqa: E402
from uneven.model.spatial.robot import load_spatial_robot  # noqa: E402
from uneven.simulation.spatial.setup import prepare  # noqa: E402
from uneven.supports.spatial.board import Board  # noqa: E402

LOCK = [f"arm_{s}_{i}_joint" for s in ("left", "right") for i in range(1, 8)] + [
    "gripper_left_joint",
    "gripper_right_joint",
    "head_1_joint",
    "head_2_joint",
]


def _median_us(f, repeat: int = 7, number: int = 200) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            f()
        times.append((time.perf_counter() - t0) / number)
    return statistics.median(times) * 1e6


def bench(lock: list[str]) -> None:
    soles = {"left_sole_link": TALOS_SOLE, "right_sole_link": TALOS_SOLE}
    robot = load_spatial_robot(
        "example-robot-data:talos", ("left_sole_link", "right_sole_link"), lock=lock, soles=soles
    )
    setup = prepare(robot, Board(tilt=(0.02,)))
    m, dyn, cset = setup.scene.model, setup.model.dynamics, setup.mode0.constraints
    rng = np.random.default_rng(0)
    q = setup.q0
    v = dyn.project(q, 0.1 * rng.normal(size=m.nv), cset).v
    tau = np.zeros(m.nv)
    solve = _median_us(lambda: dyn.solve(q, v, tau, cset))
    project = _median_us(lambda: dyn.project(q, v, cset), number=100)
    data = m.createData()
    pin.framesForwardKinematics(m, data, q)
    models = pin.StdVec_RigidConstraintModel()
    top = m.frames[setup.scene.top_frame]
    for f in setup.scene.sole_frames:
        fr = m.frames[f]
        models.append(
            pin.RigidConstraintModel(
                pin.ContactType.CONTACT_6D,
                m,
                fr.parentJoint,
                fr.placement,
                top.parentJoint,
                data.oMi[top.parentJoint].inverse() * data.oMf[f],
                pin.LOCAL,
            )
        )
    datas = pin.StdVec_RigidConstraintData()
    for c in models:
        datas.append(c.createData())
    pdata = m.createData()
    pin.initConstraintDynamics(m, pdata, models, datas)
    prox = pin.ProximalSettings(1e-12, 0.0, 1)
    native = _median_us(lambda: pin.constraintDynamics(m, pdata, q, v, tau, models, datas, prox))
    from uneven.simulation.spatial.integrate import integrate_period

    def kkt(q_, v_, mode_, t_):
        return dyn.solve(q_, v_, tau, mode_.constraints, t_).a

    def fast(q_, v_, mode_, t_):
        return dyn.accelerations(q_, v_, tau, mode_.constraints, t_)

    periods = [
        _median_us(lambda f=f: integrate_period(dyn, f, q, v, setup.mode0, 0.0, 0.002, 10), repeat=5, number=5)
        for f in (kkt, fast)
    ]
    print(
        f"talos, {setup.model.n_joints} joints (nv = {m.nv}): constrained dynamics (KKT, Python) {solve:.0f} us; "
        f"pin.constraintDynamics {native:.0f} us; projection {project:.0f} us; one 2-ms period (10 RK4 steps) "
        f"{periods[0] / 1e3:.1f} ms with the KKT, {periods[1] / 1e3:.1f} ms with pin.constraintDynamics"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--run", type=float, default=0.0, metavar="SECONDS", help="also run talos-seesaw this long")
    args = parser.parse_args()
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    bench([])
    bench(LOCK)
    if args.run > 0:
        import uneven

        t0 = time.perf_counter()
        result = uneven.run("talos-seesaw", [f"duration={args.run}"])
        wall = time.perf_counter() - t0
        print(
            f"talos-seesaw {args.run:g} s on the Python engine: {wall:.1f} s wall ({wall / args.run:.1f} x real "
            f"time), status {result.summary['status']}"
        )


if __name__ == "__main__":
    main()
