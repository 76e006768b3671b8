"""Event location in the hybrid integrator, against analytic crossing times."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import ellipk

from uneven.core.timeline import EVENT_TIME_TOL
from uneven.simulation.integrate import integrate_period
from uneven.supports.base import Event, Mode, Reset

NAMES = ["x"]


def run(accel, q0, v0, mode, duration, period=0.002, substeps=16):
    q, v = np.array([q0], float), np.array([v0], float)
    records = []
    for k in range(int(round(duration / period))):
        q, v, mode, ev = integrate_period(accel, q, v, mode, k * period, period, substeps, NAMES)
        records += ev
    return q, v, mode, records


def identity_reset(mode_after: Mode | None = None):
    def reset(q, v):
        return Reset(q.copy(), v.copy(), mode_after, {})

    return reset


def test_crossing_of_constant_acceleration_located_to_1e_10():
    """q = q0 + v0 t + a t^2 / 2 is integrated exactly by RK4; the crossing time is analytic."""
    a, q0, v0, level = 3.7, -0.05, 0.11, 0.0123
    flat = Mode("after", locked=())
    event = Event("reach", lambda q, v: q[0] - level, +1, identity_reset(flat))
    mode = Mode("before", locked=(), events=(event,))
    _, _, mode_end, records = run(lambda q, v, m: np.array([a]), q0, v0, mode, 0.2)
    t_exact = (-v0 + math.sqrt(v0**2 + 2 * a * (level - q0))) / a
    assert len(records) == 1
    assert abs(records[0].time - t_exact) <= 1e-10
    assert records[0].q_before[0] == pytest.approx(level, abs=1e-12)
    assert mode_end.name == "after"
    assert EVENT_TIME_TOL <= 1e-10


def test_pendulum_released_from_rest_reaches_the_stop_at_the_elliptic_time():
    """theta'' = -(g/L) sin(theta) from theta0 at rest reaches theta = 0 at K(sin^2(theta0/2)) / omega."""
    omega2, theta0 = 9.81 / 0.35, math.radians(60.0)
    stop = Mode("stopped", locked=(0,))
    event = Event("stop", lambda q, v: -q[0], +1, identity_reset(stop))
    mode = Mode("swinging", locked=(), events=(event,))

    def accel(q, v, m):
        return np.zeros(1) if m.locked else np.array([-omega2 * math.sin(q[0])])

    _, v_end, mode_end, records = run(accel, theta0, 0.0, mode, 0.5)
    t_exact = ellipk(math.sin(theta0 / 2) ** 2) / math.sqrt(omega2)
    assert len(records) == 1 and mode_end.name == "stopped"
    assert abs(records[0].time - t_exact) <= 1e-9
    assert v_end[0] == 0.0  # the locked coordinate keeps zero velocity


@pytest.mark.slow
def test_event_fires_once_per_crossing_and_only_in_its_direction():
    """Harmonic oscillator q = cos(w t): the guard q - 0.5 is crossed upwards once per period."""
    w = 2 * math.pi * 3.0  # 3 Hz, 1 s
    records_by_direction = {}
    for direction in (+1, -1, 0):
        holder: dict[str, Mode] = {}

        def back_to_oscillating(q, v, holder=holder):
            return Reset(q.copy(), v.copy(), holder["mode"], {})

        event = Event("level", lambda q, v: q[0] - 0.5, direction, back_to_oscillating)
        holder["mode"] = Mode("osc", locked=(), events=(event,))
        _, _, _, records = run(lambda q, v, m: -(w**2) * q, 1.0, 0.0, holder["mode"], 1.0)
        records_by_direction[direction] = [r.time for r in records]
    # downward crossings at t = (1/6 + k) / 3, upward at t = (5/6 + k) / 3
    down = [(1 / 6 + k) / 3 for k in range(3)]
    up = [(5 / 6 + k) / 3 for k in range(3)]
    assert np.allclose(records_by_direction[+1], up, atol=1e-8)
    assert np.allclose(records_by_direction[-1], down, atol=1e-8)
    assert np.allclose(records_by_direction[0], sorted(up + down), atol=1e-8)


def test_two_events_in_one_period_are_handled_in_order():
    """Two guards crossed within one control period fire in time order, each with its own reset."""
    a = 0.0
    v0 = 10.0  # [1/s]: crosses 0.001 and 0.015 within the first 2 ms period
    second_mode = Mode("second", locked=())
    second = Event("second", lambda q, v: q[0] - 0.015, +1, identity_reset(second_mode))
    first_mode = Mode("first", locked=(), events=(second,))
    first = Event("first", lambda q, v: q[0] - 0.001, +1, identity_reset(first_mode))
    mode = Mode("start", locked=(), events=(first,))
    q, v, mode_end, records = integrate_period(
        lambda q, v, m: np.array([a]), np.zeros(1), np.array([v0]), mode, 0.0, 0.002, 16, NAMES
    )
    assert [r.name for r in records] == ["first", "second"]
    assert records[0].time == pytest.approx(0.001 / v0, abs=1e-12)
    assert records[1].time == pytest.approx(0.015 / v0, abs=1e-12)
    assert mode_end.name == "second"
    assert q[0] == pytest.approx(v0 * 0.002, abs=1e-14)


def test_nan_state_stops_with_a_structured_error():
    from uneven.core.errors import DivergenceError

    mode = Mode("m", locked=())
    with pytest.raises(DivergenceError) as info:
        integrate_period(lambda q, v, m: np.array([np.nan]), np.zeros(1), np.zeros(1), mode, 0.5, 0.002, 4, NAMES)
    assert info.value.where == "x"
    assert info.value.time == pytest.approx(0.5 + 0.002 / 4)
    assert info.value.quantity == "position"
