"""A symmetric spatial robot on a massless pitch hinge under its soles moves as its sagittal reduction does."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uneven.controllers.base import ControlOutput
from uneven.model.planar import NB, PlanarModel
from uneven.model.spatial.presets import TALOS_SOLE
from uneven.model.spatial.robot import load_spatial_robot, resolve_files
from uneven.model.urdf import reduce_urdf
from uneven.simulation.plants.pinocchio_plant import PinocchioPlant
from uneven.simulation.simulate import simulate
from uneven.simulation.spatial.setup import prepare
from uneven.simulation.spatial.simulate import simulate_spatial
from uneven.supports.rotating_surface import RotatingSurface
from uneven.supports.spatial.board import Board

TORSO = "torso_2_joint"
TILT = math.radians(3.0)
TORSO_ANGLE = 0.2  # [rad], URDF coordinate


class _Zero:
    name = "zero"

    def __init__(self, n: int, base: int) -> None:
        self.n, self.base = n, base

    def compute(self, inp) -> ControlOutput:
        return ControlOutput(np.zeros(self.n), np.full(self.n, np.nan), np.full(self.base, np.nan))


@pytest.mark.slow
def test_talos_on_a_massless_pitch_hinge_moves_as_its_planar_reduction_on_the_rotating_surface():
    """Every joint but the torso pitch locked at zero, no torque: the board tilt and the torso angle of the
    spatial run (hinge axis through both sole origins, massless board, top at the axis) equal the planar
    chain's foot angle and joint angle on the rotating surface to 1e-9 rad over 0.3 s."""
    urdf = resolve_files("example-robot-data:talos").urdf
    planar = reduce_urdf(urdf, "left_sole_link", [TORSO], "talos-sagittal")
    robot = planar.robot
    model = PlanarModel(robot)
    joint = robot.joints[0]
    q0 = np.array([0.0, robot.foot_flat_phi - TILT, joint.sign * TORSO_ANGLE + joint.offset])
    support = RotatingSurface()
    traj = simulate(
        model, _Zero(1, NB), PinocchioPlant(model, 10), q0, np.zeros(3), support.initial_mode(model), 0.3, 0.002
    )

    names = [n for n in _joint_names(urdf) if n != TORSO]
    spatial_robot = load_spatial_robot(
        "example-robot-data:talos",
        ("left_sole_link", "right_sole_link"),
        lock={n: 0.0 for n in names},
        posture={TORSO: TORSO_ANGLE},
        soles={"left_sole_link": TALOS_SOLE, "right_sole_link": TALOS_SOLE},
    )
    board = Board(kind="hinge", mass=0.0, height=0.0, tilt=(TILT,))
    setup = prepare(spatial_robot, board, com="free")
    assert setup.mode0.constraints.keep is not None and len(setup.mode0.constraints.keep) == 6  # the legs are rigid
    spatial = simulate_spatial(setup, _Zero(1, 0), 0.3, 0.002, 10)

    tilt = spatial.q[:, 0]
    torso = spatial.q[:, -1]
    phi_planar = robot.foot_flat_phi - traj.q[:, 1]  # planar angles turn about -y, the board about +y
    torso_planar = (traj.q[:, 2] - joint.offset) / joint.sign
    print(
        f"tilt moved {np.ptp(tilt):.4f} rad, torso {np.ptp(torso):.4f} rad; "
        f"largest difference {np.abs(tilt - phi_planar).max():.2e}, {np.abs(torso - torso_planar).max():.2e} rad"
    )
    assert np.ptp(torso) > 0.01 and np.ptp(tilt) > 0.01  # a real motion
    assert np.abs(tilt - phi_planar).max() < 1e-9
    assert np.abs(torso - torso_planar).max() < 1e-9


def _joint_names(urdf) -> list[str]:
    import pinocchio as pin

    m = pin.buildModelFromUrdf(str(urdf))
    return [m.names[j] for j in range(1, m.njoints) if m.joints[j].nq == 1]
