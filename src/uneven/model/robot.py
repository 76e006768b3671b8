"""Robot descriptions: a planar serial chain given as a link table.

A robot file is TOML. Keys in SI units are bare; the few human-facing angle
keys carry ``_deg``. Example (Table 1 of the paper)::

    name = "tamegaya-table1"
    [[links]]                # link 0 is the foot
    name = "foot"
    mass = 0.616             # [kg]
    length = 0.0092          # [m] contact -> ankle
    com = 0.0281             # [m] CoM from the proximal end, along the link
    inertia = 0.000518       # [kg m^2] about the CoM, out of plane
    [[joints]]               # joint i joins link i-1 to link i
    name = "ankle"
    lower_deg = -90.0        # optional angle range [deg]
    upper_deg = 90.0
    torque_limit = 20.0      # optional [N m]

The foot (link 0 only) may say ``massless = true``: its mass and inertia are
kept for reference but neglected in the model (the paper does so in §3).

Keys for robots taken from a source model (a URDF, see :mod:`uneven.model.urdf`),
all optional:

- per link ``com = [along, normal]`` [m]: the CoM along the link axis and
  along its counter-clockwise normal in the sagittal plane (a scalar ``com``
  means ``[com, 0]``);
- per joint ``sign`` (+1 or -1, default 1) and ``offset_deg`` [deg] (default
  0): the chain's relative angle is ``theta = sign * q_source + offset``,
  ``q_source`` being the source model's joint coordinate; ``urdf_joint``, the
  source joint's name;
- at the top level ``foot_flat_phi_deg`` [deg]: the foot angle ``phi`` at
  which the source model's contact frame has its zero orientation (sole flat);
  ``source``: where the chain came from, one line of text.

Joint ranges (``lower_deg``, ``upper_deg``) are always in the chain's ``theta``.

Link and joint names are words of ASCII letters, digits and ``_`` joined by
single ``-`` or ``.`` (:data:`NAME_PATTERN`, e.g. ``left_knee``, ``arm-2``),
and not one of :data:`RESERVED_NAMES` (the base coordinates and the bodies and
geoms of the MuJoCo scenes), so that they are valid, unique MJCF names and
column labels everywhere.

Sizes are bounded far beyond any robot (:data:`BOUNDS`: mass and inertia at
most 1e4 kg and kg m^2, length and ``|com|`` at most 100 m), so that the
dynamics of a valid file cannot overflow; a mass is at least 1e-9 kg and an
inertia at least 1e-12 kg m^2 (:data:`MINIMA`; 0 allowed on a massless foot),
as MuJoCo needs.
"""

from __future__ import annotations

import functools
import math
import re
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path
from typing import Any

from uneven.core import config as cfg
from uneven.core.errors import InputError, UnknownNameError

#: largest allowed link values: mass [kg], inertia [kg m^2], length [m], |com| [m]
BOUNDS = {"mass": 1e4, "inertia": 1e4, "length": 100.0, "com": 100.0}
#: most links of a chain (the foot and up to 63 more) [-]
MAX_LINKS = 64
#: smallest allowed nonzero mass [kg] and inertia [kg m^2]
MINIMA = {"mass": 1e-9, "inertia": 1e-12}
#: allowed link and joint names
NAME_PATTERN = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(?:[-.][A-Za-z0-9_]+)*$")
NAME_RULE = "letters, digits and _ (not starting with a digit), words joined by single - or ., e.g. left_knee"
#: names the models use themselves: base coordinates, MuJoCo bodies, joints, geoms and sites
RESERVED_NAMES = ("x_f", "z_f", "phi", "board", "sole", "heel", "step", "ground")
LINK_KEYS = {"name", "mass", "length", "com", "inertia", "massless"}
JOINT_KEYS = {"name", "lower_deg", "upper_deg", "torque_limit", "sign", "offset_deg", "urdf_joint"}
ROBOT_KEYS = {"name", "description", "links", "joints", "foot_flat_phi_deg", "source"}


