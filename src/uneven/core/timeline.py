"""The timeline of a control period: break times cut it into segments, events are recorded as they happen.

:func:`split_period` cuts a control period at break times (a push's start and
stop, the start of a support motion): every plant integrates a period as its
segments. :class:`EventRecord` is one event (an impact, a support jump) as it
happened, with the state before and after.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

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
