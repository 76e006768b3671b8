r"""``toes``: the jointed toe in 3D — each foot on its toe line with the heel raised; the heels drop and strike.

The ground is fixed (no stage joints; its top frame is the world, ``z = 0``).
Each foot starts on its toe line (the front edge of its sole, frame
``left_toe`` / ``right_toe`` at the line's middle) with the heel raised by
its own angle ``heel_deg`` (a rotation about the toe line: ``+y`` of the
sole). On its toe a foot is held by 5 rows (the toe line's three translations
and the two rotations other than about the line): it turns freely about the
line. Its event ``heel_strike_<side>``: the guard is the height of the heel
line's middle above the ground [m], direction -1 (falling through 0). The
reset map, at the located time: the configuration is projected onto the new
constraint set (that foot flat: 6 rows; the other as it was), then a
perfectly inelastic impact (:meth:`~uneven.model.spatial.contact.SceneDynamics.impact`)
gives the velocity after it and the impulse of every row; the run continues
in the mode with that foot flat. One foot may land before the other: the
modes are ``toe-toe``, ``flat-toe``, ``toe-flat`` and ``flat-flat``
(left first).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uneven.core.fields import POSITIVE, Field
from uneven.core.lazy import lazy_module
from uneven.core.list_fields import ListField
from uneven.model.spatial.constraints import FLAT_ROWS, ROW_NAMES, TOE_ROWS, ConstraintSet, SoleOnSupport
from uneven.model.spatial.posture import FrameTarget
from uneven.model.spatial.scene import Scene, Stage
from uneven.supports.base import Event, Reset, SupportType
from uneven.supports.spatial.base import SpatialMode, feet_layout

pin = lazy_module("pinocchio")  # imported on first use

SIDES = ("left", "right")


@dataclass(frozen=True)
class Toes:
    """Both feet on their toe lines on a level ground.

    Attributes:
        heel: initial heel angle of the left and right foot [rad] (0: flat).
        feet: the feet's midpoint on the ground [m].
        mu: friction coefficient [-].
    """

    heel: tuple[float, float] = (math.radians(10.0), math.radians(10.0))
    feet: tuple[float, float] = (0.0, 0.0)
    mu: float = 1.0
    name: str = "toes"

    def stage(self) -> Stage:
        """The fixed ground: no joints; its top frame is the world."""
        return Stage("ground", (), pin.SE3.Identity(), None, pin.SE3.Identity())

    def initial_stage(self) -> tuple[np.ndarray, np.ndarray]:
        """No stage coordinates."""
        return np.zeros(0), np.zeros(0)

    def stage_force(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """No stage coordinates."""
        return np.zeros(0)

    def _toe_frame(self, scene: Scene, side: str) -> int:
        return scene.model.getFrameId(f"{side}_toe")

    def foot_targets(self, scene: Scene, q: np.ndarray, reference: np.ndarray) -> list[FrameTarget]:
        """Each sole turned about its toe line by its heel angle, the toe line on the ground."""
        out = []
        model = scene.model
        for side, frame, M, heel in zip(
            SIDES, scene.sole_frames, feet_layout(scene, reference, self.feet), self.heel, strict=True
        ):
            toe_in_sole = model.frames[frame].placement.inverse() * model.frames[self._toe_frame(scene, side)].placement
            toe = M * toe_in_sole * pin.SE3(pin.rpy.rpyToMatrix(0.0, heel, 0.0), np.zeros(3))
            out.append(FrameTarget(f"{side} sole", frame, toe * toe_in_sole.inverse()))
        return out

    def com_default(self, scene: Scene, q: np.ndarray, targets: list[FrameTarget]) -> tuple[float, float]:
        """The CoM over the middle of the two toe lines [m] (both heels down: over the feet's midpoint)."""
        if not any(self.heel):
            return self.feet
        model = scene.model
        pts = []
        for side, t in zip(SIDES, targets, strict=True):
            toe_in_sole = (
                model.frames[t.frame].placement.inverse() * model.frames[self._toe_frame(scene, side)].placement
            )
            pts.append((t.placement * toe_in_sole).translation)
        mid = 0.5 * (pts[0] + pts[1])
        return float(mid[0]), float(mid[1])

    def initial_mode(self, scene: Scene, q0: np.ndarray, dynamics: object) -> SpatialMode:
        """``toe-toe`` (or ``flat`` for a foot whose heel angle is 0)."""
        data = scene.model.createData()
        pin.framesForwardKinematics(scene.model, data, q0)
        placements = {}
        for side, sole in zip(SIDES, scene.sole_frames, strict=True):
            toe = self._toe_frame(scene, side)
            flat = data.oMf[toe] * pin.SE3(pin.rpy.rpyToMatrix(0.0, -self.heel[SIDES.index(side)], 0.0), np.zeros(3))
            sole_in_toe = data.oMf[toe].inverse() * data.oMf[sole]
            placements[side] = (data.oMf[toe].copy(), flat * sole_in_toe)
        state = tuple("flat" if h == 0.0 else "toe" for h in self.heel)
        return self._mode(scene, dynamics, placements, state)

    def _mode(self, scene: Scene, dynamics, placements: dict, state: tuple[str, str]) -> SpatialMode:
        parts = []
        for side, sole, how in zip(SIDES, scene.sole_frames, state, strict=True):
            toe_target, sole_target = placements[side]
            if how == "toe":
                parts.append(SoleOnSupport(side, self._toe_frame(scene, side), 0, toe_target, TOE_ROWS))
            else:
                parts.append(SoleOnSupport(side, sole, 0, sole_target, FLAT_ROWS))
        events = tuple(
            self._strike(scene, dynamics, placements, state, i) for i, how in enumerate(state) if how == "toe"
        )
        return SpatialMode("-".join(state), ConstraintSet(tuple(parts)), events, state)

    def _strike(self, scene: Scene, dynamics, placements: dict, state: tuple[str, str], i: int) -> Event:
        side = SIDES[i]
        heel = scene.model.getFrameId(f"{side}_heel")
        model, data = scene.model, scene.model.createData()

        def height(q: np.ndarray, v: np.ndarray) -> float:
            pin.framesForwardKinematics(model, data, q)
            return float(data.oMf[heel].translation[2])

        def reset(q: np.ndarray, v: np.ndarray) -> Reset:
            after = tuple("flat" if k == i else s for k, s in enumerate(state))
            mode = self._mode(scene, dynamics, placements, after)
            projected = dynamics.project(q, v, mode.constraints, 0.0)
            result = dynamics.impact(projected.q, v, mode.constraints)
            slices = mode.constraints.slices()
            impulse = {}
            for c in mode.constraints.constraints:
                rows = result.impulse[slices[c.name]]
                impulse[c.name] = {ROW_NAMES[r]: float(x) for r, x in zip(c.selection, rows, strict=True)}
            info = {"foot": side, "impulse": impulse, "impulse_unit": "N s, N m s (sole or toe frame)"}
            return Reset(projected.q, result.v_plus, mode, info)

        return Event(name=f"heel_strike_{side}", function=height, direction=-1, reset=reset)


#: keys of ``[support]`` with ``type = "toes"``
KEYS = {
    "heel_deg": ListField(
        "initial heel angle of the left and right foot about its toe line [deg] (0: flat)", default=[10.0, 10.0]
    ),
    "feet": ListField("the feet's midpoint on the ground [m]", default=[0.0, 0.0]),
    "mu": Field("Coulomb friction coefficient of the soles on the ground [-]", default=1.0, **POSITIVE),
}


def make(resolved: dict) -> Toes:
    """The toes support of a resolved ``[support]`` table."""
    return Toes(
        heel=tuple(math.radians(x) for x in resolved["heel_deg"]), feet=tuple(resolved["feet"]), mu=resolved["mu"]
    )


#: the registry entry (:mod:`uneven.supports.registry`)
TYPE = SupportType(
    name="toes",
    summary="a whole robot on its toe lines, heels raised; heel strikes lock each foot flat (spatial)",
    keys=KEYS,
    make=make,
    model="spatial",
)
