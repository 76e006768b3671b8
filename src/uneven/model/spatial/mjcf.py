r"""MJCF (MuJoCo's XML) of a spatial Pinocchio model: its bodies, joints and exact inertias.

:func:`spatial_mjcf` writes any ``pin.Model`` made of the joints in
:data:`JOINT_KINDS` (a URDF robot with a free-flyer, a board on a hinge of any
axis or on a ball, a reduced model with locked joints; a free-flyer below
another joint becomes three slides and a ball) as MJCF: one MuJoCo body
per Pinocchio joint, placed at the joint's ``jointPlacements`` entry in its
parent's body, with the joint at the body origin and the body's spatial inertia
``model.inertias[i]`` written exactly (mass, CoM, the full rotational inertia
about the CoM through ``fullinertia``). Gravity is ``model.gravity``; joint
damping, armature, friction loss, springs and limits are off, so the dynamics
are exactly the rigid-body equations Pinocchio computes. Geometry never sets
inertia (``inertiafromgeom="false"``); angles are radians.

A joint without a body of its own whose only child joint sits at its origin
(the chained joints of a ball with its yaw held, or of a rolling or prescribed
support) shares that child's MuJoCo body: MuJoCo applies a body's joints in
order, each in the frame the earlier ones moved, which is Pinocchio's chain.

MuJoCo refuses a moving body whose rotational inertia has an eigenvalue at or
below ``mjMINVAL`` (1e-15), or a zero mass, which Pinocchio accepts (iCub's
URDF has point-mass links). Such a body gets ``min_inertia`` added to each
principal moment (and ``min_mass`` as its mass if it has none); the export
lists every body it padded (:attr:`SpatialMjcf.padded`). At the default
1e-12 kg m^2 that changes a humanoid's mass matrix by ~1e-14 relative.

The coordinate maps between this MJCF and the Pinocchio model are
:mod:`uneven.model.spatial.coordinates`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple
from xml.sax.saxutils import quoteattr

import numpy as np

from uneven.core.errors import InputError

#: added to each principal moment of a body MuJoCo would refuse [kg m^2]
MIN_INERTIA = 1e-12
#: mass of a moving body that has none [kg]
MIN_MASS = 1e-12
#: largest departure of a joint axis' length from 1 [-]
AXIS_TOL = 1e-12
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


def _axis(model: Any, j: int) -> np.ndarray:
    """Unit axis of a 1-DoF revolute or prismatic joint in its frame: its motion subspace, by Pinocchio."""
    import pinocchio as pin

    joint = model.joints[j]
    jdata = joint.createData()
    joint.calc(jdata, pin.neutral(model))
    S = np.asarray(jdata.S, dtype=float).ravel()
    a = S[3:6] if JOINT_KINDS[joint.shortname()].startswith("hinge") else S[0:3]
    if abs(np.linalg.norm(a) - 1.0) > AXIS_TOL:
        # Pinocchio keeps a non-unit axis (the coordinate is then scaled); MuJoCo normalises every axis
        raise InputError(SOURCE, f"joints[{model.names[j]}].axis", _vec(a), f"a unit axis (to {AXIS_TOL})")
    return a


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
        collides: MuJoCo's ``contype`` and ``conaffinity`` bits: two geoms touch when one's bits meet the
            other's (the floor has bits 1 and 2, every default geom bit 1).
    """

    name: str
    frame: str
    half_size: tuple[float, float, float]
    centre: tuple[float, float, float] = (0.0, 0.0, 0.0)
    friction: tuple[float, float, float] = (1.0, 0.005, 0.0001)
    rgba: tuple[float, float, float, float] = (0.6, 0.6, 0.6, 1.0)
    collides: int = 1

    def __post_init__(self) -> None:
        if len(self.half_size) != 3 or not all(math.isfinite(h) and h > 0.0 for h in self.half_size):
            raise InputError(f"box {self.name}", "half_size", self.half_size, "three finite lengths > 0 [m]")
        if len(self.friction) != 3 or not all(math.isfinite(f) and f >= 0.0 for f in self.friction):
            raise InputError(f"box {self.name}", "friction", self.friction, "three finite coefficients >= 0")


