"""URDF import: the planar chain is exact against the full 3D Pinocchio model of the URDF.

For random kept-joint angles and rates, a random fixed foot tilt and foot rotation rate
about the contact point (the contact frame's origin held still), the chain's total mass,
CoM (x, z) relative to the contact, potential and kinetic energy equal the 3D model's
(free-flyer root placed so that the contact frame has that pose and velocity) to 1e-10
relative. Dropping the CoM offsets normal to the links breaks the identity.
"""

from __future__ import annotations

import math
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from uneven.model.planar import PlanarModel, plane_rotation
from uneven.model.robot import Robot, load_robot
from uneven.model.urdf import Reduction, reduce_urdf, resolve_urdf, robot_toml, write_robot_file

REL = 1e-10

TALOS = ("example-robot-data:talos", "left_sole_link", ["leg_left_5_joint", "leg_left_4_joint", "leg_left_3_joint"])
ROMEO = ("example-robot-data:romeo", "l_sole", ["LAnklePitch", "LKneePitch", "LHipPitch"])
ROBOTS = {"talos": TALOS, "romeo": ROMEO}


# one pytest-xdist worker builds the module-scoped fixture once for all the module's tests (--dist loadgroup)
pytestmark = pytest.mark.xdist_group("urdf")


@pytest.fixture(scope="module", params=list(ROBOTS))
def reduction(request) -> Reduction:
    ref, contact, joints = ROBOTS[request.param]
    return reduce_urdf(resolve_urdf(ref), contact, joints, request.param)


