r"""The scene: one Pinocchio model holding the support's mechanism and the floating-base robot.

:func:`build_scene` composes

- the **stage**: the support's own joints (none for the fixed ground; a
  revolute hinge; two revolutes for a ball with its yaw held; a prismatic
  slide and a revolute for a rolling seesaw; two prismatic and two revolute
  joints for a prescribed deck), all at one origin (the axis point) with one
  rigid body (the board or deck) on the last of them, and a frame
  ``support_top`` on the board's top surface where the soles stand; and
- the **robot**: its free-flyer ``root_joint`` attached to the world and its
  tree, as :class:`~uneven.model.spatial.robot.SpatialRobot` gives it, plus a
  frame ``left_sole`` / ``right_sole`` per foot (:mod:`uneven.model.spatial.feet`)
  and the frames ``left_toe``, ``left_heel``, ``right_toe``, ``right_heel`` at
  the middle of each sole's toe and heel lines (sole axes),

with ``pinocchio.appendModel``: the stage's joints come first in ``q`` and
``v``, then the base (7 entries in ``q``: position [m] and quaternion
``(x, y, z, w)``; 6 in ``v``: the base twist in the base frame [m/s, rad/s]),
then the robot's joints in the URDF's order. Board and robot are not joined
in the model: the soles are held on the board by the constraints of
:mod:`uneven.model.spatial.constraints`. The MuJoCo exporter and the compiled
engine consume this model and :class:`Scene`'s metadata.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from uneven.core.lazy import lazy_module
from uneven.model.spatial.robot import GRAVITY, SpatialRobot

pin = lazy_module("pinocchio")  # imported on first use

#: name of the frame on the support's top surface
TOP_FRAME = "support_top"


@dataclass(frozen=True)
class StageJoint:
    """One joint of the support's mechanism.

    Attributes:
        name: the joint's name (a coordinate name in outputs).
        kind: ``revolute`` or ``prismatic``.
        axis: its unit axis in the stage frame.
    """

    name: str
    kind: str
    axis: tuple[float, float, float]

    def model(self) -> pin.JointModel:
        """The Pinocchio joint model."""
        axis = np.array(self.axis, dtype=float)
        if self.kind == "revolute":
            return pin.JointModelRevoluteUnaligned(axis)
        if self.kind == "prismatic":
            return pin.JointModelPrismaticUnaligned(axis)
        raise ValueError(f"stage joint kind {self.kind!r}: 'revolute' or 'prismatic'")


@dataclass(frozen=True, eq=False)
class Stage:
    """The support's mechanism, as the support describes it.

    Attributes:
        name: ``ground``, ``board`` or ``deck``.
        joints: the joints, chained at one origin (none: the ground).
        placement: the stage frame (the joints' origin) in the world.
        inertia: the board's (or deck's) inertia on the last joint, in the stage frame; None: massless.
        top: the top surface frame in the stage frame (on the ground: in the world).
    """

    name: str
    joints: tuple[StageJoint, ...]
    placement: pin.SE3
    inertia: pin.Inertia | None
    top: pin.SE3


@dataclass(frozen=True, eq=False)
class Scene:
    """One Pinocchio model of support and robot, and where things are in it.

    Attributes:
        model: the composed model.
        robot: the robot it holds.
        stage: the support's mechanism.
        nq_stage: entries of ``q`` (and of ``v``) that belong to the stage (first in both).
        base_q: index of the base position in ``q`` (then the quaternion).
        base_v: index of the base twist in ``v``.
        sole_frames: frame ids of the left and right soles.
        top_frame: frame id of ``support_top``.
        coordinate_names: one name per entry of ``v``.
        configuration_names: one name per entry of ``q``.
    """

    model: pin.Model
    robot: SpatialRobot
    stage: Stage
    nq_stage: int
    base_q: int
    base_v: int
    sole_frames: tuple[int, int]
    top_frame: int
    coordinate_names: tuple[str, ...] = field(default=())
    configuration_names: tuple[str, ...] = field(default=())

    @property
    def passive(self) -> tuple[int, ...]:
        """Unactuated entries of ``v``: the stage's and the base's."""
        return tuple(range(self.base_v + 6))

    @property
    def actuated(self) -> tuple[int, ...]:
        """Entries of ``v`` driven by joint torques."""
        return tuple(range(self.base_v + 6, self.model.nv))

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The robot's (unlocked) joints, in ``v``'s order."""
        return self.coordinate_names[self.base_v + 6 :]


def stage_model(stage: Stage) -> pin.Model:
    """The stage alone: its joints, its body and the top frame."""
    model = pin.Model()
    model.name = stage.name
    parent, placement = 0, stage.placement
    for joint in stage.joints:
        parent = model.addJoint(parent, joint.model(), placement, joint.name)
        placement = pin.SE3.Identity()
    if stage.joints and stage.inertia is not None:
        model.appendBodyToJoint(parent, stage.inertia, pin.SE3.Identity())
    parent_frame = model.getFrameId(stage.joints[-1].name) if stage.joints else 0
    model.addFrame(pin.Frame(TOP_FRAME, parent, parent_frame, stage.top, pin.FrameType.OP_FRAME))
    return model


def build_scene(robot: SpatialRobot, stage: Stage) -> Scene:
    """Compose the stage and the robot into one model (see the module docstring)."""
    base = stage_model(stage)
    model = pin.appendModel(base, robot.model, 0, pin.SE3.Identity())
    model.name = f"{robot.name}+{stage.name}"
    model.gravity = pin.Motion(np.array([0.0, 0.0, -GRAVITY]), np.zeros(3))
    soles = []
    for sole in robot.feet:
        fid = model.getFrameId(sole.frame)
        frame = model.frames[fid]
        placement = frame.placement * sole.placement
        soles.append(
            model.addFrame(pin.Frame(sole.frame_name, frame.parentJoint, fid, placement, pin.FrameType.OP_FRAME))
        )
        cy = float(sole.centre[1])
        for line, x in (("toe", sole.toe_x), ("heel", sole.heel_x)):
            at = placement * pin.SE3(np.eye(3), np.array([x, cy, 0.0]))
            model.addFrame(pin.Frame(f"{sole.side}_{line}", frame.parentJoint, fid, at, pin.FrameType.OP_FRAME))
    root = model.getJointId("root_joint")
    base_q, base_v = model.joints[root].idx_q, model.joints[root].idx_v
    names_v: list[str] = [j.name for j in stage.joints]
    names_v += ["base_x", "base_y", "base_z", "base_wx", "base_wy", "base_wz"]
    names_q: list[str] = [j.name for j in stage.joints]
    names_q += ["base_x", "base_y", "base_z", "base_qx", "base_qy", "base_qz", "base_qw"]
    for jid in range(root + 1, model.njoints):
        names_v.append(model.names[jid])
        names_q.append(model.names[jid])
    assert len(names_v) == model.nv and len(names_q) == model.nq
    return Scene(
        model=model,
        robot=robot,
        stage=stage,
        nq_stage=base_q,
        base_q=base_q,
        base_v=base_v,
        sole_frames=(soles[0], soles[1]),
        top_frame=model.getFrameId(TOP_FRAME),
        coordinate_names=tuple(names_v),
        configuration_names=tuple(names_q),
    )