@dataclass(frozen=True)
class Cylinder:
    """A contact cylinder fixed to a Pinocchio frame (the rolling seesaw's curved underside).

    Attributes:
        name: MuJoCo geom name.
        frame: Pinocchio frame the cylinder is fixed to.
        radius: [m].
        half_length: half its length along its axis [m].
        axis: its axis in the frame (unit).
        centre: its centre in the frame [m].
        friction: MuJoCo's (sliding [-], torsional [m], rolling [m]) coefficients.
        rgba: colour.
        collides: as :attr:`Box.collides`; default 2: the floor only (a full cylinder stands in for the
            seesaw's curved underside, and must not touch what stands on the board).
    """

    name: str
    frame: str
    radius: float
    half_length: float
    axis: tuple[float, float, float] = (0.0, 1.0, 0.0)
    centre: tuple[float, float, float] = (0.0, 0.0, 0.0)
    friction: tuple[float, float, float] = (1.0, 0.005, 0.0001)
    rgba: tuple[float, float, float, float] = (0.6, 0.4, 0.2, 1.0)
    collides: int = 2

    def __post_init__(self) -> None:
        for key in ("radius", "half_length"):
            if not (math.isfinite(getattr(self, key)) and getattr(self, key) > 0.0):
                raise InputError(f"cylinder {self.name}", key, getattr(self, key), "a length > 0 [m]")
        if abs(float(np.linalg.norm(self.axis)) - 1.0) > AXIS_TOL:
            raise InputError(f"cylinder {self.name}", "axis", self.axis, "a unit vector")


def _geom_line(geom: Box | Cylinder, frame_placement: Any, attrs: str) -> str:
    """The ``<geom>`` of a box or cylinder at its place in the body of its frame's joint."""
    import pinocchio as pin

    if isinstance(geom, Box):
        rotation, kind, size = np.eye(3), "box", geom.half_size
    else:  # MuJoCo's cylinder lies along its z
        rotation = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), np.array(geom.axis)).toRotationMatrix()
        kind, size = "cylinder", (geom.radius, geom.half_length)
    placement = frame_placement * pin.SE3(rotation, np.array(geom.centre, dtype=float))
    bits = f'contype="{geom.collides}" conaffinity="{geom.collides}"'
    return (
        f'<geom name={quoteattr(geom.name)} type="{kind}"{_pose(placement)} size="{_vec(size)}" {bits} {attrs} '
        f'friction="{_vec(geom.friction)}" rgba="{_vec(geom.rgba)}"/>'
    )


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
        bodies: per Pinocchio joint index (1..njoints-1), its MuJoCo body name (chained joints share one).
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
    moments = np.linalg.eigvalsh(tensor)
    if moments[0] + moments[1] < moments[2]:
        raise InputError(
            SOURCE,
            f"inertias[{model.names[j]}]",
            f"principal moments {_vec(moments)}",
            "a rigid body's inertia: A + B >= C for its principal moments (MuJoCo refuses others)",
        )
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
    return [f'<joint name={quoteattr(name)} type="{mj_type}" axis="{_vec(_axis(model, j))}"/>']


