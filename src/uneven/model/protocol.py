r"""What a controller, a plant and an engine may ask of a model, whatever its kind.

Two kinds of model implement :class:`BalanceModel`: the planar chain
(:class:`~uneven.model.planar.PlanarModel`) and the whole robot in 3D
(:mod:`uneven.model.spatial`). The generalised coordinates are split into the
*passive* ones (the support's: a foot on a pivot, a board's tilt; moved only by
reaction) and the actuated joints, so the equation of motion reads

.. math::

    \begin{bmatrix} H_f & H_{fl} \\ H_{fl}^T & H_l \end{bmatrix}
    \begin{bmatrix} \dot\nu_f \\ \ddot\theta \end{bmatrix}
    + c + g = \begin{bmatrix} 0 \\ \tau \end{bmatrix}

and the inertial-coupling controllers work on ``H_fl``, the rows of ``H`` of the
passive coordinates and the columns of the joints. Code that is planar by
nature (a planar kernel, the planar MJCF export) checks :attr:`BalanceModel.kind`
and refuses another kind with one line (:func:`require_kind`).
"""

from __future__ import annotations

from typing import Any, Literal, Protocol, runtime_checkable

import numpy as np

from uneven.core.errors import InputError

#: the kinds of model
KINDS = ("planar", "spatial")


@runtime_checkable
class BalanceModel(Protocol):
    """The model protocol.

    Attributes:
        kind: ``"planar"`` or ``"spatial"``.
        nv: number of generalised velocities.
        coordinate_names: one name per velocity coordinate (``timeseries.csv`` columns build on them).
        passive: indices of the passive (support) coordinates in ``v``.
        actuated: indices of the actuated joints in ``v``.
        total_mass: the robot's mass [kg].
        contact_frames: names of the frames in contact with the support (the planar foot's contact point, the
            spatial soles).
    """

    kind: Literal["planar", "spatial"]
    nv: int
    coordinate_names: list[str]
    total_mass: float

    @property
    def passive(self) -> tuple[int, ...]:
        """Indices of the passive coordinates in ``v``."""
        ...

    @property
    def actuated(self) -> tuple[int, ...]:
        """Indices of the actuated joints in ``v``."""
        ...

    @property
    def contact_frames(self) -> tuple[str, ...]:
        """Frames in contact with the support."""
        ...

    def terms(self, q: np.ndarray, v: np.ndarray) -> Any:
        """The dynamics terms at ``(q, v)``: ``H`` [kg, kg m, kg m^2], ``c`` and ``g`` [N, N m]."""
        ...

    def com(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """CoM position [m] and velocity [m/s] in the world."""
        ...

    def com_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Jacobian of the CoM position in the world (3 x nv, or its in-plane rows for a planar model)."""
        ...


def require_kind(model: Any, kind: str, what: str) -> None:
    """Refuse a model of another kind for code that serves one kind only.

    Raises:
        InputError: ``model.kind`` is not ``kind``, naming ``what`` refuses it.
    """
    got = getattr(model, "kind", "planar")
    if got != kind:
        raise InputError(what, "model", got, f"a {kind} model ({what} is {kind} by nature)")
