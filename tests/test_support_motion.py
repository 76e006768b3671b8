"""``support-motion``: a moving floor and a tilting deck, in both ideal plants; physics and input checks."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from uneven.cli import main
from uneven.core.errors import InputError
from uneven.core.timeline import split_period
from uneven.disturbances import support_motion
from uneven.disturbances.support_motion import Profile, SupportMotion
from uneven.model.planar import NB, PHI, XF, PlanarModel
from uneven.scenarios.build import build
from uneven.scenarios.load import load_scenario
from uneven.simulation import engine
from uneven.simulation.plants.base import PlantState
from uneven.simulation.plants.mujoco_plant import MujocoPlant
from uneven.simulation.plants.pinocchio_plant import PinocchioPlant
from uneven.studies.run import run
from uneven.supports.base import Event, Mode

PERIOD, SUBSTEPS = 0.002, 10


def motion(coordinate: str, shape: str, i: int = 0, **keys: object) -> list[str]:
    """``--set`` overrides of one support-motion table."""
    out = [
        f"disturbance[{i}].type=support-motion",
        f"disturbance[{i}].coordinate={coordinate}",
        f"disturbance[{i}].shape={shape}",
    ]
    return out + [
        f"disturbance[{i}].{k}={v!r}" if not isinstance(v, str) else f"disturbance[{i}].{k}={v}"
        for k, v in keys.items()
    ]


def both_plants(name: str, overrides: list[str]):
    a = run(name, ["engine=python", *overrides], raise_on_failure=False)
    b = run(name, ["engine=python", "plant=mujoco", *overrides], raise_on_failure=False)
    return a, b


def assert_states_agree(a, b, tol: float) -> None:
    ta, tb = a.trajectory, b.trajectory
    assert len(ta.t) == len(tb.t) > 1
    assert (a.error is None) == (b.error is None)
    assert np.abs(ta.q - tb.q).max() < tol
    assert np.abs(ta.v - tb.v).max() < tol
    assert [(e.name, e.mode_after) for e in ta.events] == [(e.name, e.mode_after) for e in tb.events]
    for ea, eb in zip(ta.events, tb.events, strict=True):
        assert abs(ea.time - eb.time) < 1e-9


# --- time splits and timed guards ---------------------------------------------------
def test_split_period_cuts_at_breaks_inside_and_marks_a_break_at_the_start() -> None:
    parts = split_period(0.010, PERIOD, SUBSTEPS, [0.0103, 0.0113, 0.0113, 5.0])
    assert [p.steps for p in parts] == [2, 5, 4]  # 0.3, 1.0 and 0.7 ms in steps of at most 0.2 ms
    assert [p.start for p in parts] == [0.010, 0.0103, 0.0113]
    assert sum(p.length for p in parts) == pytest.approx(PERIOD, abs=1e-18)
    assert parts[1].breaks == (0.0103,) and parts[0].breaks == ()
    at_start = split_period(0.010, PERIOD, SUBSTEPS, [0.010, 0.012])
    assert len(at_start) == 1 and at_start[0].steps == SUBSTEPS and at_start[0].breaks == (0.010,)
    assert split_period(0.0, PERIOD, SUBSTEPS, []) == [(0.0, PERIOD, SUBSTEPS, PERIOD / 2, ())]


def test_a_timed_guard_gets_the_time() -> None:
    untimed = Event("e", lambda q, v: q[0], +1, lambda q, v: None)
    timed = Event("e", lambda q, v, t: q[0] - t, +1, lambda q, v, t: None, timed=True)
    q = np.array([1.0])
    assert untimed.value(q, q, 0.25) == 1.0 and timed.value(q, q, 0.25) == 0.75


# --- Pinocchio vs MuJoCo ------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize(
    ("controller", "keys"),
    [
        ([], {"amplitude": 0.01, "frequency": 1.5, "phase_deg": 90.0}),  # moving from t = 0, no jump
        (["controller.type=inertial-coupling-qp"], {"amplitude": 0.02, "frequency": 2.0, "start": 0.1013}),
    ],
)
def test_pinocchio_and_mujoco_plants_agree_on_a_moving_floor(controller, keys) -> None:
    a, b = both_plants("rotating-surface", ["duration=0.6", *controller, *motion("x", "sine", **keys)])
    assert_states_agree(a, b, 1e-8)
    assert np.abs(a.trajectory.q[:, XF]).max() > 0.005  # the floor did move
    if "start" in keys:
        assert [e.name for e in a.trajectory.events] == ["support_jump"]


@pytest.mark.slow
@pytest.mark.parametrize(
    ("controller", "start"),
    [([], 0.8), ([], 0.3), (["controller.type=inertial-coupling-qp"], 0.8)],
)
def test_pinocchio_and_mujoco_plants_agree_on_a_tilting_deck(controller, start) -> None:
    keys = {"amplitude": 2.0, "frequency": 1.0, "start": start}
    a, b = both_plants("jointed-toe", ["duration=1.4", *controller, *motion("tilt", "sine", **keys)])
    assert_states_agree(a, b, 1e-8)
    tr = a.trajectory
    assert "heel_strike" in [e.name for e in tr.events]
    flat = np.array(tr.mode) == "flat"
    tilt = [support_motion.profile(d) for d in a.scenario.resolved["disturbance"]][0]
    expected = [math.radians(120.0) + tilt.at(t, tilt.piece(t - 1e-12))[0] for t in tr.t[flat]]
    assert np.abs(tr.q[flat, PHI] - expected).max() < 1e-12  # the foot is flat on the deck
    assert np.ptp(tr.q[flat, PHI]) > math.radians(1.0)


@pytest.mark.slow
def test_pinocchio_and_mujoco_plants_agree_with_a_moving_and_tilting_deck_under_the_toe() -> None:
    """The floor jumps into a sine under the toe; the heel lands on a deck tilting at a constant rate."""
    keys = [*motion("x", "sine", amplitude=0.005, frequency=1.0, start=0.2013), *motion("tilt", "ramp", 1, rate=2.0)]
    a, b = both_plants("jointed-toe", ["duration=1.0", *keys])
    assert_states_agree(a, b, 1e-8)
    jump, strike = a.trajectory.events
    assert jump.name == "support_jump" and strike.name == "heel_strike"
    assert strike.v_after[PHI] == math.radians(2.0)  # the foot locks onto the turning deck
    sx = a.setup.support_motion.profiles[0]
    assert strike.v_after[XF] == sx.at(strike.time, 1)[1]
    assert strike.q_after[PHI] == pytest.approx(math.radians(120.0 + 2.0 * strike.time), abs=1e-15)
    for key in ("toe_x", "heel_z"):
        assert strike.info["impulse"][key] == pytest.approx(b.trajectory.events[1].info["impulse"][key], rel=1e-9)


# --- physics ------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize(
    ("name", "plant", "duration"),
    [("rotating-surface", "pinocchio", 0.4), ("rotating-surface", "mujoco", 0.4), ("jointed-toe", "pinocchio", 1.0)],
)
def test_galilean_a_floor_at_constant_velocity_leaves_the_relative_motion_unchanged(name, plant, duration) -> None:
    base = ["engine=python", f"duration={duration}", f"plant={plant}"]
    rate = 0.7
    static = run(name, base).trajectory
    moving = run(name, [*base, *motion("x", "ramp", rate=rate)]).trajectory
    assert [e.name for e in moving.events] == [e.name for e in static.events]
    for a, b in zip(moving.events, static.events, strict=True):  # the heel lands as on a still floor
        assert abs(a.time - b.time) < 1e-10
        for key in a.info.get("impulse", {}):
            assert a.info["impulse"][key] == pytest.approx(b.info["impulse"][key], rel=1e-9)
    assert np.abs(moving.q[:, 1:] - static.q[:, 1:]).max() < 1e-10
    assert np.abs(moving.v[:, 1:] - static.v[:, 1:]).max() < 1e-10
    assert np.abs(moving.tau - static.tau).max() < 1e-10
    assert np.abs(moving.q[:, XF] - rate * moving.t).max() < 1e-12
    assert np.abs(moving.v[:, XF] - rate).max() < 1e-12
    assert np.abs(moving.com_x - rate * moving.t - static.com_x).max() < 1e-10


@pytest.mark.slow
@pytest.mark.parametrize(
    "keys",
    [
        motion("x", "sine", amplitude=0.0, frequency=1.0),
        motion("x", "sine", amplitude=0.01, frequency=0.0),
        motion("x", "ramp", rate=0.0, start=0.1),
        motion("tilt", "sine", amplitude=0.0, frequency=2.0),
    ],
)
def test_a_support_at_rest_reproduces_the_undisturbed_run_bit_for_bit(keys) -> None:
    name = "jointed-toe" if "tilt" in keys[1] else "rotating-surface"
    plain = run(name, ["engine=python", "duration=0.9"]).trajectory
    still = run(name, ["engine=python", "duration=0.9", *keys]).trajectory
    for field in ("q", "v", "tau", "tau_command", "com_x", "com_xdot"):
        assert np.array_equal(getattr(plain, field), getattr(still, field)), field
    assert [e.time for e in plain.events] == [e.time for e in still.events]


class Parabola(Profile):
    """``s = a t^2 / 2`` from ``t = 0`` (the floor at constant acceleration ``a = amplitude``)."""

    def at(self, t: float, piece: int) -> tuple[float, float, float]:
        a = self.amplitude
        return (0.5 * a * t * t, a * t, a) if piece == 1 else (0.0, 0.0, 0.0)


@pytest.mark.slow
@pytest.mark.parametrize("plant_name", ["pinocchio", "mujoco"])
def test_a_floor_at_constant_acceleration_is_gravity_tilted_the_other_way(plant_name) -> None:
    """Equivalence principle: relative to a floor accelerating at ``a``, the chain moves as on a still floor
    under gravity ``(-a, -g)``; the rheonomic term ``H_FP a_P`` against the plant's own gravity terms."""
    accel = 0.8
    scenario = load_scenario("rotating-surface")
    setup = build(scenario)
    tol = 1e-9 * PERIOD / SUBSTEPS
    floor = SupportMotion((Parabola("x", XF, "ramp", (0.0,), amplitude=accel),), {XF: 0.0}, None, tol)
    still = SupportMotion((Parabola("x", XF, "ramp", (0.0,), amplitude=0.0),), {XF: 0.0}, None, tol)
    tilted = PlanarModel(scenario.robot)
    tilted.model.gravity = pin.Motion(np.array([-accel, 0.0, -9.81]), np.zeros(3))
    if plant_name == "pinocchio":
        moving = PinocchioPlant(setup.model, SUBSTEPS, None, floor)
        static = PinocchioPlant(tilted, SUBSTEPS, None, still)  # a zero motion: the full model, its gravity
    else:
        moving = MujocoPlant(setup.model, scenario.resolved["support"], SUBSTEPS, PERIOD, None, floor)
        static = MujocoPlant(setup.model, scenario.resolved["support"], SUBSTEPS, PERIOD, None, still)
        static.mj.opt.gravity[:] = [-accel, 0.0, -9.81]
    tau = np.array([0.3, -0.2, 0.1])
    a = b = PlantState(setup.q0, setup.v0, setup.mode0)
    for k in range(100):
        a, _ = moving.advance(a, tau, k * PERIOD, PERIOD)
        b, _ = static.advance(b, tau, k * PERIOD, PERIOD)
        t = (k + 1) * PERIOD
        assert np.abs(a.q[1:] - b.q[1:]).max() < 1e-12 and np.abs(a.v[1:] - b.v[1:]).max() < 1e-11
        assert a.q[XF] == pytest.approx(0.5 * accel * t * t, abs=1e-15) and a.v[XF] == pytest.approx(accel * t)
    assert np.abs(a.q[1:] - setup.q0[1:]).max() > 0.01  # it moved