def full_model_quantities(red: Reduction, q_kept, v_kept, x_f, phi, dx_f, dphi):
    """Mass, CoM (x, z), potential and kinetic energy of the 3D free-flyer model of the URDF."""
    model = pin.buildModelFromUrdf(red.urdf, pin.JointModelFreeFlyer())
    data = model.createData()
    q = pin.neutral(model)
    for name, value in red.locked.items():
        q[model.joints[model.getJointId(name)].idx_q] = value
    kept = [model.getJointId(j) for j in red.joints]
    for jid, value in zip(kept, q_kept, strict=True):
        q[model.joints[jid].idx_q] = value
    fid = model.getFrameId(red.contact)
    pin.framesForwardKinematics(model, data, q)
    # place the root so that the contact frame is at (x_f, 0, 0), turned by phi - phi_flat about -y
    wanted = pin.SE3(plane_rotation(phi - red.robot.foot_flat_phi), np.array([x_f, 0.0, 0.0]))
    base = wanted * data.oMf[fid].inverse() * data.oMi[1]
    q[:7] = pin.SE3ToXYZQUAT(base)
    pin.framesForwardKinematics(model, data, q)
    assert data.oMf[fid].isApprox(wanted, 1e-12)
    # root velocity such that the contact frame moves as the chain's foot does
    v = np.zeros(model.nv)
    for jid, value in zip(kept, v_kept, strict=True):
        v[model.joints[jid].idx_v] = value
    J = pin.computeFrameJacobian(model, data, q, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    target = np.array([dx_f, 0.0, 0.0, 0.0, -dphi, 0.0])
    v[:6] = np.linalg.solve(J[:, :6], target - J[:, 6:] @ v[6:])
    pin.forwardKinematics(model, data, q, v)
    assert np.allclose(pin.getFrameVelocity(model, data, fid, pin.LOCAL_WORLD_ALIGNED).vector, target, atol=1e-12)
    pin.computeAllTerms(model, data, q, v)
    com = pin.centerOfMass(model, data, q)
    return {
        "mass": pin.computeTotalMass(model),
        "com": com[[0, 2]] - np.array([x_f, 0.0]),
        "potential": pin.computePotentialEnergy(model, data, q),
        "kinetic": pin.computeKineticEnergy(model, data, q, v),
    }


def chain_quantities(robot: Robot, q_kept, v_kept, x_f, phi, dx_f, dphi):
    model = PlanarModel(robot)
    theta = [j.theta_from_source(x) for j, x in zip(robot.joints, q_kept, strict=True)]
    dtheta = [j.sign * x for j, x in zip(robot.joints, v_kept, strict=True)]
    q = np.array([x_f, phi, *theta])
    v = np.array([dx_f, dphi, *dtheta])
    com, _ = model.com(q, v)
    return {
        "mass": model.total_mass,
        "com": com - np.array([x_f, 0.0]),
        "potential": model.potential_energy(q),
        "kinetic": model.kinetic_energy(q, v),
    }


def worst_relative_error(robot: Robot, red: Reduction, seed: int, count: int = 20) -> float:
    rng = np.random.default_rng(seed)
    worst = 0.0
    for _ in range(count):
        q_kept = rng.uniform(-1.2, 1.2, len(red.joints))
        v_kept = rng.normal(scale=2.0, size=len(red.joints))
        phi = red.robot.foot_flat_phi + rng.uniform(-0.5, 0.5)
        x_f, dx_f, dphi = rng.uniform(-0.2, 0.2), rng.normal(), rng.normal()
        full = full_model_quantities(red, q_kept, v_kept, x_f, phi, dx_f, dphi)
        chain = chain_quantities(robot, q_kept, v_kept, x_f, phi, dx_f, dphi)
        for key in full:
            scale = max(float(np.abs(full[key]).max()), 1e-300)
            worst = max(worst, float(np.abs(np.asarray(chain[key]) - full[key]).max()) / scale)
    return worst


@pytest.mark.slow
def test_chain_equals_the_3d_model(reduction):
    assert worst_relative_error(reduction.robot, reduction, seed=11) < REL


@pytest.mark.slow
def test_written_file_equals_the_3d_model(reduction, tmp_path):
    path = tmp_path / "robot.toml"
    write_robot_file(robot_toml(reduction), path)
    robot = load_robot(path)
    assert robot.n_joints == len(reduction.joints)
    assert worst_relative_error(robot, reduction, seed=12) < REL


def test_dropping_the_normal_com_offset_breaks_it(reduction):
    robot = reduction.robot
    assert max(abs(link.com_normal) for link in robot.links) > 1e-3
    flat = replace(robot, links=tuple(replace(link, com_normal=0.0) for link in robot.links))
    assert worst_relative_error(flat, reduction, seed=13, count=5) > 1e-4


def test_dropping_the_joint_offset_breaks_it(reduction):
    robot = reduction.robot
    assert max(abs(j.offset) for j in robot.joints) > 1e-3
    zero = replace(robot, joints=tuple(replace(j, offset=0.0) for j in robot.joints))
    assert worst_relative_error(zero, reduction, seed=14, count=5) > 1e-4


def test_talos_reduction_as_expected():
    """Talos on its left sole: the sole is under the ankle (phi_flat = 90 deg), the whole URDF is lumped."""
    red = reduce_urdf(resolve_urdf(TALOS[0]), TALOS[1], TALOS[2], "talos")
    full = pin.buildModelFromUrdf(red.urdf, pin.JointModelFreeFlyer())
    assert red.robot.total_mass == pytest.approx(pin.computeTotalMass(full), rel=1e-14)
    assert math.degrees(red.robot.foot_flat_phi) == pytest.approx(90.0, abs=1e-9)
    assert red.reversed == (True, True, True)  # the leg runs against the pelvis-rooted URDF
    assert [j.torque_limit for j in red.robot.joints] == [160.0, 300.0, 160.0]
    bodies = [b for part in red.lumped for b in part]
    assert len(bodies) == len(set(bodies))
    assert "left_sole_link" in red.lumped[0] and "base_link" in red.lumped[-1]


def test_limits_map_through_sign_and_offset():
    red = reduce_urdf(resolve_urdf(TALOS[0]), TALOS[1], TALOS[2], "talos")
    model = pin.buildModelFromUrdf(red.urdf)
    for joint in red.robot.joints:
        iq = model.joints[model.getJointId(joint.urdf_joint)].idx_q
        ends = sorted(joint.theta_from_source(x) for x in (model.lowerPositionLimit[iq], model.upperPositionLimit[iq]))
        assert (joint.lower, joint.upper) == pytest.approx(ends, abs=1e-15)


# --- the command ---------------------------------------------------------------------
TALOS_ARGS = ["--contact", TALOS[1], "--joints", ",".join(TALOS[2]), "--name", "talos"]


def import_urdf(args, out, capsys):
    from uneven.cli import main

    code = main(["import-urdf", *args, "--out", str(out)])
    captured = capsys.readouterr()
    return code, captured.out, captured.err.strip()


def test_import_urdf_writes_a_loadable_commented_file(tmp_path, capsys):
    out = tmp_path / "talos.toml"
    code, stdout, err = import_urdf([TALOS[0], *TALOS_ARGS], out, capsys)
    assert (code, err) == (0, "")
    assert "the chain is exact for planar motion" in stdout
    text = out.read_text()
    for needle in (
        "# source URDF:",
        "talos_reduced.urdf",
        "# contact frame: left_sole_link",
        "# kept joints",
        "# lumped URDF bodies:",
        "# total mass: 90.272192 kg",
    ):
        assert needle in text
    robot = load_robot(out)
    assert [j.urdf_joint for j in robot.joints] == TALOS[2]
    assert not [p for p in tmp_path.iterdir() if p.name != "talos.toml"]  # no temporary file left


def test_import_urdf_refuses_existing_files(tmp_path, capsys):
    out = tmp_path / "talos.toml"
    out.write_text("my own notes\n")
    for extra in ([], ["--overwrite"]):
        code, _, err = import_urdf([TALOS[0], *TALOS_ARGS, *extra], out, capsys)
        assert code == 2
        expected = (
            "a file that uneven import-urdf did not write, or that was edited since; "
            "choose another --out (it is never replaced)"
        )
        assert err == f"uneven: error: {out}: {expected}"
    assert out.read_text() == "my own notes\n"
    out.unlink()
    assert import_urdf([TALOS[0], *TALOS_ARGS], out, capsys)[0] == 0
    code, _, err = import_urdf([TALOS[0], *TALOS_ARGS], out, capsys)
    assert (code, err) == (2, f"uneven: error: {out}: a robot file exists there; give --overwrite to replace it")
    assert import_urdf([TALOS[0], *TALOS_ARGS, "--overwrite"], out, capsys)[0] == 0
    code, _, err = import_urdf([TALOS[0], *TALOS_ARGS], tmp_path / "nofolder" / "t.toml", capsys)
    assert code == 3 and err.startswith("uneven: error: cannot write the robot file ") and "no such folder" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["talos.toml"]


def test_lock_changes_the_reduction(tmp_path, capsys):
    plain = reduce_urdf(resolve_urdf(TALOS[0]), TALOS[1], TALOS[2], "t")
    locked = reduce_urdf(resolve_urdf(TALOS[0]), TALOS[1], TALOS[2], "t", {"arm_left_4_joint": -1.0})
    assert locked.locked["arm_left_4_joint"] == -1.0
    assert locked.robot.links[-1].inertia != plain.robot.links[-1].inertia
    assert worst_relative_error(locked.robot, locked, seed=15, count=5) < REL


BAD = [
    (
        ["--contact", "left_sole", "--joints", "leg_left_5_joint"],
        "talos_reduced.urdf: key 'contact': value 'left_sole' is invalid: a link or frame of the URDF: base_link,",
    ),
    (
        ["--contact", "left_sole_link", "--joints", "leg_left_5_joint,knee"],
        "talos_reduced.urdf: key 'joints[1]': value 'knee' is invalid: a joint of the URDF: leg_left_1_joint,",
    ),
    (
        ["--contact", "left_sole_link", "--joints", "leg_left_5_joint,leg_left_3_joint,leg_left_4_joint"],
        "talos_reduced.urdf: key 'joints[1]': value 'leg_left_3_joint' is invalid: a joint on the body that "
        "carries joint leg_left_5_joint: the kept joints must form a path from the contact, listed foot upward",
    ),
    (
        ["--contact", "left_sole_link", "--joints", "leg_left_4_joint,leg_left_5_joint"],
        "talos_reduced.urdf: key 'joints[0]': value 'leg_left_4_joint' is invalid: a joint on the body that "
        "carries contact frame left_sole_link",
    ),
    (
        ["--contact", "left_sole_link", "--joints", "leg_left_5_joint,leg_left_4_joint,leg_left_2_joint"],
        "talos_reduced.urdf: key 'joints[2]': value 'leg_left_2_joint' is invalid: a joint turning about +-y of "
        "left_sole_link, normal to the sagittal x-z plane (within 0.0001 rad); its axis is [1, 0, 0] in that frame, "
        "1.57 rad off, so the planar reduction would not be exact",
    ),
    (
        ["--contact", "left_sole_link", "--joints", "leg_left_5_joint", "--lock", "leg_left_5_joint=0.1"],
        "talos_reduced.urdf: key 'lock.leg_left_5_joint': value 0.1 is invalid: a joint that is not kept",
    ),
    (
        ["--contact", "left_sole_link", "--joints", "leg_left_5_joint", "--lock", "leg_left_4_joint=bent"],
        "--lock leg_left_4_joint=bent: key '--lock': value 'leg_left_4_joint=bent' is invalid: JOINT=VALUE",
    ),
]


@pytest.mark.parametrize(("args", "message"), BAD)
def test_bad_input_is_one_line_naming_file_and_item(tmp_path, capsys, args, message):
    out = tmp_path / "robot.toml"
    code, stdout, err = import_urdf([TALOS[0], *args, "--name", "t"], out, capsys)
    assert code == 2 and stdout == ""
    assert len(err.splitlines()) == 1
    assert message in err
    assert not list(tmp_path.iterdir())


def test_unparsable_and_missing_urdf(tmp_path, capsys):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot>")
    out = tmp_path / "robot.toml"
    code, _, err = import_urdf([str(bad), "--contact", "a", "--joints", "j", "--name", "t"], out, capsys)
    assert code == 2 and len(err.splitlines()) == 1
    assert f"{bad}: key '<file>': value '<unparsable>' is invalid: a URDF that Pinocchio can parse (" in err
    code, _, err = import_urdf(
        [str(tmp_path / "no.urdf"), "--contact", "a", "--joints", "j", "--name", "t"], out, capsys
    )
    assert code == 2 and err.endswith("no.urdf' is invalid: a urdf file: cannot open it (No such file or directory)")
    code, _, err = import_urdf(
        ["example-robot-data:nosuch", "--contact", "a", "--joints", "j", "--name", "t"], out, capsys
    )
    assert code == 2 and "example-robot-data:NAME with NAME one of: " in err and "talos" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.urdf"]


# --- a URDF where a robot is accepted, and the real-robot scenarios ---------------------
def scenario_text(robot_line: str) -> str:

    path = Path(__file__).resolve().parents[1] / "src/uneven/scenarios/talos-rotating-surface.toml"
    lines = [robot_line if line.startswith("robot = ") else line for line in path.read_text().splitlines()]
    return "\n".join(lines) + "\n"


def test_scenario_robot_table_with_a_relative_urdf_path(tmp_path):
    from uneven.scenarios.load import load_scenario

    (tmp_path / "models").mkdir()
    shutil.copy(resolve_urdf(TALOS[0]), tmp_path / "models" / "talos.urdf")
    joints = ", ".join(f'"{j}"' for j in TALOS[2])
    path = tmp_path / "scenario.toml"
    path.write_text(
        scenario_text(f'robot = {{ urdf = "models/talos.urdf", contact = "{TALOS[1]}", joints = [{joints}] }}')
    )
    robot = load_scenario(path).robot
    reference = reduce_urdf(resolve_urdf(TALOS[0]), TALOS[1], TALOS[2], "talos").robot
    assert robot.name == "talos"  # the URDF's stem
    assert [link.mass for link in robot.links] == [link.mass for link in reference.links]
    assert [link.com_normal for link in robot.links] == [link.com_normal for link in reference.links]


SCENARIO_BAD = [
    (
        'robot = { urdf = "example-robot-data:talos", contact = "sole", joints = ["leg_left_5_joint"] }',
        "talos_reduced.urdf: key 'robot.contact': value 'sole' is invalid: a link or frame of the URDF",
    ),
    (
        'robot = { urdf = "example-robot-data:talos", contact = "left_sole_link", joints = ["leg_left_5_joint", "x"] }',
        "talos_reduced.urdf: key 'robot.joints[1]': value 'x' is invalid: a joint of the URDF",
    ),
    (
        'robot = { urdf = "example-robot-data:talos", contact = "left_sole_link", joints = ["leg_left_6_joint"] }',
        "talos_reduced.urdf: key 'robot.joints[0]': value 'leg_left_6_joint' is invalid: a joint turning about +-y",
    ),
    (
        'robot = { urdf = "missing.urdf", contact = "left_sole_link", joints = ["leg_left_5_joint"] }',
        "missing.urdf: key '<file>': value",
    ),
    (
        'robot = { urdf = "example-robot-data:talos", contact = "left_sole_link" }',
        "key 'robot.joints': value '<missing>' is invalid: a required key",
    ),
    (
        'robot = { urdf = "example-robot-data:talos", contact = "left_sole_link", joints = ["leg_left_5_joint"], '
        "frame = 1 }",
        "key 'robot.frame': value 1 is invalid: no such key here; known keys are: contact, joints, lock, name, urdf",
    ),
    (
        'robot = "example-robot-data:talos"',
        "key 'robot': value 'example-robot-data:talos' is invalid: a robot TOML file or built-in robot; a URDF "
        "needs its chain: robot = { urdf = ..., contact = FRAME, joints = [J1, ...] }",
    ),
]


@pytest.mark.parametrize(("line", "message"), SCENARIO_BAD)
def test_bad_urdf_robot_in_a_scenario(tmp_path, capsys, line, message):
    from uneven.cli import main

    path = tmp_path / "scenario.toml"
    path.write_text(scenario_text(line))
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err, err
    assert not out.exists()


@pytest.mark.slow
def test_imported_talos_file_exports_to_mjcf_and_balances(tmp_path, capsys):
    """Done-when of the issue: import, load, MJCF (MuJoCo's mass matrix = Pinocchio's at 1e-12), balance."""
    import mujoco

    from uneven.cli import main
    from uneven.model.planar import PlanarModel
    from uneven.scenarios.load import load_scenario
    from uneven.studies.run import run

    robot_file = tmp_path / "talos.toml"
    assert import_urdf([TALOS[0], *TALOS_ARGS], robot_file, capsys)[0] == 0
    scenario = tmp_path / "scenario.toml"
    scenario.write_text(scenario_text('robot = "talos.toml"'))
    xml = tmp_path / "talos.xml"
    assert main(["export-mjcf", str(scenario), str(xml)]) == 0
    sc = load_scenario(scenario)
    model = PlanarModel(sc.robot)
    m = mujoco.MjModel.from_xml_path(str(xml))
    d = mujoco.MjData(m)
    rng = np.random.default_rng(5)
    for _ in range(50):
        q, v = rng.uniform(-np.pi, np.pi, model.nv), rng.normal(size=model.nv)
        d.qpos[:], d.qvel[:] = q, v
        mujoco.mj_forward(m, d)
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        H = model.mass_matrix(q)
        assert np.abs(M - H).max() < 1e-12 * np.abs(H).max()
        bias = model.inverse_dynamics(q, v, np.zeros(model.nv))
        assert np.abs(d.qfrc_bias - bias).max() < 1e-12 * np.abs(bias).max()
    # the scenario's paper controller asks the pivot to pull at t = 0 (test below); the default controller stands
    result = run(sc, ["controller.type=inertial-coupling-qp"])
    assert result.summary["recovered"] is True


@pytest.mark.slow
def test_talos_scenario_asks_the_pivot_to_pull_on_both_plants():
    """The paper's controller with Talos's gains: its first torque needs -1302 N at the pivot (weight 886 N)."""
    from uneven.scenarios.load import load_scenario
    from uneven.studies.run import run

    for plant in ("pinocchio", "mujoco"):
        s = run(load_scenario("talos-rotating-surface", [f"plant={plant}"]), raise_on_failure=False).summary
        f = s["failure"]
        assert (f["criterion"], f["where"], f["time"]) == ("contact_normal", "pivot", 0.0), f
        assert f["value"] == pytest.approx(-1301.57, abs=0.01)


@pytest.mark.slow
def test_real_robots_command(tmp_path, capsys):
    import json

    from uneven.cli import main

    out = tmp_path / "real"
    assert main(["real-robots", "--out", str(out), "--quiet"]) == 1  # Talos stops at t = 0: a row, not an abort
    printed = capsys.readouterr().out
    assert "1 of 2 real-robot scenarios recovered" in printed
    rows = json.loads((out / "summary.json").read_text())["scenarios"]
    assert [r["scenario"] for r in rows] == ["talos-rotating-surface", "romeo-rotating-surface"]
    assert rows[0]["recovered"] is False and rows[0]["failure"]["criterion"] == "contact_normal"
    assert (out / rows[0]["scenario"] / "run.json").is_file()
    for r in rows[1:]:
        assert r["recovered"] is True
        assert abs(r["final_x_g_error_m"]) < 1e-5 and abs(r["final_phi_error_deg"]) < 1e-4
        assert r["max_peak_torque_over_limit"] <= 1.0
        assert (out / r["scenario"] / "figure.png").is_file()
    assert rows[0]["mass_kg"] == pytest.approx(90.272192, abs=1e-6)


TOY_URDF = """<?xml version="1.0"?>
<robot name="toy">
  <link name="foot">
    <inertial><origin xyz="0.03 0.01 0.02" rpy="0.1 0.2 0.3"/><mass value="1.0"/>
      <inertia ixx="0.01" ixy="0.001" ixz="0.002" iyy="0.02" iyz="0.001" izz="0.015"/></inertial>
  </link>
  <link name="sole"/>
  <joint name="sole_fixed" type="fixed"><parent link="foot"/><child link="sole"/>
    <origin xyz="-0.01 0.0 -0.05" rpy="0 0.1 0"/></joint>
  <link name="shin">
    <inertial><origin xyz="0.02 -0.01 0.2" rpy="0.2 0 0.1"/><mass value="3.0"/>
      <inertia ixx="0.05" ixy="0.002" ixz="0.003" iyy="0.06" iyz="0.001" izz="0.01"/></inertial>
  </link>
  <joint name="ankle" type="revolute"><parent link="foot"/><child link="shin"/>
    <origin xyz="0 0.02 0.05"/><axis xyz="0 -1 0"/><limit lower="-1" upper="0.5" effort="50" velocity="1"/></joint>
  <link name="thigh">
    <inertial><origin xyz="-0.03 0.02 0.15"/><mass value="5.0"/>
      <inertia ixx="0.08" ixy="0" ixz="0.004" iyy="0.09" iyz="0" izz="0.02"/></inertial>
  </link>
  <joint name="knee" type="revolute"><parent link="shin"/><child link="thigh"/>
    <origin xyz="0.01 0 0.4" rpy="0 0.3 0"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="2" effort="80" velocity="1"/></joint>
  <link name="torso">
    <inertial><origin xyz="0.02 0.0 0.3"/><mass value="20.0"/>
      <inertia ixx="0.8" ixy="0.01" ixz="0.02" iyy="0.7" iyz="0.01" izz="0.3"/></inertial>
  </link>
  <joint name="hip" type="revolute"><parent link="thigh"/><child link="torso"/>
    <origin xyz="0 0 0.4"/><axis xyz="0 1 0"/><limit lower="-2" upper="1" effort="120" velocity="1"/></joint>
  <link name="arm">
    <inertial><origin xyz="0 0.05 -0.2"/><mass value="2.0"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.002"/></inertial>
  </link>
  <joint name="shoulder_roll" type="revolute"><parent link="torso"/><child link="arm"/>
    <origin xyz="0 0.2 0.3"/><axis xyz="1 0 0"/><limit lower="-2" upper="2" effort="10" velocity="1"/></joint>
</robot>
"""


def test_chain_running_parent_to_child_with_mixed_axes_and_a_lock(tmp_path):
    """A foot-rooted URDF: the chain runs parent -> child, one axis is -y, a pitched joint frame, a tilted sole."""
    path = tmp_path / "toy.urdf"
    path.write_text(TOY_URDF)
    red = reduce_urdf(path, "sole", ["ankle", "knee", "hip"], "toy", {"shoulder_roll": 0.4})
    robot = red.robot
    assert red.reversed == (False, False, False)
    assert [j.sign for j in robot.joints] == [1, -1, -1]
    # ankle seen from the sole (pitched 0.1 rad about +y): the foot-frame vector (0.01, 0.10) turned by -0.1
    c, s = math.cos(0.1), math.sin(0.1)
    assert robot.foot_flat_phi == pytest.approx(math.atan2(s * 0.01 + c * 0.10, c * 0.01 - s * 0.10), abs=1e-14)
    assert robot.joints[0].lower == pytest.approx(-1.0 + robot.joints[0].offset, abs=1e-15)
    assert [j.torque_limit for j in robot.joints] == [50.0, 80.0, 120.0]
    assert robot.total_mass == pytest.approx(31.0, rel=1e-15)
    assert red.lumped[-1] == ("torso", "arm")
    assert worst_relative_error(robot, red, seed=21) < REL
    unlocked = reduce_urdf(path, "sole", ["ankle", "knee", "hip"], "toy")
    assert worst_relative_error(unlocked.robot, red, seed=22, count=5) > 1e-6  # the lock matters


def test_urdf_names_become_valid_chain_names(tmp_path):
    from uneven.model.robot import NAME_PATTERN
    from uneven.model.urdf import chain_name

    for raw, clean in [("leg_left_5_joint", "leg_left_5_joint"), ("l/knee joint", "l_knee_joint"), ("2dof", "_2dof")]:
        assert chain_name(raw) == clean and NAME_PATTERN.match(clean)
    assert chain_name("sole") == "sole_link"
    text = TOY_URDF.replace('"foot"', '"sole"').replace(
        '"sole"/>\n  <joint name="sole_fixed"', '"contact"/>\n  <joint name="sole_fixed"'
    )
    text = text.replace('<child link="sole"/>', '<child link="contact"/>').replace('name="knee"', 'name="knee/pitch"')
    path = tmp_path / "named.urdf"
    path.write_text(text)
    robot = reduce_urdf(path, "contact", ["ankle", "knee/pitch", "hip"], "named").robot
    assert robot.links[0].name == "sole_link"
    assert robot.joints[1].name == "knee_pitch" and robot.joints[1].urdf_joint == "knee/pitch"


ICUB = ("example-robot-data:icub_reduced", "l_sole", ["l_ankle_pitch", "l_knee", "l_hip_pitch"])


def test_icub_imports_within_the_axis_tolerance_and_reports_its_misalignment(tmp_path, capsys):
    """iCub prints rpy = 3.14159 and 1.5708: its leg axes are 2.7e-6 to 1.1e-5 rad off the sagittal normal."""
    ref, contact, joints = ICUB
    red = reduce_urdf(resolve_urdf(ref), contact, joints, "icub-left-leg")
    assert [round(m, 8) for m in red.misalignment] == [2.65e-06, 4.53e-06, 1.099e-05]
    # the chain takes each axis as the normal: it equals the 3D model up to terms of the misalignment's order
    assert worst_relative_error(red.robot, red, seed=5) < 10 * max(red.misalignment)
    out = tmp_path / "icub.toml"
    code, stdout, err = import_urdf(
        [ref, "--contact", contact, "--joints", ",".join(joints), "--name", "icub"], out, capsys
    )
    assert code == 0, err
    assert "largest misalignment 1.1e-05 rad, accepted up to 0.0001 rad" in stdout
    text = out.read_text()
    assert "accepted up to 0.0001 rad: l_ankle_pitch=2.65e-06, l_knee=4.53e-06, l_hip_pitch=1.1e-05" in text
    assert load_robot(out).n_joints == 3
    code, stdout, err = import_urdf(
        [ref, "--contact", contact, "--joints", ",".join(joints), "--name", "icub", "--axis-tol", "1e-9"],
        tmp_path / "strict.toml",
        capsys,
    )
    assert code == 2 and len(err.splitlines()) == 1
    assert "key 'joints[0]': value 'l_ankle_pitch' is invalid" in err and "2.65e-06 rad off" in err
    code, stdout, err = import_urdf(
        [ref, "--contact", contact, "--joints", ",".join(joints), "--name", "icub", "--axis-tol", "nan"],
        tmp_path / "nan.toml",
        capsys,
    )
    assert code == 2 and "key '--axis-tol': value nan is invalid: a finite angle >= 0 [rad]" in err
