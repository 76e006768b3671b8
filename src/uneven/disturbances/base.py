"""What a disturbance type declares, and the measurement the measurement-side types transform."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, NamedTuple, Protocol

import numpy as np

from uneven.core.fields import Field
from uneven.model.robot import Robot
from uneven.supports.base import Mode


class Measurement(NamedTuple):
    """What the controller's sensors report at one sample.

    Attributes:
        q: measured configuration ``[x_f, phi, theta]`` [m, rad].
        v: measured velocity [m/s, rad/s].
        mode: the contact mode as the controller knows it.
        com_error: additive error of the CoM estimate ``[x_g, xdot_g]`` [m, m/s]
            (on top of the CoM the controller's model computes at ``(q, v)``).
    """

    q: np.ndarray
    v: np.ndarray
    mode: Mode
    com_error: np.ndarray


class Stage(Protocol):
    """One transformation of the measurement, applied once per control sample."""

    def reset(self) -> None:
        """Start a new run (sample 0)."""
        ...

    def measure(self, meas: Measurement, k: int) -> Measurement:
        """The measurement after this stage at sample ``k`` (called for k = 0, 1, 2, ... in order)."""
        ...


@dataclass(frozen=True)
class DisturbanceType:
    """One member of the disturbance family, as the registry knows it.

    Attributes:
        name: the ``disturbance[i].type`` string.
        summary: one line for ``uneven keys``.
        keys: its scenario keys (units and defaults in each field's doc).
        identity: whether resolved keys leave the run unchanged (zero noise, zero delay, unit scales).
        resolve: fills computed defaults (per-link lists) given the robot and the control period [s]; may raise
            :class:`~uneven.core.fields.FieldProblem`.
        stage: builds the measurement stage from the resolved keys, the number of joints and the
            control period [s] (measurement-side types), else ``None``.
        controller_robot: the robot the controller's model is built from, given the plant's
            (model-side types), else ``None``.
        push: the :class:`~uneven.disturbances.push.Push` the plants apply (force types), else ``None``.
        files: keys that are file paths (relative to the scenario file; the scenario resolves them and
            checks that the file exists before ``resolve``).
    """

    name: str
    summary: str
    keys: Mapping[str, Field]
    identity: Callable[[dict[str, Any]], bool]
    resolve: Callable[[dict[str, Any], Robot, float], dict[str, Any]] = field(default=lambda d, robot, period: d)
    stage: Callable[[dict[str, Any], int, float], Stage] | None = None
    controller_robot: Callable[[dict[str, Any], Robot], Robot] | None = None
    push: Callable[[dict[str, Any], Robot], Any] | None = None
    files: tuple[str, ...] = ()