@pytest.mark.slow
def test_the_moving_heel_impact_is_todays_impact_when_the_deck_is_still() -> None:
    """A tilt that starts after the run: the heel strike goes through the moving-deck reset, with zero motion."""
    plain = run("jointed-toe", ["engine=python", "duration=1.0"]).trajectory
    later = run("jointed-toe", ["engine=python", "duration=1.0", *motion("tilt", "ramp", rate=5.0, start=2.0)])
    moving = later.trajectory
    assert later.setup.support_motion is not None
    (a,), (b,) = plain.events, moving.events
    assert abs(a.time - b.time) < 1e-12
    assert np.abs(a.v_after - b.v_after).max() < 1e-12
    for key in ("toe_x", "heel_z"):
        assert b.info["impulse"][key] == pytest.approx(a.info["impulse"][key], rel=1e-10, abs=1e-12)
    assert np.abs(plain.q - moving.q).max() < 1e-12 and np.abs(plain.v - moving.v).max() < 1e-10


def free_floor(plant_name: str, table: dict):
    """A rotating surface with gravity off, zero torques and a support motion (plant, state, motion, inertia)."""
    scenario = load_scenario("rotating-surface", ["engine=python"])
    setup = build(scenario)
    d = {"type": "support-motion", "start": 0.0, "phase_deg": 0.0, "amplitude": None, "frequency": None}
    d.update({"rate": None, "file": None, **table})
    sm = support_motion.make([d], setup.support, PERIOD / SUBSTEPS)
    model = PlanarModel(scenario.robot)
    model.model.gravity = pin.Motion.Zero()
    if plant_name == "pinocchio":
        plant = PinocchioPlant(model, SUBSTEPS, None, sm)
    else:
        plant = MujocoPlant(model, scenario.resolved["support"], SUBSTEPS, PERIOD, None, sm)
        plant.mj.opt.gravity[:] = 0.0
    v = np.zeros(model.nv)
    v[PHI], v[NB:] = 0.3, [-0.5, 0.8, 0.2]
    return plant, PlantState(setup.q0.copy(), v, setup.mode0), sm, model


