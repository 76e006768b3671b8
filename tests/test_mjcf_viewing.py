"""export-mjcf for viewing: MuJoCo opens on the initial state, with motors; qpos and the dynamics keep their meaning."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from uneven.cli import main
from uneven.model.planar import NB
from uneven.scenarios.build import build
from uneven.scenarios.load import load_scenario

SCENARIOS = ["rotating-surface", "jointed-toe"]  # a foot with mass, and a massless foot


def exported(tmp_path, name, *extra):
    path = tmp_path / f"{name}.xml"
    assert main(["export-mjcf", name, str(path), *extra]) == 0
    return mujoco.MjModel.from_xml_string(path.read_text())


def joint_points(m, d, setup):
    """World (x, z) of the contact and of every joint, from MuJoCo's bodies."""
    robot = setup.model.robot
    names = [link.name for link in robot.links[1:]]
    pts = [d.xpos[m.body(n).id][[0, 2]] for n in names]
    if not robot.links[0].massless:
        pts.insert(0, d.xpos[m.body(robot.links[0].name).id][[0, 2]])
    return np.array(pts), (0 if not robot.links[0].massless else 1)


@pytest.mark.parametrize("name", SCENARIOS)
def test_default_configuration_is_the_initial_state(tmp_path, name):
    m = exported(tmp_path, name)
    setup = build(load_scenario(name))
    assert np.abs(m.qpos0 - setup.q0).max() <= 1e-15
    d = mujoco.MjData(m)  # MuJoCo's viewer opens here: qpos = qpos0
    mujoco.mj_forward(m, d)
    pts, skip = joint_points(m, d, setup)
    expected = setup.model.chain_points(setup.q0)[skip:-1]
    assert np.abs(pts - expected).max() <= 1e-12
    assert m.nkey == 1 and m.key("initial").id == 0
    assert np.abs(m.key_qpos[0] - setup.q0).max() <= 1e-15


@pytest.mark.parametrize("name", SCENARIOS)
def test_qpos_is_still_q_and_the_dynamics_are_unchanged(tmp_path, name, rng):
    m = exported(tmp_path, name)
    setup = build(load_scenario(name))
    model = setup.model
    d = mujoco.MjData(m)
    for _ in range(10):
        q = setup.q0 + rng.uniform(-1.0, 1.0, model.nv)
        d.qpos[:] = q
        mujoco.mj_forward(m, d)
        pts, skip = joint_points(m, d, setup)
        assert np.abs(pts - model.chain_points(q)[skip:-1]).max() <= 1e-12
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        assert np.abs(M - model.mass_matrix(q)).max() <= 1e-12 * max(1.0, np.abs(M).max())
        g = pin.computeGeneralizedGravity(model.model, model.data, q)
        assert np.abs(d.qfrc_bias - g).max() <= 1e-10  # at rest: the bias force is gravity


def test_motors_apply_the_joint_torques_within_their_limits(tmp_path):
    m = exported(tmp_path, "rotating-surface", "--set", "robot_options.torque_limits=[5,6,inf]")
    robot = load_scenario("rotating-surface").robot
    assert m.nu == robot.n_joints
    assert [m.actuator(i).name for i in range(m.nu)] == [j.name for j in robot.joints]
    assert m.actuator_ctrlrange[:2].tolist() == [[-5.0, 5.0], [-6.0, 6.0]]
    assert m.actuator_ctrllimited.tolist() == [1, 1, 0]
    d = mujoco.MjData(m)
    d.ctrl[:] = [1.5, -2.0, 30.0]
    mujoco.mj_forward(m, d)
    assert np.allclose(d.qfrc_actuator[NB:], [1.5, -2.0, 30.0], rtol=0, atol=1e-12)
    assert np.all(d.qfrc_actuator[:NB] == 0.0)


@pytest.mark.parametrize("name", SCENARIOS)
def test_real_contact_scene_has_the_resting_initial_state_as_keyframe(tmp_path, name):
    m = exported(tmp_path, name, "--real-contact")
    setup = build(load_scenario(name, ["plant=mujoco", "contact.model=real"]))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    for coordinate, value in zip(setup.model.coordinate_names, setup.q0, strict=True):
        assert d.qpos[m.joint(coordinate).qposadr[0]] == pytest.approx(value, abs=1e-12)
    z = d.qpos[m.joint("z_f").qposadr[0]]
    assert -0.005 <= z <= 0.0  # resting on the support, not dropped onto it
    assert m.nu == setup.model.n_joints
    assert np.abs(m.qpos0 - m.key_qpos[0]).max() <= 1e-15  # the viewer opens on it


@pytest.mark.parametrize("name", SCENARIOS)
def test_real_contact_viewing_pose_keeps_qpos_and_dynamics(tmp_path, name, rng):
    """The turned default poses and refs describe the same model as the scene the plant steps."""
    from uneven.model.planar_mjcf import contact_mjcf

    view = exported(tmp_path, name, "--real-contact")
    sc = load_scenario(name, ["plant=mujoco", "contact.model=real"])
    r = sc.resolved
    plain = mujoco.MjModel.from_xml_string(contact_mjcf(sc.robot, r["support"], r["contact"], 2e-4))
    assert view.nq == plain.nq and view.nv == plain.nv
    dv, dp = mujoco.MjData(view), mujoco.MjData(plain)
    for k in range(6):
        q = view.key_qpos[0] + (rng.uniform(-0.5, 0.5, view.nq) if k else 0.0)
        dv.qpos[:], dp.qpos[:] = q, q
        mujoco.mj_forward(view, dv)
        mujoco.mj_forward(plain, dp)
        assert np.abs(dv.xpos - dp.xpos).max() <= 1e-12
        assert np.abs(dv.geom_xpos - dp.geom_xpos).max() <= 1e-12
        Mv, Mp = np.zeros((view.nv, view.nv)), np.zeros((plain.nv, plain.nv))
        mujoco.mj_fullM(view, dv, Mv)
        mujoco.mj_fullM(plain, dp, Mp)
        assert np.abs(Mv - Mp).max() <= 1e-12 * max(1.0, np.abs(Mp).max())
