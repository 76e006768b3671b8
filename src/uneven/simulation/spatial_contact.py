r"""The real-contact MuJoCo scene of a spatial model: soles as boxes on a board on its joints, MuJoCo stepping.

The ideal model holds each sole on the board by a holonomic constraint. Here
the same Pinocchio model (robot + board, exported by
:func:`uneven.model.spatial.mjcf.spatial_mjcf`, exact inertias) gets a rigid
box under each sole and a box for the board (a rolling seesaw also a roller
on a floor, and a vertical slide so that the floor carries it); MuJoCo resolves their soft,
frictional contact (``solref``/``solimp``, a pyramid friction cone of
coefficient ``friction``) and steps on its own. The controller is called once
per control period with the state in Pinocchio's coordinates and its torques
are held over the period (zero-order hold, as on the ideal path), applied
through ``qfrc_applied``. :func:`run_contact_scene` returns the trajectory a
comparison with the ideal run needs: board tilt, the robot's CoM, the base
pose, each sole's normal force; :func:`departure` compares two runs. The run
starts with the soles just touching the board: the first ~0.1 s the soft
contact settles under the robot's weight (Talos: its CoM by 0.02 mm).

:mod:`uneven.simulation.spatial_standing` has a joint PD that holds the robot
standing and a minimal board to stand on, for checks and benchmarks.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from uneven.core.errors import InputError
from uneven.model.spatial.coordinates import CoordinateMap
from uneven.model.spatial.mjcf import Box, ContactOptions, Cylinder, JointSpring, spatial_mjcf

#: the controller: (t [s], q, v) in Pinocchio's coordinates -> torques of the actuated joints [N m]
Controller = Callable[[float, np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class Sole:
    """A foot's sole rectangle, as a rigid box whose bottom face is the sole plane.

    Attributes:
        frame: Pinocchio sole frame (``z`` out of the foot, origin on the sole plane).
        length: along the frame's ``x`` [m].
        width: along the frame's ``y`` [m].
        centre: rectangle centre in the frame's ``x, y`` [m].
        thickness: box height above the sole plane [m] (inside the foot; it sets no dynamics).
    """

    frame: str
    length: float
    width: float
    centre: tuple[float, float] = (0.0, 0.0)
    thickness: float = 0.01

    def __post_init__(self) -> None:
        for key in ("length", "width", "thickness"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value > 0.0):
                raise InputError(f"sole {self.frame}", key, value, "a length > 0 [m]")

    def box(self, friction: float) -> Box:
        """The sole's contact box (geom named after the frame)."""
        half = (0.5 * self.length, 0.5 * self.width, 0.5 * self.thickness)
        return Box(self.frame, self.frame, half, (*self.centre, 0.5 * self.thickness), (friction, 0.005, 0.0001))


@dataclass(frozen=True)
class Board:
    """The board's contact geometry.

    Attributes:
        joints: the board's Pinocchio joints, the last carrying the board (a hinge or a ball; a rolling
            seesaw: a slide, then the hinge at the roller's axis); all passive.
        frame: Pinocchio frame at the centre of the board's top face (``z`` normal to it).
        length: along the frame's ``x`` [m].
        width: along the frame's ``y`` [m].
        thickness: below the top face [m].
        roller_radius: a rolling seesaw's radius [m]: a cylinder about the last joint's axis, centred on it,
            rolls on a floor (a plane ``roller_radius`` below the axis at the neutral configuration); none: no
            roller and no floor.
    """

    joints: tuple[str, ...]
    frame: str
    length: float
    width: float
    thickness: float
    roller_radius: float | None = None

    @property
    def joint(self) -> str:
        """The joint carrying the board."""
        return self.joints[-1]

    def geoms(self, model: Any, friction: float) -> list[Box | Cylinder]:
        """The board's box (geom ``board``) and, on a rolling seesaw, its roller (geom ``roller``)."""
        half = (0.5 * self.length, 0.5 * self.width, 0.5 * self.thickness)
        out: list[Box | Cylinder] = [
            Box("board", self.frame, half, (0.0, 0.0, -0.5 * self.thickness), (friction, 0.005, 0.0001))
        ]
        if self.roller_radius is not None:  # centred on the joint's axis, given in the top frame
            top = model.frames[model.getFrameId(self.frame)].placement
            axis = top.rotation.T @ np.array(_joint_axis(model, self.joint))
            centre = top.actInv(np.zeros(3))
            friction3 = (friction, 0.005, 0.0001)
            out.append(
                Cylinder(
                    "roller", self.frame, self.roller_radius, 0.5 * self.width, tuple(axis), tuple(centre), friction3
                )
            )
        return out


