r"""``board``: the paper's rotating surface in 3D — a rigid board on a passive hinge, ball or rolling bottom.

The board frame (the stage frame) sits on the board's axis with its ``y``
axis along the hinge axis, its ``x`` axis horizontal across it and ``z`` up;
it is the world turned by ``axis_deg`` about ``z``: ``axis_deg = 0`` puts the
axis along the world ``y`` (the robot, facing ``+x``, pitches forward and
back, as in the paper), ``90`` along ``x`` (it rolls sideways). The top
surface is ``height`` [m] above the axis (negative: below it), the board's CoM
``com_height`` above it. Kinds:

- ``hinge``: one revolute joint ``board_tilt`` about the axis, at the world origin.
- ``ball``: two revolute joints, ``board_tilt_x`` about the board's ``x`` then
  ``board_tilt_y`` about its (turned) ``y``: two tilts, the yaw held (a Cardan joint).
- ``rolling``: a semi-cylinder of radius ``radius`` whose curved bottom rolls
  without slipping on the floor ``z = 0``: a slide ``board_roll`` along the
  board's ``x`` and a revolute ``board_tilt`` about its axis, which stays at
  height ``radius``, with the rolling constraint
  :math:`s = R\,\theta` (:class:`~uneven.model.spatial.constraints.LinearRows`).

The tilt coordinates are passive, with an optional spring and damper
``-k theta - c dtheta`` [N m]. Both soles are welded flat to the top surface
(6 rows each): one mode, ``board``, no events.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uneven.core.fields import NONNEG, POSITIVE, Field
from uneven.core.lazy import lazy_module
from uneven.core.list_fields import ListField, NumberOrListField
from uneven.model.spatial.constraints import ConstraintSet, LinearRows, SoleOnSupport
from uneven.model.spatial.posture import FrameTarget
from uneven.model.spatial.scene import Scene, Stage, StageJoint
from uneven.supports.base import SupportType
from uneven.supports.spatial.base import SpatialMode, feet_layout, top_placement

pin = lazy_module("pinocchio")  # imported on first use

KINDS = ("hinge", "ball", "rolling")


def segment_centroid(radius: float, height: float) -> float:
    """Distance [m] from the axis down to the centroid of a circular segment of the given height."""
    alpha = math.acos((radius - height) / radius)
    return 4.0 * radius * math.sin(alpha) ** 3 / (3.0 * (2.0 * alpha - math.sin(2.0 * alpha)))


@dataclass(frozen=True)
class Board:
    """A board on a passive axis.

    Attributes:
        kind: ``hinge``, ``ball`` or ``rolling``.
        axis_deg: direction of the axis: the world ``y`` turned about ``z`` by this [deg].
        mass: board mass [kg] (0: massless).
        inertia: principal inertia about its CoM along the board's ``x, y, z`` [kg m^2]
            (None: a uniform box of ``length x width x thickness``).
        length: along the board's ``x`` (across the axis) [m].
        width: along the axis [m].
        thickness: [m].
        height: the top surface above the axis [m] (rolling: the axis is ``radius`` above the floor).
        com_height: the board's CoM above the axis [m] (None: ``height - thickness / 2``;
            rolling: the centroid of the circular segment under the top).
        radius: rolling: radius of the curved bottom [m].
        stiffness: hinge spring on each tilt [N m/rad].
        damping: hinge damper on each tilt [N m s/rad].
        tilt: initial tilt(s) [rad] (ball: about ``x`` then ``y``).
        tilt_rate: initial tilt rate(s) [rad/s].
        feet: the feet's midpoint on the top surface, in the board frame [m].
        mu: friction coefficient of the soles on the board [-].
    """

    kind: str = "hinge"
    axis_deg: float = 0.0
    mass: float = 2.0
    inertia: tuple[float, float, float] | None = None
    length: float = 0.6
    width: float = 0.5
    thickness: float = 0.02
    height: float = 0.02
    com_height: float | None = None
    radius: float = 0.0
    stiffness: float = 0.0
    damping: float = 0.0
    tilt: tuple[float, ...] = (0.0,)
    tilt_rate: tuple[float, ...] = (0.0,)
    feet: tuple[float, float] = (0.0, 0.0)
    mu: float = 1.0
    name: str = "board"

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"board kind {self.kind!r}: one of {KINDS}")
        n = 2 if self.kind == "ball" else 1
        for name in ("tilt", "tilt_rate"):
            if getattr(self, name) == (0.0,) and n == 2:
                object.__setattr__(self, name, (0.0, 0.0))  # the default, for both tilts
        if len(self.tilt) != n or len(self.tilt_rate) != n:
            raise ValueError(f"a {self.kind} board has {n} tilt(s) and tilt rate(s)")
        if self.kind == "rolling" and not self.radius > 0.0:
            raise ValueError("a rolling board needs radius > 0 [m]")

    @property
    def n_tilts(self) -> int:
        """Number of tilt coordinates."""
        return 2 if self.kind == "ball" else 1

    @property
    def tilt_indices(self) -> tuple[int, ...]:
        """Entries of ``q`` and ``v`` of the tilts (the rolling slide comes first)."""
        return (1,) if self.kind == "rolling" else tuple(range(self.n_tilts))

    def _com_height(self) -> float:
        if self.com_height is not None:
            return self.com_height
        if self.kind == "rolling":
            return -segment_centroid(self.radius, self.radius + self.height)
        return self.height - 0.5 * self.thickness

    def _inertia(self) -> pin.Inertia | None:
        if self.mass == 0.0:
            return None
        if self.inertia is None:
            a, b, c = self.length, self.width, self.thickness
            diag = self.mass / 12.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
        else:
            diag = np.array(self.inertia, dtype=float)
        return pin.Inertia(self.mass, np.array([0.0, 0.0, self._com_height()]), np.diag(diag))

    def stage(self) -> Stage:
        """The board's joints at its axis and its body."""
        turn = pin.rpy.rpyToMatrix(0.0, 0.0, math.radians(self.axis_deg))
        if self.kind == "hinge":
            joints = (StageJoint("board_tilt", "revolute", (0.0, 1.0, 0.0)),)
            origin = np.zeros(3)
        elif self.kind == "ball":
            joints = (
                StageJoint("board_tilt_x", "revolute", (1.0, 0.0, 0.0)),
                StageJoint("board_tilt_y", "revolute", (0.0, 1.0, 0.0)),
            )
            origin = np.zeros(3)
        else:
            joints = (
                StageJoint("board_roll", "prismatic", (1.0, 0.0, 0.0)),
                StageJoint("board_tilt", "revolute", (0.0, 1.0, 0.0)),
            )
            origin = np.array([0.0, 0.0, self.radius])
        top = pin.SE3(np.eye(3), np.array([0.0, 0.0, self.height]))
        return Stage(self.name, joints, pin.SE3(turn, origin), self._inertia(), top)

    def initial_stage(self) -> tuple[np.ndarray, np.ndarray]:
        """Tilt(s) and rate(s); the rolling slide at ``R theta``."""
        if self.kind == "rolling":
            R = self.radius
            return np.array([R * self.tilt[0], self.tilt[0]]), np.array([R * self.tilt_rate[0], self.tilt_rate[0]])
        return np.array(self.tilt, dtype=float), np.array(self.tilt_rate, dtype=float)

    def sole_targets(self, scene: Scene, reference: np.ndarray) -> list[pin.SE3]:
        """Each sole's placement in the top frame (the robot facing the world's way, whatever ``axis_deg``)."""
        return feet_layout(scene, reference, self.feet, math.radians(self.axis_deg))

    def foot_targets(self, scene: Scene, q: np.ndarray, reference: np.ndarray) -> list[FrameTarget]:
        """The soles on the (tilted) top surface."""
        top = top_placement(scene, q)
        return [
            FrameTarget(f"{side} sole", frame, top * M)
            for side, frame, M in zip(
                ("left", "right"), scene.sole_frames, self.sole_targets(scene, reference), strict=True
            )
        ]

    def com_default(self, scene: Scene, q: np.ndarray, targets: list[FrameTarget]) -> tuple[float, float]:
        """The CoM over the feet's midpoint, in the top frame [m]."""
        return self.feet

    def constraints(self, scene: Scene, q0: np.ndarray) -> ConstraintSet:
        """Both soles welded to the top at their placement in ``q0``; the rolling rows."""
        data = scene.model.createData()
        pin.framesForwardKinematics(scene.model, data, q0)
        top = data.oMf[scene.top_frame]
        parts = [
            SoleOnSupport(side, frame, scene.top_frame, top.inverse() * data.oMf[frame])
            for side, frame in zip(("left", "right"), scene.sole_frames, strict=True)
        ]
        if self.kind == "rolling":
            parts.append(LinearRows("rolling", np.array([[1.0, -self.radius]]), np.zeros(2)))
        return ConstraintSet(tuple(parts))

    def initial_mode(self, scene: Scene, q0: np.ndarray, dynamics: object = None) -> SpatialMode:
        """The only mode, ``board``: both feet flat on the board."""
        return SpatialMode("board", self.constraints(scene, q0))

    def stage_force(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``-k theta - c dtheta`` on each tilt [N m]."""
        out = np.zeros(len(self.initial_stage()[0]))
        for i in self.tilt_indices:
            out[i] = -self.stiffness * q[i] - self.damping * v[i]
        return out


#: keys of ``[support]`` with ``type = "board"`` (:func:`uneven.scenarios.spatial.parse_spatial` reads them)
KEYS = {
    "kind": Field(
        "passive mechanism: hinge, ball (two tilts, yaw held) or rolling (semi-cylinder)",
        "choice",
        default="hinge",
        options=KINDS,
    ),
    "axis_deg": Field("axis direction: world y turned about z by this [deg] (0: pitch, 90: roll)", default=0.0),
    "mass": Field("board mass [kg] (0: massless)", default=2.0, **NONNEG),
    "inertia": ListField(
        "principal inertia about the board's CoM along its x, y, z [kg m^2] "
        "(default: a uniform box length x width x thickness)",
        default=None,
        count=3,
        low=0.0,
        low_open=True,
    ),
    "length": Field("board length across the axis [m]", default=0.6, **POSITIVE),
    "width": Field("board width along the axis [m]", default=0.5, **POSITIVE),
    "thickness": Field("board thickness [m]", default=0.02, **POSITIVE),
    "height": Field(
        "top surface above the axis [m] (rolling: above the cylinder's axis, negative below it)", default=0.02
    ),
    "com_height": Field(
        "board CoM above the axis [m] (default: height - thickness/2; rolling: the centroid "
        "of the circular segment under the top)",
        default=None,
    ),
    "radius": Field(
        "rolling: radius of the curved bottom [m] (the axis is this high above the floor)", default=None, **POSITIVE
    ),
    "stiffness": Field("spring on each tilt [N m/rad]", default=0.0, **NONNEG),
    "damping": Field("damper on each tilt [N m s/rad]", default=0.0, **NONNEG),
    "tilt_deg": NumberOrListField("initial tilt [deg] (ball: [about x, about y])", default=0.0),
    "tilt_rate_deg_s": NumberOrListField("initial tilt rate [deg/s] (ball: two)", default=0.0),
    "feet": ListField("the feet's midpoint on the top, in the board frame [m]", default=[0.0, 0.0]),
    "mu": Field("Coulomb friction coefficient of the soles on the board [-]", default=1.0, **POSITIVE),
}


def make(resolved: dict) -> Board:
    """The board of a resolved ``[support]`` table."""
    import math as _m

    def tilts(key: str) -> tuple[float, ...]:
        value = resolved[key]
        return tuple(_m.radians(x) for x in (value if isinstance(value, list) else [value]))

    return Board(
        kind=resolved["kind"],
        axis_deg=resolved["axis_deg"],
        mass=resolved["mass"],
        inertia=None if resolved["inertia"] is None else tuple(resolved["inertia"]),
        length=resolved["length"],
        width=resolved["width"],
        thickness=resolved["thickness"],
        height=resolved["height"],
        com_height=resolved["com_height"],
        radius=resolved["radius"] or 0.0,
        stiffness=resolved["stiffness"],
        damping=resolved["damping"],
        tilt=tilts("tilt_deg"),
        tilt_rate=tilts("tilt_rate_deg_s"),
        feet=tuple(resolved["feet"]),
        mu=resolved["mu"],
    )


#: the registry entry (:mod:`uneven.supports.registry`)
TYPE = SupportType(
    name="board",
    summary="a whole robot on a rigid board on a passive hinge, ball or rolling bottom (spatial)",
    keys=KEYS,
    make=make,
    model="spatial",
)
