"""MuJoCo as the independent engine: the same robot from the same link table, the same dynamics.

Tolerances: mass matrix, bias forces, accelerations, heel Jacobian and impact
velocities agree to 1e-9 relative (both engines are exact to ~1e-14 here); a
3-s scenario on the idealised MuJoCo plant follows the Pinocchio plant to 1e-6
(absolute, SI units) in every logged quantity, the landing time to 1e-9 s.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from uneven.model.planar import NB, PHI, XF, PlanarModel
from uneven.model.planar_mjcf import contact_mjcf, ideal_mjcf
from uneven.model.robot import builtin_robots, load_robot
from uneven.scenarios.load import load_scenario
from uneven.simulation.plants.mujoco_plant import MujocoPlant
from uneven.studies.run import run
from uneven.supports import JointedToe

REL = 1e-9
#: condition number of M above which an unconstrained forward-dynamics comparison is meaningless at REL
MAX_COND = 1e6
ROBOTS = [(name, massless) for name in ("tamegaya-table1", "tamegaya-table2") for massless in (True, False)]
SUPPORTS = {
    "rotating-surface": {"type": "rotating-surface"},
    "jointed-toe": {"type": "jointed-toe", "phi_flat_deg": 120.0, "heel_length": 0.1},
}


def rel_err(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


def random_states(nv: int, count: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q = rng.uniform(-np.pi, np.pi, nv)
        q[XF] = rng.uniform(-0.5, 0.5)
        yield q, rng.normal(scale=2.0, size=nv), rng.normal(scale=3.0, size=nv - NB)


def plant_for(name: str, massless: bool, support: str = "jointed-toe") -> tuple[PlanarModel, MujocoPlant]:
    model = PlanarModel(load_robot(name).with_foot_massless(massless))
    return model, MujocoPlant(model, SUPPORTS[support], substeps=16)


@pytest.mark.parametrize("name", builtin_robots())
@pytest.mark.parametrize("massless", [True, False])
def test_mjcf_generated_for_every_builtin_robot(name: str, massless: bool) -> None:
    robot = load_robot(name).with_foot_massless(massless)
    m = mujoco.MjModel.from_xml_string(ideal_mjcf(robot, 0.002 / 16, JointedToe().heel_in_foot()))
    assert m.nv == robot.n_joints + NB
    assert [m.joint(i).name for i in range(m.njnt)] == ["x_f", "phi"] + [j.name for j in robot.joints]
    assert m.opt.timestep == 0.002 / 16 and m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert np.all(m.dof_damping == 0) and np.all(m.dof_armature == 0) and np.all(m.dof_frictionloss == 0)
    assert np.all(m.geom_contype == 0) and np.all(m.geom_conaffinity == 0)
    assert m.body_mass.sum() == pytest.approx(robot.total_mass, rel=1e-15)
    contact = load_scenario("jointed-toe", ["plant=mujoco", "contact.model=real"]).resolved["contact"]
    for support in SUPPORTS.values():
        mc = mujoco.MjModel.from_xml_string(contact_mjcf(robot, support, contact, 2e-4))
        assert mc.nv == robot.n_joints + 3 + (support["type"] == "rotating-surface")


@pytest.mark.slow
@pytest.mark.parametrize(("name", "massless"), ROBOTS)
def test_mass_matrix_bias_and_accelerations_agree(name: str, massless: bool) -> None:
    model, plant = plant_for(name, massless)
    for q, v, tau in random_states(model.nv, 200, seed=4):
        generalized = np.concatenate([np.zeros(NB), tau])
        plant.forward(q, v, generalized)
        terms = model.terms(q, v)
        assert rel_err(plant.mass_matrix(), terms.H) < REL
        assert rel_err(plant.bias(), terms.c + terms.g) < REL
        for locked in [(), (XF,), (XF, PHI)]:
            if not locked and np.linalg.cond(terms.H) > MAX_COND:
                # nothing locked, massless foot near vertical: M is near-singular (a massless
                # foot standing upright has no horizontal inertia); any solver's relative
                # error is then ~cond(M) * eps, so no engine agrees to 1e-9. No plant uses this mode.
                continue
            v_locked = v.copy()
            v_locked[list(locked)] = 0.0
            a_mj = plant.accelerations(q, v_locked, generalized, locked)
            a_pin = model.forward_dynamics(q, v_locked, generalized, locked)
            assert rel_err(a_mj, a_pin) < REL, locked


@pytest.mark.parametrize(("name", "massless"), ROBOTS)
def test_heel_jacobian_and_impact_agree(name: str, massless: bool) -> None:
    model, plant = plant_for(name, massless)
    toe = JointedToe()
    for q, v, _ in random_states(model.nv, 10, seed=7):
        v[XF] = 0.0
        q[PHI] = toe.phi_flat
        plant.forward(q, v, np.zeros(model.nv))
        J_pin = model.foot_point_jacobian(q, toe.heel_in_foot())[1]
        assert rel_err(plant.heel_jacobian_z(), J_pin) < REL
        ours, theirs = plant.impact(q, v), toe.impact(model, q, v)
        assert rel_err(ours.v, theirs.v) < REL
        assert ours.mode.name == theirs.mode.name == "flat"
        assert ours.info["impulse"]["heel_z"] == pytest.approx(theirs.info["impulse"]["heel_z"], rel=REL)


def _compare_runs(scenario: str) -> tuple:
    pin_run = run(scenario)
    mj_run = run(scenario, ["plant=mujoco"])
    a, b = pin_run.trajectory, mj_run.trajectory
    assert a.complete and b.complete and len(a.t) == len(b.t) == 1501
    for field in ("q", "v", "tau", "com_x", "com_xdot"):
        err = float(np.abs(getattr(a, field) - getattr(b, field)).max())
        assert err < 1e-6, (field, err)
    assert a.mode == b.mode
    return pin_run, mj_run


@pytest.mark.slow
def test_rotating_surface_on_mujoco_follows_pinocchio() -> None:
    pin_run, mj_run = _compare_runs("rotating-surface")
    assert pin_run.summary["recovered"] and mj_run.summary["recovered"]


@pytest.mark.slow
def test_jointed_toe_on_mujoco_follows_pinocchio() -> None:
    pin_run, mj_run = _compare_runs("jointed-toe")
    (ea,), (eb,) = pin_run.trajectory.events, mj_run.trajectory.events
    assert ea.name == eb.name == "heel_strike"
    assert abs(ea.time - eb.time) < 1e-9
    assert rel_err(eb.v_after, ea.v_after) < 1e-6


@pytest.mark.slow
def test_cli_plant_option_gives_the_same_outputs(tmp_path) -> None:
    """`uneven run ... --plant mujoco` writes the same files, columns and (to 1e-6) values as the default plant."""
    import csv
    import json

    from uneven.cli import main

    args = ["run", "jointed-toe", "--set", "duration=1.0", "--quiet"]
    assert main([*args, "--out", str(tmp_path / "pin")]) == 0
    assert main([*args, "--plant", "mujoco", "--out", str(tmp_path / "mj")]) == 0
    names = sorted(p.name for p in (tmp_path / "pin").iterdir())
    assert (
        names
        == sorted(p.name for p in (tmp_path / "mj").iterdir())
        == [
            "animation.html",
            "figure.png",
            "run.json",
            "snapshots.png",
            "timeseries.csv",
            "uneven-manifest.json",
        ]
    )
    rows = {}
    for plant in ("pin", "mj"):
        with open(tmp_path / plant / "timeseries.csv", newline="") as f:
            rows[plant] = list(csv.reader(f))
    assert rows["pin"][0] == rows["mj"][0]
    mode = rows["pin"][0].index("mode")
    assert [r[mode] for r in rows["pin"]] == [r[mode] for r in rows["mj"]]
    numeric = [[float(x) for i, x in enumerate(r) if i != mode] for r in rows["pin"][1:]]
    numeric_mj = [[float(x) for i, x in enumerate(r) if i != mode] for r in rows["mj"][1:]]
    assert np.abs(np.array(numeric) - np.array(numeric_mj)).max() < 1e-6
    info_pin, info_mj = (json.loads((tmp_path / p / "run.json").read_text()) for p in ("pin", "mj"))
    assert info_pin.keys() == info_mj.keys()
    assert info_mj["scenario"]["plant"] == "mujoco" and info_mj["versions"]["mujoco"] != "not installed"
    assert len(info_pin["events"]) == len(info_mj["events"]) == 1