def _joint_axis(model: Any, joint: str) -> tuple[float, float, float]:
    """A revolute joint's axis in its frame (its motion subspace's angular part)."""
    import pinocchio as pin

    j = model.getJointId(joint)
    jdata = model.joints[j].createData()
    model.joints[j].calc(jdata, pin.neutral(model))
    a = np.asarray(jdata.S, dtype=float).ravel()[3:6]
    return tuple(float(x) for x in a / np.linalg.norm(a))


@dataclass(frozen=True)
class ContactScene:
    """Everything the real-contact scene needs besides the controller.

    Attributes:
        model: Pinocchio model of robot + board (a free-flyer robot, the board's joints).
        soles: the soles standing on the board.
        board: the board's joint, top frame and box.
        friction: Coulomb coefficient of sole-board contact [-].
        spring: MuJoCo spring-damper on the board hinge (not in the ideal model unless it has one too).
        contact: soft-contact settings.
        timestep: MuJoCo's time step [s] (a whole fraction of the control period).
        integrator: MuJoCo's integrator.
    """

    model: Any
    soles: tuple[Sole, ...]
    board: Board
    friction: float = 1.0
    spring: JointSpring = field(default_factory=JointSpring)
    contact: ContactOptions = field(default_factory=ContactOptions)
    timestep: float = 5e-4
    integrator: str = "implicitfast"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.friction) and self.friction > 0.0):
            raise InputError("ContactScene", "friction", self.friction, "a Coulomb coefficient > 0")
        if not (math.isfinite(self.timestep) and self.timestep > 0.0):
            raise InputError("ContactScene", "timestep", self.timestep, "a time step > 0 [s]")
        for joint in self.board.joints:
            if joint not in list(self.model.names):
                raise InputError("ContactScene", "board.joints", joint, "a joint of the model")

    def actuated(self) -> list[str]:
        """The actuated joints: every 1-DoF joint but the board's, in Pinocchio's order."""
        m, board = self.model, set(self.board.joints)
        return [m.names[j] for j in range(1, m.njoints) if m.joints[j].nv == 1 and m.names[j] not in board]

    def floor_height(self) -> float | None:
        """Height of the floor under a rolling seesaw's roller [m] (none without a roller)."""
        import pinocchio as pin

        if self.board.roller_radius is None:
            return None
        data = self.model.createData()
        pin.forwardKinematics(self.model, data, pin.neutral(self.model))
        return float(data.oMi[self._board_id()].translation[2]) - self.board.roller_radius

    def mjcf(self) -> str:
        """The scene's MJCF (robot + board, the sole and board geoms, contacts on)."""
        geoms = [s.box(self.friction) for s in self.soles] + self.board.geoms(self.model, self.friction)
        springs = {self.board.joint: self.spring} if self.model.joints[self._board_id()].nv == 1 else {}
        return spatial_mjcf(
            self.model,
            name="uneven-spatial-contact",
            timestep=self.timestep,
            integrator=self.integrator,
            sites=[s.frame for s in self.soles] + [self.board.frame],
            geoms=geoms,
            springs=springs,
            floor_height=self.floor_height(),
            contact=self.contact,
        ).xml

    def _board_id(self) -> int:
        return self.model.getJointId(self.board.joint)