@dataclass(frozen=True)
class Link:
    """One rigid link of the planar chain.

    Attributes:
        name: unique link name.
        mass: mass [kg].
        length: distance from the proximal joint (or the ground contact, for
            the foot) to the distal joint [m].
        com: CoM position from the proximal joint along the link axis [m].
        inertia: moment of inertia about the CoM, out of plane [kg m^2].
        massless: only for the foot: mass and inertia are neglected.
        com_normal: CoM position from the proximal joint along the link axis's
            counter-clockwise normal in the x-z plane [m].
    """

    name: str
    mass: float
    length: float
    com: float
    inertia: float
    massless: bool = False
    com_normal: float = 0.0

    @property
    def effective_mass(self) -> float:
        """Mass used by the model [kg] (0 when neglected)."""
        return 0.0 if self.massless else self.mass

    @property
    def effective_inertia(self) -> float:
        """Inertia about the CoM used by the model [kg m^2] (0 when neglected)."""
        return 0.0 if self.massless else self.inertia


@dataclass(frozen=True)
class Joint:
    """An actuated revolute joint between two links.

    Attributes:
        name: unique joint name.
        lower: lower angle limit [rad] or ``None``.
        upper: upper angle limit [rad] or ``None``.
        torque_limit: symmetric torque limit [N m] or ``None`` (unlimited).
        sign: +1 or -1: ``theta = sign * q_source + offset`` [-].
        offset: ``theta`` at the source model's zero joint position [rad].
        urdf_joint: the source model's joint name, or ``None``.
    """

    name: str
    lower: float | None = None
    upper: float | None = None
    torque_limit: float | None = None
    sign: int = 1
    offset: float = 0.0
    urdf_joint: str | None = None

    def theta_from_source(self, q_source: float) -> float:
        """Chain angle ``theta`` [rad] of a source-model joint coordinate [rad]."""
        return self.sign * q_source + self.offset

    def source_from_theta(self, theta: float) -> float:
        """Source-model joint coordinate [rad] of a chain angle ``theta`` [rad]."""
        return self.sign * (theta - self.offset)


@dataclass(frozen=True)
class Robot:
    """A validated planar chain: link 0 is the foot, joint i drives link i.

    Attributes:
        name: robot name.
        links: the links, foot first.
        joints: the joints; joint i joins link i-1 to link i.
        description: one line on the robot.
        source: the file it was read from (for messages).
        foot_flat_phi: foot angle ``phi`` [rad] at which the source model's
            contact frame has its zero orientation, or ``None``.
        origin: where the chain came from (e.g. the URDF), one line, or "".
    """

    name: str
    links: tuple[Link, ...]
    joints: tuple[Joint, ...]
    description: str = ""
    source: str = "<memory>"
    foot_flat_phi: float | None = None
    origin: str = ""

    def __post_init__(self) -> None:
        validate_robot(self)

    @property
    def n_joints(self) -> int:
        """Number of actuated joints ``n``."""
        return len(self.joints)

    @property
    def total_mass(self) -> float:
        """Total mass used by the model [kg]."""
        return sum(link.effective_mass for link in self.links)

    def with_foot_massless(self, massless: bool) -> Robot:
        """The same robot with the foot's mass neglected or kept."""
        links = (replace(self.links[0], massless=massless),) + self.links[1:]
        return replace(self, links=links)

    def with_joint_limits(
        self,
        torque: tuple[float | None, ...],
        lower: tuple[float | None, ...],
        upper: tuple[float | None, ...],
    ) -> Robot:
        """The same robot with per-joint torque limits [N m] and angle ranges [rad] replaced."""
        joints = tuple(
            replace(j, torque_limit=t, lower=lo, upper=hi)
            for j, t, lo, hi in zip(self.joints, torque, lower, upper, strict=True)
        )
        return replace(self, joints=joints)