@pytest.mark.slow
@pytest.mark.parametrize("plant_name", ["pinocchio", "mujoco"])
def test_an_impulsive_start_conserves_the_free_rows_momentum(plant_name) -> None:
    rate = 0.4
    plant, state, sm, model = free_floor(
        plant_name, {"coordinate": "x", "shape": "ramp", "rate": rate, "start": 0.0113}
    )
    mj = MujocoPlant(model, {"type": "rotating-surface"}, SUBSTEPS, PERIOD)  # an independent inertia
    tau = np.zeros(model.n_joints)
    events, t = [], 0.0
    rows = []
    for k in range(40):
        state, new = plant.advance(state, tau, k * PERIOD, PERIOD)
        events += new
        t = (k + 1) * PERIOD
        rows.append((t, state.q.copy(), state.v.copy()))
    (jump,) = events
    assert jump.name == "support_jump" and jump.time == 0.0113 and jump.info["coordinate"] == "x"
    assert jump.info["dv"] == pytest.approx(rate, abs=1e-15)
    H = mj.inertia_at(jump.q_before)
    free = [PHI, *range(NB, model.nv)]
    before, after = (H @ jump.v_before)[free], (H @ jump.v_after)[free]
    assert np.abs(after - before).max() < 1e-12 * max(1.0, np.abs(before).max())
    assert np.abs(jump.v_after - jump.v_before).max() > 0.05  # the jump did move the chain
    # after the jump the floor is an inertial frame: energy and angular momentum about the pivot in it are constant
    later = [(q, v - np.eye(model.nv)[XF] * rate) for t, q, v in rows if t > 0.0114]
    energy = [0.5 * v @ model.mass_matrix(q) @ v for q, v in later]
    momentum = [(model.mass_matrix(q) @ v)[PHI] for q, v in later]
    assert np.ptp(energy) < 1e-10 * abs(energy[0]) and np.ptp(momentum) < 1e-10
    assert all(abs(q[XF] - rate * (t - 0.0113)) < 1e-15 for t, q, _ in rows if t > 0.0114)


