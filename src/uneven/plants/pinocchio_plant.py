"""The default plant: Pinocchio forward dynamics, RK4 with event location."""

from __future__ import annotations

import numpy as np

from uneven.disturbances.push import Push, segments
from uneven.dynamics import NB, PlanarModel
from uneven.integrate import EventRecord, integrate_period
from uneven.plants.base import PlantState
from uneven.supports.base import Mode


class PinocchioPlant:
    """Ideal supports (locked coordinates), Pinocchio dynamics.

    Args:
        model: the robot's model.
        substeps: RK4 steps per control period.
    """

    name = "pinocchio"

    def __init__(self, model: PlanarModel, substeps: int, pushes: tuple[Push, ...] | None = None) -> None:
        self.model = model
        self.substeps = substeps
        self.pushes = pushes or ()

    def advance(
        self, state: PlantState, tau: np.ndarray, t0: float, duration: float
    ) -> tuple[PlantState, list[EventRecord]]:
        """Integrate one period with ``tau`` [N m] held (zero-order hold), pushes as ``J^T f``."""
        generalized = np.concatenate([np.zeros(NB), tau])
        if not self.pushes:

            def accel(q: np.ndarray, v: np.ndarray, mode: Mode) -> np.ndarray:
                return self.model.forward_dynamics(q, v, generalized, mode.locked)

            q, v, mode, events = integrate_period(
                accel, state.q, state.v, state.mode, t0, duration, self.substeps, self.model.coordinate_names
            )
            return PlantState(q, v, mode), events
        q, v, mode, t, events = state.q, state.v, state.mode, t0, []
        for length, steps, acting in segments(t0, duration, self.substeps, self.pushes):

            def pushed(q: np.ndarray, v: np.ndarray, mode: Mode, acting: tuple[Push, ...] = acting) -> np.ndarray:
                f = generalized.copy()
                for p in acting:
                    f += self.model.link_point_jacobian(q, p.link, np.array(p.point)).T @ np.array(p.force)
                return self.model.forward_dynamics(q, v, f, mode.locked)

            q, v, mode, new = integrate_period(pushed, q, v, mode, t, length, steps, self.model.coordinate_names)
            events += new
            t += length
        return PlantState(q, v, mode), events