def validate_robot(robot: Robot) -> None:
    """Check a robot before any model is built (Pinocchio does not)."""
    src = robot.source
    if len(robot.links) > MAX_LINKS:
        raise InputError(
            src, "links", len(robot.links), f"at most {MAX_LINKS} links (the foot and {MAX_LINKS - 1} more)"
        )
    if len(robot.links) < 2:
        raise InputError(src, "links", len(robot.links), "at least 2 links (the foot and one more)")
    if len(robot.joints) != len(robot.links) - 1:
        raise InputError(
            src, "joints", len(robot.joints), f"exactly one joint per link after the foot ({len(robot.links) - 1})"
        )
    names: set[str] = set()
    for key, name in [(f"links[{i}].name", x.name) for i, x in enumerate(robot.links)] + [
        (f"joints[{i}].name", x.name) for i, x in enumerate(robot.joints)
    ]:
        if not NAME_PATTERN.match(name):
            raise InputError(src, key, name, f"a name of {NAME_RULE}")
        if name in RESERVED_NAMES:
            raise InputError(src, key, name, f"a name other than {', '.join(RESERVED_NAMES)} (used by the models)")
    for i, link in enumerate(robot.links):
        key = f"links[{i}]"
        if link.name in names:
            raise InputError(src, f"{key}.name", link.name, "a name not used by another link or joint")
        names.add(link.name)
        cfg.number(src, f"{key}.length", link.length, low=0.0, high=BOUNDS["length"])
        cfg.number(src, f"{key}.com", link.com, low=-BOUNDS["com"], high=BOUNDS["com"])
        cfg.number(src, f"{key}.com[1]", link.com_normal, low=-BOUNDS["com"], high=BOUNDS["com"])
        if i > 0 and link.massless:
            raise InputError(src, f"{key}.massless", True, "false: only the foot (link 0) may be massless")
        hint = "" if i > 0 else " (or massless = true on the foot to neglect it)"
        for name, value, unit in (("mass", link.mass, "kg"), ("inertia", link.inertia, "kg m^2")):
            low, high = MINIMA[name], BOUNDS[name]
            if link.massless:
                if not (value == 0.0 or low <= value <= high):
                    raise InputError(src, f"{key}.{name}", value, f"0, or a number in [{low:g}, {high:g}] [{unit}]")
            elif not (math.isfinite(value) and low <= value <= high):
                raise InputError(
                    src, f"{key}.{name}", value, f"a number in [{low:g}, {high:g}] [{unit}] on a moving link{hint}"
                )
    for i, joint in enumerate(robot.joints):
        key = f"joints[{i}]"
        if joint.name in names:
            raise InputError(src, f"{key}.name", joint.name, "a name not used by another link or joint")
        names.add(joint.name)
        if joint.lower is not None and joint.upper is not None and not joint.lower < joint.upper:
            raise InputError(
                src,
                f"{key}.upper_deg",
                math.degrees(joint.upper),
                f"greater than lower_deg ({math.degrees(joint.lower):g})",
            )
        if joint.torque_limit is not None:
            cfg.number(src, f"{key}.torque_limit", joint.torque_limit, low=0.0, low_open=True)
        if joint.sign not in (1, -1) or isinstance(joint.sign, bool):
            raise InputError(src, f"{key}.sign", joint.sign, "1 or -1")
        cfg.number(src, f"{key}.offset_deg", math.degrees(joint.offset))
    if robot.foot_flat_phi is not None:
        cfg.number(src, "foot_flat_phi_deg", math.degrees(robot.foot_flat_phi))


def _parse_link(src: str, i: int, table: Any) -> Link:
    key = f"links[{i}]"
    cfg.check_keys(src, table, key, LINK_KEYS, {"name", "mass", "length", "com", "inertia"})
    com = table["com"]
    if isinstance(com, list):
        if len(com) != 2:
            raise InputError(src, f"{key}.com", com, "a number [m] or a list of 2 numbers [along, normal] [m]")
        along, normal = (cfg.number(src, f"{key}.com[{k}]", x) for k, x in enumerate(com))
    else:
        along, normal = cfg.number(src, f"{key}.com", com), 0.0
    return Link(
        name=cfg.text(src, f"{key}.name", table["name"]),
        mass=cfg.number(src, f"{key}.mass", table["mass"]),
        length=cfg.number(src, f"{key}.length", table["length"], low=0.0),
        com=along,
        com_normal=normal,
        inertia=cfg.number(src, f"{key}.inertia", table["inertia"]),
        massless=cfg.boolean(src, f"{key}.massless", table.get("massless", False)),
    )