def test_the_initial_state_moves_with_the_support() -> None:
    setup = build(load_scenario("rotating-surface", motion("x", "sine", amplitude=0.02, frequency=1.0, phase_deg=30.0)))
    assert setup.q0[XF] == 0.0 and setup.v0[XF] == pytest.approx(0.02 * 2 * math.pi * math.cos(math.radians(30)))


@pytest.mark.slow
@pytest.mark.parametrize("other", [["disturbance[1].type=delay", "disturbance[1].periods=2"], []])
def test_the_floor_frame_comes_before_the_other_stages(other) -> None:
    """A delayed controller on a floor at constant velocity: the same run as the delayed one on a still floor."""
    base = ["engine=python", "duration=0.3", "controller.type=inertial-coupling-qp"]
    static = run("rotating-surface", [*base, *[o.replace("[1]", "[0]") for o in other]]).trajectory
    moving = run("rotating-surface", [*base, *motion("x", "ramp", rate=0.5), *other]).trajectory
    assert np.abs(moving.q[:, 1:] - static.q[:, 1:]).max() < 1e-10
    assert np.abs(moving.tau - static.tau).max() < 1e-10


def test_the_controller_sees_the_state_relative_to_the_floor() -> None:
    from uneven.controllers.base import ControlInput

    result = run("rotating-surface", ["engine=python", "duration=0.1", *motion("x", "ramp", rate=0.5)])
    controller, traj = result.setup.controller, result.trajectory
    assert traj.q[-1, XF] == pytest.approx(0.05)

    model = result.setup.model
    q, v = traj.q[-1], traj.v[-1]
    com, vcom = model.com(q, v)
    inp = ControlInput(traj.t[-1], q, v, result.setup.mode0, model.terms(q, v), float(com[0]), float(vcom[0]))
    rel = controller.floor_frame(inp)
    assert rel.q[XF] == 0.0 and rel.v[XF] == 0.0
    assert rel.com_x == pytest.approx(com[0] - 0.05, abs=1e-15) and rel.com_xdot == pytest.approx(vcom[0] - 0.5)
    assert np.array_equal(rel.q[1:], q[1:]) and np.array_equal(rel.v[1:], v[1:])


