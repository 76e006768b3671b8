"""Fixed-step RK4 with event location: the hybrid integrator behind every ideal plant.

The state is ``(q, v)`` with ``qdot = v`` (all coordinates are scalar and
additive in a planar chain). Within a mode, ``accel(q, v, mode)`` gives the
accelerations; locked coordinates have zero velocity and acceleration.

After every RK4 substep the guards of the current mode's events are
evaluated. If one changed sign in its direction, the crossing is located by
Brent's method on the RK4 step length ``s`` (the same formula, evaluated for a
shorter step, so the located time is consistent with the integrator), the reset
map is applied at ``t + s``, and the rest of the substep is integrated in the
new mode. Guards are sampled at substep ends: a guard that changes sign twice
within one substep is missed.

Time-dependent (rheonomic) plants, such as a support moving on a prescribed
trajectory, pass ``timed=True``: ``accel`` then takes the time as a fourth
argument (RK4's stage times ``t, t + h/2, t + h/2, t + h``), guards marked
``timed`` take it as a third, and ``exact(q, v, mode, t)`` overwrites the
prescribed entries of the state at the end of every substep and after every
reset. Without them the arithmetic is the time-independent one, bit for bit.

:func:`split_period` cuts a control period at break times (a push's start and
stop, the start of a support motion): every plant integrates a period as its
segments, one :func:`integrate_period` call each.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from uneven.core.errors import DivergenceError, SimulationError
from uneven.core.timeline import EVENT_TIME_TOL, MAX_EVENTS_PER_PERIOD, EventRecord, Segment, split_period  # noqa: F401
from uneven.supports.base import Event, Mode

Accel = Callable[..., np.ndarray]
#: ``exact(q, v, mode, t)``: the state with its prescribed entries at their exact values
Exact = Callable[[np.ndarray, np.ndarray, Mode, float], tuple[np.ndarray, np.ndarray]]


def rk4_step(
    accel: Accel, q: np.ndarray, v: np.ndarray, mode: Mode, h: float, t: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """One classical Runge-Kutta step of length ``h`` [s] for ``qdot = v, vdot = accel``.

    With ``t`` [s] given, ``accel`` is called with the stage time as its fourth argument.
    """
    if t is not None:
        return _rk4_timed(accel, q, v, mode, h, t)
    a1 = accel(q, v, mode)
    q2, v2 = q + 0.5 * h * v, v + 0.5 * h * a1
    a2 = accel(q2, v2, mode)
    q3, v3 = q + 0.5 * h * v2, v + 0.5 * h * a2
    a3 = accel(q3, v3, mode)
    q4, v4 = q + h * v3, v + h * a3
    a4 = accel(q4, v4, mode)
    q_next = q + (h / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4)
    v_next = v + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    return q_next, v_next


def _rk4_timed(
    accel: Accel, q: np.ndarray, v: np.ndarray, mode: Mode, h: float, t: float
) -> tuple[np.ndarray, np.ndarray]:
    a1 = accel(q, v, mode, t)
    q2, v2 = q + 0.5 * h * v, v + 0.5 * h * a1
    a2 = accel(q2, v2, mode, t + 0.5 * h)
    q3, v3 = q + 0.5 * h * v2, v + 0.5 * h * a2
    a3 = accel(q3, v3, mode, t + 0.5 * h)
    q4, v4 = q + h * v3, v + h * a3
    a4 = accel(q4, v4, mode, t + h)
    q_next = q + (h / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4)
    v_next = v + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    return q_next, v_next


def _first_crossing(
    accel: Accel,
    events: tuple[Event, ...],
    q: np.ndarray,
    v: np.ndarray,
    mode: Mode,
    h: float,
    q1: np.ndarray,
    v1: np.ndarray,
    t: float | None = None,
) -> tuple[float, Event] | None:
    """Earliest event crossed within a step of length ``h`` from ``t`` [s] (timed plants), with its length ``s``."""
    found: tuple[float, Event] | None = None
    tt = 0.0 if t is None else t
    for event in events:
        g0, g1 = event.value(q, v, tt), event.value(q1, v1, tt + h)
        if not event.crossed(g0, g1):
            continue

        def guard(s: float, event: Event = event) -> float:
            return event.value(*rk4_step(accel, q, v, mode, s, t), tt + s)

        s = h
        if g1 != 0.0:
            from scipy.optimize import brentq

            s = brentq(guard, 0.0, h, xtol=EVENT_TIME_TOL, rtol=4 * np.finfo(float).eps, maxiter=200)
            # take the state just past the surface, so that the guard does not fire again
            # from the wrong side at the start of the next step
            if not event.crossed(g0, guard(s)):
                s = min(s + 2 * EVENT_TIME_TOL, h)
        if found is None or s < found[0]:
            found = (s, event)
    return found


def integrate_period(
    accel: Accel,
    q: np.ndarray,
    v: np.ndarray,
    mode: Mode,
    t0: float,
    duration: float,
    substeps: int,
    names: list[str],
    timed: bool = False,
    exact: Exact | None = None,
) -> tuple[np.ndarray, np.ndarray, Mode, list[EventRecord]]:
    """Integrate ``duration`` [s] in ``substeps`` RK4 steps, handling events on the way.

    Args:
        accel: accelerations of the plant in a mode, with the torque held.
        q: configuration at ``t0``.
        v: velocity at ``t0``.
        mode: mode at ``t0``.
        t0: start time [s].
        duration: length of the period [s].
        substeps: number of RK4 steps in the period (without events).
        names: coordinate names, for error messages.
        timed: ``accel`` takes the time [s] as a fourth argument (a rheonomic plant).
        exact: overwrites the prescribed entries of ``(q, v)`` at the end of every
            substep and after every reset (with ``timed``).

    Returns:
        the configuration, velocity and mode at ``t0 + duration``, and the events
        that fired, in time order.
    """
    h = duration / substeps
    records: list[EventRecord] = []
    t = t0
    for k in range(substeps):
        t_end = t0 + (k + 1) * h
        remaining = t_end - t
        while remaining > 0.0:
            at = t if timed else None
            q1, v1 = rk4_step(accel, q, v, mode, remaining, at)
            hit = _first_crossing(accel, mode.events, q, v, mode, remaining, q1, v1, at) if mode.events else None
            if hit is None:
                q, v = q1, v1
                break
            s, event = hit
            if len(records) >= MAX_EVENTS_PER_PERIOD:
                raise SimulationError(
                    t + s,
                    "events",
                    event.name,
                    f"more than {MAX_EVENTS_PER_PERIOD} events in one control period (chattering)",
                )
            qc, vc = rk4_step(accel, q, v, mode, s, at)
            _check_finite(names, t + s, qc, vc)
            reset = event.reset(qc, vc, t + s) if event.timed else event.reset(qc, vc)
            q_after, v_after = reset.q, reset.v.copy()
            # a locked coordinate has zero velocity by definition: drop the reset's rounding residue
            v_after[list(reset.mode.locked)] = 0.0
            if exact is not None:
                q_after, v_after = exact(q_after, v_after, reset.mode, t + s)
            records.append(
                EventRecord(
                    time=t + s,
                    name=event.name,
                    mode_before=mode.name,
                    mode_after=reset.mode.name,
                    q_before=qc,
                    v_before=vc,
                    q_after=q_after,
                    v_after=v_after,
                    info=reset.info,
                )
            )
            q, v, mode = q_after, v_after, reset.mode
            t += s
            remaining = t_end - t
        t = t_end
        if exact is not None:
            q, v = exact(q, v, mode, t)
        _check_finite(names, t, q, v)
    return q, v, mode, records


def _check_finite(names: list[str], t: float, q: np.ndarray, v: np.ndarray) -> None:
    for name, arr in (("position", q), ("velocity", v)):
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise DivergenceError(t, name, names[bad[0]], f"{name} became {arr[bad[0]]}")