def _parse_joint(src: str, i: int, table: Any) -> Joint:
    key = f"joints[{i}]"
    cfg.check_keys(src, table, key, JOINT_KEYS, {"name"})

    def angle(k: str) -> float | None:
        return math.radians(cfg.number(src, f"{key}.{k}", table[k])) if k in table else None

    limit = table.get("torque_limit")
    sign = table.get("sign", 1)
    if isinstance(sign, bool) or sign not in (1, -1):
        raise InputError(src, f"{key}.sign", sign, "1 or -1 (theta = sign * q_source + offset)")
    urdf_joint = table.get("urdf_joint")
    return Joint(
        name=cfg.text(src, f"{key}.name", table["name"]),
        lower=angle("lower_deg"),
        upper=angle("upper_deg"),
        torque_limit=None if limit is None else cfg.number(src, f"{key}.torque_limit", limit, low=0.0, low_open=True),
        sign=int(sign),
        offset=math.radians(cfg.number(src, f"{key}.offset_deg", table.get("offset_deg", 0.0))),
        urdf_joint=None if urdf_joint is None else cfg.text(src, f"{key}.urdf_joint", urdf_joint),
    )


def robot_from_dict(data: Any, source: str) -> Robot:
    """Build and validate a :class:`Robot` from parsed TOML."""
    cfg.check_keys(source, data, "", ROBOT_KEYS, {"name", "links", "joints"})
    for key in ("links", "joints"):
        if not isinstance(data[key], list):
            raise InputError(source, key, data[key], f"an array of tables ([[{key}]])")
        if len(data[key]) > MAX_LINKS:
            raise InputError(source, key, len(data[key]), f"at most {MAX_LINKS} {key} (a planar chain)")
    flat = data.get("foot_flat_phi_deg")
    return Robot(
        name=cfg.text(source, "name", data["name"]),
        description=cfg.string(source, "description", data.get("description", "")),
        links=tuple(_parse_link(source, i, t) for i, t in enumerate(data["links"])),
        joints=tuple(_parse_joint(source, i, t) for i, t in enumerate(data["joints"])),
        source=source,
        foot_flat_phi=None if flat is None else math.radians(cfg.number(source, "foot_flat_phi_deg", flat)),
        origin=cfg.string(source, "source", data.get("source", "")),
    )


def builtin_robots() -> list[str]:
    """Names of the robots shipped with the package."""
    return sorted(
        p.name.removesuffix(".toml")
        for p in resources.files("uneven.model.robots").iterdir()
        if p.name.endswith(".toml")
    )


def load_robot(name_or_path: str | Path) -> Robot:
    """Load a built-in robot by name, or a robot file by path.

    A :class:`Robot` is immutable, so each file is read and validated once per
    process while it is unchanged (same modification time and size): a sweep
    loads the same robot for every point.
    """
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        try:
            st = path.stat()
        except OSError:  # unreadable or missing: read_toml says why
            return robot_from_dict(cfg.read_toml(path, "robot"), str(path))
        return _robot_file(str(path), st.st_mtime_ns, st.st_size)
    return _builtin_robot(str(name_or_path))


@functools.lru_cache(maxsize=32)
def _robot_file(path: str, mtime_ns: int, size: int) -> Robot:
    return robot_from_dict(cfg.read_toml(Path(path), "robot"), path)


@functools.lru_cache(maxsize=32)
def _builtin_robot(name: str) -> Robot:
    if name not in builtin_robots():
        raise UnknownNameError("robot", name, builtin_robots())
    res = resources.files("uneven.model.robots") / f"{name}.toml"
    with resources.as_file(res) as p:
        return robot_from_dict(cfg.read_toml(p, "robot"), f"robot:{name}")
