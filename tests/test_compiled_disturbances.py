"""Disturbances on the compiled engine against the Python engine (the reference) at the same settings."""

from __future__ import annotations

import numpy as np
import pytest

from test_compiled_engine import assert_equal_runs, both
from uneven import engine
from uneven.run import run

pytestmark = pytest.mark.skipif(engine.UNAVAILABLE is not None, reason=str(engine.UNAVAILABLE))


def push(i: int, link: str, along: float, normal: float, start: float, **amount: float) -> list[str]:
    """``--set`` lines of ``disturbance[i]``: a push with ``force_x``/``force_z``/``duration`` or an impulse."""
    keys = {"type": "push", "link": link, "along": along, "normal": normal, "start": start, **amount}
    return [
        f"disturbance[{i}].{k}={v!r}" if not isinstance(v, str) else f"disturbance[{i}].{k}={v}"
        for k, v in keys.items()
    ]


BODY_MID_PERIOD = push(0, "body", 0.3, 0.02, 0.1003, force_x=3.0, force_z=1.5, duration=0.05)
ARM_MID_PERIOD = push(0, "arm", 0.1, -0.01, 0.0501, force_x=-2.0, duration=0.0127)
TWO_OVERLAPPING = [
    *push(0, "body", 0.2, 0.0, 0.0203, force_x=4.0, duration=0.0311),
    *push(1, "arm", 0.05, 0.01, 0.0389, force_x=-1.0, force_z=2.0, duration=0.0057),
]
IMPULSE = push(0, "body", 0.1, 0.0, 0.05, impulse_x=0.3)
FALLING = push(0, "body", 0.3, 0.0, 0.0507, force_x=150.0, duration=0.04)


@pytest.mark.parametrize(
    "name, overrides",
    [
        ("rotating-surface", BODY_MID_PERIOD),
        ("rotating-surface", ARM_MID_PERIOD),
        ("rotating-surface", TWO_OVERLAPPING),
        ("rotating-surface", IMPULSE),
        ("rotating-surface", ["controller.type=inertial-coupling-qp", *BODY_MID_PERIOD]),
        ("rotating-surface", ["controller.type=inertial-coupling-qp", *IMPULSE]),
        ("jointed-toe", push(0, "body", 0.2, 0.01, 0.3001, force_x=-5.0, force_z=2.0, duration=0.0433)),
        ("jointed-toe", push(0, "thigh", 0.1, 0.0, 0.7903, force_x=8.0, duration=0.0211)),  # across the heel strike
        ("jointed-toe", push(0, "tibia", 0.15, 0.0, 1.2001, impulse_x=0.5)),  # after landing
    ],
)
def test_pushes_give_the_same_run_on_both_engines(name, overrides):
    base = ["duration=1.5", *overrides]
    py, cc = both(name, base)
    assert cc.setup.pushes and py.setup.pushes == cc.setup.pushes
    assert_equal_runs(py, cc)
    plain = run(name, ["duration=1.5", "engine=compiled", *[o for o in overrides if not o.startswith("dist")]])
    k = min(len(plain.trajectory.t), len(cc.trajectory.t))
    assert np.abs(plain.trajectory.q[:k] - cc.trajectory.q[:k]).max() > 1e-5  # the push acted
    if name == "jointed-toe":
        assert len(cc.trajectory.events) == 1


@pytest.mark.parametrize("controller", ["inertial-coupling", "inertial-coupling-qp"])
def test_a_push_that_makes_the_robot_fall_fails_the_same_way(controller):
    py, cc = both("rotating-surface", ["duration=1.0", f"controller.type={controller}", *FALLING])
    assert py.trajectory.failure is not None and py.trajectory.failure["reason"] in ("fell", "joint_limit")
    assert_equal_runs(py, cc)
    assert str(py.error) == str(cc.error)


def test_a_push_with_noise_and_delay_through_the_callback():
    """The measured controller (a Python controller on the compiled engine) and a push natively."""
    noisy = [
        "disturbance[1].type=sensor-noise",
        "disturbance[1].std_phi_deg=0.01",
        "disturbance[1].seed=3",
        "disturbance[2].type=delay",
        "disturbance[2].periods=1",
    ]
    py, cc = both(
        "rotating-surface", ["duration=0.5", "controller.type=inertial-coupling-qp", *BODY_MID_PERIOD, *noisy]
    )
    assert type(cc.setup.controller).__name__ == "MeasuredController"
    assert_equal_runs(py, cc)


def test_pushes_run_on_the_compiled_engine_without_a_notice(capsys):
    engine._noticed.clear()
    result = run("rotating-surface", ["duration=0.1", *BODY_MID_PERIOD])
    assert result.scenario.resolved["engine"] == "compiled"
    assert "Python engine" not in capsys.readouterr().err
