r"""MJCF (MuJoCo's XML) of a spatial Pinocchio model, and the maps between the two engines' coordinates.

:func:`spatial_mjcf` writes any ``pin.Model`` made of the joints in
:data:`JOINT_KINDS` (a URDF robot with a free-flyer, a board on a hinge of any
axis or on a ball, a reduced model with locked joints) as MJCF: one MuJoCo body
per Pinocchio joint, placed at the joint's ``jointPlacements`` entry in its
parent's body, with the joint at the body origin and the body's spatial inertia
``model.inertias[i]`` written exactly (mass, CoM, the full rotational inertia
about the CoM through ``fullinertia``). Gravity is ``model.gravity``; joint
damping, armature, friction loss, springs and limits are off, so the dynamics
are exactly the rigid-body equations Pinocchio computes. Geometry never sets
inertia (``inertiafromgeom="false"``); angles are radians.

MuJoCo refuses a moving body whose rotational inertia has an eigenvalue at or
below ``mjMINVAL`` (1e-15), or a zero mass, which Pinocchio accepts (iCub's
URDF has point-mass links). Such a body gets ``min_inertia`` added to each
principal moment (and ``min_mass`` as its mass if it has none); the export
lists every body it padded (:attr:`SpatialMjcf.padded`). At the default
1e-12 kg m^2 that changes a humanoid's mass matrix by ~1e-14 relative.

Coordinates (:class:`CoordinateMap`; Pinocchio ``q, v`` against MuJoCo
``qpos, qvel``), per joint:

- free-flyer, top level (MuJoCo ``free``): Pinocchio's ``q = (p, x, y, z, w)``
  and MuJoCo's ``qpos = (p, w, x, y, z)`` (MuJoCo ignores a free body's
  default pose, so ``qpos`` is the world pose ``M_0 M(q)`` with ``M_0`` the
  joint placement). Pinocchio's velocity is the body twist in the body frame,
  ``v = (R^T \dot p, \omega_{body})``; MuJoCo's is
  ``qvel = (\dot p_{world}, \omega_{body})``. So
  ``qvel = T v`` with ``T = diag(R, I_3)``, ``R`` the body's rotation in the world.
- free-flyer below another joint (MuJoCo allows ``free`` only at the top): three
  ``slide`` joints along the body's default axes, then a ``ball``; the same
  ``qpos`` layout and ``T = diag(R_q, I_3)`` with ``R_q`` the joint's own rotation.
- spherical (``ball``): quaternion reordered as above; both velocities are the
  angular velocity in the child frame, ``T = I_3``.
- revolute, any axis (``hinge``), prismatic, any axis (``slide``): the same
  coordinate; an unbounded revolute (Pinocchio ``q = (cos, sin)``) is the angle
  ``atan2(sin, cos)``.

Forces follow from the power ``\tau^T v = f^T \dot q_{mj}``: ``\tau = T^T f``.
With ``\dot q_{mj} = T v``, ``\ddot q_{mj} = T \dot v + \dot T v``, so
Pinocchio's mass matrix and bias forces are MuJoCo's

.. math::

    M = T^T M_{mj} T, \qquad b = T^T (b_{mj} + M_{mj} \dot T v),

with ``\dot T v = ((R (\omega \times v_{lin})), 0)`` on a free-flyer block, zero elsewhere.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple
from xml.sax.saxutils import quoteattr

import numpy as np

from uneven.errors import InputError

#: added to each principal moment of a body MuJoCo would refuse [kg m^2]
MIN_INERTIA = 1e-12
#: mass of a moving body that has none [kg]
MIN_MASS = 1e-12
#: MuJoCo's smallest admissible mass and principal moment (``mjMINVAL``) [kg, kg m^2]
MJ_MINVAL = 1e-15
#: Pinocchio joint kinds and the MuJoCo joint they become
JOINT_KINDS = {
    "JointModelFreeFlyer": "free",
    "JointModelSpherical": "ball",
    "JointModelRX": "hinge",
    "JointModelRY": "hinge",
    "JointModelRZ": "hinge",
    "JointModelRevoluteUnaligned": "hinge",
    "JointModelRUBX": "hinge-unbounded",
    "JointModelRUBY": "hinge-unbounded",
    "JointModelRUBZ": "hinge-unbounded",
    "JointModelRevoluteUnboundedUnaligned": "hinge-unbounded",
    "JointModelPX": "slide",
    "JointModelPY": "slide",
    "JointModelPZ": "slide",
    "JointModelPrismaticUnaligned": "slide",
}
_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}
#: where an error about the exported model comes from
SOURCE = "pinocchio model"
#: suffixes of the four MuJoCo joints of a free-flyer below another joint
NESTED_FREE = ("_x", "_y", "_z", "_rot")


def _f(x: float) -> str:
    return repr(float(x))


def _vec(xs: Any) -> str:
    return " ".join(_f(x) for x in np.ravel(xs))


def _wxyz(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternion ``(w, x, y, z)`` of a rotation matrix, by Pinocchio."""
    import pinocchio as pin

    xyzw = pin.Quaternion(np.asarray(rotation)).normalized().coeffs()
    return np.array([xyzw[3], xyzw[0], xyzw[1], xyzw[2]])


