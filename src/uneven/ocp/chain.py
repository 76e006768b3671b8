"""The chain in one contact mode, as Crocoddyl sees it.

Locked base coordinates are not coordinates of the Crocoddyl model at all:
they are built as fixed placements at their values
(:func:`uneven.model.planar.build_pinocchio_model` with ``fixed``), exactly the
model :meth:`uneven.model.planar.PlanarModel.forward_dynamics` integrates in that
mode. Its state is ``x = [q_free, v_free]`` with ``q_free`` the free entries
of ``uneven``'s ``q = [x_f, phi, theta]``.

Actuation: :class:`crocoddyl.ActuationModelFull` (one control per free
coordinate) with the passive base channel's control bounds set to ``[0, 0]``.
Box-FDDP clamps every control it tries to its bounds, so the passive
generalised force is exactly 0 in every iterate and every solution (tested),
and its feedback-gain rows are 0. The alternative, a custom actuation model
with a selection matrix, would have to be a Python subclass called back from
C++ at every knot; the full actuation keeps the whole problem in C++.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from uneven.model.planar import NB, PlanarModel, build_pinocchio_model
from uneven.ocp import require_crocoddyl
from uneven.supports.base import Mode


class ModeChain:
    """Crocoddyl state and actuation of the chain with ``mode``'s coordinates locked.

    Args:
        model: the robot's model (all coordinates).
        mode: the contact mode; its locked coordinates are held at their values in ``q_locked``.
        q_locked: a configuration whose locked entries give the lock values [m, rad].

    Attributes:
        free: indices in ``uneven``'s ``q`` of the Crocoddyl model's coordinates.
        passive: indices in the control vector of the passive base coordinates (bounded to 0).
        joints: indices in the control vector of the robot's joints.
        state: the :class:`crocoddyl.StateMultibody`.
        actuation: the :class:`crocoddyl.ActuationModelFull`.
    """

    def __init__(self, model: PlanarModel, mode: Mode, q_locked: np.ndarray) -> None:
        crocoddyl = require_crocoddyl()
        self.model = model
        self.mode = mode
        self.lock_values = {i: float(q_locked[i]) for i in sorted(mode.locked)}
        self.pin_model = build_pinocchio_model(model.robot, fixed=self.lock_values)
        self.free = np.array([i for i in range(model.nv) if i not in mode.locked])
        self.passive = np.array([k for k, i in enumerate(self.free) if i < NB], dtype=int)
        self.joints = np.array([k for k, i in enumerate(self.free) if i >= NB], dtype=int)
        self.nq = len(self.free)
        self.state = crocoddyl.StateMultibody(self.pin_model)
        self.actuation = crocoddyl.ActuationModelFull(self.state)
        self.nu = self.actuation.nu

    @property
    def key(self) -> tuple:
        """What identifies this chain: the locked coordinates and their values."""
        return tuple(self.lock_values.items())

    def to_x(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Crocoddyl state ``[q_free, v_free]`` of an ``uneven`` state [m, rad, m/s, rad/s]."""
        return np.concatenate([q[self.free], v[self.free]])

    def from_x(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``uneven``'s ``(q, v)`` of a Crocoddyl state (locked entries at their values, zero velocity)."""
        q = np.zeros(self.model.nv)
        v = np.zeros(self.model.nv)
        for i, value in self.lock_values.items():
            q[i] = value
        q[self.free] = x[: self.nq]
        v[self.free] = x[self.nq :]
        return q, v

    def control_bounds(self, torque_limits: Sequence[float | None]) -> tuple[np.ndarray, np.ndarray]:
        """Control bounds [N m]: the joints' torque limits (``None``: unbounded), 0 on the passive channel."""
        ub = np.zeros(self.nu)
        ub[self.joints] = [np.inf if x is None else float(x) for x in torque_limits]
        return -ub, ub

    def joint_torque(self, u: np.ndarray) -> np.ndarray:
        """The joint torques [N m] of a control vector (the passive channel dropped)."""
        return np.asarray(u)[self.joints]

    def control(self, tau: np.ndarray) -> np.ndarray:
        """The control vector of joint torques ``tau`` [N m] (passive channel 0)."""
        u = np.zeros(self.nu)
        u[self.joints] = tau
        return u
