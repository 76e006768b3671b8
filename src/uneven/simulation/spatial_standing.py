r"""A robot standing on a board, for the real-contact scene's checks and benchmarks.

:class:`JointPD` is the simplest law that holds a standing humanoid (a joint PD
about the posture with the static torques of standing); :func:`append_board`
a minimal board (a uniform box on a hinge or ball at the world origin; the
spatial model's own board builder produces the same kind of model);
:func:`stand_on_board` places the robot on it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from uneven.core.errors import InputError
from uneven.simulation.spatial_contact import Board, Sole


@dataclass(frozen=True)
class JointPD:
    r"""Joint PD about a posture plus a constant feedforward: the simplest law that holds a standing robot.

    .. math::

        \tau = \tau_{ff} + K_p (q_{ref} - q_a) - K_d \dot q_a

    on the actuated joints ``a``. :meth:`standing` sets ``tau_ff`` to the joint torques of static
    equilibrium in the posture with the soles held (the least-norm sole wrenches that carry the base's
    gravity, by Pinocchio's Jacobians), and the gains to ``K_{p,i} = \min(k_p, \omega_{max}^2 M_{ii})``,
    ``K_{d,i} = 2 \zeta \sqrt{K_{p,i} M_{ii}}`` (``M`` the free-floating mass matrix at the posture), so a
    light distal joint stays stable under a held torque over the period.

    Attributes:
        idx_q: configuration index of each actuated joint.
        idx_v: velocity index of each actuated joint.
        q_ref: posture held [rad].
        kp: stiffness per joint [N m/rad].
        kd: damping per joint [N m s/rad].
        tau_ff: feedforward torque per joint [N m].
    """

    idx_q: np.ndarray
    idx_v: np.ndarray
    q_ref: np.ndarray
    kp: np.ndarray
    kd: np.ndarray
    tau_ff: np.ndarray

    @classmethod
    def standing(
        cls,
        model: Any,
        q_ref: np.ndarray,
        joints: Sequence[str],
        soles: Sequence[str],
        kp: float = 3000.0,
        omega_max: float = 60.0,
        zeta: float = 1.0,
    ) -> JointPD:
        """The PD about ``q_ref`` with the static torques of standing on the ``soles`` frames.

        Args:
            model: Pinocchio model.
            q_ref: the posture (its actuated joints are held) [rad].
            joints: the actuated joints.
            soles: sole frames carrying the robot in the posture.
            kp: joint stiffness [N m/rad] (capped by ``omega_max``).
            omega_max: largest natural frequency of a joint alone [rad/s].
            zeta: damping ratio [-].
        """
        import pinocchio as pin

        q_ref = np.asarray(q_ref, dtype=float)
        data = model.createData()
        idx_q = np.array([model.joints[model.getJointId(n)].idx_q for n in joints], dtype=int)
        idx_v = np.array([model.joints[model.getJointId(n)].idx_v for n in joints], dtype=int)
        M = pin.crba(model, data, q_ref)
        M = np.triu(M) + np.triu(M, 1).T
        apparent = 1.0 / np.diag(np.linalg.inv(M))[idx_v]  # joint i's inertia with every other coordinate free
        g = pin.computeGeneralizedGravity(model, data, q_ref)
        pin.computeJointJacobians(model, data, q_ref)
        pin.updateFramePlacements(model, data)
        J = np.vstack([pin.getFrameJacobian(model, data, model.getFrameId(f), pin.LOCAL) for f in soles])
        free = next(j for j in range(1, model.njoints) if model.joints[j].shortname() == "JointModelFreeFlyer")
        base = np.arange(model.joints[free].idx_v, model.joints[free].idx_v + 6)
        wrenches = np.linalg.lstsq(J[:, base].T, g[base], rcond=None)[0]
        tau_ff = g[idx_v] - J[:, idx_v].T @ wrenches
        k = np.minimum(kp, omega_max**2 * apparent)
        return cls(idx_q, idx_v, q_ref[idx_q], k, 2.0 * zeta * np.sqrt(k * apparent), tau_ff)

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Torques of the actuated joints [N m]."""
        return self.tau_ff + self.kp * (self.q_ref - q[self.idx_q]) - self.kd * v[self.idx_v]


def append_board(
    model: Any,
    joint: str = "hinge",
    axis_deg: float = 0.0,
    mass: float = 5.0,
    size: tuple[float, float, float] = (0.6, 0.5, 0.04),
    top_height: float = 0.0,
    name: str = "board",
    radius: float = 0.362,
) -> tuple[Any, Board]:
    """The model with a level box board appended at the world origin, and its :class:`Board`.

    Args:
        model: the robot's Pinocchio model (free-flyer on the world).
        joint: ``hinge``, ``ball``, or ``rolling``: a slide along ``axis x z`` (``NAME_slide``), a vertical
            slide (``NAME_lift``), then the hinge at the roller's axis, at the world origin in the neutral
            configuration; the roller rests on a floor ``radius`` below it, which carries the board (the real
            contact of a rolling seesaw: friction makes it roll; the ideal model instead holds the rolling
            by a constraint on slide and hinge alone).
        axis_deg: direction of a hinge's horizontal axis [deg]: 0 along ``y`` (pitches a robot facing ``x``),
            90 along ``x`` (rolls it).
        mass: board mass [kg] (a uniform box).
        size: length (``x``), width (``y``), thickness [m].
        top_height: height of the top face above the axis [m].
        name: the board joint's name; its top frame is ``NAME_top``.
        radius: a rolling seesaw's radius [m].
    """
    import pinocchio as pin

    if joint not in ("hinge", "ball", "rolling"):
        raise InputError("append_board", "joint", joint, "hinge, ball or rolling")
    model = pin.Model(model)
    a = math.radians(axis_deg)
    axis = np.array([math.sin(a), math.cos(a), 0.0])
    parent, joints = 0, ()
    if joint == "rolling":  # free in the vertical plane across the axis: the floor carries it, friction rolls it
        along = pin.JointModelPrismaticUnaligned(np.cross(axis, [0.0, 0.0, 1.0]))
        parent = model.addJoint(0, along, pin.SE3.Identity(), f"{name}_slide")
        parent = model.addJoint(parent, pin.JointModelPZ(), pin.SE3.Identity(), f"{name}_lift")
        joints = (f"{name}_slide", f"{name}_lift")
    jm = pin.JointModelSpherical() if joint == "ball" else pin.JointModelRevoluteUnaligned(axis)
    j = model.addJoint(parent, jm, pin.SE3.Identity(), name)
    length, width, thick = size
    inertia = pin.Inertia.FromBox(mass, length, width, thick)
    model.appendBodyToJoint(j, inertia, pin.SE3(np.eye(3), np.array([0.0, 0.0, top_height - 0.5 * thick])))
    top = pin.SE3(np.eye(3), np.array([0.0, 0.0, top_height]))
    model.addFrame(pin.Frame(f"{name}_top", j, 0, top, pin.FrameType.OP_FRAME))
    roller = radius if joint == "rolling" else None
    return model, Board((*joints, name), f"{name}_top", length, width, thick, roller)


def stand_on_board(model: Any, q: np.ndarray, soles: Sequence[Sole], board: Board) -> np.ndarray:
    """``q`` with the base moved (not turned) so the robot's CoM is over the board centre and the soles on it.

    The board is level (its coordinate set to zero); the lowest sole origin touches the board's top face.
    """
    import pinocchio as pin

    q, neutral = np.array(q, dtype=float), pin.neutral(model)
    for name in board.joints:
        joint = model.joints[model.getJointId(name)]
        q[joint.idx_q : joint.idx_q + joint.nq] = neutral[joint.idx_q : joint.idx_q + joint.nq]
    free = next(j for j in range(1, model.njoints) if model.joints[j].shortname() == "JointModelFreeFlyer")
    data = model.createData()
    pin.centerOfMass(model, data, q, True)
    pin.framesForwardKinematics(model, data, q)
    top = data.oMf[model.getFrameId(board.frame)].translation
    lowest = min(data.oMf[model.getFrameId(s.frame)].translation[2] for s in soles)
    i = model.joints[free].idx_q
    q[i : i + 2] += top[:2] - data.com[free][:2]
    q[i + 2] += top[2] - lowest
    return q