# --- csv ----------------------------------------------------------------------------
def smoothstep(t0: float, t1: float, amplitude: float):
    """A cubic with zero slope at both ends: a clamped spline through its samples is the cubic itself."""

    def at(t: float) -> tuple[float, float, float]:
        d = t1 - t0
        u = min(max((t - t0) / d, 0.0), 1.0)
        inside = 0.0 <= (t - t0) / d < 1.0  # the right limit at the ends, as Profile.piece
        s = amplitude * (3 * u * u - 2 * u**3)
        ds = amplitude * (6 * u - 6 * u * u) / d if inside else 0.0
        dds = amplitude * (6 - 12 * u) / d**2 if inside else 0.0
        return s, ds, dds

    return at


class AnalyticProfile(Profile):
    """The smoothstep as a profile, without a spline."""

    def at(self, t: float, piece: int) -> tuple[float, float, float]:
        t0, t1 = self.breaks
        if piece == 1:
            d = t1 - t0
            u = (t - t0) / d
            a = self.amplitude
            return a * (3 * u * u - 2 * u**3), a * (6 * u - 6 * u * u) / d, a * (6 - 12 * u) / d**2
        return (0.0, 0.0, 0.0) if piece == 0 else (self.amplitude, 0.0, 0.0)


@pytest.mark.slow
def test_a_csv_cubic_is_the_analytic_motion(tmp_path) -> None:
    t0, t1, amplitude = 0.0503, 0.3503, 0.004
    exact = smoothstep(t0, t1, amplitude)
    times = np.linspace(t0, t1, 7)
    (tmp_path / "floor.csv").write_text("t,value\n" + "".join(f"{float(t)!r},{exact(float(t))[0]!r}\n" for t in times))
    scenario_file = tmp_path / "floor.toml"
    scenario_file.write_text(
        (Path(load_scenario("rotating-surface").source).read_text())
        + '\n[[disturbance]]\ntype = "support-motion"\ncoordinate = "x"\nshape = "csv"\nfile = "floor.csv"\n'
    )
    result = run(scenario_file, ["engine=python", "duration=0.5", "controller.type=inertial-coupling-qp"])
    prof = result.setup.support_motion.profiles[0]
    for t in np.linspace(t0 - 0.01, t1 + 0.01, 97):
        got = prof.at(t, prof.piece(t))
        assert np.allclose(got, exact(t), rtol=0, atol=1e-12)
    analytic = SupportMotion(
        (AnalyticProfile("x", XF, "csv", (t0, t1), amplitude=amplitude),), {XF: 0.0}, None, 1e-9 * PERIOD / SUBSTEPS
    )
    setup = result.setup
    plant = PinocchioPlant(setup.model, SUBSTEPS, None, analytic)
    state = PlantState(setup.q0, setup.v0, setup.mode0)
    traj = result.trajectory
    for k in range(len(traj.t) - 1):
        assert np.abs(state.q - traj.q[k]).max() < 1e-11 and np.abs(state.v - traj.v[k]).max() < 1e-9
        state, _ = plant.advance(state, traj.tau[k], k * PERIOD, PERIOD)
    assert traj.q[-1, XF] == pytest.approx(amplitude, abs=1e-15)
    assert traj.events == []  # the clamped ends: breaks without a velocity jump


