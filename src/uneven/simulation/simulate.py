"""The control loop: sample, compute torque, hold it over one period, repeat.

:func:`simulate` is a plain function over small objects (model, support,
controller, plant); :func:`uneven.scenarios.build.build` makes them from a scenario.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from uneven.controllers.base import ControlInput, Controller
from uneven.core.errors import DivergenceError, LimitViolationError, SimulationError
from uneven.core.timeline import EventRecord
from uneven.model.planar import NB, PHI, PlanarModel
from uneven.simulation.falls import FallCriteria, check, check_contact
from uneven.simulation.plants.base import Plant, PlantState
from uneven.supports.base import Mode

#: the contact row of a mode without a passive contact
NO_CONTACT = (np.nan, np.nan, np.nan, np.nan)


@dataclass
class Trajectory:
    """A run, one row per control period from ``t = 0`` to ``t = duration``.

    Row ``k`` holds the state at ``t_k = k * dt`` and the torque the controller
    computed there and held over ``[t_k, t_k + dt)``; the last row's torque is
    the one it would hold next (it is not applied within the run).

    Attributes:
        t: sample times [s] (N + 1).
        q: configurations ``[x_f, phi, theta]`` [m, rad] (N + 1, nv).
        v: velocities [m/s, rad/s] (N + 1, nv).
        tau: applied (saturated) joint torques [N m] (N + 1, n).
        tau_command: torques the controller asked for [N m] (N + 1, n).
        com_x: CoM horizontal position ``x_g`` [m] (N + 1).
        com_xdot: CoM horizontal velocity [m/s] (N + 1).
        mode: contact mode name of each row.
        foot_locked: whether the foot angle ``phi`` is locked in each row's mode.
        events: events in time order.
        coordinate_names: names of the entries of ``q``.
        period: control period [s].
        contact: the passive contact's force at each row under the row's torque [N] (N + 1, 4): normal,
            tangential, the toe's and the heel's normal force (a flat foot; NaN otherwise)
            (:class:`~uneven.supports.contact.ContactForce`); NaN rows where the mode has no passive contact;
            None for a plant without ideal contacts.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    tau_command: np.ndarray
    com_x: np.ndarray
    com_xdot: np.ndarray
    mode: list[str]
    foot_locked: np.ndarray
    events: list[EventRecord]
    coordinate_names: list[str]
    period: float
    complete: bool = True
    failure: dict | None = field(default=None)
    contact: np.ndarray | None = field(default=None)

    @property
    def phi(self) -> np.ndarray:
        """Foot angle [rad]."""
        return self.q[:, 1]

    @property
    def theta(self) -> np.ndarray:
        """Joint angles [rad] (N + 1, n)."""
        return self.q[:, NB:]

    @property
    def theta_dot(self) -> np.ndarray:
        """Joint velocities [rad/s] (N + 1, n)."""
        return self.v[:, NB:]


@dataclass(frozen=True)
class JointLimits:
    """Per-joint limits; ``None`` entries are unlimited.

    Attributes:
        torque: symmetric torque limits [N m].
        lower: lower angle limits [rad].
        upper: upper angle limits [rad].
    """

    torque: tuple[float | None, ...]
    lower: tuple[float | None, ...]
    upper: tuple[float | None, ...]

    @staticmethod
    def from_model(model: PlanarModel) -> JointLimits:
        """The limits declared in the robot file."""
        joints = model.robot.joints
        return JointLimits(
            torque=tuple(j.torque_limit for j in joints),
            lower=tuple(j.lower for j in joints),
            upper=tuple(j.upper for j in joints),
        )

    def saturate(self, tau: np.ndarray) -> np.ndarray:
        """Torques clipped to their limits [N m]."""
        lim = np.array([np.inf if x is None else x for x in self.torque])
        return np.clip(tau, -lim, lim)

    def check_angles(self, t: float, theta: np.ndarray, names: list[str]) -> None:
        """Raise :class:`LimitViolationError` if a joint left its range."""
        for i, (lo, hi) in enumerate(zip(self.lower, self.upper, strict=True)):
            if (lo is not None and theta[i] < lo) or (hi is not None and theta[i] > hi):
                raise LimitViolationError(
                    t,
                    "joint angle",
                    names[i],
                    f"{np.degrees(theta[i]):.3f} deg outside "
                    f"[{'-inf' if lo is None else f'{np.degrees(lo):g}'}, "
                    f"{'inf' if hi is None else f'{np.degrees(hi):g}'}] deg",
                )


