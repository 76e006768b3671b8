"""The closed loop of a spatial run: sample, compute torque, hold it over one period, repeat.

At each sample ``t_k`` the loop, in this order: logs the state; asks the
controller for a torque (a non-finite one stops the run as ``diverged``),
saturates and logs it; solves the constrained dynamics at the sample with that
torque and logs each foot's wrench and CoP, and every constraint's drift;
checks the failure criteria (:mod:`.falls`; a met one stops the run as
``fell`` at this sample, the last row kept); and advances the plant over the
period (:func:`.integrate.integrate_period`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from uneven.controllers.spatial_joint_pd import SpatialControlInput
from uneven.core.errors import DivergenceError, SimulationError
from uneven.core.timeline import EventRecord, split_period
from uneven.simulation.spatial.falls import SpatialFallCriteria, check_body, check_feet
from uneven.simulation.spatial.integrate import PeriodResult, integrate_period
from uneven.simulation.spatial.setup import SpatialSetup
from uneven.simulation.spatial.wrench import foot_wrenches


@dataclass
class SpatialTrajectory:
    """A spatial run, one row per control period from ``t = 0``.

    Attributes:
        t: sample times [s] (N + 1).
        q: configurations (N + 1, nq).
        v: velocities (N + 1, nv).
        tau: applied joint torques [N m] (N + 1, n).
        tau_command: commanded torques [N m].
        com: robot CoM in the world [m] (N + 1, 3).
        com_velocity: its velocity [m/s].
        com_in_top: the CoM in the support's top frame [m] (N + 1, 3).
        force: per foot (left, right) the contact force in the sole frame [N] (N + 1, 2, 3).
        moment: per foot the moment at the sole origin [N m] (N + 1, 2, 3).
        cop: per foot the CoP in the sole frame [m] (N + 1, 2, 2).
        acceleration: the constrained accelerations ``dv/dt`` at the sample with the torque held over the
            next period (N + 1, nv) [m/s^2, rad/s^2] (the ones the wrenches go with).
        contact: per row, each foot's contact (``flat``, ``toe`` or ``none``), left then right.
        drift_position: per constraint, ``max |e|`` of the logged state [m or rad].
        drift_velocity: per constraint, ``max |J v - w|`` of the logged state [m/s or rad/s].
        step_drift_position: per constraint, the largest ``|e|`` before projection over the period
            that ends at the row [m or rad] (0 on the first row).
        step_drift_velocity: the same for the velocity [m/s or rad/s].
        mode: the mode of each row.
        events: events in time order.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    tau_command: np.ndarray
    com: np.ndarray
    com_velocity: np.ndarray
    com_in_top: np.ndarray
    force: np.ndarray
    moment: np.ndarray
    cop: np.ndarray
    acceleration: np.ndarray
    contact: list[tuple[str, str]]
    drift_position: dict[str, np.ndarray]
    drift_velocity: dict[str, np.ndarray]
    step_drift_position: dict[str, np.ndarray]
    step_drift_velocity: dict[str, np.ndarray]
    mode: list[str]
    events: list[EventRecord]
    period: float
    complete: bool = True
    failure: dict | None = field(default=None)


DRIFT_NAMES = ("left", "right", "rolling")