def _pose(placement: Any) -> str:
    """``pos`` and ``quat`` attributes of an SE3 placement (empty for the identity)."""
    out = ""
    if np.any(placement.translation != 0.0):
        out += f' pos="{_vec(placement.translation)}"'
    if np.any(placement.rotation != np.eye(3)):
        out += f' quat="{_vec(_wxyz(placement.rotation))}"'
    return out


def _axis(joint: Any) -> np.ndarray:
    """Unit axis of a 1-DoF revolute or prismatic Pinocchio joint, in its frame."""
    short = joint.shortname()
    if short.endswith("Unaligned"):
        a = np.asarray(joint.extract().axis, dtype=float)
        return a / np.linalg.norm(a)
    return np.array(_AXES[short[-1]])


@dataclass(frozen=True)
class JointSpring:
    """A MuJoCo spring-damper on one joint (the real-contact scene's board hinge; not in Pinocchio's model).

    Attributes:
        stiffness: [N m/rad] or [N/m].
        damping: [N m s/rad] or [N s/m].
        rest: coordinate at which the spring is relaxed [rad] or [m].
    """

    stiffness: float = 0.0
    damping: float = 0.0
    rest: float = 0.0

    def __post_init__(self) -> None:
        for key in ("stiffness", "damping", "rest"):
            value = getattr(self, key)
            if not math.isfinite(value) or (key != "rest" and value < 0.0):
                raise InputError("JointSpring", key, value, "a finite number, >= 0 for stiffness and damping")


@dataclass(frozen=True)
class Box:
    """A contact box fixed to a Pinocchio frame (a sole, the board).

    Attributes:
        name: MuJoCo geom name.
        frame: Pinocchio frame the box is fixed to.
        half_size: half lengths along the frame's x, y, z [m].
        centre: box centre in the frame [m].
        friction: MuJoCo's (sliding [-], torsional [m], rolling [m]) coefficients.
        rgba: colour.
    """

    name: str
    frame: str
    half_size: tuple[float, float, float]
    centre: tuple[float, float, float] = (0.0, 0.0, 0.0)
    friction: tuple[float, float, float] = (1.0, 0.005, 0.0001)
    rgba: tuple[float, float, float, float] = (0.6, 0.6, 0.6, 1.0)

    def __post_init__(self) -> None:
        if len(self.half_size) != 3 or not all(math.isfinite(h) and h > 0.0 for h in self.half_size):
            raise InputError(f"box {self.name}", "half_size", self.half_size, "three finite lengths > 0 [m]")
        if len(self.friction) != 3 or not all(math.isfinite(f) and f >= 0.0 for f in self.friction):
            raise InputError(f"box {self.name}", "friction", self.friction, "three finite coefficients >= 0")