@pytest.mark.slow
@pytest.mark.parametrize("eng", ["python", "compiled"])
def test_a_sine_starting_at_a_crest_is_no_impulsive_start(eng) -> None:
    """cos(90 deg) is 6e-17, not 0: below JUMP_TOL the velocity is set without an impulse, on both engines."""
    if eng == "compiled" and engine.UNAVAILABLE is not None:
        pytest.skip(str(engine.UNAVAILABLE))
    keys = motion("x", "sine", amplitude=0.01, frequency=1.0, phase_deg=90.0, start=0.1013)
    result = run("rotating-surface", [f"engine={eng}", "duration=0.2", *keys])
    assert result.scenario.resolved["engine"] == eng
    assert result.trajectory.events == [] and result.trajectory.q[-1, XF] < -1e-5


# --- outputs, sweeps, the compiled engine --------------------------------------------
@pytest.mark.skipif(engine.UNAVAILABLE is not None, reason=str(engine.UNAVAILABLE))
def test_the_compiled_engine_runs_a_support_motion_itself(capsys) -> None:
    """(Compiled against Python: tests/test_compiled_disturbances.py.)"""
    engine._noticed.clear()
    result = run("rotating-surface", ["engine=compiled", "duration=0.02", *motion("x", "ramp", rate=0.1)])
    assert result.scenario.resolved["engine"] == "compiled"
    assert result.plant.name == "pinocchio" and result.trajectory.q[-1, XF] == pytest.approx(0.002)
    assert "Python engine" not in capsys.readouterr().err


