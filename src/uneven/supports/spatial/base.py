r"""What a spatial support says to the simulator: its mechanism, its contact modes and their events.

The spatial counterpart of :class:`uneven.supports.base.Support`. A spatial
support

- describes its **stage** (:class:`~uneven.model.spatial.scene.Stage`): the
  joints and body of the board or deck, composed with the robot into one
  Pinocchio model by :func:`~uneven.model.spatial.scene.build_scene`;
- places the **feet**: :meth:`SpatialSupport.foot_targets` gives the
  placement of every constrained foot frame in the world at the start (the
  posture solve puts the soles there);
- gives the **modes**: a :class:`SpatialMode` is a set of holonomic
  constraints (:mod:`uneven.model.spatial.constraints`) and the events that
  end it (:class:`uneven.supports.base.Event`: a guard, a direction, a reset
  returning :class:`uneven.supports.base.Reset` with the next mode);
- adds the stage's **passive forces** (a hinge's spring and damper).

Every sole stands on the support's top frame; :func:`feet_layout` keeps the
feet where the robot's reference posture has them (their ``x, y`` offsets
from their midpoint and their yaw), on the top surface, centred at ``feet_x``,
``feet_y`` [m] in the top frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from uneven.core.lazy import lazy_module
from uneven.model.spatial.constraints import ConstraintSet
from uneven.model.spatial.posture import FrameTarget
from uneven.model.spatial.scene import Scene, Stage
from uneven.supports.base import Event

pin = lazy_module("pinocchio")  # imported on first use


@dataclass(frozen=True, eq=False)
class SpatialMode:
    """A contact mode of a spatial support.

    Attributes:
        name: label written to ``timeseries.csv`` (column ``mode``).
        constraints: the holonomic constraints that hold in it.
        events: the events that can end it.
        feet: per foot, ``flat`` or ``toe`` (how its wrench and CoP are read).
    """

    name: str
    constraints: ConstraintSet
    events: tuple[Event, ...] = field(default=())
    feet: tuple[str, str] = ("flat", "flat")

    @property
    def locked(self) -> tuple[int, ...]:
        """No coordinate is locked: every one is held by constraints (the planar mode's field)."""
        return ()


class SpatialSupport(Protocol):
    """A support for a whole robot."""

    name: str
    #: Coulomb friction coefficient of the soles on it [-]
    mu: float

    def stage(self) -> Stage:
        """The support's mechanism."""
        ...

    def initial_stage(self) -> tuple[np.ndarray, np.ndarray]:
        """The stage's coordinates and velocities at the start [m, rad; m/s, rad/s]."""
        ...

    def foot_targets(self, scene: Scene, q: np.ndarray, reference: np.ndarray) -> list[FrameTarget]:
        """Every foot frame's placement at the start (``q``: stage coordinates set; ``reference``: the posture)."""
        ...

    def com_default(self, scene: Scene, q: np.ndarray, targets: list[FrameTarget]) -> tuple[float, float]:
        """Where the CoM's ``x, y`` goes in the top frame when the scenario does not say [m]."""
        ...

    def initial_mode(self, scene: Scene, q0: np.ndarray, dynamics: object) -> SpatialMode:
        """The mode a run starts in, from the solved initial configuration ``q0``."""
        ...

    def stage_force(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Passive generalized forces on the stage's coordinates [N, N m] (its entries of ``v``)."""
        ...


def feet_layout(
    scene: Scene, reference: np.ndarray, offset: tuple[float, float], top_yaw: float = 0.0
) -> list[pin.SE3]:
    """Each sole's placement in the top frame: the reference posture's ``x, y`` offsets and yaw, flat, at ``offset``.

    The offsets and yaws are the reference posture's in the world; a top frame turned by ``top_yaw`` about
    the world ``z`` (a board whose axis is turned by ``axis_deg``) gets them turned back by it, so that the
    robot faces the same way in the world whatever the support's heading.

    Args:
        scene: the scene.
        reference: a configuration in the reference posture.
        offset: the feet's midpoint in the top frame [m].
        top_yaw: the top frame's yaw in the world at level [rad].
    """
    model = scene.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, reference)
    soles = [data.oMf[f] for f in scene.sole_frames]
    mid = 0.5 * (soles[0].translation + soles[1].translation)
    c, s = np.cos(top_yaw), np.sin(top_yaw)
    out = []
    for M in soles:
        yaw = float(np.arctan2(M.rotation[1, 0], M.rotation[0, 0])) - top_yaw
        p = M.translation - mid
        p_top = np.array([c * p[0] + s * p[1], -s * p[0] + c * p[1]])
        out.append(
            pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, yaw), np.array([p_top[0] + offset[0], p_top[1] + offset[1], 0.0]))
        )
    return out


def top_placement(scene: Scene, q: np.ndarray) -> pin.SE3:
    """The top frame in the world at ``q``."""
    data = scene.model.createData()
    pin.framesForwardKinematics(scene.model, data, q)
    return data.oMf[scene.top_frame].copy()