def spatial_mjcf(
    model: Any,
    *,
    name: str = "uneven-spatial",
    timestep: float = 0.002,
    integrator: str = "RK4",
    sites: Sequence[str] = (),
    geoms: Sequence[Box | Cylinder] = (),
    welds: Sequence[tuple[str, str]] = (),
    springs: Mapping[str, JointSpring] | None = None,
    floor_height: float | None = None,
    contact: ContactOptions | None = None,
    min_inertia: float = MIN_INERTIA,
    min_mass: float = MIN_MASS,
) -> SpatialMjcf:
    """MJCF of a Pinocchio model: its bodies, joints and exact inertias; optional sites, contact geoms and welds.

    Args:
        model: a ``pin.Model`` whose joints are all in :data:`JOINT_KINDS`.
        name: the MJCF model's name.
        timestep: MuJoCo's time step [s].
        integrator: MuJoCo's integrator (``Euler``, ``RK4``, ``implicit``, ``implicitfast``).
        sites: Pinocchio frames to write as MuJoCo sites (same name, same placement).
        geoms: contact boxes and cylinders fixed to frames; with any (or a floor), contacts are on (else the
            contact flag is off).
        welds: pairs of Pinocchio frames held together by a MuJoCo ``weld`` equality (site semantics: the
            two frames' poses coincide); both frames become sites.
        springs: per Pinocchio joint name, a MuJoCo spring-damper (1-DoF joints only).
        floor_height: height of a floor plane [m] (contact scene), or none.
        contact: soft-constraint settings of every box, the floor and every weld (default
            :class:`ContactOptions`).
        min_inertia: padding of a body MuJoCo would refuse [kg m^2] (module docstring).
        min_mass: mass of a moving body that has none [kg].

    Raises:
        InputError: a joint kind MuJoCo cannot express, a joint axis that is not a unit vector, an unknown
            frame or spring joint, a non-finite inertia or one no rigid body has (A + B < C).
    """
    for key, value in (("min_inertia", min_inertia), ("min_mass", min_mass)):
        if not (math.isfinite(value) and value > MJ_MINVAL):
            raise InputError("spatial_mjcf", key, value, f"a number > {MJ_MINVAL} (MuJoCo's mjMINVAL)")
    springs = dict(springs or {})
    contact = contact or ContactOptions()
    frames = {f.name for f in model.frames}
    welded = [s for pair in welds for s in pair]
    for key, names in (("sites", list(sites) + welded), ("geoms", [g.frame for g in geoms])):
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
    geoms_of: dict[int, list[Box | Cylinder]] = {}
    for g in geoms:
        geoms_of.setdefault(model.frames[model.getFrameId(g.frame)].parentJoint, []).append(g)
    solref = f'solref="{_vec((contact.timeconst, contact.dampratio))}" solimp="{_vec(contact.impedance)}"'
    padded: dict[str, float] = {}

    def attached(j: int, pad: str) -> list[str]:
        lines = []
        for s in sites_of.get(j, []):
            placement = model.frames[model.getFrameId(s)].placement
            lines.append(f'{pad}<site name={quoteattr(s)}{_pose(placement)} size="0.01"/>')
        attrs = f'condim="{contact.condim}" {solref}'
        for g in geoms_of.get(j, []):
            lines.append(pad + _geom_line(g, model.frames[model.getFrameId(g.frame)].placement, attrs))
        return lines

    def merges(j: int) -> bool:
        """Joint ``j``'s body is empty and its only child sits at its origin: one MuJoCo body takes both."""
        inertia, kids = model.inertias[j], children[j]
        return (
            inertia.mass == 0.0
            and not np.any(inertia.inertia)
            and len(kids) == 1
            and model.jointPlacements[kids[0]].isIdentity()
            and j not in sites_of
            and j not in geoms_of
            and JOINT_KINDS.get(model.joints[j].shortname()) != "free"
            and JOINT_KINDS.get(model.joints[kids[0]].shortname()) != "free"
        )

    def body(j: int, depth: int) -> list[str]:
        pad = "  " * depth
        chain = [j]
        while merges(chain[-1]):
            chain.append(children[chain[-1]][0])
        last = chain[-1]
        for k in chain:
            bodies[k] = bodies[last]
        lines = [f"{pad}<body name={quoteattr(bodies[last])}{_pose(model.jointPlacements[j])}>"]
        for k in chain:
            for line in _joint_lines(model, k, model.parents[k] != 0):
                spring = springs.get(model.names[k])
                if spring is not None:
                    k_, c, rest = (_f(x) for x in (spring.stiffness, spring.damping, spring.rest))
                    line = line[:-2] + f' stiffness="{k_}" damping="{c}" springref="{rest}"/>'
                lines.append(pad + "  " + line)
        line, amount = _inertial(model, last, min_inertia, min_mass)
        if amount:
            padded[bodies[last]] = amount
        lines.append(pad + "  " + line)
        lines += attached(last, pad + "  ")
        for c in children[last]:
            lines += body(c, depth + 1)
        lines.append(f"{pad}</body>")
        return lines

    gravity = np.asarray(model.gravity.linear, dtype=float)
    flag = "" if (geoms or floor_height is not None) else '\n    <flag contact="disable"/>'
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
            f'    <geom name="floor" type="plane" pos="0 0 {_f(floor_height)}" size="0 0 1" contype="3" '
            f'conaffinity="3" condim="{contact.condim}" {solref} rgba="0.8 0.8 0.8 1"/>'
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