def simulate(
    model: PlanarModel,
    controller: Controller,
    plant: Plant,
    q0: np.ndarray,
    v0: np.ndarray,
    mode0: Mode,
    duration: float,
    period: float,
    limits: JointLimits | None = None,
    progress: Callable[[int, int], None] | None = None,
    falls: FallCriteria | None = None,
) -> Trajectory:
    """Run the sampled control loop.

    At each sample ``t_k`` the loop, in this order: logs the state; raises
    :class:`LimitViolationError` if a joint left its angle range (the row is
    dropped); asks the controller for a torque and raises
    :class:`DivergenceError` if it is not finite (the row is dropped);
    saturates it and logs it with the plant's contact force under it (a plant with ideal contacts),
    which completes row ``k``; raises
    :class:`~uneven.simulation.falls.FellError` if row ``k`` meets a failure criterion
    (:func:`uneven.simulation.falls.check`, then :func:`uneven.simulation.falls.check_contact`; row ``k``
    is the last row kept); and advances the plant over the period.

    Args:
        model: the controller's model (also gives the logged CoM).
        controller: computes torques at each sample.
        plant: integrates the robot over each period.
        q0: initial configuration [m, rad].
        v0: initial velocity [m/s, rad/s].
        mode0: initial contact mode.
        duration: simulated time [s]; must be a whole number of periods.
        period: control period [s].
        limits: torque saturation and angle ranges (default: the robot's).
        progress: called as ``progress(k, N)`` after each period.
        falls: the physical failure criteria (None: none are checked).

    Raises:
        SimulationError: on divergence, a singular coupling inertia, a joint
            leaving its range or a fall; its ``trajectory`` attribute holds the rows so far.
    """
    limits = limits or JointLimits.from_model(model)
    n_periods = int(round(duration / period))
    n = model.n_joints
    names = model.coordinate_names
    rows_q, rows_v, rows_tau, rows_cmd, rows_x, rows_xd, rows_mode, rows_locked = [], [], [], [], [], [], [], []
    contact_of = getattr(plant, "contact_force", None)  # a plant with ideal (passive) contacts
    rows_contact: list[tuple[float, float, float, float]] = []
    events: list[EventRecord] = []
    state = PlantState(np.array(q0, dtype=float), np.array(v0, dtype=float), mode0)
    height0 = float(model.com(state.q, state.v)[0][1])  # the first row's CoM height above the contact [m]

    def trajectory(complete: bool, failure: dict | None = None) -> Trajectory:
        k = len(rows_tau)
        return Trajectory(
            t=np.arange(k) * period,
            q=np.array(rows_q[:k]).reshape(k, model.nv),
            v=np.array(rows_v[:k]).reshape(k, model.nv),
            tau=np.array(rows_tau).reshape(k, n),
            tau_command=np.array(rows_cmd).reshape(k, n),
            com_x=np.array(rows_x[:k]),
            com_xdot=np.array(rows_xd[:k]),
            mode=rows_mode[:k],
            foot_locked=np.array(rows_locked[:k], dtype=bool),
            events=events,
            coordinate_names=names,
            period=period,
            complete=complete,
            failure=failure,
            contact=np.array(rows_contact[:k]).reshape(k, 4) if contact_of is not None else None,
        )

    try:
        for k in range(n_periods + 1):
            t = k * period
            q, v = state.q, state.v
            com, vcom = model.com(q, v)
            rows_q.append(q)
            rows_v.append(v)
            rows_x.append(com[0])
            rows_xd.append(vcom[0])
            rows_mode.append(state.mode.name)
            rows_locked.append(PHI in state.mode.locked)
            limits.check_angles(t, q[NB:], names[NB:])
            terms = model.terms(q, v)
            for label, value in (("H", terms.H), ("c", terms.c), ("g", terms.g), ("CoM", com), ("CoM velocity", vcom)):
                if not np.isfinite(value).all():
                    raise DivergenceError(t, "dynamics terms", label, "became NaN or infinite")
            try:
                out = controller.compute(ControlInput(t, q, v, state.mode, terms, float(com[0]), float(vcom[0])))
            except np.linalg.LinAlgError as exc:
                raise DivergenceError(t, "controller", "linear algebra", str(exc)) from None
            bad = np.flatnonzero(~np.isfinite(out.tau))
            if bad.size:
                raise DivergenceError(t, "torque", names[NB + bad[0]], f"controller returned {out.tau[bad[0]]}")
            tau = limits.saturate(out.tau)
            rows_cmd.append(out.tau)
            rows_tau.append(tau)
            force = None
            if contact_of is not None:
                try:
                    force = contact_of(state, tau, t)
                except np.linalg.LinAlgError as exc:  # the same failed solve as the plant's, reported as it is
                    rows_contact.append(NO_CONTACT)  # the row is kept, as for any stop at a sample
                    raise DivergenceError(t, "plant", "linear algebra", str(exc)) from None
                rows_contact.append(NO_CONTACT if force is None else force[1:])
            if falls is not None:
                fell = check(falls, t, q[PHI], float(com[1]), height0, v[NB:], tau)
                if fell is None:
                    fell = check_contact(falls, t, force)
                if fell is not None:
                    raise fell
            if k < n_periods:
                try:
                    state, new_events = plant.advance(state, tau, t, period)
                except np.linalg.LinAlgError as exc:
                    raise DivergenceError(t, "plant", "linear algebra", str(exc)) from None
                events.extend(new_events)
            if progress is not None:
                progress(k, n_periods)
    except SimulationError as exc:
        exc.trajectory = trajectory(False, exc.as_dict())
        raise
    return trajectory(True)
