"""A contact that can only push: the passive contact's force, and the runs it stops.

Identities (to 1e-9 relative): the x_f lock's multiplier is Newton's law in x, ``M x_g'' - sum f_x``;
the free rows' reaction is 0; a robot held still over its pivot by its gravity torques stands on
``F_z = M g``. Constructed runs: a pulling contact (a push lifting the robot, a CoM target in front of the toe
of a flat foot tipping onto its heel) and a slipping one (a friction coefficient below the start's force
ratio) stop as ``fell`` naming the contact, on both engines and on both ideal plants, and the engines'
contact forces agree to 1e-9 N.
"""

from __future__ import annotations

import numpy as np
import pytest

from uneven.core.errors import SimulationError
from uneven.model.planar import NB, PHI, PlanarModel
from uneven.model.robot import load_robot
from uneven.simulation.plants.base import PlantState
from uneven.simulation.plants.mujoco_plant import MujocoPlant
from uneven.simulation.plants.pinocchio_plant import PinocchioPlant
from uneven.studies.run import run
from uneven.supports.contact import Contact, contact_force
from uneven.supports.jointed_toe import JointedToe
from uneven.supports.rotating_surface import RotatingSurface

#: a push on the body lifting the 7.1-kg robot off its contact for 10 ms (about six times its weight)
LIFT = [
    "disturbance[0].type=push",
    "disturbance[0].link=body",
    "disturbance[0].force_z=400.0",
    "disturbance[0].start=0.02",
    "disturbance[0].duration=0.01",
]


def test_the_lock_multiplier_is_newtons_law_and_the_free_rows_carry_no_reaction():
    model = PlanarModel(load_robot("tamegaya-table1"))
    plant = PinocchioPlant(model, substeps=4)
    rng = np.random.default_rng(3)
    for mode in (RotatingSurface().initial_mode(), JointedToe().flat_mode()):
        for _ in range(5):
            q = np.concatenate([[0.0, np.radians(rng.uniform(60, 120))], rng.uniform(-1, 1, model.n_joints)])
            v = np.concatenate([[0.0], rng.normal(size=model.nv - 1)])
            if PHI in mode.locked:
                v[PHI] = 0.0
            tau = rng.normal(scale=5.0, size=model.n_joints)
            f = plant.contact_force(PlantState(q, v, mode), tau, 0.0)
            a = model.forward_dynamics(q, v, np.concatenate([np.zeros(NB), tau]), mode.locked)
            acc = model.com_acceleration(q, v, a)
            M = model.total_mass
            assert f.tangential == pytest.approx(M * acc[0], rel=1e-9, abs=1e-9)
            assert f.normal == pytest.approx(M * (acc[1] + 9.81), rel=1e-9)
            reaction = model.mass_matrix(q) @ a + model.nonlinear_effects(q, v) - np.concatenate([np.zeros(NB), tau])
            free = [i for i in range(model.nv) if i not in mode.locked]
            assert np.abs(reaction[free]).max() < 1e-9 * max(1.0, np.abs(reaction).max())
            if PHI in mode.locked:  # the toe and the heel share the normal force; the heel's moment is the lock's
                assert f.toe_normal + f.heel_normal == pytest.approx(f.normal, rel=1e-12)
                assert f.heel_normal == pytest.approx(-reaction[PHI] / JointedToe().heel_length, rel=1e-12)
            else:
                assert np.isnan(f.heel_normal)


def test_held_still_over_the_pivot_the_robot_stands_on_its_weight():
    model = PlanarModel(load_robot("tamegaya-table1"))
    q = np.zeros(model.nv)
    q[PHI] = np.pi / 2
    q[NB + 2] = np.pi  # the arm hanging down: the CoM over the pivot
    g = model.terms(q, np.zeros(model.nv)).g
    assert model.com(q, np.zeros(model.nv))[0][0] == pytest.approx(0.0, abs=1e-12)
    for plant in (PinocchioPlant(model, 4), MujocoPlant(model, {"type": "rotating-surface"}, 4)):
        f = plant.contact_force(PlantState(q, np.zeros(model.nv), RotatingSurface().initial_mode()), g[NB:], 0.0)
        assert f.contact == "pivot"
        assert f.normal == pytest.approx(model.total_mass * 9.81, rel=1e-9)
        assert abs(f.tangential) < 1e-9


