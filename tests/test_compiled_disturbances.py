"""Disturbances on the compiled engine against the Python engine (the reference) at the same settings."""

from __future__ import annotations

import numpy as np
import pytest

from test_compiled_engine import assert_equal_runs, both
from uneven.simulation import engine
from uneven.studies.run import run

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


#: each run lasts until its push has acted: 0.3 s past the push's end or more (0.5 s on the rotating surface, whose
#: pushes end by 0.15 s), and on the toe past the heel strike
@pytest.mark.slow
@pytest.mark.parametrize(
    "name, overrides, duration",
    [
        ("rotating-surface", BODY_MID_PERIOD, 0.5),
        ("rotating-surface", ARM_MID_PERIOD, 0.5),
        ("rotating-surface", TWO_OVERLAPPING, 0.5),
        ("rotating-surface", IMPULSE, 0.5),
        ("rotating-surface", ["controller.type=inertial-coupling-qp", *BODY_MID_PERIOD], 0.5),
        ("rotating-surface", ["controller.type=inertial-coupling-qp", *IMPULSE], 0.5),
        # the heel strikes at 0.62 s (0.80 s without the push)
        ("jointed-toe", push(0, "body", 0.2, 0.01, 0.3001, force_x=-5.0, force_z=2.0, duration=0.0433), 0.8),
        (
            "jointed-toe",
            push(0, "thigh", 0.1, 0.0, 0.7903, force_x=8.0, duration=0.0211),
            1.1,
        ),  # across the heel strike
        ("jointed-toe", push(0, "tibia", 0.15, 0.0, 1.2001, impulse_x=0.5), 1.5),  # after landing
    ],
)
def test_pushes_give_the_same_run_on_both_engines(name, overrides, duration):
    base = [f"duration={duration}", *overrides]
    py, cc = both(name, base)
    assert cc.setup.pushes and py.setup.pushes == cc.setup.pushes
    assert_equal_runs(py, cc)
    plain = run(name, [f"duration={duration}", "engine=compiled", *[o for o in overrides if not o.startswith("dist")]])
    k = min(len(plain.trajectory.t), len(cc.trajectory.t))
    assert np.abs(plain.trajectory.q[:k] - cc.trajectory.q[:k]).max() > 1e-5  # the push acted
    if name == "jointed-toe":
        assert len(cc.trajectory.events) == 1


@pytest.mark.parametrize("controller", ["inertial-coupling", "inertial-coupling-qp"])
def test_a_push_that_makes_the_robot_fall_fails_the_same_way(controller):
    py, cc = both("rotating-surface", ["duration=1.0", f"controller.type={controller}", *FALLING])
    # the run stops: it falls, or (the QP controller, whose QP holds the pivot's force in its cone) no torque keeps
    # the pivot from slipping and the QP is infeasible (qp_failed, naming the level)
    assert py.trajectory.failure is not None and py.trajectory.failure["reason"] in ("fell", "joint_limit", "qp_failed")
    assert_equal_runs(py, cc)
    assert str(py.error) == str(cc.error)


@pytest.mark.slow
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


# --- support motion: a moving floor and a tilting deck ----------------------------------------------
def motion(i: int, coordinate: str, shape: str, **keys: object) -> list[str]:
    """``--set`` lines of ``disturbance[i]``: a support-motion table."""
    out = [f"disturbance[{i}].type=support-motion", f"disturbance[{i}].coordinate={coordinate}"]
    return out + [f"disturbance[{i}].shape={shape}"] + [f"disturbance[{i}].{k}={v!r}" for k, v in keys.items()]