@dataclass(frozen=True)
class ContactOptions:
    """Soft-contact settings of the real-contact scene (MuJoCo's ``solref``/``solimp``, applied to every box).

    Attributes:
        timeconst: contact time constant [s] (``solref[0]``; at least two time steps).
        dampratio: contact damping ratio [-] (``solref[1]``).
        impedance: MuJoCo's ``solimp`` (d0 [-], d_width [-], width [m], midpoint [-], power [-]).
        condim: contact dimension (3: sliding friction; 4: and torsional; 6: and rolling).
    """

    timeconst: float = 0.004
    dampratio: float = 1.0
    impedance: tuple[float, ...] = (0.95, 0.99, 0.001, 0.5, 2.0)
    condim: int = 4

    def __post_init__(self) -> None:
        if not (math.isfinite(self.timeconst) and self.timeconst > 0.0):
            raise InputError("ContactOptions", "timeconst", self.timeconst, "a time constant > 0 [s]")
        if not (math.isfinite(self.dampratio) and self.dampratio > 0.0):
            raise InputError("ContactOptions", "dampratio", self.dampratio, "a damping ratio > 0")
        if self.condim not in (1, 3, 4, 6):
            raise InputError("ContactOptions", "condim", self.condim, "one of 1, 3, 4, 6")


class SpatialMjcf(NamedTuple):
    """An exported scene.

    Attributes:
        xml: the MJCF text.
        padded: per MuJoCo body whose inertia was padded, the amount added to each principal moment [kg m^2].
        bodies: per Pinocchio joint index (1..njoints-1), its MuJoCo body name.
    """

    xml: str
    padded: dict[str, float]
    bodies: dict[int, str]


def _body_names(model: Any) -> dict[int, str]:
    """A MuJoCo body name per joint: its URDF child link (the BODY frame on the joint), else the joint's name."""
    import pinocchio as pin

    names: dict[int, str] = {}
    for frame in model.frames:
        j = frame.parentJoint
        if (
            j > 0
            and j not in names
            and frame.type == pin.FrameType.BODY
            and frame.placement.isIdentity()
            and frame.name not in names.values()
        ):
            names[j] = frame.name
    for j in range(1, model.njoints):
        if j not in names:
            name = model.names[j]
            while name in names.values():
                name += "_body"
            names[j] = name
    return names


def _inertial(model: Any, j: int, min_inertia: float, min_mass: float) -> tuple[str, float]:
    """The ``<inertial>`` line of joint ``j``'s body and the padding it needed [kg m^2]."""
    inertia = model.inertias[j]
    mass = float(inertia.mass)
    tensor = np.array(inertia.inertia, dtype=float)
    if not (math.isfinite(mass) and mass >= 0.0 and np.all(np.isfinite(tensor))):
        raise InputError(SOURCE, f"inertias[{model.names[j]}]", mass, "a finite mass >= 0 and a finite inertia")
    pad = 0.0
    eig = np.linalg.eigvalsh(tensor)
    if eig[0] <= max(MJ_MINVAL, min_inertia):
        pad = min_inertia
        tensor = tensor + pad * np.eye(3)
    mass = mass if mass > MJ_MINVAL else min_mass
    full = (tensor[0, 0], tensor[1, 1], tensor[2, 2], tensor[0, 1], tensor[0, 2], tensor[1, 2])
    line = f'<inertial pos="{_vec(inertia.lever)}" mass="{_f(mass)}" fullinertia="{_vec(full)}"/>'
    return line, pad


