r"""``SpatialModel``: the whole robot on its support, behind the model protocol the controllers see.

Coordinates (``v`` order, :attr:`coordinate_names`): the stage's (board tilt,
...), the base twist in the base frame (``base_x .. base_wz``), then the
robot's joints. The passive coordinates are the stage's and the base's; the
actuated ones the joints. :meth:`terms` gives ``H`` (CRBA), ``c`` and ``g``
(RNEA) of the unconstrained scene, as the planar model's
:class:`~uneven.dynamics.DynamicsTerms`; the contact constraints of the
current mode are :meth:`constraint_rows`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from uneven.core.lazy import lazy_module
from uneven.model.spatial.constraints import ConstraintSet, Rows
from uneven.model.spatial.contact import SceneDynamics
from uneven.model.spatial.scene import Scene

pin = lazy_module("pinocchio")  # imported on first use


class SpatialTerms(NamedTuple):
    """The scene's equation of motion terms at one state (``H vdot + c + g = tau + J^T lambda``).

    Attributes:
        H: joint-space inertia (nv x nv) [kg, kg m, kg m^2].
        c: Coriolis and centrifugal terms (nv) [N, N m].
        g: gravity terms (nv) [N, N m].
    """

    H: np.ndarray
    c: np.ndarray
    g: np.ndarray


class SpatialModel:
    """The model protocol for a :class:`~uneven.model.spatial.scene.Scene`.

    Args:
        scene: the composed model.
    """

    kind = "spatial"

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        self.model = scene.model
        self.data = scene.model.createData()
        self.dynamics = SceneDynamics(scene)
        self.nv = scene.model.nv
        self.nq = scene.model.nq
        self.coordinate_names = list(scene.coordinate_names)
        self.passive = scene.passive
        self.actuated = scene.actuated
        self.n_joints = len(scene.actuated)
        self.joint_names = list(scene.joint_names)
        self.contact_frames = tuple(scene.model.frames[f].name for f in scene.sole_frames)
        self.contact_frame_ids = scene.sole_frames
        self.total_mass = float(pin.computeTotalMass(scene.model))
        self.robot_mass = scene.robot.mass

    def terms(self, q: np.ndarray, v: np.ndarray) -> SpatialTerms:
        """``H`` (CRBA, symmetrised), ``c`` and ``g`` (RNEA)."""
        H = self.dynamics.mass_matrix(q)
        nle = pin.nonLinearEffects(self.model, self.data, q, v).copy()
        g = pin.computeGeneralizedGravity(self.model, self.data, q).copy()
        return SpatialTerms(H, nle - g, g)

    def com(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The robot's CoM position [m] and velocity [m/s] in the world (the board excluded)."""
        c, vc, m = np.zeros(3), np.zeros(3), 0.0
        pin.forwardKinematics(self.model, self.data, q, v)
        first = self.scene.model.getJointId("root_joint")
        for j in range(first, self.model.njoints):
            inertia = self.model.inertias[j]
            M = self.data.oMi[j]
            c += inertia.mass * M.act(inertia.lever)
            vel = self.data.v[j]
            vc += inertia.mass * (M.rotation @ (vel.linear + np.cross(vel.angular, inertia.lever)))
            m += inertia.mass
        return c / m, vc / m

    def com_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Jacobian of the robot's CoM (3 x nv) [m] (Pinocchio's subtree CoM Jacobian of the base)."""
        root = self.scene.model.getJointId("root_joint")
        return pin.jacobianSubtreeCenterOfMass(self.model, self.data, q, root).copy()

    def constraint_rows(self, q: np.ndarray, v: np.ndarray, constraints: ConstraintSet, t: float = 0.0) -> Rows:
        """The kept constraint rows of a mode at ``(q, v, t)``."""
        return self.dynamics.rows(q, v, constraints, t)

    def kinetic_energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """Kinetic energy of robot and board [J]."""
        return float(pin.computeKineticEnergy(self.model, self.data, q, v))

    def potential_energy(self, q: np.ndarray) -> float:
        """Gravitational potential energy of robot and board [J] (zero at ``z = 0``)."""
        return float(pin.computePotentialEnergy(self.model, self.data, q))
