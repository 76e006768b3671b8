"""A user's 4-link robot from a URDF with joint limits: the default controller takes a torso push within its ranges.

The URDF is written here (foot, shank, thigh, torso, 41.5 kg; ankle, knee and hip pitch with position and effort
limits, the knee starting 17 deg from its stop, bent 10 deg). The default controller (``inertial-coupling-qp``,
automatic gains) takes the joint ranges as constraints (2 deg inside each limit), so after a 1 N s push on the
torso no joint comes within 1 deg of a limit at any sample, and the CoM, the foot and the joints come to rest
on target. It does *not* stand back up: it ends 3.0 % lower (knee -21.7 deg), outside the strict recovery's
2 %. Its posture pull acts in the null space of the momentum rows H_fl, and at rest with the CoM over the pivot
that null space is one direction: the posture can only slide along one curve, and the pull stops where the
posture error is normal to it (still there at 10 s). Returning to the nominal posture needs a deliberate CoM
excursion (the only source of angular momentum about the pivot), which the controller does not plan; the
second test holds that gap open (strict xfail) until it does.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from uneven.model.planar import NB
from uneven.studies.run import run

LINK = """  <link name="{name}">
    <inertial><origin xyz="{cx} 0 {cz}"/><mass value="{m}"/>
      <inertia ixx="{i}" iyy="{i}" izz="{i}" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>"""
JOINT = """  <joint name="{name}" type="revolute">
    <parent link="{parent}"/><child link="{child}"/><origin xyz="0 0 {z}"/><axis xyz="0 1 0"/>
    <limit lower="{lo}" upper="{hi}" effort="{effort}" velocity="10"/>
  </joint>"""


def user_urdf() -> str:
    links = [
        LINK.format(name="foot", cx=0.03, cz=0.03, m=1.0, i=0.002),
        LINK.format(name="shank", cx=0.0, cz=0.2, m=3.5, i=0.05),
        LINK.format(name="thigh", cx=0.0, cz=0.2, m=7.0, i=0.1),
        LINK.format(name="torso", cx=0.0, cz=0.3, m=30.0, i=1.2),
    ]
    sole = (
        '  <link name="sole"/>\n  <joint name="sole_fixed" type="fixed"><parent link="foot"/><child link="sole"/>'
        '<origin xyz="0 0 0"/></joint>'
    )
    joints = [
        JOINT.format(name="ankle", parent="foot", child="shank", z=0.06, lo=-0.6, hi=0.6, effort=150),
        JOINT.format(name="knee", parent="shank", child="thigh", z=0.42, lo=-0.3, hi=2.2, effort=200),
        JOINT.format(name="hip", parent="thigh", child="torso", z=0.42, lo=-2.0, hi=0.5, effort=200),
    ]
    return '<robot name="user4">\n' + "\n".join(links + [sole] + joints) + "\n</robot>\n"


def scenario(tmp_path) -> str:
    (tmp_path / "user4.urdf").write_text(user_urdf())
    text = """
name = "user4-push"
robot = { urdf = "user4.urdf", contact = "sole", joints = ["ankle", "knee", "hip"] }
duration = 3.0
[support]
type = "rotating-surface"
[initial]
phi_deg = 90.0
theta_deg = [0.0, -10.0, 0.0]
solve = { free = ["ankle"], com_x = 0.0 }
[[disturbance]]
type = "push"
link = "torso"
along = 0.3
impulse_x = 1.0
start = 0.3
"""
    path = tmp_path / "user4.toml"
    path.write_text(text)
    return str(path)


@pytest.fixture(scope="module")
def pushed(tmp_path_factory):
    return run(scenario(tmp_path_factory.mktemp("user4")))


@pytest.mark.slow
def test_the_default_controller_takes_a_torso_push_without_touching_a_limit(pushed):
    result = pushed
    assert result.scenario.resolved["controller"]["type"] == "inertial-coupling-qp"
    joints = result.scenario.robot.joints
    assert all(j.lower is not None and j.upper is not None for j in joints)
    checks = result.summary["recovery_checks"]
    for name in ("x_g_error", "phi_error", "joint_speed", "torque_change", "joint_limit", "posture"):
        assert checks[name]["ok"], (name, checks[name])
    theta = result.trajectory.q[:, NB:]
    lower = np.array([j.lower for j in joints])
    upper = np.array([j.upper for j in joints])
    closest = float(np.minimum(theta - lower, upper - theta).min())
    assert closest > math.radians(1.0), math.degrees(closest)


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="the posture pull cannot bring the CoM height back within 2 % (module doc)")
def test_the_default_controller_stands_back_up_after_the_push(pushed):
    assert pushed.summary["recovery_checks"]["com_height"]["ok"], pushed.summary["recovery_checks"]["com_height"]