def _joint_lines(model: Any, j: int, nested: bool) -> list[str]:
    joint = model.joints[j]
    short = joint.shortname()
    kind = JOINT_KINDS.get(short)
    name = model.names[j]
    if kind is None:
        raise InputError(SOURCE, f"joints[{name}]", short, "one of " + ", ".join(sorted(JOINT_KINDS)))
    if kind == "free" and nested:
        x, y, z, rot = (quoteattr(name + s) for s in NESTED_FREE)
        return [
            f'<joint name={x} type="slide" axis="1 0 0"/>',
            f'<joint name={y} type="slide" axis="0 1 0"/>',
            f'<joint name={z} type="slide" axis="0 0 1"/>',
            f'<joint name={rot} type="ball"/>',
        ]
    if kind in ("free", "ball"):
        return [f"<joint name={quoteattr(name)} type={quoteattr(kind)}/>"]
    mj_type = "slide" if kind == "slide" else "hinge"
    return [f'<joint name={quoteattr(name)} type="{mj_type}" axis="{_vec(_axis(joint))}"/>']


def spatial_mjcf(
    model: Any,
    *,
    name: str = "uneven-spatial",
    timestep: float = 0.002,
    integrator: str = "RK4",
    sites: Sequence[str] = (),
    boxes: Sequence[Box] = (),
    welds: Sequence[tuple[str, str]] = (),
    springs: Mapping[str, JointSpring] | None = None,
    floor_height: float | None = None,
    contact: ContactOptions | None = None,
    min_inertia: float = MIN_INERTIA,
    min_mass: float = MIN_MASS,
) -> SpatialMjcf:
    """MJCF of a Pinocchio model: its bodies, joints and exact inertias; optional sites, contact boxes and welds.

    Args:
        model: a ``pin.Model`` whose joints are all in :data:`JOINT_KINDS`.
        name: the MJCF model's name.
        timestep: MuJoCo's time step [s].
        integrator: MuJoCo's integrator (``Euler``, ``RK4``, ``implicit``, ``implicitfast``).
        sites: Pinocchio frames to write as MuJoCo sites (same name, same placement).
        boxes: contact boxes fixed to frames; with any, contacts are on (else the contact flag is off).
        welds: pairs of Pinocchio frames held together by a MuJoCo ``weld`` equality (site semantics: the
            two frames' poses coincide); both frames become sites.
        springs: per Pinocchio joint name, a MuJoCo spring-damper (1-DoF joints only).
        floor_height: height of a floor plane [m] (contact scene), or none.
        contact: soft-constraint settings of every box, the floor and every weld (default
            :class:`ContactOptions`).
        min_inertia: padding of a body MuJoCo would refuse [kg m^2] (module docstring).
        min_mass: mass of a moving body that has none [kg].

    Raises:
        InputError: a joint kind MuJoCo cannot express, a free-flyer below a joint, an unknown frame or
            spring joint, a non-finite inertia.
    """
    import pinocchio as pin

    springs = dict(springs or {})
    contact = contact or ContactOptions()
    frames = {f.name for f in model.frames}
    welded = [s for pair in welds for s in pair]
    for key, names in (("sites", list(sites) + welded), ("boxes", [b.frame for b in boxes])):
        for frame in names:
            if frame not in frames:
                raise InputError(SOURCE, key, frame, "a frame of the model")
    joint_names = list(model.names)
    for joint, _spring in springs.items():
        if joint not in joint_names or model.joints[joint_names.index(joint)].nv != 1:
            raise InputError(SOURCE, "springs", joint, "a 1-DoF joint of the model")
    bodies = _body_names(model)
    children: dict[int, list[int]] = {j: [] for j in range(model.njoints)}
    for j in range(1, model.njoints):
        children[model.parents[j]].append(j)
    site_names = list(dict.fromkeys(list(sites) + welded))
    sites_of: dict[int, list[str]] = {}
    for s in site_names:
        sites_of.setdefault(model.frames[model.getFrameId(s)].parentJoint, []).append(s)
    boxes_of: dict[int, list[Box]] = {}
    for b in boxes:
        boxes_of.setdefault(model.frames[model.getFrameId(b.frame)].parentJoint, []).append(b)
    solref = f'solref="{_vec((contact.timeconst, contact.dampratio))}" solimp="{_vec(contact.impedance)}"'
    padded: dict[str, float] = {}

    def attached(j: int, pad: str) -> list[str]:
        lines = []
        for s in sites_of.get(j, []):
            placement = model.frames[model.getFrameId(s)].placement
            lines.append(f'{pad}<site name={quoteattr(s)}{_pose(placement)} size="0.01"/>')
        for b in boxes_of.get(j, []):
            placement = model.frames[model.getFrameId(b.frame)].placement * pin.SE3(np.eye(3), np.array(b.centre))
            lines.append(
                f'{pad}<geom name={quoteattr(b.name)} type="box"{_pose(placement)} size="{_vec(b.half_size)}" '
                f'contype="1" conaffinity="1" condim="{contact.condim}" friction="{_vec(b.friction)}" {solref} '
                f'rgba="{_vec(b.rgba)}"/>'
            )
        return lines

    def body(j: int, depth: int) -> list[str]:
        pad = "  " * depth
        nested = model.parents[j] != 0
        lines = [f"{pad}<body name={quoteattr(bodies[j])}{_pose(model.jointPlacements[j])}>"]
        for line in _joint_lines(model, j, nested):
            spring = springs.get(model.names[j])
            if spring is not None:
                k, c, rest = (_f(x) for x in (spring.stiffness, spring.damping, spring.rest))
                line = line[:-2] + f' stiffness="{k}" damping="{c}" springref="{rest}"/>'
            lines.append(pad + "  " + line)
        line, amount = _inertial(model, j, min_inertia, min_mass)
        if amount:
            padded[bodies[j]] = amount
        lines.append(pad + "  " + line)
        lines += attached(j, pad + "  ")
        for c in children[j]:
            lines += body(c, depth + 1)
        lines.append(f"{pad}</body>")
        return lines

    gravity = np.asarray(model.gravity.linear, dtype=float)
    flag = "" if (boxes or floor_height is not None) else '\n    <flag contact="disable"/>'
    lines = [
        f"<mujoco model={quoteattr(name)}>",
        '  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>',
        f'  <option timestep="{_f(timestep)}" integrator="{integrator}" gravity="{_vec(gravity)}">{flag}',
        "  </option>",
        "  <default>",
        '    <joint damping="0" armature="0" frictionloss="0" stiffness="0" limited="false"/>',
        '    <geom contype="0" conaffinity="0"/>',
        "  </default>",
        "  <worldbody>",
    ]
    if floor_height is not None:
        lines.append(
            f'    <geom name="floor" type="plane" pos="0 0 {_f(floor_height)}" size="0 0 1" contype="1" '
            f'conaffinity="1" condim="{contact.condim}" {solref} rgba="0.8 0.8 0.8 1"/>'
        )
    lines += attached(0, "    ")
    for c in children[0]:
        lines += body(c, 2)
    lines.append("  </worldbody>")
    if welds:
        lines.append("  <equality>")
        for a, b in welds:
            lines.append(f"    <weld site1={quoteattr(a)} site2={quoteattr(b)} {solref}/>")
        lines.append("  </equality>")
    lines += ["</mujoco>", ""]
    return SpatialMjcf("\n".join(lines), padded, bodies)