FLOOR = motion(0, "x", "sine", amplitude=0.004, frequency=1.5)  # moving with the floor from t = 0
FLOOR_LATER = motion(0, "x", "sine", amplitude=0.004, frequency=1.5, start=0.3001)  # impulsive start mid-period
FLOOR_RAMP = motion(0, "x", "ramp", rate=0.05, start=0.2)  # impulsive start on a period boundary
DECK = motion(0, "tilt", "sine", amplitude=1.0, frequency=0.5, start=1.0)  # after landing, on a period boundary
DECK_MID = motion(0, "tilt", "sine", amplitude=1.0, frequency=0.7, phase_deg=40.0, start=1.1003)
DECK_BEFORE = motion(0, "tilt", "sine", amplitude=1.0, frequency=0.5, start=0.5003)  # the heel lands on a moving deck
QP = ["controller.type=inertial-coupling-qp"]


#: each run lasts until its motion has acted: 0.4 s past its start, and on the toe 0.1 s past the heel strike
#: (0.80 s on the deck at rest, 0.82 s on the moving deck, 0.69 s on the floor moving from 0.4 s); those that fall
#: (FLOOR_LATER and FLOOR_RAMP without the QP, at 0.21-0.32 s) fall well within it
@pytest.mark.slow
@pytest.mark.parametrize(
    "name, overrides, native, duration",
    [
        ("rotating-surface", FLOOR, True, 0.7),  # a whole period of the 1.5 Hz sine
        ("rotating-surface", FLOOR_LATER, True, 0.7),
        ("rotating-surface", FLOOR_RAMP, True, 0.6),
        ("rotating-surface", [*QP, *FLOOR], False, 0.7),
        pytest.param(
            "rotating-surface",
            [*QP, *FLOOR_LATER],
            False,
            0.7,
            marks=pytest.mark.xfail(
                strict=True,
                reason="open: with the pivot's force cone and the joint-range horizon in its QP, the QP controller on "
                "the later floor motion takes the two engines 9.0e-9 apart (bound 1e-9); not yet analysed",
            ),
        ),
        ("rotating-surface", [*FLOOR_LATER, *push(1, "body", 0.2, 0.0, 0.2999, force_x=2.0, duration=0.1)], True, 0.7),
        ("jointed-toe", DECK, True, 1.4),
        ("jointed-toe", DECK_MID, True, 1.5),
        ("jointed-toe", DECK_BEFORE, True, 1.0),
        ("jointed-toe", motion(0, "x", "sine", amplitude=0.003, frequency=1.0, start=0.4), True, 0.8),
        (
            "jointed-toe",
            [*DECK_MID, *motion(1, "x", "sine", amplitude=0.002, frequency=0.8, start=1.1003)],
            True,
            1.5,
        ),
    ],
)
def test_support_motion_gives_the_same_run_on_both_engines(name, overrides, native, duration):
    py, cc = both(name, [f"duration={duration}", *overrides])
    assert cc.setup.support_motion is not None
    assert_equal_runs(py, cc)
    assert (cc.trajectory.q[:, 0] != 0.0).any() or name == "jointed-toe"
    if name == "jointed-toe":  # the heel strike is in the run
        assert "heel_strike" in [e.name for e in cc.trajectory.events]
    spec = engine._spec(cc.setup, duration, 0.002, 10)
    assert spec["floor_frame"]  # the engine takes the sample to the floor's frame, before A/B or the callback
    assert (spec["controller"] == 2) != native and engine.native(cc.setup) == native  # A/B natively
    plain = run(name, [f"duration={duration}", "engine=compiled", *[o for o in overrides if not o.startswith("dist")]])
    k = min(len(plain.trajectory.t), len(cc.trajectory.t))
    assert np.abs(plain.trajectory.q[:k, 1:] - cc.trajectory.q[:k, 1:]).max() > 1e-6  # the support moved the robot


def test_a_support_motion_with_noise_through_the_callback():
    """Controller A wrapped with a noise stage runs through the callback, which takes the floor's frame itself."""
    noisy = ["disturbance[1].type=sensor-noise", "disturbance[1].std_phi_deg=0.002", "disturbance[1].seed=5"]
    py, cc = both("rotating-surface", ["duration=1.0", *FLOOR_LATER, *noisy])
    assert engine._spec(cc.setup, 1.0, 0.002, 10)["controller"] == 2
    assert_equal_runs(py, cc)


