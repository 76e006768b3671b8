r"""Holonomic constraints of the scene: soles held on the support, the board's own rows, prescribed motion.

Every constraint gives, at ``(q, v, t)``, ``k`` rows of

.. math::

    J(q)\, \dot v + \gamma(q, v, t) = 0, \qquad
    e(q, t) = 0, \qquad J(q)\, v - w(t) = 0

(the acceleration, position and velocity levels; ``w`` is non-zero only for a
prescribed motion). The kinds:

- :class:`SoleOnSupport` — the frame ``A`` (a sole, or a toe line) held at a
  fixed placement ``B`` on the support's top frame (the board, the deck or the
  world). With twists in each frame's own coordinates (Pinocchio's
  ``pin.ReferenceFrame.LOCAL``), :math:`{}^A X_B` the motion transform from ``B`` to ``A`` and
  :math:`\nu_A^B = {}^B X_A \nu_A`, the relative twist and its derivative are

  .. math::

      \nu_{rel} = \nu_A - {}^A X_B\, \nu_B, \qquad
      \dot\nu_{rel} = a_A - {}^A X_B\, a_B - {}^A X_B\, (\nu_B \times \nu_A^B)

  so ``J = S (J_A - AX_B J_B)`` and ``gamma = S (a_A - AX_B a_B - AX_B (nu_B x nu_A^B))`` at zero
  joint acceleration, with ``S`` the selected rows: all six for a flat foot
  (a weld: the wrench is the full 6D wrench), ``(vx, vy, vz, wx, wz)`` for a
  toe line (a hinge about the line's ``y``: no moment about it). The position
  error is the translation of ``A`` from ``B`` in ``B``'s axes [m] and the
  rotation vector of :math:`R_B^T R_A` [rad], on the same rows.
- :class:`LinearRows` — a constant ``C q_stage = C q_stage(0)`` on the stage's
  one-degree-of-freedom coordinates (the rolling seesaw's ``s - R theta``).
- :class:`Prescribed` — a stage coordinate on a given trajectory
  ``q_i = f(t)`` (the deck): ``J = e_i``, ``gamma = -f''(t)``, ``w = f'(t)``.

:func:`evaluate_kinematics` runs the Pinocchio kinematics every constraint
reads (joint Jacobians, frame placements, velocities, accelerations at zero
joint acceleration) once per evaluation.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple, Protocol

import numpy as np

from uneven.core.lazy import lazy_module

pin = lazy_module("pinocchio")  # imported on first use

#: the rows of a flat foot and of a toe line in the 6D twist ``(vx, vy, vz, wx, wy, wz)``
FLAT_ROWS = (0, 1, 2, 3, 4, 5)
TOE_ROWS = (0, 1, 2, 3, 5)
ROW_NAMES = ("fx", "fy", "fz", "mx", "my", "mz")


class Rows(NamedTuple):
    """One constraint's rows at a state.

    Attributes:
        J: Jacobian (k x nv).
        gamma: acceleration drift (k): ``J a + gamma = 0``.
        position: position error (k) [m or rad].
        velocity: velocity error ``J v - w`` (k) [m/s or rad/s].
    """

    J: np.ndarray
    gamma: np.ndarray
    position: np.ndarray
    velocity: np.ndarray


class Constraint(Protocol):
    """A holonomic constraint: its name, size and rows."""

    name: str

    @property
    def size(self) -> int:
        """Number of rows."""
        ...

    def rows(self, model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray, t: float) -> Rows:
        """Rows at ``(q, v, t)`` (the kinematics of :func:`evaluate_kinematics` already computed)."""
        ...


def evaluate_kinematics(model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray) -> None:
    """Joint Jacobians, then placements, velocities and accelerations at ``a = 0`` of every joint and frame."""
    pin.computeJointJacobians(model, data, q)
    pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
    pin.updateFramePlacements(model, data)


def _action(M: pin.SE3) -> np.ndarray:
    return M.action


@dataclass(frozen=True)
class SoleOnSupport:
    """Frame ``frame`` held at ``target`` (its placement in the support frame ``support``).

    Attributes:
        name: ``left`` / ``right`` (the foot), for outputs.
        frame: the constrained frame's id (``left_sole``, ``left_toe``...).
        support: the support's top frame id (0: the world).
        target: the frame's placement in the support frame.
        selection: the rows of the 6D relative twist kept (:data:`FLAT_ROWS` or :data:`TOE_ROWS`).
    """

    name: str
    frame: int
    support: int
    target: pin.SE3
    selection: tuple[int, ...] = FLAT_ROWS

    def __post_init__(self) -> None:
        object.__setattr__(self, "_rows", list(self.selection))
        object.__setattr__(self, "_target_inverse_action", self.target.inverse().action)

    @property
    def size(self) -> int:
        """Number of rows."""
        return len(self.selection)

    def rows(self, model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray, t: float) -> Rows:
        """Rows at the current kinematics (see the module docstring)."""
        S = self._rows
        oMA = data.oMf[self.frame]
        J_A = pin.getFrameJacobian(model, data, self.frame, pin.ReferenceFrame.LOCAL)
        nu_A = pin.getFrameVelocity(model, data, self.frame, pin.ReferenceFrame.LOCAL).vector
        a_A = pin.getFrameAcceleration(model, data, self.frame, pin.ReferenceFrame.LOCAL).vector
        if self.support == 0:
            oMB = self.target
            J = J_A
            nu_rel = nu_A
            gamma = a_A
        else:
            oMB = data.oMf[self.support] * self.target
            X_tB = self._target_inverse_action  # motion from the support frame to the target frame
            J_B = X_tB @ pin.getFrameJacobian(model, data, self.support, pin.ReferenceFrame.LOCAL)
            nu_B = X_tB @ pin.getFrameVelocity(model, data, self.support, pin.ReferenceFrame.LOCAL).vector
            a_B = X_tB @ pin.getFrameAcceleration(model, data, self.support, pin.ReferenceFrame.LOCAL).vector
            AMB = oMA.inverse() * oMB
            X_AB = _action(AMB)
            nu_A_in_B = _action(AMB.inverse()) @ nu_A
            cross = pin.Motion(nu_B).cross(pin.Motion(nu_A_in_B)).vector
            J = J_A - X_AB @ J_B
            nu_rel = nu_A - X_AB @ nu_B
            gamma = a_A - X_AB @ (a_B + cross)
        BMA = oMB.inverse() * oMA
        err = np.concatenate([BMA.translation, pin.log3(BMA.rotation)])
        return Rows(J[S], gamma[S], err[S], nu_rel[S])


@dataclass(frozen=True)
class LinearRows:
    """``C (q_stage - q_stage0) = 0`` on one-degree-of-freedom stage coordinates (``q`` and ``v`` entries equal).

    Attributes:
        name: for outputs.
        C: the rows (k x n_stage) [-, m/rad].
        reference: ``q_stage0`` (n_stage).
    """

    name: str
    C: np.ndarray
    reference: np.ndarray

    @property
    def size(self) -> int:
        """Number of rows."""
        return self.C.shape[0]

    def rows(self, model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray, t: float) -> Rows:
        """Constant rows; no drift."""
        n = self.C.shape[1]
        J = np.zeros((self.C.shape[0], model.nv))
        J[:, :n] = self.C
        return Rows(J, np.zeros(self.size), self.C @ (q[:n] - self.reference), self.C @ v[:n])


@dataclass(frozen=True)
class Prescribed:
    """Stage coordinate ``index`` (a one-degree-of-freedom joint) on ``q_i = reference + f(t)``.

    Attributes:
        name: for outputs.
        index: the entry of ``q`` and ``v``.
        reference: its value at rest [m or rad].
        motion: ``t -> (f, f', f'')`` [m, m/s, m/s^2 or rad, ...].
    """

    name: str
    index: int
    reference: float
    motion: Callable[[float], tuple[float, float, float]] = field(compare=False)

    @property
    def size(self) -> int:
        """One row."""
        return 1

    def rows(self, model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray, t: float) -> Rows:
        """``e_i a = f''(t)``."""
        f, df, ddf = self.motion(t)
        J = np.zeros((1, model.nv))
        J[0, self.index] = 1.0
        return Rows(J, np.array([-ddf]), np.array([q[self.index] - self.reference - f]), np.array([v[self.index] - df]))


@dataclass(frozen=True)
class ConstraintSet:
    """The constraints of one contact mode, with the rows that are kept (independent).

    Attributes:
        constraints: the constraints, in order.
        keep: the kept rows of the stacked constraints (None: all; a subset where some are redundant,
            e.g. two welded feet with every leg joint locked); a dropped row carries no force.
    """

    constraints: tuple[Constraint, ...]
    keep: tuple[int, ...] | None = None

    @property
    def size(self) -> int:
        """Number of stacked rows (dropped ones included)."""
        return sum(c.size for c in self.constraints)

    def slices(self) -> dict[str, slice]:
        """Each constraint's rows in the stacked vector."""
        out, k = {}, 0
        for c in self.constraints:
            out[c.name] = slice(k, k + c.size)
            k += c.size
        return out

    def stack(self, model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray, t: float) -> Rows:
        """Every constraint's rows, stacked (kinematics already evaluated)."""
        parts = [c.rows(model, data, q, v, t) for c in self.constraints]
        if not parts:
            z = np.zeros(0)
            return Rows(np.zeros((0, model.nv)), z, z, z)
        return Rows(*(np.concatenate([getattr(p, f) for p in parts]) for f in Rows._fields))

    def with_independent_rows(self, J: np.ndarray, tol: float = 1e-9) -> ConstraintSet:
        """This set keeping a maximal independent subset of ``J``'s rows (QR with column pivoting on ``J^T``)."""
        import scipy.linalg

        if J.shape[0] == 0:
            return ConstraintSet(self.constraints, ())
        _, R, piv = scipy.linalg.qr(J.T, mode="economic", pivoting=True)
        d = np.abs(np.diag(R))
        rank = int(np.sum(d > tol * d[0]))
        if rank == J.shape[0]:
            return ConstraintSet(self.constraints, None)
        return ConstraintSet(self.constraints, tuple(sorted(int(i) for i in piv[:rank])))


def select(rows: Rows, keep: Sequence[int] | None) -> Rows:
    """The kept rows."""
    if keep is None:
        return rows
    k = list(keep)
    return Rows(rows.J[k], rows.gamma[k], rows.position[k], rows.velocity[k])
