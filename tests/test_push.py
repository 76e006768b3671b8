"""``push`` disturbances: both plants apply them independently and agree; physics checks."""

from __future__ import annotations

import numpy as np
import pytest

from uneven.core.errors import InputError
from uneven.disturbances.push import Push, segments
from uneven.model.planar import NB, XF, PlanarModel
from uneven.model.robot import load_robot
from uneven.scenarios.load import load_scenario
from uneven.simulation import engine
from uneven.simulation.plants.base import PlantState
from uneven.simulation.plants.mujoco_plant import MujocoPlant
from uneven.simulation.plants.pinocchio_plant import PinocchioPlant
from uneven.studies.run import run
from uneven.supports.base import Mode

PERIOD, SUBSTEPS = 0.002, 10


def push(link: str, fx: float, fz: float, along: float, normal: float, start: float, duration: float) -> list[str]:
    return [
        "disturbance[0].type=push",
        f"disturbance[0].link={link}",
        f"disturbance[0].force_x={fx!r}",
        f"disturbance[0].force_z={fz!r}",
        f"disturbance[0].along={along!r}",
        f"disturbance[0].normal={normal!r}",
        f"disturbance[0].start={start!r}",
        f"disturbance[0].duration={duration!r}",
    ]


def test_segments_split_the_period_at_start_and_stop() -> None:
    p = Push(1, (0.1, 0.0), (5.0, 0.0), 0.0103, 0.0137)
    assert segments(0.0, PERIOD, SUBSTEPS, (p,)) == [(PERIOD, SUBSTEPS, ())]
    parts = segments(0.010, PERIOD, SUBSTEPS, (p,))
    assert [steps for _, steps, _ in parts] == [2, 9]
    assert [acting for _, _, acting in parts] == [(), (p,)]
    assert sum(length for length, _, _ in parts) == pytest.approx(PERIOD, abs=1e-18)
    assert segments(0.012, PERIOD, SUBSTEPS, (p,))[0] == (pytest.approx(0.0017), 9, (p,))


@pytest.mark.slow
@pytest.mark.parametrize(
    ("controller", "case"),
    [
        ("inertial-coupling-qp", ("body", 3.0, 1.5, 0.3, 0.02, 0.1003, 0.05)),
        ("inertial-coupling-qp", ("arm", -2.0, 0.0, 0.1, -0.01, 0.05, 0.0127)),
        ("inertial-coupling", ("body", 1.0, 0.0, 0.2, 0.0, 0.0501, 0.02)),
    ],
)
def test_pinocchio_and_mujoco_plants_agree_with_a_push(controller, case) -> None:
    base = ["duration=0.5", f"controller.type={controller}", *push(*case)]
    pin_run = run("rotating-surface", base, raise_on_failure=False)
    mj_run = run("rotating-surface", [*base, "plant=mujoco"], raise_on_failure=False)
    plain = run("rotating-surface", base[:2], raise_on_failure=False)
    a, b = pin_run.trajectory, mj_run.trajectory
    assert len(a.t) == len(b.t) > 1 and (pin_run.error is None) == (mj_run.error is None)
    assert max(np.abs(a.q - b.q).max(), np.abs(a.v - b.v).max()) <= 1e-8
    k = min(len(a.t), len(plain.trajectory.t))
    assert np.abs(a.q[:k] - plain.trajectory.q[:k]).max() > 1e-4  # the push acts


def free_chain():
    """A massive foot, gravity off, nothing locked: the contact slides freely."""
    robot = load_robot("tamegaya-table1").with_foot_massless(False)
    model = PlanarModel(robot)
    model.model.gravity.linear[:] = 0.0
    q = np.zeros(model.nv)
    q[1] = 1.6
    q[NB:] = [-0.2, 0.4, 2.9]
    v = np.zeros(model.nv)
    v[NB:] = [0.3, -0.5, 1.0]
    return robot, model, q, v


@pytest.mark.parametrize("plant_name", ["pinocchio", "mujoco"])
def test_a_horizontal_push_changes_the_horizontal_momentum_by_its_impulse(plant_name) -> None:
    _, model, q, v = free_chain()
    force, start, duration = 7.0, 0.0013, 0.0314
    pushes = (Push(2, (0.2, 0.05), (force, 0.0), start, start + duration),)
    if plant_name == "pinocchio":
        plant = PinocchioPlant(model, SUBSTEPS, pushes)

        def momentum(q, v):
            return float(model.mass_matrix(q)[XF] @ v)
    else:
        plant = MujocoPlant(model, {"type": "rotating-surface"}, SUBSTEPS, PERIOD, pushes)
        plant.mj.opt.gravity[:] = 0.0

        def momentum(q, v):
            plant.forward(q, v, np.zeros_like(v))
            return float(plant.mass_matrix()[XF] @ v)

    state = PlantState(q, v, Mode("free", ()))
    p0 = momentum(q, v)
    t = 0.0
    for _ in range(20):  # 40 ms: before, during and after the push
        state, _ = plant.advance(state, np.zeros(model.n_joints), t, PERIOD)
        t += PERIOD
    assert momentum(state.q, state.v) - p0 == pytest.approx(force * duration, abs=1e-9)
    assert abs(state.v[XF]) > 1e-3  # the contact slid