@pytest.mark.slow
def test_a_csv_support_motion_gives_the_same_run_on_both_engines(tmp_path):
    """The clamped cubic spline evaluated in C++ from scipy's piecewise polynomial."""
    times = np.linspace(0.1033, 0.9, 9)
    values = 0.003 * np.sin(7.0 * times) * np.linspace(0.0, 1.0, 9)
    path = tmp_path / "floor.csv"
    path.write_text("t,value\n" + "".join(f"{float(t)!r},{float(v)!r}\n" for t, v in zip(times, values, strict=True)))
    keys = [*motion(0, "x", "csv"), f"disturbance[0].file={path}"]
    py, cc = both("rotating-surface", ["duration=1.2", *keys])
    assert_equal_runs(py, cc)
    profile = cc.setup.support_motion.profiles[0]
    spec = engine._motion_spec(profile)
    for t in np.concatenate([np.linspace(0.0, 1.0, 201), times]):
        piece, *mine = engine._engine.motion_at(spec, float(t))
        assert piece == profile.piece(float(t))
        ref = profile.at(float(t), piece)
        assert np.abs(np.array(mine) - ref).max() <= 1e-15 * max(1.0, np.abs(ref).max()) * 100


@pytest.mark.parametrize(
    "keys",
    [
        motion(0, "x", "sine", amplitude=0.01, frequency=1.3, phase_deg=25.0, start=0.2),
        motion(0, "x", "ramp", rate=-0.2, start=0.1),
        motion(0, "tilt", "sine", amplitude=3.0, frequency=0.9, start=0.0),
    ],
)
def test_profiles_are_evaluated_as_the_python_profile(keys):
    name = "jointed-toe" if "tilt" in keys[1] else "rotating-surface"
    setup = run(name, ["duration=0.01", "engine=python", *keys]).setup
    profile = setup.support_motion.profiles[0]
    spec = engine._motion_spec(profile)
    for t in np.linspace(0.0, 2.0, 401):
        piece, *mine = engine._engine.motion_at(spec, float(t))
        assert piece == profile.piece(float(t))
        assert np.abs(np.array(mine) - profile.at(float(t), piece)).max() <= 1e-14


@pytest.mark.parametrize("name", ["rotating-surface", "jointed-toe"])
def test_galilean_a_floor_at_constant_velocity_on_the_compiled_engine(name):
    """A ramp from t = 0: the motion relative to the floor is the static run's (1e-10); the heel lands alike."""
    rate = 0.7
    static = run(name, ["engine=compiled", "duration=1.0"]).trajectory
    moving = run(name, ["engine=compiled", "duration=1.0", *motion(0, "x", "ramp", rate=rate)])
    assert moving.scenario.resolved["engine"] == "compiled"
    tr = moving.trajectory
    assert [e.name for e in tr.events] == [e.name for e in static.events]
    for a, b in zip(tr.events, static.events, strict=True):
        assert abs(a.time - b.time) < 1e-10
        for key in b.info["impulse"]:
            assert a.info["impulse"][key] == pytest.approx(b.info["impulse"][key], rel=1e-9)
    assert np.abs(tr.q[:, 1:] - static.q[:, 1:]).max() < 1e-10
    assert np.abs(tr.v[:, 1:] - static.v[:, 1:]).max() < 1e-10
    assert np.abs(tr.tau - static.tau).max() < 1e-10
    assert np.abs(tr.q[:, 0] - rate * tr.t).max() < 1e-12 and np.abs(tr.v[:, 0] - rate).max() < 1e-12
    assert np.abs(tr.com_x - rate * tr.t - static.com_x).max() < 1e-10