@dataclass(frozen=True)
class SpatialPush:
    """An external force on a frame of the robot over ``[start, start + duration)``.

    Attributes:
        frame: the frame the force acts at (its origin) [name].
        force: the force in world axes [N] (3).
        start: when it starts [s].
        duration: how long it lasts [s].
    """

    frame: str
    force: tuple[float, float, float]
    start: float
    duration: float

    def active(self, t: float) -> bool:
        """Whether it acts at time ``t`` [s]."""
        return self.start <= t < self.start + self.duration

    def generalized(self, model, q: np.ndarray) -> np.ndarray:
        """``J^T f`` [N, N m] with ``J`` the frame origin's world-aligned linear Jacobian."""
        import pinocchio as pin

        fid = model.model.getFrameId(self.frame)
        J = pin.computeFrameJacobian(model.model, model.data, q, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        return J[:3].T @ np.asarray(self.force, dtype=float)


def simulate_spatial(
    setup: SpatialSetup,
    controller,
    duration: float,
    period: float,
    substeps: int = 10,
    torque_limits: np.ndarray | None = None,
    falls: SpatialFallCriteria | None = None,
    progress: Callable[[int, int], None] | None = None,
    pushes: tuple[SpatialPush, ...] = (),
) -> SpatialTrajectory:
    """Run the sampled loop (see the module docstring).

    Pushes (:class:`SpatialPush`) add ``J^T f`` to the generalized forces; a period is split at their
    start and stop times (:func:`uneven.core.timeline.split_period`), each piece integrated with the pushes
    active at its midpoint.

    Raises:
        SimulationError: divergence or a fall; its ``trajectory`` attribute holds the rows so far.
    """
    model, scene, support = setup.model, setup.scene, setup.support
    dyn = model.dynamics
    n_periods = int(round(duration / period))
    n = model.n_joints
    act = list(model.actuated)
    ns = scene.nq_stage
    lim = np.full(n, np.inf) if torque_limits is None else np.asarray(torque_limits, dtype=float)
    rows: dict[str, list] = {
        k: [] for k in ("q", "v", "tau", "cmd", "com", "vcom", "ctop", "f", "m", "cop", "a", "contact", "mode")
    }
    drift = {k: {name: [] for name in DRIFT_NAMES} for k in ("p", "v", "sp", "sv")}
    events: list[EventRecord] = []
    q, v, mode = setup.q0.copy(), setup.v0.copy(), setup.mode0
    last: PeriodResult | None = None

    breaks = sorted({t for p in pushes for t in (p.start, p.start + p.duration)})

    def generalized(q_: np.ndarray, v_: np.ndarray, tau: np.ndarray, at: float) -> np.ndarray:
        out = np.zeros(model.nv)
        out[act] = tau
        out[:ns] += support.stage_force(q_, v_)
        for p in pushes:
            if p.active(at):
                out += p.generalized(model, q_)
        return out

    def trajectory(complete: bool, failure: dict | None = None) -> SpatialTrajectory:
        k = len(rows["tau"])
        return SpatialTrajectory(
            t=np.arange(k) * period,
            q=np.array(rows["q"][:k]).reshape(k, model.nq),
            v=np.array(rows["v"][:k]).reshape(k, model.nv),
            tau=np.array(rows["tau"]).reshape(k, n),
            tau_command=np.array(rows["cmd"]).reshape(k, n),
            com=np.array(rows["com"][:k]).reshape(k, 3),
            com_velocity=np.array(rows["vcom"][:k]).reshape(k, 3),
            com_in_top=np.array(rows["ctop"][:k]).reshape(k, 3),
            force=np.array(rows["f"][:k]).reshape(k, 2, 3),
            moment=np.array(rows["m"][:k]).reshape(k, 2, 3),
            cop=np.array(rows["cop"][:k]).reshape(k, 2, 2),
            acceleration=np.array(rows["a"][:k]).reshape(k, model.nv),
            contact=rows["contact"][:k],
            drift_position={s: np.array(x[:k]) for s, x in drift["p"].items()},
            drift_velocity={s: np.array(x[:k]) for s, x in drift["v"].items()},
            step_drift_position={s: np.array(x[:k]) for s, x in drift["sp"].items()},
            step_drift_velocity={s: np.array(x[:k]) for s, x in drift["sv"].items()},
            mode=rows["mode"][:k],
            events=events,
            period=period,
            complete=complete,
            failure=failure,
        )

    top0 = None
    try:
        for k in range(n_periods + 1):
            t = k * period
            com, vcom = model.com(q, v)
            pin_top = _top(model, q)
            com_top = pin_top.actInv(com)
            if top0 is None:
                top0 = float(com_top[2])
            rows["q"].append(q)
            rows["v"].append(v)
            rows["com"].append(com)
            rows["vcom"].append(vcom)
            rows["ctop"].append(com_top)
            rows["mode"].append(mode.name)
            try:
                out = controller.compute(SpatialControlInput(t, q, v, mode, model))
            except np.linalg.LinAlgError as exc:
                raise DivergenceError(t, "controller", "linear algebra", str(exc)) from None
            bad = np.flatnonzero(~np.isfinite(out.tau))
            if bad.size:
                raise DivergenceError(t, "torque", model.joint_names[bad[0]], f"controller returned {out.tau[bad[0]]}")
            tau = np.clip(out.tau, -lim, lim)
            tau_full = generalized(q, v, tau, t)
            sol = dyn.solve(q, v, tau_full, mode.constraints, t)
            wrenches = foot_wrenches(scene, mode, sol.force)
            rows["f"].append(np.array([w.force for w in wrenches]))
            rows["m"].append(np.array([w.moment for w in wrenches]))
            rows["cop"].append(np.array([w.cop for w in wrenches]))
            rows["a"].append(sol.a.copy())
            rows["contact"].append((wrenches[0].contact, wrenches[1].contact))
            slices = mode.constraints.slices()
            full_p = np.zeros(mode.constraints.size)
            full_v = np.zeros(mode.constraints.size)
            keep = list(mode.constraints.keep) if mode.constraints.keep is not None else slice(None)
            full_p[keep] = np.abs(sol.rows.position)
            full_v[keep] = np.abs(sol.rows.velocity)
            for name in DRIFT_NAMES:
                s = slices.get(name)
                drift["p"][name].append(float(full_p[s].max()) if s is not None else 0.0)
                drift["v"][name].append(float(full_v[s].max()) if s is not None else 0.0)
                drift["sp"][name].append(last.position_drift.get(name, 0.0) if last is not None else 0.0)
                drift["sv"][name].append(last.velocity_drift.get(name, 0.0) if last is not None else 0.0)
            rows["cmd"].append(out.tau)
            rows["tau"].append(tau)
            if falls is not None:
                fell = check_feet(falls, t, wrenches, scene.robot.feet) or check_body(
                    falls, t, float(com_top[2]), top0, v[act], tau
                )
                if fell is not None:
                    raise fell
            if k < n_periods:
                try:
                    for seg in split_period(t, period, substeps, breaks):

                        def accel(q_: np.ndarray, v_: np.ndarray, mode_, t_: float, tau=tau, mid=seg.mid) -> np.ndarray:
                            return dyn.accelerations(q_, v_, generalized(q_, v_, tau, mid), mode_.constraints, t_)

                        last = integrate_period(dyn, accel, q, v, mode, seg.start, seg.length, seg.steps)
                        q, v, mode = last.q, last.v, last.mode
                        events.extend(last.events)
                except np.linalg.LinAlgError as exc:
                    raise DivergenceError(t, "plant", "linear algebra", str(exc)) from None
            if progress is not None:
                progress(k, n_periods)
    except SimulationError as exc:
        exc.trajectory = trajectory(False, exc.as_dict())
        raise
    return trajectory(True)


def _top(model, q: np.ndarray):
    import pinocchio as pin

    pin.framesForwardKinematics(model.model, model.data, q)
    return model.data.oMf[model.scene.top_frame].copy()
