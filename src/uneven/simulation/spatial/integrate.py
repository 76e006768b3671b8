r"""Fixed-step RK4 on the scene's configuration space, with event location and projection onto the constraints.

The state is ``(q, v)``: ``q`` holds the base quaternion, so
:math:`\dot q = G(q) v` (:meth:`~uneven.model.spatial.contact.SceneDynamics.qdot`:
the base position moves with the rotated base velocity, the quaternion with
:math:`\tfrac12 \mathbf q \otimes \omega`, every other coordinate with its
velocity). Classical RK4 integrates ``(q, v)`` in :math:`\mathbb R^{n_q +
n_v}`; the accelerations are evaluated at the stage's configuration with its
quaternion normalised (a smooth extension off the unit sphere, whose exact
flow keeps the norm), so the scheme is of order 4. At the end of every step
(and after every reset) the state is projected onto the mode's constraint
manifold (:meth:`~uneven.model.spatial.contact.SceneDynamics.project`) at the
end of every control period and after every reset (RK4 leaves about 1e-13
per period on the built-in scenarios, logged as the pre-projection error of
each constraint, so projecting every step would cost without changing any
logged digit that matters); the largest position and velocity error of each
constraint row before the projection is kept for the log.

Events as in the planar integrator (:mod:`uneven.integrate`): after every
step the guards of the current mode are evaluated; a sign change in the
event's direction is located by Brent's method on the RK4 step length to
:data:`~uneven.integrate.EVENT_TIME_TOL`, the reset is applied there (then the
projection onto the new mode's constraints) and the rest of the step is
integrated in the new mode.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from uneven.core.errors import DivergenceError, SimulationError
from uneven.core.timeline import EVENT_TIME_TOL, MAX_EVENTS_PER_PERIOD, EventRecord
from uneven.model.spatial.contact import SceneDynamics, normalized
from uneven.supports.base import Event
from uneven.supports.spatial.base import SpatialMode

#: ``accel(q, v, mode, t)``: accelerations [m/s^2, rad/s^2]
Accel = Callable[[np.ndarray, np.ndarray, SpatialMode, float], np.ndarray]


def rk4_step(
    dyn: SceneDynamics, accel: Accel, q: np.ndarray, v: np.ndarray, mode: SpatialMode, h: float, t: float
) -> tuple[np.ndarray, np.ndarray]:
    """One classical RK4 step of length ``h`` [s] for ``qdot = G(q) v, vdot = accel`` (no projection)."""
    b = dyn.scene.base_q
    a1, k1 = accel(q, v, mode, t), dyn.qdot(q, v)
    q2, v2 = q + 0.5 * h * k1, v + 0.5 * h * a1
    a2, k2 = accel(normalized(q2, b), v2, mode, t + 0.5 * h), dyn.qdot(q2, v2)
    q3, v3 = q + 0.5 * h * k2, v + 0.5 * h * a2
    a3, k3 = accel(normalized(q3, b), v3, mode, t + 0.5 * h), dyn.qdot(q3, v3)
    q4, v4 = q + h * k3, v + h * a3
    a4, k4 = accel(normalized(q4, b), v4, mode, t + h), dyn.qdot(q4, v4)
    q_next = q + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    v_next = v + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    return normalized(q_next, b), v_next


class PeriodResult:
    """The state after a period, its events and the largest pre-projection error of each constraint row."""

    def __init__(self, q: np.ndarray, v: np.ndarray, mode: SpatialMode, events: list[EventRecord]) -> None:
        self.q, self.v, self.mode, self.events = q, v, mode, events
        self.position_drift: dict[str, float] = {}
        self.velocity_drift: dict[str, float] = {}

    def note(self, mode: SpatialMode, position: np.ndarray, velocity: np.ndarray) -> None:
        """Keep the largest errors per constraint."""
        for name, rows in mode.constraints.slices().items():
            self.position_drift[name] = max(
                self.position_drift.get(name, 0.0), float(np.max(position[rows], initial=0))
            )
            self.velocity_drift[name] = max(
                self.velocity_drift.get(name, 0.0), float(np.max(velocity[rows], initial=0))
            )


def _crossing(
    dyn: SceneDynamics,
    accel: Accel,
    events: tuple[Event, ...],
    q: np.ndarray,
    v: np.ndarray,
    mode: SpatialMode,
    h: float,
    q1: np.ndarray,
    v1: np.ndarray,
    t: float,
) -> tuple[float, Event] | None:
    found: tuple[float, Event] | None = None
    for event in events:
        g0, g1 = event.value(q, v, t), event.value(q1, v1, t + h)
        if not event.crossed(g0, g1):
            continue

        def guard(s: float, event: Event = event) -> float:
            return event.value(*rk4_step(dyn, accel, q, v, mode, s, t), t + s)

        s = h
        if g1 != 0.0:
            from scipy.optimize import brentq

            s = brentq(guard, 0.0, h, xtol=EVENT_TIME_TOL, rtol=4 * np.finfo(float).eps, maxiter=200)
            if not event.crossed(g0, guard(s)):
                s = min(s + 2 * EVENT_TIME_TOL, h)
        if found is None or s < found[0]:
            found = (s, event)
    return found


def integrate_period(
    dyn: SceneDynamics,
    accel: Accel,
    q: np.ndarray,
    v: np.ndarray,
    mode: SpatialMode,
    t0: float,
    duration: float,
    substeps: int,
) -> PeriodResult:
    """Integrate ``duration`` [s] in ``substeps`` RK4 steps from ``t0`` [s], with events and projection."""
    names = dyn.scene.coordinate_names
    h = duration / substeps
    records: list[EventRecord] = []
    result = PeriodResult(q, v, mode, records)
    t = t0
    for k in range(substeps):
        t_end = t0 + (k + 1) * h
        remaining = t_end - t
        while remaining > 0.0:
            q1, v1 = rk4_step(dyn, accel, q, v, mode, remaining, t)
            hit = _crossing(dyn, accel, mode.events, q, v, mode, remaining, q1, v1, t) if mode.events else None
            if hit is None:
                q, v = q1, v1
                break
            s, event = hit
            if len(records) >= MAX_EVENTS_PER_PERIOD:
                raise SimulationError(
                    t + s, "events", event.name, f"more than {MAX_EVENTS_PER_PERIOD} events in a period"
                )
            qc, vc = rk4_step(dyn, accel, q, v, mode, s, t)
            _check_finite(names, t + s, qc, vc)
            reset = event.reset(qc, vc, t + s) if event.timed else event.reset(qc, vc)
            records.append(
                EventRecord(t + s, event.name, mode.name, reset.mode.name, qc, vc, reset.q, reset.v, reset.info)
            )
            q, v, mode = reset.q, reset.v, reset.mode
            projected = dyn.project(q, v, mode.constraints, t + s)
            result.note(mode, projected.position_before, projected.velocity_before)
            q, v = projected.q, projected.v
            t += s
            remaining = t_end - t
        t = t_end
        _check_finite(names, t, q, v)
    projected = dyn.project(q, v, mode.constraints, t)
    result.note(mode, projected.position_before, projected.velocity_before)
    q, v = projected.q, projected.v
    result.q, result.v, result.mode = q, v, mode
    return result


def _check_finite(names: tuple[str, ...], t: float, q: np.ndarray, v: np.ndarray) -> None:
    bad = np.flatnonzero(~np.isfinite(v))
    if bad.size:
        raise DivergenceError(t, "velocity", names[bad[0]], f"velocity became {v[bad[0]]}")
    if not np.isfinite(q).all():
        raise DivergenceError(t, "position", "q", "a configuration entry became NaN or infinite")
