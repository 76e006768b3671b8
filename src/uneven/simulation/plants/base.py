"""The plant interface: what the simulator integrates the controller against."""

from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np

from uneven.core.timeline import EventRecord
from uneven.supports.base import Mode


class PlantState(NamedTuple):
    """Plant state in ``uneven``'s coordinates.

    Attributes:
        q: configuration ``[x_f, phi, theta]`` [m, rad].
        v: velocity [m/s, rad/s].
        mode: current contact mode.
    """

    q: np.ndarray
    v: np.ndarray
    mode: Mode


class Plant(Protocol):
    """Advances the robot over one control period with the joint torque held."""

    name: str

    def advance(
        self, state: PlantState, tau: np.ndarray, t0: float, duration: float
    ) -> tuple[PlantState, list[EventRecord]]:
        """State at ``t0 + duration`` [s] under joint torques ``tau`` [N m], and the events on the way."""
        ...
