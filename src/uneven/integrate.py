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

import math
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
from scipy.optimize import brentq

from uneven.errors import DivergenceError, SimulationError
from uneven.supports.base import Event, Mode

Accel = Callable[..., np.ndarray]
#: ``exact(q, v, mode, t)``: the state with its prescribed entries at their exact values
Exact = Callable[[np.ndarray, np.ndarray, Mode, float], tuple[np.ndarray, np.ndarray]]

#: tolerance on the located event time [s]
EVENT_TIME_TOL = 1e-12
#: a run stops if more events than this fire within one control period
MAX_EVENTS_PER_PERIOD = 100


class EventRecord(NamedTuple):
    """One event as it happened.

    Attributes:
        time: located crossing time [s].
        name: event type.
        mode_before: mode name before the event.
        mode_after: mode name after the event.
        q_before: configuration at the crossing, before the reset.
        v_before: velocity just before the reset.
        q_after: configuration after the reset.
        v_after: velocity just after the reset.
        info: event-specific data (impulse...).
    """

    time: float
    name: str
    mode_before: str
    mode_after: str
    q_before: np.ndarray
    v_before: np.ndarray
    q_after: np.ndarray
    v_after: np.ndarray
    info: dict[str, Any]


class Segment(NamedTuple):
    """One piece of a control period between break times.

    Attributes:
        start: its start time [s] (the period's start or a break time).
        length: its length [s].
        steps: RK4 steps in it.
        mid: its midpoint [s] (which side of every break it is on).
        breaks: the break times at its start (within the tolerance of :func:`split_period`) [s].
    """

    start: float
    length: float
    steps: int
    mid: float
    breaks: tuple[float, ...]


def split_period(t0: float, duration: float, substeps: int, breaks: tuple[float, ...] | list[float]) -> list[Segment]:
    """The period ``[t0, t0 + duration)`` split at the break times inside it.

    A break within ``1e-9 x duration / substeps`` of the period's start is at the
    start of its first segment; one that close to its end belongs to the next
    period's start. A segment gets as many RK4 steps as it needs for steps of at
    most ``duration / substeps``, so a period without a break inside is one
    segment of ``substeps`` steps and length ``duration``, as without breaks.

    Args:
        t0: start of the period [s].
        duration: its length [s].
        substeps: RK4 steps of a whole period.
        breaks: break times [s], in any order, repeats allowed.
    """
    h = duration / substeps
    end = t0 + duration
    eps = 1e-9 * h
    cuts = sorted({t for t in breaks if t0 + eps < t < end - eps})
    bounds = [t0, *cuts, end]
    out = []
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        steps = substeps if len(bounds) == 2 else max(1, math.ceil((b - a) / h - 1e-9))
        at = tuple(sorted({t for t in breaks if abs(t - a) <= eps}))
        length = duration if len(bounds) == 2 else b - a  # unsplit: the period itself, as without breaks
        out.append(Segment(a, length, steps, 0.5 * (a + b), at))
    return out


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
