"""Named spatial test cases: Talos with arms, grippers and head locked, on each spatial support."""

from __future__ import annotations

import functools
import math

from uneven.model.spatial.presets import TALOS_SOLE
from uneven.model.spatial.robot import SpatialRobot, load_spatial_robot
from uneven.simulation.spatial.setup import SpatialSetup, prepare
from uneven.supports.spatial.board import Board

ARMS = [f"arm_{s}_{i}_joint" for s in ("left", "right") for i in range(1, 8)]
LOCKED = ARMS + ["gripper_left_joint", "gripper_right_joint", "head_1_joint", "head_2_joint"]


@functools.cache
def talos(lock: tuple[str, ...] = tuple(LOCKED)) -> SpatialRobot:
    """Talos from example-robot-data, the given joints locked at half-sitting."""
    soles = {"left_sole_link": TALOS_SOLE, "right_sole_link": TALOS_SOLE}
    return load_spatial_robot(
        "example-robot-data:talos", ("left_sole_link", "right_sole_link"), lock=list(lock), soles=soles
    )


def talos_on_board(**board) -> SpatialSetup:
    """Talos on a board (keys of :class:`~uneven.supports.spatial.board.Board`; tilt in degrees as ``tilt_deg``)."""
    tilt = board.pop("tilt_deg", 0.0)
    rate = board.pop("tilt_rate_deg_s", 0.0)
    return prepare(talos(), Board(tilt=(math.radians(tilt),), tilt_rate=(math.radians(rate),), **board))