@pytest.mark.slow
def test_timeseries_and_run_json_have_the_support_motion(tmp_path) -> None:
    import json

    out = tmp_path / "out"
    cmd = ["run", "jointed-toe", "--out", str(out), "--set", "duration=1.0", "--set", "engine=python"]
    cmd += [
        f"--set={s}"
        for s in [
            *motion("x", "sine", amplitude=0.01, frequency=1.0, start=0.2),
            *motion("tilt", "ramp", 1, rate=3.0, start=0.9),
        ]
    ]
    assert main(cmd) == 0
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    for name in ("support_x", "support_dx", "support_tilt", "support_dtilt"):
        assert name in header
    assert not any(h.startswith("meas_err") for h in header)
    rows = np.genfromtxt(out / "timeseries.csv", delimiter=",", names=True, dtype=None, encoding="utf-8")
    t = rows["t"]
    expected = np.where(t > 0.2, 0.01 * np.sin(2 * np.pi * (t - 0.2)), 0.0)
    assert np.abs(rows["support_x"] - expected).max() < 1e-15
    assert np.abs(rows["support_dtilt"] - np.where(t > 0.9, math.radians(3.0), 0.0)).max() < 1e-15
    info = json.loads((out / "run.json").read_text())
    assert info["columns"]["support_x"]["unit"] == "m" and info["columns"]["support_dtilt"]["unit"] == "rad/s"
    assert [d["coordinate"] for d in info["scenario"]["disturbance"]] == ["x", "tilt"]
    assert [e["type"] for e in info["events"]] == ["support_jump", "heel_strike", "support_jump"]


@pytest.mark.slow
def test_the_amplitude_sweeps_and_each_row_is_its_run(tmp_path) -> None:
    import pyarrow.parquet as pq

    out = tmp_path / "sweep"
    keys = motion("x", "sine", amplitude=0.0, frequency=1.0, phase_deg=90.0)
    argv = ["sweep", "rotating-surface", "--param", "disturbance[0].amplitude=0:0.02:3", "--workers", "1"]
    argv += [*(f"--set={k}" for k in ["duration=0.2", "engine=python", *keys]), "--quiet", "--out", str(out)]
    assert main(argv) == 0
    rows = pq.read_table(out / "results.parquet").to_pylist()
    assert [r["disturbance[0].amplitude"] for r in rows] == [0.0, 0.01, 0.02]
    for r in rows:
        amplitude = f"disturbance[0].amplitude={r['disturbance[0].amplitude']!r}"
        one = run("rotating-surface", ["duration=0.2", "engine=python", *keys, amplitude], raise_on_failure=False)
        assert r["final_x_g_error"] == one.summary["final"]["x_g_error"]  # scored relative to the floor
    plain = run("rotating-surface", ["duration=0.2", "engine=python"])
    assert rows[0]["final_x_g_error"] == plain.summary["final"]["x_g_error"]


def test_uneven_keys_lists_the_support_motion_keys(capsys) -> None:
    assert main(["keys"]) == 0
    text = capsys.readouterr().out
    section = text[text.index("support-motion") :]
    for key in ("coordinate", "shape", "start", "amplitude", "frequency", "phase_deg", "rate", "file"):
        assert key in section
    assert "[Hz]" in section and "[m for x, deg for tilt]" in section