@pytest.mark.skipif(engine.UNAVAILABLE is not None, reason=str(engine.UNAVAILABLE))
def test_the_compiled_engine_runs_a_push_itself(capsys) -> None:
    engine._noticed.clear()
    result = run("rotating-surface", ["duration=0.1", "engine=compiled", *push("body", 1.0, 0.0, 0.1, 0.0, 0.01, 0.01)])
    assert result.scenario.resolved["engine"] == "compiled"
    assert "Python engine" not in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.parametrize("eng", ["python", "compiled"] if engine.UNAVAILABLE is None else ["python"])
def test_a_zero_push_reproduces_the_undisturbed_run_bit_for_bit(eng) -> None:
    base = ["duration=0.3", f"engine={eng}"]
    plain = run("rotating-surface", base)
    same = run("rotating-surface", [*base, *push("body", 0.0, 0.0, 0.1, 0.0, 0.01, 0.1)])
    assert same.scenario.resolved["engine"] == eng
    assert np.array_equal(plain.trajectory.q, same.trajectory.q) and np.array_equal(
        plain.trajectory.v, same.trajectory.v
    )


def test_bad_push_keys_name_the_key_and_what_is_valid() -> None:
    with pytest.raises(InputError, match=r"disturbance\[0\].link.*'hand'.*a link of robot"):
        load_scenario("rotating-surface", push("hand", 1.0, 0.0, 0.0, 0.0, 0.0, 0.1))
    with pytest.raises(InputError, match=r"disturbance\[0\].duration.*> 0"):
        load_scenario("rotating-surface", push("body", 1.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    with pytest.raises(InputError, match=r"disturbance\[0\].link.*'foot'.*a link with mass"):
        load_scenario(
            "rotating-surface", ["robot_options.foot_massless=true", *push("foot", 1.0, 0.0, 0.0, 0.0, 0.0, 0.1)]
        )


@pytest.mark.slow
def test_timeseries_has_the_push_force(tmp_path) -> None:
    import csv
    import json

    from uneven.reports.outputs import write_run

    result = run("rotating-surface", ["duration=0.1", *push("body", 2.5, -1.0, 0.1, 0.0, 0.0203, 0.03)])
    write_run(result, tmp_path / "out")
    with open(tmp_path / "out" / "timeseries.csv", newline="") as f:
        table = list(csv.DictReader(f))
    record = json.loads((tmp_path / "out" / "run.json").read_text())
    assert record["columns"]["push_force_x"]["unit"] == "N" and list(record["columns"]) == list(table[0])
    t = np.array([float(r["t"]) for r in table])
    fx = np.array([float(r["push_force_x"]) for r in table])
    fz = np.array([float(r["push_force_z"]) for r in table])
    on = (t >= 0.0203) & (t < 0.0503)
    assert on.sum() == 15 and np.all(fx[on] == 2.5) and np.all(fz[on] == -1.0) and np.all(fx[~on] == 0.0)
    assert record["scenario"]["disturbance"][0]["link"] == "body"


def test_an_impulse_is_its_force_over_one_period() -> None:
    base = ["duration=0.2", "controller.type=inertial-coupling-qp"]
    common = [
        "disturbance[0].type=push",
        "disturbance[0].link=body",
        "disturbance[0].along=0.1",
        "disturbance[0].start=0.05",
    ]
    by_impulse = run("rotating-surface", [*base, *common, "disturbance[0].impulse_x=0.3"])
    d = by_impulse.scenario.resolved["disturbance"][0]
    assert d["duration"] == 0.002 and d["force_x"] == 0.3 / 0.002 and d["impulse_x"] == 0.3
    by_force = run(
        "rotating-surface", [*base, *common, f"disturbance[0].force_x={0.3 / 0.002!r}", "disturbance[0].duration=0.002"]
    )
    assert np.array_equal(by_impulse.trajectory.q, by_force.trajectory.q)
    with pytest.raises(InputError, match=r"disturbance\[0\].force_x.*a force or an impulse"):
        load_scenario("rotating-surface", [*common, "disturbance[0].impulse_x=0.3", "disturbance[0].force_x=1"])
    with pytest.raises(InputError, match=r"--set disturbance\[0\].type=push: key 'disturbance\[0\].duration'"):
        load_scenario("rotating-surface", [*common, "disturbance[0].force_x=1"])
