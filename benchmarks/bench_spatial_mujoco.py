"""Benchmark (not a test): MuJoCo stepping the exported Talos + board model under a joint PD, per 2-ms period.

Talos (example-robot-data's talos_reduced.urdf, free-flyer, 38 DoF) in its
``half_sitting`` posture on a 5-kg board on a pitch hinge (2000 N m/rad,
50 N m s/rad), the model exported by ``uneven.model.spatial.mjcf.spatial_mjcf``
with its exact inertias, in two scenes:

- ``contact``: the real-contact scene (sole and board boxes, friction 1, soft
  contact), ``uneven.simulation.spatial_contact``;
- ``welded``: no contacts, each sole welded to the board by a MuJoCo ``weld``
  equality (MuJoCo's soft version of the ideal model's constraint).

The controller is ``JointPD.standing`` (kp 1000 N m/rad capped at 40 rad/s per
joint), called once per control period with the state mapped into Pinocchio's
coordinates; its torques are held over the period. Per period it reports the
mean wall-clock time [ms] of MuJoCo's steps (``substeps`` x ``mj_step``), of the
controller and of the coordinate maps, the CPU (process) time of the steps and
of the whole period (robust to other load on a shared machine), the real-time
factor (simulated time / wall time of the loop) and the final base height [m]
(the robot still standing: about 1.07 m).

Usage::

    python benchmarks/bench_spatial_mujoco.py [--duration 3.0] [--timestep 5e-4] [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
import pinocchio as pin

from uneven.model.spatial.mjcf import JointSpring
from uneven.model.urdf import resolve_urdf
from uneven.simulation.spatial_contact import (
    ContactScene,
    SceneSim,
    Sole,
    welded_sim,
)
from uneven.simulation.spatial_standing import JointPD, append_board, stand_on_board

PERIOD = 0.002
SOLES = tuple(Sole(f, 0.21, 0.138, (-0.005, 0.0)) for f in ("left_sole_link", "right_sole_link"))


def talos_on_board(timestep: float) -> tuple[ContactScene, np.ndarray]:
    from example_robot_data.robots_loader import ROBOTS, getModelPath

    robot = pin.buildModelFromUrdf(str(resolve_urdf("example-robot-data:talos")), pin.JointModelFreeFlyer())
    loader = ROBOTS["talos"]
    sub = os.path.join(loader.path, loader.srdf_subpath, loader.srdf_filename)
    pin.loadReferenceConfigurations(robot, os.path.join(getModelPath(sub), sub), False)
    posture = robot.referenceConfigurations[loader.ref_posture]
    model, board = append_board(robot, "hinge", 0.0, mass=5.0, size=(0.6, 0.5, 0.04), top_height=0.05)
    q = np.concatenate([posture, pin.neutral(model)[robot.nq :]])
    scene = ContactScene(model, SOLES, board, spring=JointSpring(2000.0, 50.0), timestep=timestep)
    return scene, stand_on_board(model, q, SOLES, board)


def timed(sim: SceneSim, q0: np.ndarray, pd: JointPD, duration: float) -> dict[str, float]:
    """Run the loop once; mean times per period [ms] and the real-time factor."""
    sim.set_state(q0, np.zeros(sim.scene.model.nv))
    periods = int(round(duration / PERIOD))
    t_map = t_ctrl = t_step = cpu_step = 0.0
    wall0, cpu0 = time.perf_counter(), time.process_time()
    for i in range(periods):
        a = time.perf_counter()
        q, v = sim.state()
        b = time.perf_counter()
        tau = pd(i * PERIOD, q, v)
        c, c_cpu = time.perf_counter(), time.process_time()
        sim.step_period(q, tau)
        d = time.perf_counter()
        cpu_step += time.process_time() - c_cpu
        t_map, t_ctrl, t_step = t_map + (b - a), t_ctrl + (c - b), t_step + (d - c)
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    q, _ = sim.state()
    ms = 1e3 / periods
    return {
        "step_ms": t_step * ms,
        "step_cpu_ms": cpu_step * ms,
        "controller_ms": t_ctrl * ms,
        "maps_ms": t_map * ms,
        "period_cpu_ms": cpu * ms,
        "realtime_factor": duration / wall,
        "final_base_height": float(q[2]),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3.0, help="simulated time per run [s]")
    parser.add_argument("--timestep", type=float, default=5e-4, help="MuJoCo time step [s]")
    parser.add_argument("--repeat", type=int, default=3, help="runs per scene (the best is reported)")
    args = parser.parse_args()
    scene, q0 = talos_on_board(args.timestep)
    pd = JointPD.standing(scene.model, q0, scene.actuated(), [s.frame for s in scene.soles], kp=1000.0, omega_max=40.0)
    sims = {"contact": SceneSim(scene, PERIOD), "welded": welded_sim(scene, q0, PERIOD)}
    print(
        f"Talos + board: nq={scene.model.nq}, nv={scene.model.nv}; period {PERIOD * 1e3:g} ms, "
        f"MuJoCo timestep {args.timestep:g} s ({sims['contact'].substeps} steps per period), "
        f"{args.duration:g} s simulated, best of {args.repeat}"
    )
    print(
        f"{'scene':8s} {'step ms':>8s} {'step cpu':>8s} {'ctrl ms':>8s} {'maps ms':>8s} {'cpu ms':>8s} "
        f"{'x realtime':>10s} {'z_base':>7s}"
    )
    for name, sim in sims.items():
        runs = [timed(sim, q0, pd, args.duration) for _ in range(args.repeat)]
        best = min(runs, key=lambda r: r["period_cpu_ms"])
        print(
            f"{name:8s} {best['step_ms']:8.3f} {best['step_cpu_ms']:8.3f} {best['controller_ms']:8.3f} "
            f"{best['maps_ms']:8.3f} {best['period_cpu_ms']:8.3f} {best['realtime_factor']:10.2f} "
            f"{best['final_base_height']:7.4f}"
        )


if __name__ == "__main__":
    main()