@pytest.mark.parametrize("overrides", [FLOOR_LATER, FLOOR_RAMP])
def test_an_impulsive_start_conserves_the_free_rows_momentum_on_the_compiled_engine(overrides):
    """Across the support_jump the free rows' momentum (Pinocchio's H v) is unchanged; x_f takes s'(t_b+)."""
    result = run("rotating-surface", ["engine=compiled", "duration=0.5", *overrides], raise_on_failure=False)
    (jump,) = [e for e in result.trajectory.events if e.name == "support_jump"]
    H = result.setup.model.mass_matrix(jump.q_before)
    free = list(range(1, H.shape[0]))
    before, after = (H @ jump.v_before)[free], (H @ jump.v_after)[free]
    assert np.abs(after - before).max() <= 1e-12 * max(1.0, np.abs(before).max())
    profile = result.setup.support_motion.profiles[0]
    assert jump.v_after[0] == profile.at(jump.time, 1)[1] and jump.v_before[0] == 0.0
    assert jump.info["dv"] == jump.v_after[0]


def test_the_heel_lands_on_the_moving_deck_at_its_exact_velocity():
    result = run("jointed-toe", ["engine=compiled", "duration=1.0", *DECK_BEFORE])
    (strike,) = result.trajectory.events
    profile = result.setup.support_motion.profiles[0]
    s, ds, _ = profile.at(strike.time, 1)
    assert strike.q_after[1] == result.setup.support.phi_flat + s and strike.v_after[1] == ds
    assert strike.info["on"] == "moving support (heel_z normal to the deck)"


@pytest.mark.slow
@pytest.mark.parametrize("name", ["push-recovery", "moving-floor", "tilting-deck"])
def test_the_disturbed_builtin_scenarios_run_natively_and_equal_over_the_whole_run(name):
    """No fallback: the built-in push and support-motion scenarios on the compiled engine, to 1e-9."""
    py, cc = both(name, [])
    assert cc.setup.pushes or cc.setup.support_motion
    assert engine.setup_unsupported(cc.setup) is None
    assert len(py.trajectory.t) == round(py.scenario.duration / py.scenario.control_period) + 1
    assert_equal_runs(py, cc)


def test_native_runs_with_disturbances_release_the_gil_for_the_whole_run():
    """engine.native (the threads backend's choice): pushes and the floor frame keep A and B native."""
    from uneven.scenarios.build import build
    from uneven.scenarios.load import load_scenario

    def native(name, overrides):
        return engine.native(build(load_scenario(name, ["engine=compiled", *overrides])))

    assert native("rotating-surface", BODY_MID_PERIOD) and native("rotating-surface", FLOOR)
    assert native("jointed-toe", DECK)
    assert not native("rotating-surface", [*QP, *FLOOR]) and not native("rotating-surface", [*QP, *BODY_MID_PERIOD])
    noisy = ["disturbance[1].type=sensor-noise", "disturbance[1].std_phi_deg=0.002"]
    assert not native("rotating-surface", [*FLOOR, *noisy])


# --- a motion that has not started, and a failed solve on a moving support ---------------------------
TORQUE_LIMITED = ["controller.type=joint-pd", "robot_options.torque_limits=[3.0,3.0,3.0]"]  # falls at about 0.7 s


