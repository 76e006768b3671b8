r"""``deck``: both feet flat on a floor whose pose is prescribed — the planar ``support-motion`` in 3D.

The deck is a stage of four joints at the world origin: ``deck_x``,
``deck_y`` (translations along the world's ``x``, ``y`` [m]), ``deck_roll``
(about ``x``) and ``deck_pitch`` (about the rolled ``y``) [rad], carrying the
deck body (its mass and inertia only matter for the reaction, not for the
robot: the deck's motion is imposed). Its top surface is the plane through
the joints' origin. Each coordinate follows its profile ``s(t)`` from
``t = 0`` (:class:`Motion`: ``sine`` :math:`A[\sin(2\pi f t + \varphi) - \sin\varphi]`,
``ramp`` :math:`r t`, or ``csv``: a clamped cubic spline through ``t, value``
rows, constant outside them), as a rheonomic constraint
(:class:`~uneven.model.spatial.constraints.Prescribed`); the run starts with
the robot moving with the deck. Both soles are welded flat to the top: one
mode, ``deck``, no events.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uneven.core.fields import POSITIVE, Field
from uneven.core.lazy import lazy_module
from uneven.core.list_fields import ListField, TableField
from uneven.model.spatial.constraints import ConstraintSet, Prescribed, SoleOnSupport
from uneven.model.spatial.posture import FrameTarget
from uneven.model.spatial.scene import Scene, Stage, StageJoint
from uneven.supports.base import SupportType
from uneven.supports.spatial.base import SpatialMode, feet_layout, top_placement

pin = lazy_module("pinocchio")  # imported on first use

COORDINATES = ("x", "y", "roll", "pitch")


@dataclass(frozen=True, eq=False)
class Motion:
    """One coordinate's prescribed displacement ``s(t)`` [m or rad] from ``t = 0``.

    Attributes:
        shape: ``rest``, ``sine``, ``ramp`` or ``csv``.
        amplitude: sine amplitude [m or rad].
        frequency: sine frequency [Hz].
        phase: sine phase [rad].
        rate: ramp rate [m/s or rad/s].
        spline: csv spline (times [s], values [m or rad]).
    """

    shape: str = "rest"
    amplitude: float = 0.0
    frequency: float = 0.0
    phase: float = 0.0
    rate: float = 0.0
    spline: Any = field(default=None)  # scipy.interpolate.CubicSpline

    def __call__(self, t: float) -> tuple[float, float, float]:
        """``(s, s', s'')`` at ``t`` [s]."""
        if self.shape == "sine":
            w = 2.0 * math.pi * self.frequency
            arg = w * t + self.phase
            a = self.amplitude
            return a * (math.sin(arg) - math.sin(self.phase)), a * w * math.cos(arg), -a * w * w * math.sin(arg)
        if self.shape == "ramp":
            return self.rate * t, self.rate, 0.0
        if self.shape == "csv":
            sp = self.spline
            tc = min(max(t, sp.x[0]), sp.x[-1])
            inside = sp.x[0] <= t <= sp.x[-1]
            return float(sp(tc)), float(sp(tc, 1)) if inside else 0.0, float(sp(tc, 2)) if inside else 0.0
        return 0.0, 0.0, 0.0


@dataclass(frozen=True, eq=False)
class Deck:
    """A floor on a prescribed trajectory.

    Attributes:
        motions: per coordinate (``x``, ``y``, ``roll``, ``pitch``) its motion.
        mass: the deck's mass [kg] (its inertia: a uniform 1 m x 1 m x 0.02 m plate).
        feet: the feet's midpoint on the deck [m].
        mu: friction coefficient [-].
    """

    motions: dict[str, Motion] = field(default_factory=dict)
    mass: float = 10.0
    feet: tuple[float, float] = (0.0, 0.0)
    mu: float = 1.0
    name: str = "deck"

    def stage(self) -> Stage:
        """Four joints at the origin and the deck plate."""
        joints = (
            StageJoint("deck_x", "prismatic", (1.0, 0.0, 0.0)),
            StageJoint("deck_y", "prismatic", (0.0, 1.0, 0.0)),
            StageJoint("deck_roll", "revolute", (1.0, 0.0, 0.0)),
            StageJoint("deck_pitch", "revolute", (0.0, 1.0, 0.0)),
        )
        a, b, c = 1.0, 1.0, 0.02
        inertia = pin.Inertia(
            self.mass,
            np.array([0.0, 0.0, -0.5 * c]),
            np.diag(self.mass / 12.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])),
        )
        return Stage(self.name, joints, pin.SE3.Identity(), inertia, pin.SE3.Identity())

    def motion(self, coordinate: str) -> Motion:
        """The motion of one coordinate (at rest if not given)."""
        return self.motions.get(coordinate, Motion())

    def initial_stage(self) -> tuple[np.ndarray, np.ndarray]:
        """``s(0)`` and ``s'(0)`` of each coordinate."""
        at = [self.motion(c)(0.0) for c in COORDINATES]
        return np.array([x[0] for x in at]), np.array([x[1] for x in at])

    def stage_force(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """None: the deck is driven by its constraints."""
        return np.zeros(4)

    def foot_targets(self, scene: Scene, q: np.ndarray, reference: np.ndarray) -> list[FrameTarget]:
        """The soles flat on the deck at its pose at ``t = 0``."""
        top = top_placement(scene, q)
        layout = feet_layout(scene, reference, self.feet)
        return [
            FrameTarget(f"{side} sole", frame, top * M)
            for side, frame, M in zip(("left", "right"), scene.sole_frames, layout, strict=True)
        ]

    def com_default(self, scene: Scene, q: np.ndarray, targets: list[FrameTarget]) -> tuple[float, float]:
        """Over the feet's midpoint [m]."""
        return self.feet

    def initial_mode(self, scene: Scene, q0: np.ndarray, dynamics: object = None) -> SpatialMode:
        """``deck``: both soles welded to the deck, the deck on its trajectory."""
        data = scene.model.createData()
        pin.framesForwardKinematics(scene.model, data, q0)
        top = data.oMf[scene.top_frame]
        parts: list = [
            SoleOnSupport(side, frame, scene.top_frame, top.inverse() * data.oMf[frame])
            for side, frame in zip(("left", "right"), scene.sole_frames, strict=True)
        ]
        parts += [Prescribed(f"deck_{c}", i, 0.0, self.motion(c)) for i, c in enumerate(COORDINATES)]
        return SpatialMode("deck", ConstraintSet(tuple(parts)))


MOTION_DOC = (
    "motion of the deck's {what}: a table {{ shape = 'sine' | 'ramp' | 'csv', amplitude [{unit}], "
    "frequency [Hz], phase_deg [deg], rate [{unit}/s], file (csv: header t,value; t [s], value [{unit}]) }} "
    "from t = 0 (default: at rest)"
)

#: keys of ``[support]`` with ``type = "deck"``
KEYS = {
    "x": TableField(MOTION_DOC.format(what="x translation", unit="m"), default=None),
    "y": TableField(MOTION_DOC.format(what="y translation", unit="m"), default=None),
    "roll_deg": TableField(MOTION_DOC.format(what="roll (about x)", unit="deg"), default=None),
    "pitch_deg": TableField(MOTION_DOC.format(what="pitch (about the rolled y)", unit="deg"), default=None),
    "mass": Field("deck mass [kg] (only its reaction depends on it)", default=10.0, **POSITIVE),
    "feet": ListField("the feet's midpoint on the deck [m]", default=[0.0, 0.0]),
    "mu": Field("Coulomb friction coefficient of the soles on the deck [-]", default=1.0, **POSITIVE),
}
#: deck key -> (coordinate, unit factor to SI)
MOTION_KEYS = {
    "x": ("x", 1.0),
    "y": ("y", 1.0),
    "roll_deg": ("roll", math.pi / 180.0),
    "pitch_deg": ("pitch", math.pi / 180.0),
}


def make(resolved: dict) -> Deck:
    """The deck of a resolved ``[support]`` table (motion tables already resolved)."""
    motions = {}
    for key, (coordinate, unit) in MOTION_KEYS.items():
        m = resolved[key]
        if m is None:
            continue
        spline = None
        if m["shape"] == "csv":
            from scipy.interpolate import CubicSpline

            from uneven.core.files import read_time_table

            times, values = read_time_table(m["file"])  # checked at load (scenarios.spatial): cached here
            spline = CubicSpline(times, values * unit, bc_type="clamped")
        motions[coordinate] = Motion(
            m["shape"],
            amplitude=(m.get("amplitude") or 0.0) * unit,
            frequency=m.get("frequency") or 0.0,
            phase=math.radians(m.get("phase_deg") or 0.0),
            rate=(m.get("rate") or 0.0) * unit,
            spline=spline,
        )
    return Deck(motions, mass=resolved["mass"], feet=tuple(resolved["feet"]), mu=resolved["mu"])


#: the registry entry (:mod:`uneven.supports.registry`)
TYPE = SupportType(
    name="deck",
    summary="a whole robot flat on a floor with a prescribed pose: x, y, roll, pitch (spatial)",
    keys=KEYS,
    make=make,
    model="spatial",
)