# --- bad inputs ---------------------------------------------------------------------
BAD = [
    (
        "rotating-surface",
        motion("tilt", "sine", amplitude=1.0, frequency=1.0),
        "--set disturbance[0].coordinate=tilt: key 'disturbance[0].coordinate': value 'tilt' is invalid: a coordinate "
        "support 'rotating-surface' locks: 'x' ('tilt' needs a foot lock, e.g. jointed-toe)",
    ),
    (
        "rotating-surface",
        motion("x", "sine", amplitude=1.0, frequency=1.0) + motion("x", "ramp", 1, rate=1.0),
        "--set disturbance[1].coordinate=x: key 'disturbance[1].coordinate': value 'x' is invalid: a coordinate no "
        "other table prescribes (disturbance[0] prescribes 'x'; one table per coordinate)",
    ),
    (
        "rotating-surface",
        motion("x", "sine", amplitude=1.0),
        "--set disturbance[0].type=support-motion: key 'disturbance[0].frequency': value None is invalid: a value "
        "with shape 'sine' (it uses: amplitude, frequency, phase_deg, start)",
    ),
    (
        "rotating-surface",
        motion("x", "sine", amplitude=1.0, frequency=1.0, rate=2.0),
        "--set disturbance[0].rate=2.0: key 'disturbance[0].rate': value 2.0 is invalid: not given with shape "
        "'sine' (it uses: amplitude, frequency, phase_deg, start)",
    ),
    (
        "rotating-surface",
        motion("x", "ramp", rate=1.0, phase_deg=30.0),
        "--set disturbance[0].phase_deg=30.0: key 'disturbance[0].phase_deg': value 30.0 is invalid: 0 (not given) "
        "with shape 'ramp' (it uses: rate, start)",
    ),
    (
        "rotating-surface",
        motion("x", "wave", amplitude=1.0),
        "--set disturbance[0].shape=wave: key 'disturbance[0].shape': value 'wave' is invalid: "
        "one of: 'sine', 'ramp', 'csv'",
    ),
    (
        "rotating-surface",
        motion("x", "sine", amplitude=1.0, frequency=-1.0),
        None,
    ),
    (
        "rotating-surface",
        [*motion("x", "ramp", rate=1.0), "plant=mujoco", "contact.model=real"],
        "--set disturbance[0].type=support-motion: key 'disturbance[0].type': value 'support-motion' is invalid: a "
        "disturbance the real-contact scene applies (support-motion: contact.model = 'ideal' only)",
    ),
]


@pytest.mark.parametrize(("name", "keys", "message"), BAD)
def test_bad_support_motion_tables_are_one_line_naming_the_key(name, keys, message) -> None:
    with pytest.raises(InputError) as err:
        load_scenario(name, keys)
    text = str(err.value)
    assert "\n" not in text
    if message is not None:
        assert text == message
    else:
        assert "disturbance[0].frequency" in text


def test_bad_csv_files_name_the_file_and_row(tmp_path) -> None:
    cases = {
        "header.csv": ("time,x\n0,0\n1,1\n", "row 1", "the header t,value (time [s], value [m or deg])"),
        "order.csv": ("t,value\n0,0\n0.5,1\n0.5,2\n", "row 4", "a time after the previous row's (0.5 s)"),
        "text.csv": ("t,value\n0,0\n0.5,abc\n", "row 3", "two numbers: t [s], value [m or deg]"),
        "short.csv": ("t,value\n0,0\n", "<file>", "at least 2 rows of t,value"),
    }
    for file, (text, key, expected) in cases.items():
        (tmp_path / file).write_text(text)
        with pytest.raises(InputError) as err:
            load_scenario("rotating-surface", motion("x", "csv", file=str(tmp_path / file)))
        assert err.value.source == str(tmp_path / file) and err.value.key == key
        assert err.value.expected == expected and "\n" not in str(err.value)
    with pytest.raises(InputError) as err:
        load_scenario("rotating-surface", motion("x", "csv", file=str(tmp_path / "missing.csv")))
    assert err.value.key == "disturbance[0].file" and err.value.expected.startswith("an existing file")
    (tmp_path / "ok.csv").write_text("t,value\n0,0\n1,0.01\n")
    with pytest.raises(InputError) as err:
        load_scenario("rotating-surface", motion("x", "csv", file=str(tmp_path / "ok.csv"), start=0.5))
    assert err.value.key == "disturbance[0].start"


def test_mode_wrapping_keeps_the_supports_mode() -> None:
    setup = build(load_scenario("jointed-toe", motion("tilt", "sine", amplitude=1.0, frequency=1.0)))
    sm = setup.support_motion
    seg = split_period(0.0, PERIOD, SUBSTEPS, sm.break_times())[0]
    on, inertia = sm.on(seg), setup.model.mass_matrix
    moving = on.mode(setup.mode0, inertia)
    assert moving is not setup.mode0 and sm.support_mode(moving) is setup.mode0
    assert on.mode(moving, inertia) is moving  # never wrapped twice
    assert isinstance(moving, Mode) and moving.events[0].timed