def test_a_tilted_ground_takes_the_force_in_its_own_frame():
    point = contact_force(Contact("toe"), np.array([3.0, 0.0, 0.0]), 2.0, 0.0, 0.0, tilt=np.radians(30.0))
    fx, fz = 3.0, 2.0 * 9.81
    c, s = np.cos(np.radians(30.0)), np.sin(np.radians(30.0))
    assert point.normal == pytest.approx(-s * fx + c * fz, rel=1e-15)
    assert point.tangential == pytest.approx(c * fx + s * fz, rel=1e-15)


CASES = {
    "pulling pivot": ("rotating-surface", [*LIFT, "duration=0.1"], "contact_normal", "pivot", 0.02),
    "slipping pivot": ("rotating-surface", ["failure.mu=0.3", "duration=0.1"], "contact_friction", "pivot", 0.0),
    "pulling toe": ("jointed-toe", [*LIFT, "duration=0.1"], "contact_normal", "toe", None),
    # the heel lands at 0.796 s; the toe-mode torque held over the next period tips the flat foot onto its heel
    "tipping sole": (
        "jointed-toe",
        ["failure.sole_cop=true", "controller.x_gd_landed=0.03", "duration=0.9"],
        "contact_normal",
        "toe",
        0.796,
    ),
}


def stopped(name: str, overrides: list[str]) -> SimulationError:
    with pytest.raises(SimulationError) as info:
        run(name, overrides)
    return info.value


@pytest.mark.slow
@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("where", ["python", "compiled", "mujoco"])
def test_a_pulling_or_slipping_contact_stops_the_run_as_fell(case, where):
    name, overrides, criterion, contact, time = CASES[case]
    extra = ["plant=mujoco", "engine=python"] if where == "mujoco" else [f"engine={where}"]
    exc = stopped(name, overrides + extra)
    failure = exc.as_dict()
    assert failure["reason"] == "fell" and failure["criterion"] == criterion and failure["where"] == contact
    if time is not None:
        assert failure["time"] == pytest.approx(time, abs=1e-12)
    value = failure["value"]
    assert value < 0.0 if criterion == "contact_normal" else value > failure["bound"]
    contact_row = exc.trajectory.contact[-1]
    assert np.isfinite(contact_row[:3]).all()


@pytest.mark.slow
@pytest.mark.parametrize("case", list(CASES))
def test_both_engines_and_both_plants_compute_the_same_contact_force(case):
    name, overrides, *_ = CASES[case]
    runs = {
        w: stopped(name, overrides + extra).trajectory
        for w, extra in (
            ("python", ["engine=python"]),
            ("compiled", ["engine=compiled"]),
            ("mujoco", ["plant=mujoco", "engine=python"]),
        )
    }
    ref = runs["python"].contact
    for w in ("compiled", "mujoco"):
        other = runs[w].contact
        assert other.shape == ref.shape
        both = ~np.isnan(ref)
        assert (both == ~np.isnan(other)).all()
        assert np.abs(other[both] - ref[both]).max() < (1e-9 if w == "compiled" else 1e-6)


def test_the_paper_scenarios_never_pull_or_slip_and_the_criteria_can_be_turned_off():
    for name in ("rotating-surface", "jointed-toe"):
        result = run(name, ["engine=compiled"])
        c = result.trajectory.contact
        assert result.summary["recovered"]
        assert np.nanmin(c[:, 0]) > 0.5 * result.setup.model.total_mass * 9.81
        assert np.nanmax(np.abs(c[:, 1]) / c[:, 0]) < 1.0
    result = run(
        "rotating-surface",
        [*LIFT, "duration=0.1", "failure.min_normal_force=-inf", "failure.mu=inf", "engine=compiled"],
    )
    assert result.summary["completed"]
    assert np.nanmin(result.trajectory.contact[:, 0]) < 0.0


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["inertial-coupling-qp", "wbc-qp"])
def test_the_qp_controllers_keep_the_contact_inside_its_cone(controller):
    # the shoulder unlimited: the tasks then ask for more than the cone gives
    over = ["initial.phi_deg=94", "robot_options.torque_limits=[10.0,10.0,inf]", "duration=0.1"]
    result = run("rotating-surface", [*over, f"controller.type={controller}", "engine=compiled"])
    assert result.summary["completed"]
    c = result.trajectory.contact
    weight = result.setup.model.total_mass * 9.81
    assert c[:, 0].min() >= 0.01 * weight * (1 - 1e-6)
    assert (np.abs(c[:, 1]) <= 0.99 * c[:, 0] * (1 + 1e-6)).all()
    assert (np.abs(c[:, 1]) > 0.9 * c[:, 0]).any()  # near the cone (without the constraints both slipped, 14-50 ms)