@pytest.mark.slow
@pytest.mark.parametrize(
    "name, base, table, start",
    [
        ("rotating-surface", ["duration=0.4"], FLOOR_LATER, 0.3001),  # controller A, natively
        ("rotating-surface", ["duration=0.4", *QP], FLOOR_LATER, 0.3001),  # through the callback
        ("rotating-surface", ["duration=0.5"], FLOOR_RAMP, 0.2),  # on a period boundary
        ("jointed-toe", ["duration=1.1"], DECK_MID, 1.1003),  # B; the heel lands on the deck at rest
        ("jointed-toe", ["duration=1.1"], motion(0, "x", "sine", amplitude=0.003, frequency=1.0, start=1.0003), 1.0003),
        (
            "jointed-toe",
            ["duration=0.9", *TORQUE_LIMITED],
            motion(0, "tilt", "sine", amplitude=5.0, frequency=0.5, start=0.7003),
            0.7003,
        ),
        ("tilting-deck", ["duration=1.0", *TORQUE_LIMITED, "disturbance[0].amplitude=5.0"], [], 1.0),
    ],
)
def test_the_rows_before_a_motion_starts_are_the_run_without_it_on_both_engines(name, base, table, start):
    """Bit for bit: a table that has not started changes no arithmetic (dynamics, segments, impact, floor frame)."""
    plain_base = base if table else [*base, "disturbance[0].amplitude=0"]  # a built-in table: amplitude 0 is none
    for eng in ("python", "compiled"):
        plain = run(name, [*plain_base, f"engine={eng}"], raise_on_failure=False)
        moved = run(name, [*base, *table, f"engine={eng}"], raise_on_failure=False)
        assert plain.setup.support_motion is None and moved.setup.support_motion is not None
        a, b = plain.trajectory, moved.trajectory
        k = int(np.sum(a.t < start - 1e-12))
        assert 0 < k <= len(b.t)
        for x in ("q", "v", "tau", "tau_command", "com_x", "com_xdot"):
            assert np.array_equal(getattr(a, x)[:k], getattr(b, x)[:k]), (eng, x)
        before = [(e.time, e.name, e.info) for e in a.events if e.time < start]
        assert before == [(e.time, e.name, e.info) for e in b.events if e.time < start]
        if len(b.t) > k + 5:  # the motion then acts
            n = min(len(a.t), len(b.t))
            assert np.abs(a.q[k:n, 1:] - b.q[k:n, 1:]).max() > 1e-9


def test_a_failed_solve_on_a_moving_support_is_the_same_divergence_on_both_engines():
    """numpy's LinAlgError in the rheonomic solve and the compiled engine's failed Cholesky: the same failure.

    No valid robot reaches it (every link above the foot has mass and inertia, so H
    and each H_FF are positive definite; validate_robot refuses a massless link), so
    the robot's arm is made massless past the validation: its column of H is 0.
    """
    import copy
    import dataclasses

    from uneven.core.errors import SimulationError
    from uneven.scenarios.build import build
    from uneven.scenarios.load import load_scenario
    from uneven.simulation.plants.pinocchio_plant import PinocchioPlant
    from uneven.simulation.simulate import simulate

    sc = load_scenario("rotating-surface", ["duration=0.2", *FLOOR])
    robot = copy.copy(sc.robot)
    object.__setattr__(robot, "links", (*robot.links[:-1], dataclasses.replace(robot.links[-1], massless=True)))
    object.__setattr__(sc, "robot", robot)
    setup = build(sc)
    assert (setup.model.mass_matrix(setup.q0)[-1] == 0.0).all()
    plant = PinocchioPlant(setup.model, 10, support_motion=setup.support_motion)
    with pytest.raises(SimulationError) as python:
        simulate(setup.model, setup.controller, plant, setup.q0, setup.v0, setup.mode0, 0.2, 0.002, setup.limits)
    with pytest.raises(SimulationError) as compiled:
        engine.simulate_compiled(setup, 0.2, 0.002, 10)
    expected = {"reason": "diverged", "time": 0.0, "quantity": "plant", "where": "linear algebra"}
    assert {k: python.value.as_dict()[k] for k in expected} == expected
    assert compiled.value.as_dict() == python.value.as_dict() and str(compiled.value) == str(python.value)
    assert len(compiled.value.trajectory.t) == len(python.value.trajectory.t) == 1


@pytest.mark.slow
def test_the_rows_before_a_push_are_the_run_without_it_on_both_engines():
    """An unsplit period keeps its own length (split_period), so a push changes nothing before it starts."""
    for eng in ("python", "compiled"):
        a = run("rotating-surface", ["duration=0.4", f"engine={eng}"]).trajectory
        b = run("rotating-surface", ["duration=0.4", f"engine={eng}", *BODY_MID_PERIOD]).trajectory
        k = int(np.sum(a.t < 0.1003))
        assert k == 51 and all(np.array_equal(getattr(a, x)[:k], getattr(b, x)[:k]) for x in ("q", "v", "tau"))
        assert np.abs(a.q[k:, 1:] - b.q[k:, 1:]).max() > 1e-9
