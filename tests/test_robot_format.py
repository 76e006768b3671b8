"""The extended link-table format: CoM normal to the link, joint sign and offset, foot-flat angle.

Old files (scalar ``com``, no sign/offset) load unchanged; the normal CoM offset is
counter-clockwise positive in both engines (checked against a hand computation and
against MuJoCo's mass matrix at 1e-12).
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np
import pytest

from uneven.core.errors import InputError
from uneven.model.planar import NB, PlanarModel
from uneven.model.planar_mjcf import ideal_mjcf
from uneven.model.robot import load_robot
from uneven.simulation.plants.mujoco_plant import MujocoPlant

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "uneven"

EXTENDED = """
name = "offset-chain"
foot_flat_phi_deg = 80.0
source = "hand-written test chain"
[[links]]
name = "foot"
mass = 0.6
length = 0.05
com = [0.01, -0.02]
inertia = 0.0005
[[links]]
name = "shin"
mass = 2.0
length = 0.4
com = [0.2, 0.03]
inertia = 0.03
[[links]]
name = "body"
mass = 10.0
length = 0.5
com = 0.25
inertia = 0.4
[[joints]]
name = "ankle"
sign = -1
offset_deg = 10.0
urdf_joint = "ankle_pitch"
lower_deg = -20.0
upper_deg = 40.0
[[joints]]
name = "hip"
"""


@pytest.fixture
def extended(tmp_path):
    path = tmp_path / "chain.toml"
    path.write_text(EXTENDED)
    return load_robot(path)


def test_old_files_keep_their_meaning():
    robot = load_robot("tamegaya-table1")
    assert [link.com_normal for link in robot.links] == [0.0] * 4
    assert [j.sign for j in robot.joints] == [1, 1, 1]
    assert [j.offset for j in robot.joints] == [0.0] * 3
    assert robot.foot_flat_phi is None
    assert robot.links[1].com == 0.1001


def test_extended_keys_are_read(extended):
    assert (extended.links[0].com, extended.links[0].com_normal) == (0.01, -0.02)
    assert (extended.links[2].com, extended.links[2].com_normal) == (0.25, 0.0)
    ankle = extended.joints[0]
    assert (ankle.sign, ankle.urdf_joint) == (-1, "ankle_pitch")
    assert ankle.offset == pytest.approx(math.radians(10.0), abs=1e-15)
    assert ankle.theta_from_source(0.3) == pytest.approx(-0.3 + math.radians(10.0), abs=1e-15)
    assert ankle.source_from_theta(ankle.theta_from_source(0.3)) == pytest.approx(0.3, abs=1e-15)
    assert extended.foot_flat_phi == pytest.approx(math.radians(80.0), abs=1e-15)
    assert extended.origin == "hand-written test chain"
    assert extended.joints[1].sign == 1 and extended.joints[1].offset == 0.0


def test_normal_com_is_counter_clockwise_in_the_model(extended, rng):
    """CoM, by hand from link angles, against Pinocchio's centerOfMass."""
    model = PlanarModel(extended)
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, model.nv)
        angles = model.link_angles(q)
        joint_at = np.array([q[0], 0.0])
        total = np.zeros(2)
        for link, a in zip(extended.links, angles, strict=True):
            u, n = np.array([np.cos(a), np.sin(a)]), np.array([-np.sin(a), np.cos(a)])
            total += link.mass * (joint_at + link.com * u + link.com_normal * n)
            joint_at = joint_at + link.length * u
        com, _ = model.com(q, np.zeros(model.nv))
        assert np.abs(com - total / extended.total_mass).max() < 1e-14


def test_mujoco_mass_matrix_agrees_with_normal_offsets(extended, rng):
    for massless in (False, True):
        model = PlanarModel(extended.with_foot_massless(massless))
        plant = MujocoPlant(model, {"type": "rotating-surface"}, substeps=16)
        for _ in range(50):
            q, v = rng.uniform(-np.pi, np.pi, model.nv), rng.normal(size=model.nv)
            plant.forward(q, v, np.zeros(model.nv))
            terms = model.terms(q, v)
            scale = np.abs(terms.H).max()
            assert np.abs(plant.mass_matrix() - terms.H).max() < 1e-12 * scale
            assert np.abs(plant.bias() - (terms.c + terms.g)).max() < 1e-12 * max(np.abs(terms.c + terms.g).max(), 1)


def test_mjcf_puts_the_normal_offset_on_body_z(extended):
    m = mujoco.MjModel.from_xml_string(ideal_mjcf(extended, 0.001))
    shin = m.body("shin").id
    assert np.allclose(m.body_ipos[shin], [0.2, 0.0, 0.03], atol=0, rtol=0)


def test_dropping_the_normal_offset_changes_the_model(extended):
    flat = replace(extended, links=tuple(replace(link, com_normal=0.0) for link in extended.links))
    q = np.zeros(NB + 2)
    q[1] = math.pi / 2
    a = PlanarModel(extended).com(q, np.zeros_like(q))[0]
    b = PlanarModel(flat).com(q, np.zeros_like(q))[0]
    assert abs(a[0] - b[0]) > 1e-3


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("com = [0.2, 0.03]", "com = [0.2]", "key 'links[1].com': value [0.2] is invalid: a number [m] or a list"),
        ("com = [0.2, 0.03]", 'com = [0.2, "x"]', "key 'links[1].com[1]': value 'x' is invalid: a finite number"),
        ("sign = -1", "sign = 2", "key 'joints[0].sign': value 2 is invalid: 1 or -1"),
        ("sign = -1", "sign = true", "key 'joints[0].sign': value True is invalid: 1 or -1"),
        ("offset_deg = 10.0", "offset_deg = nan", "key 'joints[0].offset_deg': value nan is invalid: a finite number"),
        ("foot_flat_phi_deg = 80.0", 'foot_flat_phi_deg = "up"', "key 'foot_flat_phi_deg': value 'up' is invalid"),
    ],
)
def test_bad_extended_keys(tmp_path, old, new, message):
    assert old in EXTENDED
    path = tmp_path / "bad.toml"
    path.write_text(EXTENDED.replace(old, new, 1))
    with pytest.raises(InputError) as info:
        load_robot(path)
    assert str(info.value).startswith(f"{path}: {message}")