@dataclass(frozen=True)
class JointSlot:
    """One Pinocchio joint and where its coordinates sit on both sides.

    Attributes:
        name: Pinocchio joint name.
        kind: the value of :data:`JOINT_KINDS` (``free``, ``ball``, ``hinge``, ``hinge-unbounded``, ``slide``).
        idx_q, nq, idx_v, nv: Pinocchio's configuration and velocity slices.
        qposadr, dofadr: MuJoCo's first ``qpos`` and ``qvel`` entries of the joint (contiguous).
        placement: the joint's placement in its parent (free-flyer at the top level: ``qpos`` is ``placement M(q)``).
        top_level: a free-flyer on the world (MuJoCo ``free``) rather than below another joint.
    """

    name: str
    kind: str
    idx_q: int
    nq: int
    idx_v: int
    nv: int
    qposadr: int
    dofadr: int
    placement: Any = field(repr=False)
    top_level: bool = True


@dataclass(frozen=True)
class CoordinateMap:
    """Maps between Pinocchio's ``(q, v, tau)`` and MuJoCo's ``(qpos, qvel, qfrc)`` of the same model.

    Build it with :meth:`between`; the formulas are in the module docstring.
    """

    slots: tuple[JointSlot, ...]
    nq: int
    nv: int
    mj_nq: int
    mj_nv: int

    def __post_init__(self) -> None:
        # vectorised paths: coordinates copied as they are (hinge, slide), velocities too (all but free-flyers)
        same_q = [s for s in self.slots if s.kind in ("hinge", "slide")]
        same_v = [s for s in self.slots if s.kind != "free"]
        for key, value in (
            ("_q_same", [i for s in same_q for i in range(s.idx_q, s.idx_q + s.nq)]),
            ("_qpos_same", [i for s in same_q for i in range(s.qposadr, s.qposadr + s.nq)]),
            ("_v_same", [i for s in same_v for i in range(s.idx_v, s.idx_v + s.nv)]),
            ("_dof_same", [i for s in same_v for i in range(s.dofadr, s.dofadr + s.nv)]),
        ):
            object.__setattr__(self, key, np.array(value, dtype=int))
        object.__setattr__(self, "_other_q", tuple(s for s in self.slots if s.kind not in ("hinge", "slide")))
        object.__setattr__(self, "_free", tuple(s for s in self.slots if s.kind == "free"))

    @classmethod
    def between(cls, model: Any, mj_model: Any) -> CoordinateMap:
        """The map between a Pinocchio model and a MuJoCo model exported from it (joints matched by name).

        Raises:
            InputError: a Pinocchio joint missing in the MuJoCo model, or MuJoCo joints the map does not cover.
        """
        import mujoco

        slots = []
        covered = set()
        for j in range(1, model.njoints):
            joint, name = model.joints[j], model.names[j]
            kind = JOINT_KINDS.get(joint.shortname())
            top = model.parents[j] == 0
            mj_name = name + NESTED_FREE[0] if (kind == "free" and not top) else name
            jid = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, mj_name)
            if kind is None or jid < 0:
                raise InputError("mujoco model", "joint", name, "a joint exported by spatial_mjcf from this model")
            parts = [name + s for s in NESTED_FREE] if (kind == "free" and not top) else [name]
            covered.update(parts)
            slots.append(
                JointSlot(
                    name,
                    kind,
                    joint.idx_q,
                    joint.nq,
                    joint.idx_v,
                    joint.nv,
                    int(mj_model.jnt_qposadr[jid]),
                    int(mj_model.jnt_dofadr[jid]),
                    model.jointPlacements[j],
                    top,
                )
            )
        extra = sorted(set(mj_model.joint(i).name for i in range(mj_model.njnt)) - covered)
        if extra:
            raise InputError("mujoco model", "joint", extra[0], "only joints of the Pinocchio model")
        return cls(tuple(slots), model.nq, model.nv, mj_model.nq, mj_model.nv)

    # -- configuration ---------------------------------------------------------------------------------------
    def to_qpos(self, q: np.ndarray) -> np.ndarray:
        """MuJoCo ``qpos`` of Pinocchio's ``q`` [m, rad, quaternions]."""
        import pinocchio as pin

        q = np.asarray(q, dtype=float)
        qpos = np.zeros(self.mj_nq)
        qpos[self._qpos_same] = q[self._q_same]
        for s in self._other_q:
            qs = q[s.idx_q : s.idx_q + s.nq]
            if s.kind == "free":
                x, y, z, w = qs[3:7]
                p, quat = qs[:3], pin.Quaternion(w, x, y, z)
                if s.top_level:  # the world pose placement * M(q), its quaternion's sign kept
                    p, quat = s.placement.act(p), pin.Quaternion(s.placement.rotation) * quat
                qpos[s.qposadr : s.qposadr + 7] = [*p, quat.w, quat.x, quat.y, quat.z]
            elif s.kind == "ball":
                qpos[s.qposadr : s.qposadr + 4] = [qs[3], qs[0], qs[1], qs[2]]
            elif s.kind == "hinge-unbounded":
                qpos[s.qposadr] = math.atan2(qs[1], qs[0])
            else:
                qpos[s.qposadr] = qs[0]
        return qpos

    def to_q(self, qpos: np.ndarray) -> np.ndarray:
        """Pinocchio's ``q`` of MuJoCo's ``qpos``."""
        import pinocchio as pin

        qpos = np.asarray(qpos, dtype=float)
        q = np.zeros(self.nq)
        q[self._q_same] = qpos[self._qpos_same]
        for s in self._other_q:
            qm = qpos[s.qposadr : s.qposadr + (7 if s.kind == "free" else 4 if s.kind == "ball" else 1)]
            if s.kind == "free":
                w, x, y, z = qm[3:7]
                p, quat = qm[:3], pin.Quaternion(w, x, y, z)
                if s.top_level:
                    p = s.placement.actInv(p)
                    quat = pin.Quaternion(s.placement.rotation).conjugate() * quat
                q[s.idx_q : s.idx_q + 7] = [*p, quat.x, quat.y, quat.z, quat.w]
            elif s.kind == "ball":
                q[s.idx_q : s.idx_q + 4] = [qm[1], qm[2], qm[3], qm[0]]
            elif s.kind == "hinge-unbounded":
                q[s.idx_q : s.idx_q + 2] = [math.cos(qm[0]), math.sin(qm[0])]
            else:
                q[s.idx_q] = qm[0]
        return q

    # -- velocity ----------------------------------------------------------------------------------------------
    def _rotation(self, s: JointSlot, q: np.ndarray) -> np.ndarray:
        """Rotation taking a free-flyer's body-frame linear velocity to MuJoCo's translational ``qvel``."""
        import pinocchio as pin

        x, y, z, w = q[s.idx_q + 3 : s.idx_q + 7]
        rotation = pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()
        return (s.placement.rotation @ rotation) if s.top_level else rotation

    def _apply(self, q: np.ndarray, x: np.ndarray, transpose: bool) -> np.ndarray:
        """``T x`` (Pinocchio's ``nv`` -> MuJoCo's), or ``T^T x`` (back) with ``transpose``."""
        q, x = np.asarray(q, dtype=float), np.asarray(x, dtype=float)
        out = np.zeros(self.nv if transpose else self.mj_nv)
        src, dst = (self._dof_same, self._v_same) if transpose else (self._v_same, self._dof_same)
        out[dst] = x[src]
        for s in self._free:
            R = self._rotation(s, q)
            i, d = (s.dofadr, s.idx_v) if transpose else (s.idx_v, s.dofadr)
            out[d : d + 3] = (R.T if transpose else R) @ x[i : i + 3]
            out[d + 3 : d + 6] = x[i + 3 : i + 6]
        return out

    def velocity_matrix(self, q: np.ndarray) -> np.ndarray:
        """``T(q)`` with ``qvel = T v`` (MuJoCo's ``nv`` rows, Pinocchio's ``nv`` columns)."""
        q = np.asarray(q, dtype=float)
        T = np.zeros((self.mj_nv, self.nv))
        for s in self.slots:
            block = np.eye(s.nv)
            if s.kind == "free":
                block[:3, :3] = self._rotation(s, q)
            T[s.dofadr : s.dofadr + s.nv, s.idx_v : s.idx_v + s.nv] = block
        return T

    def velocity_matrix_rate(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        r"""``\dot T v`` [MuJoCo ``qacc`` units]: ``R (\omega \times v_{lin})`` on each free-flyer's translation."""
        q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        out = np.zeros(self.mj_nv)
        for s in self.slots:
            if s.kind == "free":
                lin, ang = v[s.idx_v : s.idx_v + 3], v[s.idx_v + 3 : s.idx_v + 6]
                out[s.dofadr : s.dofadr + 3] = self._rotation(s, q) @ np.cross(ang, lin)
        return out

    def to_qvel(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """MuJoCo ``qvel`` of Pinocchio's ``v`` at ``q``."""
        return self._apply(q, v, transpose=False)

    def to_v(self, q: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """Pinocchio's ``v`` of MuJoCo's ``qvel`` at ``q`` (``T`` is orthogonal)."""
        return self._apply(q, qvel, transpose=True)

    def to_qacc(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        r"""MuJoCo ``qacc`` of Pinocchio's ``\dot v``: ``T a + \dot T v``."""
        return self._apply(q, a, transpose=False) + self.velocity_matrix_rate(q, v)

    # -- forces and dynamics terms -------------------------------------------------------------------------
    def force_to_pinocchio(self, q: np.ndarray, qfrc: np.ndarray) -> np.ndarray:
        """Pinocchio's generalised force of a MuJoCo ``qfrc`` [N, N m]: ``T^T f``."""
        return self._apply(q, qfrc, transpose=True)

    def force_to_mujoco(self, q: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """MuJoCo ``qfrc`` of a Pinocchio generalised force [N, N m]: ``T^{-T} tau = T tau``."""
        return self._apply(q, tau, transpose=False)

    def mass_matrix_to_pinocchio(self, q: np.ndarray, mass_matrix: np.ndarray) -> np.ndarray:
        """Pinocchio's mass matrix of MuJoCo's (``mj_fullM``): ``T^T M_mj T``."""
        T = self.velocity_matrix(q)
        return T.T @ np.asarray(mass_matrix, dtype=float) @ T

    def bias_to_pinocchio(self, q: np.ndarray, v: np.ndarray, mass_matrix: np.ndarray, bias: np.ndarray) -> np.ndarray:
        r"""Pinocchio's ``nle`` of MuJoCo's ``qfrc_bias``: ``T^T (b_mj + M_mj \dot T v)``."""
        T = self.velocity_matrix(q)
        return T.T @ (np.asarray(bias, dtype=float) + np.asarray(mass_matrix) @ self.velocity_matrix_rate(q, v))


class DynamicsTerms(NamedTuple):
    """Mass matrix [kg, kg m, kg m^2] and bias forces ``C v + g`` [N, N m] in Pinocchio's coordinates."""

    mass_matrix: np.ndarray
    bias: np.ndarray


def mujoco_terms(mj_model: Any, mj_data: Any, cmap: CoordinateMap, q: np.ndarray, v: np.ndarray) -> DynamicsTerms:
    """MuJoCo's mass matrix and bias forces at Pinocchio's ``(q, v)``, mapped into Pinocchio's coordinates.

    MuJoCo computes both (``mj_forward``, ``mj_fullM``, ``qfrc_bias``); only the maps are ``uneven``'s.
    """
    import mujoco

    mj_data.qpos[:] = cmap.to_qpos(q)
    mj_data.qvel[:] = cmap.to_qvel(q, v)
    mj_data.qfrc_applied[:] = 0.0
    mj_data.ctrl[:] = 0.0
    mujoco.mj_forward(mj_model, mj_data)
    full = np.zeros((mj_model.nv, mj_model.nv))
    mujoco.mj_fullM(mj_model, mj_data, full)
    return DynamicsTerms(cmap.mass_matrix_to_pinocchio(q, full), cmap.bias_to_pinocchio(q, v, full, mj_data.qfrc_bias))


def pinocchio_terms(model: Any, data: Any, q: np.ndarray, v: np.ndarray) -> DynamicsTerms:
    """Pinocchio's mass matrix (``crba``, symmetrised) and bias forces (``nonLinearEffects``) at ``(q, v)``."""
    import pinocchio as pin

    M = pin.crba(model, data, q).copy()
    M = np.triu(M) + np.triu(M, 1).T
    return DynamicsTerms(M, pin.nonLinearEffects(model, data, q, v).copy())
