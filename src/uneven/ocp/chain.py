r"""The chain in one contact mode, as Crocoddyl sees it, with the force of its contact.

The locked base coordinates of a mode are held in one of two ways:

- ``contact=True`` (the problems of ``uneven bound`` and ``mpc`` wherever it is well posed): the
  contact point is carried by two prismatic coordinates, horizontal ``x_f``
  and vertical ``z_f`` (:func:`contact_pinocchio_model`), held at the pinned
  point by a 2-D contact (:class:`crocoddyl.ContactModel2D` on the
  ``contact`` frame, whose axes stay world-aligned), so that the dynamics are
  :class:`crocoddyl.DifferentialActionModelContactFwdDynamics` (Pinocchio's
  KKT solve) and the contact force :math:`(F_x, F_z)` the ground exerts on the
  robot is a function of the state and the control that a residual (friction
  cone, :mod:`uneven.ocp.problem`) can bound. With the contact held, its
  accelerations equal those of the chain with the point fixed (equal to
  uneven's forward dynamics within 1e-9, tested) and
  :math:`F = M(\ddot{\mathbf{x}}_g + g\,\mathbf{e}_z)`, the rate of the linear momentum minus gravity.
  A locked foot angle (the flat foot) is a fixed placement at its value: the foot is then part of the
  ground, and the model's force leaves out its weight (its ``F_z`` is the true one minus the foot's
  weight, so ``F_z >= 0`` is the more demanding).
- ``contact=False`` (where the contact chain is not well posed, :func:`contact_possible`: a massless
  passive foot): every locked coordinate is a fixed placement at its value
  (:func:`uneven.model.planar.build_pinocchio_model` with ``fixed``), exactly
  the model :meth:`uneven.model.planar.PlanarModel.forward_dynamics` integrates
  in that mode; no contact force.

Its state is ``x = [q_c, v_c]`` with ``q_c = [x_f, z_f, q_free]`` (contact) or
``q_free`` (the free entries of ``uneven``'s ``q = [x_f, phi, theta]``).

Actuation: :class:`crocoddyl.ActuationModelFull` (one control per
coordinate) with the passive channels' control bounds (``x_f``, ``z_f`` and
a passive foot angle) set to ``[0, 0]``. Box-FDDP and CSQP clamp every
control they try to its bounds, so the passive generalised forces are exactly
0 in every iterate and solution (tested), and their feedback-gain rows are 0.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from uneven.core.errors import UnevenError
from uneven.model.planar import (
    GRAVITY,
    NB,
    PHI,
    XF,
    PlanarModel,
    append_links,
    build_pinocchio_model,
)
from uneven.model.robot import Robot
from uneven.ocp import require_crocoddyl
from uneven.supports.base import Mode

#: name of the contact frame (on the vertical coordinate's body: world-aligned axes)
CONTACT_FRAME = "contact"


def contact_pinocchio_model(robot: Robot, fixed: Mapping[int, float] | None = None) -> Any:
    """Pinocchio model: prismatic ``x_f``, prismatic ``z_f``, the ``contact`` frame, revolute ``phi``, the joints.

    The links are built as in :func:`uneven.model.planar.build_pinocchio_model` (same frames, inertias and
    placements); ``fixed`` may hold the foot angle ``PHI`` [rad], built as a fixed placement.
    """
    import pinocchio as pin

    fixed = dict(fixed or {})
    model = pin.Model()
    model.name = robot.name
    model.gravity = pin.Motion(np.array([0.0, 0.0, -GRAVITY]), np.zeros(3))
    parent = model.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "x_f")
    parent = model.addJoint(parent, pin.JointModelPZ(), pin.SE3.Identity(), "z_f")
    model.addFrame(pin.Frame(CONTACT_FRAME, parent, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    append_links(model, parent, pin.SE3.Identity(), robot, fixed)
    return model


class ModeChain:
    """Crocoddyl state and actuation of the chain with ``mode``'s coordinates locked.

    Args:
        model: the robot's model (all coordinates).
        mode: the contact mode; its locked coordinates are held at their values in ``q_locked``.
        q_locked: a configuration whose locked entries give the lock values [m, rad].
        contact: hold the contact point by a 2-D contact (its force available), see the module docstring;
            ``None``: where :func:`contact_possible`.

    Attributes:
        free: indices in ``uneven``'s ``q`` of the chain's coordinates other than ``x_f``, ``z_f``.
        offset: position of ``free[0]`` among the Crocoddyl model's coordinates (2 with the contact, else 0).
        passive: indices in the control vector of the passive coordinates (bounded to 0).
        joints: indices in the control vector of the robot's joints.
        state: the :class:`crocoddyl.StateMultibody`.
        actuation: the :class:`crocoddyl.ActuationModelFull`.
        contact_id: the contact frame's id (``None`` without the contact).
    """

    def __init__(self, model: PlanarModel, mode: Mode, q_locked: np.ndarray, contact: bool | None = None) -> None:
        crocoddyl = require_crocoddyl()
        if contact is None:
            contact = contact_possible(model, mode)
        self.model = model
        self.mode = mode
        self.contact = contact
        self.lock_values = {i: float(q_locked[i]) for i in sorted(mode.locked)}
        if contact and XF not in mode.locked:
            raise UnevenError(f"mode {mode.name!r}: the contact force needs the contact pinned (x_f locked)")
        self.pin_model = self.build(self.lock_values)
        self.free = np.array([i for i in range(model.nv) if i not in mode.locked])
        self.offset = 2 if contact else 0
        self.nq = self.offset + len(self.free)
        self.passive = np.array(
            [*range(self.offset), *(self.offset + k for k, i in enumerate(self.free) if i < NB)], dtype=int
        )
        self.joints = np.array([self.offset + k for k, i in enumerate(self.free) if i >= NB], dtype=int)
        self.state = crocoddyl.StateMultibody(self.pin_model)
        self.actuation = crocoddyl.ActuationModelFull(self.state)
        self.nu = self.actuation.nu
        self.contact_id = self.pin_model.getFrameId(CONTACT_FRAME) if contact else None

    def build(self, values: Mapping[int, float]) -> Any:
        """The Pinocchio model of this chain at lock values ``values`` [m, rad]."""
        if self.contact:
            return contact_pinocchio_model(self.model.robot, {i: v for i, v in values.items() if i == PHI})
        return build_pinocchio_model(self.model.robot, fixed=dict(values))

    @property
    def key(self) -> tuple:
        """What identifies this chain: the locked coordinates and their values."""
        return tuple(self.lock_values.items())

    def contacts(self) -> Any:
        """The :class:`crocoddyl.ContactModelMultiple` holding the contact at its pinned point (``pivot``)."""
        crocoddyl = require_crocoddyl()
        contacts = crocoddyl.ContactModelMultiple(self.state, self.nu)
        point = np.array([self.lock_values[XF], 0.0])
        contacts.addContact("pivot", crocoddyl.ContactModel2D(self.state, self.contact_id, point, self.nu))
        return contacts

    def q_index(self, i: int) -> int:
        """Position among the Crocoddyl coordinates of ``uneven``'s coordinate ``i`` (a free one)."""
        return self.offset + int(np.flatnonzero(self.free == i)[0])

    def to_x(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Crocoddyl state of an ``uneven`` state [m, rad, m/s, rad/s] (contact at its pinned point, at rest)."""
        base_q = [float(q[XF]), 0.0][: self.offset]
        base_v = [0.0, 0.0][: self.offset]
        return np.concatenate([base_q, q[self.free], base_v, v[self.free]])

    def from_x(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``uneven``'s ``(q, v)`` of a Crocoddyl state (locked entries at their values, zero velocity)."""
        q = np.zeros(self.model.nv)
        v = np.zeros(self.model.nv)
        for i, value in self.lock_values.items():
            q[i] = value
        q[self.free] = x[self.offset : self.nq]
        v[self.free] = x[self.nq + self.offset :]
        return q, v

    def control_bounds(self, torque_limits: Sequence[float | None]) -> tuple[np.ndarray, np.ndarray]:
        """Control bounds [N m]: the joints' torque limits (``None``: unbounded), 0 on the passive channels."""
        ub = np.zeros(self.nu)
        ub[self.joints] = [np.inf if x is None else float(x) for x in torque_limits]
        return -ub, ub

    def joint_torque(self, u: np.ndarray) -> np.ndarray:
        """The joint torques [N m] of a control vector (the passive channels dropped)."""
        return np.asarray(u)[self.joints]

    def control(self, tau: np.ndarray) -> np.ndarray:
        """The control vector of joint torques ``tau`` [N m] (passive channels 0)."""
        u = np.zeros(self.nu)
        u[self.joints] = tau
        return u


def contact_possible(model: PlanarModel, mode: Mode) -> bool:
    """Whether the contact chain is well posed: the contact pinned, and the foot not massless where it is free.

    With a massless passive foot the chain of ``x_f``, ``z_f``, ``phi`` and the ankle can move the foot alone,
    which has no inertia: the mass matrix is singular (condition number 1e17 on tamegaya-table2) and the
    contact dynamics meaningless. Those modes keep the fixed placements (no contact force in the problem).
    """
    if XF not in mode.locked:
        return False
    return PHI in mode.locked or model.robot.links[0].effective_mass > 0.0


def contact_force(model: PlanarModel, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
    r"""The force ``(F_x, F_z)`` [N] the ground exerts on the robot at ``(q, v)`` with accelerations ``a``.

    .. math::

        F = M\,(\ddot{\mathbf{x}}_g + g\,\mathbf{e}_z)

    (Newton's law for the whole robot: the contact force and gravity are its only external forces).
    """
    import pinocchio as pin

    pin.centerOfMass(model.model, model.data, q, v, a)
    acom = model.data.acom[0][[0, 2]]
    return model.total_mass * (acom + np.array([0.0, GRAVITY]))