class ContactTrajectory(NamedTuple):
    """Samples once per control period, the first at ``t = 0``.

    Attributes:
        t: time [s] (N).
        q: configuration in Pinocchio's coordinates (N, nq).
        v: velocity in Pinocchio's coordinates (N, nv).
        tau: torques of the actuated joints held over the period from each sample [N m] (N, n_actuated).
        board_tilt: angle between the board's top normal and the world's ``z`` [rad] (N); on a hinge, signed
            like the hinge angle.
        com: the robot's centre of mass in the world (MuJoCo's subtree CoM of the base body) [m] (N, 3).
        base_position: base body origin in the world [m] (N, 3).
        base_orientation: base orientation in the world, Pinocchio's quaternion order (x, y, z, w) (N, 4).
        normal_force: total normal contact force on each sole (order of ``scene.soles``) [N] (N, n_soles).
        steps: MuJoCo steps taken.
        diverged_at: the time MuJoCo reported an unstable step (``mjWARN_BADQACC``) and the run stopped [s];
            None if it did not.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    board_tilt: np.ndarray
    com: np.ndarray
    base_position: np.ndarray
    base_orientation: np.ndarray
    normal_force: np.ndarray
    steps: int
    diverged_at: float | None = None


class SceneSim:
    """The compiled scene: MuJoCo model and data, the coordinate map, and one-period stepping."""

    def __init__(self, scene: ContactScene, period: float, xml: str | None = None, model: Any = None) -> None:
        """Compile ``scene.mjcf()``, or another ``xml`` exported from ``model`` (default ``scene.model``)."""
        import mujoco

        self.scene = scene
        self.mj_model = mujoco.MjModel.from_xml_string(scene.mjcf() if xml is None else xml)
        self.mj_data = mujoco.MjData(self.mj_model)
        self.cmap = CoordinateMap.between(scene.model if model is None else model, self.mj_model)
        substeps = period / scene.timestep
        if abs(substeps - round(substeps)) > 1e-9 * substeps or round(substeps) < 1:
            raise InputError("ContactScene", "timestep", scene.timestep, f"a whole fraction of the period {period} s")
        self.substeps = round(substeps)
        m = scene.model
        self.actuated_v = np.array([m.joints[m.getJointId(n)].idx_v for n in scene.actuated()], dtype=int)
        free = [j for j in range(1, m.njoints) if m.joints[j].shortname() == "JointModelFreeFlyer"]
        if len(free) != 1:
            raise InputError("ContactScene", "model", f"{len(free)} free-flyers", "a model with one free-flyer")
        self.base_body = self._body_of(m.names[free[0]] + ("" if m.parents[free[0]] == 0 else "_x"))
        self.board_body = self._body_of(scene.board.joint)
        self.board_frame_site = mujoco.mj_name2id(self.mj_model, mujoco.mjtObj.mjOBJ_SITE, scene.board.frame)
        self.sole_geoms = [mujoco.mj_name2id(self.mj_model, mujoco.mjtObj.mjOBJ_GEOM, s.frame) for s in scene.soles]
        self.board_idx_q = m.joints[scene._board_id()].idx_q
        self.board_is_hinge = m.joints[scene._board_id()].nv == 1

    def _body_of(self, joint: str) -> int:
        import mujoco

        return int(self.mj_model.jnt_bodyid[mujoco.mj_name2id(self.mj_model, mujoco.mjtObj.mjOBJ_JOINT, joint)])

    def set_state(self, q: np.ndarray, v: np.ndarray) -> None:
        """MuJoCo's state at Pinocchio's ``(q, v)``, kinematics computed."""
        import mujoco

        self.mj_data.qpos[:] = self.cmap.to_qpos(q)
        self.mj_data.qvel[:] = self.cmap.to_qvel(q, v)
        self.mj_data.qfrc_applied[:] = 0.0
        mujoco.mj_forward(self.mj_model, self.mj_data)

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """Pinocchio's ``(q, v)`` of MuJoCo's state."""
        q = self.cmap.to_q(self.mj_data.qpos)
        return q, self.cmap.to_v(q, self.mj_data.qvel)

    def step_period(self, q: np.ndarray, tau: np.ndarray) -> None:
        """Hold the actuated torques ``tau`` [N m] over one control period (``substeps`` MuJoCo steps)."""
        import mujoco

        generalised = np.zeros(self.scene.model.nv)
        generalised[self.actuated_v] = tau
        self.mj_data.qfrc_applied[:] = self.cmap.force_to_mujoco(q, generalised)
        for _ in range(self.substeps):
            mujoco.mj_step(self.mj_model, self.mj_data)

    def board_tilt(self, q: np.ndarray) -> float:
        """Tilt of the board's top normal from the world's ``z`` [rad]; signed as the hinge angle on a hinge."""
        z = self.mj_data.site_xmat[self.board_frame_site].reshape(3, 3)[:, 2]
        angle = math.acos(max(-1.0, min(1.0, float(z[2]))))
        if self.board_is_hinge:
            return math.copysign(angle, q[self.board_idx_q]) if q[self.board_idx_q] != 0.0 else 0.0
        return angle

    def normal_forces(self) -> np.ndarray:
        """Total normal contact force on each sole box [N]."""
        import mujoco

        out = np.zeros(len(self.sole_geoms))
        wrench = np.zeros(6)
        d = self.mj_data
        for i in range(d.ncon):
            c = d.contact[i]
            for k, g in enumerate(self.sole_geoms):
                if g in (c.geom1, c.geom2):
                    mujoco.mj_contactForce(self.mj_model, d, i, wrench)
                    out[k] += wrench[0]
        return out


def run_contact_scene(
    scene: ContactScene,
    q0: np.ndarray,
    v0: np.ndarray,
    controller: Controller,
    duration: float,
    period: float = 0.002,
    welded: bool = False,
) -> ContactTrajectory:
    """Run the real-contact scene for ``duration`` [s] from ``(q0, v0)`` (Pinocchio's coordinates).

    Args:
        scene: the scene.
        q0: initial configuration (the soles on the board: :func:`stand_on_board`).
        v0: initial velocity [m/s, rad/s].
        controller: torques of ``scene.actuated()`` from ``(t, q, v)``, once per period.
        duration: simulated time [s].
        period: control period [s] (torques held over it).
        welded: instead of contact, each sole welded to the board where it stands at ``q0``
            (:func:`welded_sim`; the normal forces are then zero).
    """
    import mujoco

    if not (math.isfinite(duration) and duration >= 0.0):
        raise InputError("run_contact_scene", "duration", duration, "a time >= 0 [s]")
    sim = welded_sim(scene, q0, period) if welded else SceneSim(scene, period)
    sim.set_state(np.asarray(q0, dtype=float), np.asarray(v0, dtype=float))
    n = int(round(duration / period)) + 1
    rows: dict[str, list[Any]] = {k: [] for k in ContactTrajectory._fields if k not in ("steps", "diverged_at")}
    d = sim.mj_data
    for i in range(n):
        t = i * period
        q, v = sim.state()
        tau = np.asarray(controller(t, q, v), dtype=float) if i < n - 1 else np.zeros(len(sim.actuated_v))
        xyzw = d.xquat[sim.base_body][[1, 2, 3, 0]]
        for key, value in (
            ("t", t),
            ("q", q),
            ("v", v),
            ("tau", tau),
            ("board_tilt", sim.board_tilt(q)),
            ("com", d.subtree_com[sim.base_body].copy()),
            ("base_position", d.xpos[sim.base_body].copy()),
            ("base_orientation", xyzw),
            ("normal_force", sim.normal_forces()),
        ):
            rows[key].append(value)
        if i < n - 1:
            sim.step_period(q, tau)
            if d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0:  # MuJoCo reset the state: stop here
                steps = (i + 1) * sim.substeps
                return ContactTrajectory(**{k: np.array(v) for k, v in rows.items()}, steps=steps, diverged_at=t)
            mujoco.mj_forward(sim.mj_model, d)  # subtree CoM, contacts and site poses at the new state
    return ContactTrajectory(**{k: np.array(v) for k, v in rows.items()}, steps=(n - 1) * sim.substeps)


def welded_sim(scene: ContactScene, q0: np.ndarray, period: float) -> SceneSim:
    """The scene without sole contacts, each sole welded (MuJoCo ``weld``, the scene's ``solref``) to the board.

    A rolling seesaw keeps its roller on the floor (that contact is the rolling).

    The weld's board frame is the sole's pose at ``q0`` in the board's joint frame (frame
    ``board_SOLE``, added to a copy of the model), so the welds hold at ``q0``.
    """
    import pinocchio as pin

    model = pin.Model(scene.model)
    data = model.createData()
    pin.framesForwardKinematics(model, data, np.asarray(q0, dtype=float))
    board = model.getJointId(scene.board.joint)
    welds = []
    for sole in scene.soles:
        on_board = data.oMi[board].inverse() * data.oMf[model.getFrameId(sole.frame)]
        model.addFrame(pin.Frame(f"board_{sole.frame}", board, 0, on_board, pin.FrameType.OP_FRAME))
        welds.append((sole.frame, f"board_{sole.frame}"))
    springs = {scene.board.joint: scene.spring} if model.joints[board].nv == 1 else {}
    roller = [g for g in scene.board.geoms(model, scene.friction) if isinstance(g, Cylinder)]
    xml = spatial_mjcf(
        model,
        name="uneven-spatial-welded",
        timestep=scene.timestep,
        integrator=scene.integrator,
        sites=[scene.board.frame],
        geoms=roller,
        welds=welds,
        springs=springs,
        floor_height=scene.floor_height(),
        contact=scene.contact,
    ).xml
    return SceneSim(scene, period, xml, model)


class Departure(NamedTuple):
    """How far one run departs from another sampled at the same times (largest over the samples).

    Attributes:
        board_tilt: largest ``|tilt_a - tilt_b|`` [rad].
        com: largest distance between the CoMs [m].
        base_position: largest distance between the base origins [m].
        base_orientation: largest angle between the base orientations [rad].
    """

    board_tilt: float
    com: float
    base_position: float
    base_orientation: float


def departure(run: Any, reference: Any) -> Departure:
    """:class:`Departure` of ``run`` from ``reference``, e.g. the real-contact scene from the ideal run.

    Both are any objects with the sample arrays of a :class:`ContactTrajectory` (``t``, ``board_tilt``,
    ``com``, ``base_position``, ``base_orientation`` as x, y, z, w quaternions).

    Raises:
        InputError: the two runs are not sampled at the same times.
    """
    t_a, t_b = np.asarray(run.t), np.asarray(reference.t)
    if t_a.shape != t_b.shape or np.abs(t_a - t_b).max(initial=0.0) > 1e-9:
        raise InputError("departure", "t", f"{len(t_a)} vs {len(t_b)} samples", "two runs on the same sample times")
    qa, qb = np.asarray(run.base_orientation), np.asarray(reference.base_orientation)
    # angle between unit quaternions, exact at zero: 4 asin(|qa -+ qb| / 2), the sign that is nearer
    chord = np.minimum(np.linalg.norm(qa - qb, axis=1), np.linalg.norm(qa + qb, axis=1))
    return Departure(
        float(np.abs(np.asarray(run.board_tilt) - reference.board_tilt).max(initial=0.0)),
        float(np.linalg.norm(np.asarray(run.com) - reference.com, axis=1).max(initial=0.0)),
        float(np.linalg.norm(np.asarray(run.base_position) - reference.base_position, axis=1).max(initial=0.0)),
        float((4.0 * np.arcsin(np.clip(0.5 * chord, 0.0, 1.0))).max(initial=0.0)),
    )
