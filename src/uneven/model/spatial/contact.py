r"""Exact constrained dynamics of the scene on Pinocchio: accelerations, contact forces, impacts, projection.

**Constrained dynamics.** With ``M`` (CRBA), ``b = c + g`` (RNEA,
``nonLinearEffects``) and the stacked constraint rows
:math:`J \dot v + \gamma = 0` (:mod:`uneven.model.spatial.constraints`), the
accelerations and the constraint forces solve one KKT system

.. math::

    \begin{bmatrix} M & -J^T \\ J & 0 \end{bmatrix}
    \begin{bmatrix} \dot v \\ \lambda \end{bmatrix}
    = \begin{bmatrix} \tau - b \\ -\gamma \end{bmatrix},
    \qquad M \dot v + b = \tau + J^T \lambda

(LU, ``numpy.linalg.solve``; :meth:`SceneDynamics.accelerations` hands a mode of
welded soles alone to ``pinocchio.constraintDynamics``, the same system in
C++). ``M`` need not be invertible (a massless board):
the system is regular as long as ``J`` has full row rank and ``M`` is
positive definite on its null space. ``lambda`` on a sole's rows is the
wrench the support exerts on the foot, in the sole frame, at its origin [N, N m].

**Impact.** A perfectly inelastic impact onto the constraint set (a heel
strike) conserves the generalized momentum up to the constraint impulse
``Lambda`` [N s, N m s]:

.. math::

    \begin{bmatrix} M & -J^T \\ J & 0 \end{bmatrix}
    \begin{bmatrix} v^+ \\ \Lambda \end{bmatrix}
    = \begin{bmatrix} M v^- \\ w \end{bmatrix}

**Projection.** At the end of every control period (and after every reset) the state is put back on the
constraint manifold: the position by Gauss-Newton steps
:math:`\delta q = \arg\min \tfrac12 \delta q^T M \delta q` subject to
:math:`J \delta q = -e` (the same KKT matrix with right-hand side
``(0, -e)``), applied with ``pinocchio.integrate``, until ``|e| <``
:data:`PROJECTION_TOL`; then the velocity by one such step with ``J v - w``
(exact: it is linear). The minimum-kinetic-energy metric changes the motion
least.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from uneven.core.lazy import lazy_module
from uneven.model.spatial.constraints import FLAT_ROWS, ConstraintSet, Rows, SoleOnSupport, evaluate_kinematics, select
from uneven.model.spatial.scene import Scene

pin = lazy_module("pinocchio")  # imported on first use


#: the position projection stops below this error [m or rad]
PROJECTION_TOL = 1e-13
#: at most this many Gauss-Newton steps per projection
PROJECTION_ITERATIONS = 4


class Solution(NamedTuple):
    """Constrained accelerations and forces at one state.

    Attributes:
        a: accelerations ``dv/dt`` (nv).
        force: constraint forces ``lambda`` of every stacked row (0 on dropped rows) [N, N m].
        rows: the stacked constraint rows at the state.
    """

    a: np.ndarray
    force: np.ndarray
    rows: Rows


class ImpactResult(NamedTuple):
    """Velocity after an impact and the impulse of every stacked row (0 on dropped rows) [N s, N m s]."""

    v_plus: np.ndarray
    impulse: np.ndarray


class Projected(NamedTuple):
    """A state put back on its constraint manifold, and how far off it was.

    Attributes:
        q: configuration on the manifold.
        v: velocity on its tangent.
        position_before: ``|e|`` of every stacked row before [m or rad] (0 on dropped rows).
        velocity_before: ``|J v - w|`` of every stacked row before [m/s or rad/s].
    """

    q: np.ndarray
    v: np.ndarray
    position_before: np.ndarray
    velocity_before: np.ndarray


class Drift(NamedTuple):
    """How far a state is from its constraint manifold.

    Attributes:
        position: largest ``|e|`` over the rows [m or rad].
        velocity: largest ``|J v - w|`` over the rows [m/s or rad/s].
    """

    position: float
    velocity: float


def kkt(M: np.ndarray, J: np.ndarray) -> np.ndarray:
    """``[[M, -J^T], [J, 0]]``."""
    nv, m = M.shape[0], J.shape[0]
    K = np.zeros((nv + m, nv + m))
    K[:nv, :nv] = M
    K[:nv, nv:] = -J.T
    K[nv:, :nv] = J
    return K


class SceneDynamics:
    """Dynamics of a :class:`~uneven.model.spatial.scene.Scene` (its own Pinocchio data).

    Args:
        scene: the composed model.
    """

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        self.model = scene.model
        self.data = scene.model.createData()
        self.nv = scene.model.nv
        self._base_q = scene.base_q
        self._natives: dict[int, tuple] = {}
        self._prox = pin.ProximalSettings(1e-12, 0.0, 1)

    # --- terms --------------------------------------------------------------
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """``M(q)`` by CRBA, symmetric."""
        M = pin.crba(self.model, self.data, q)
        return np.triu(M) + np.triu(M, 1).T

    def bias(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``b = c + g`` [N, N m] (RNEA)."""
        return pin.nonLinearEffects(self.model, self.data, q, v).copy()

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """``g(q)`` [N, N m]."""
        return pin.computeGeneralizedGravity(self.model, self.data, q).copy()

    def rows(self, q: np.ndarray, v: np.ndarray, cset: ConstraintSet, t: float) -> Rows:
        """The kept constraint rows at ``(q, v, t)``."""
        evaluate_kinematics(self.model, self.data, q, v)
        return select(cset.stack(self.model, self.data, q, v, t), cset.keep)

    def _full(self, cset: ConstraintSet, kept: np.ndarray) -> np.ndarray:
        if cset.keep is None:
            return kept
        out = np.zeros(cset.size)
        out[list(cset.keep)] = kept
        return out

    # --- dynamics -----------------------------------------------------------
    def solve(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, cset: ConstraintSet, t: float = 0.0) -> Solution:
        """Accelerations and constraint forces under generalized forces ``tau`` (nv) [N, N m]."""
        M = self.mass_matrix(q)
        b = pin.nonLinearEffects(self.model, self.data, q, v).copy()
        rows = self.rows(q, v, cset, t)
        nv = self.nv
        if rows.J.shape[0] == 0:
            return Solution(np.linalg.solve(M, tau - b), np.zeros(0), rows)
        x = np.linalg.solve(kkt(M, rows.J), np.concatenate([tau - b, -rows.gamma]))
        return Solution(x[:nv], self._full(cset, x[nv:]), rows)

    def accelerations(
        self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, cset: ConstraintSet, t: float = 0.0
    ) -> np.ndarray:
        """Accelerations only (what the integrator needs).

        :meth:`solve`'s, or, when every constraint of ``cset`` is a welded sole (6 independent rows each) and
        the board has mass, ``pinocchio.constraintDynamics`` on the same 6D contacts: the same system solved in
        C++ (the tests hold the two to 1e-9).
        """
        native = self._native(cset)
        if native is None:
            return self.solve(q, v, tau, cset, t).a
        models, datas, data = native
        return pin.constraintDynamics(self.model, data, q, v, tau, models, datas, self._prox).copy()

    def _native(self, cset: ConstraintSet):
        key = id(cset)
        if key in self._natives:
            return self._natives[key][1]
        entry = None
        massive = not self.scene.stage.joints or self.scene.stage.inertia is not None  # M invertible
        if (
            massive
            and cset.constraints
            and cset.keep is None
            and all(isinstance(c, SoleOnSupport) and c.selection == FLAT_ROWS for c in cset.constraints)
        ):
            models = pin.StdVec_RigidConstraintModel()
            for c in cset.constraints:
                a = self.model.frames[c.frame]
                if c.support == 0:
                    joint2, placement2 = 0, c.target
                else:
                    b = self.model.frames[c.support]
                    joint2, placement2 = b.parentJoint, b.placement * c.target
                models.append(
                    pin.RigidConstraintModel(
                        pin.ContactType.CONTACT_6D,
                        self.model,
                        a.parentJoint,
                        a.placement,
                        joint2,
                        placement2,
                        pin.ReferenceFrame.LOCAL,
                    )
                )
            datas = pin.StdVec_RigidConstraintData()
            for m in models:
                datas.append(m.createData())
            data = self.model.createData()
            pin.initConstraintDynamics(self.model, data, models, datas)
            entry = (models, datas, data)
        self._natives[key] = (cset, entry)  # the set is kept so that its id is not reused
        return entry

    def impact(self, q: np.ndarray, v_minus: np.ndarray, cset: ConstraintSet, t: float = 0.0) -> ImpactResult:
        """Velocity after a perfectly inelastic impact onto ``cset`` and the impulses."""
        M = self.mass_matrix(q)
        rows = self.rows(q, v_minus, cset, t)
        w = rows.J @ v_minus - rows.velocity  # the prescribed velocity of each row
        x = np.linalg.solve(kkt(M, rows.J), np.concatenate([M @ v_minus, w]))
        return ImpactResult(x[: self.nv], self._full(cset, x[self.nv :]))

    def project(self, q: np.ndarray, v: np.ndarray, cset: ConstraintSet, t: float = 0.0) -> Projected:
        """The state moved onto the constraint manifold (see the module docstring); quaternion normalised."""
        q = normalized(q, self._base_q)
        if not cset.constraints:
            return Projected(q, v, np.zeros(0), np.zeros(0))
        nv = self.nv
        rows = self.rows(q, v, cset, t)
        before_p, before_v = np.abs(rows.position), np.abs(rows.velocity)
        for _ in range(PROJECTION_ITERATIONS):
            if np.max(np.abs(rows.position), initial=0.0) < PROJECTION_TOL:
                break
            M = self.mass_matrix(q)
            dq = np.linalg.solve(kkt(M, rows.J), np.concatenate([np.zeros(nv), -rows.position]))[:nv]
            q = normalized(pin.integrate(self.model, q, dq), self._base_q)
            rows = self.rows(q, v, cset, t)
        M = self.mass_matrix(q)
        dv = np.linalg.solve(kkt(M, rows.J), np.concatenate([np.zeros(nv), -rows.velocity]))[:nv]
        return Projected(q, v + dv, self._full(cset, before_p), self._full(cset, before_v))

    def drift(self, q: np.ndarray, v: np.ndarray, cset: ConstraintSet, t: float = 0.0) -> Drift:
        """Largest position and velocity error of the kept rows."""
        rows = self.rows(q, v, cset, t)
        return Drift(
            float(np.max(np.abs(rows.position), initial=0.0)), float(np.max(np.abs(rows.velocity), initial=0.0))
        )

    # --- kinematics of the state ------------------------------------------
    def qdot(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        r"""Time derivative of ``q`` (nq).

        ``v`` for 1-DoF joints; for the base :math:`\dot p = R v_{lin}` and
        :math:`\dot{\mathbf q} = \tfrac12 \mathbf q \otimes (\omega, 0)`.
        """
        i, j = self._base_q, self.scene.base_v
        out = np.empty(self.model.nq)
        out[:i] = v[:j]
        x, y, z, w = q[i + 3 : i + 7].tolist()
        vx, vy, vz, wx, wy, wz = v[j : j + 6].tolist()
        k = 2.0 / (x * x + y * y + z * z + w * w)  # the rotation of the normalised quaternion
        out[i] = (1.0 - k * (y * y + z * z)) * vx + k * (x * y - z * w) * vy + k * (x * z + y * w) * vz
        out[i + 1] = k * (x * y + z * w) * vx + (1.0 - k * (x * x + z * z)) * vy + k * (y * z - x * w) * vz
        out[i + 2] = k * (x * z - y * w) * vx + k * (y * z + x * w) * vy + (1.0 - k * (x * x + y * y)) * vz
        out[i + 3] = 0.5 * (w * wx + y * wz - z * wy)
        out[i + 4] = 0.5 * (w * wy + z * wx - x * wz)
        out[i + 5] = 0.5 * (w * wz + x * wy - y * wx)
        out[i + 6] = -0.5 * (x * wx + y * wy + z * wz)
        out[i + 7 :] = v[j + 6 :]
        return out


def normalized(q: np.ndarray, base_q: int) -> np.ndarray:
    """``q`` with its base quaternion of unit norm."""
    q = np.array(q, dtype=float)
    quat = q[base_q + 3 : base_q + 7]
    q[base_q + 3 : base_q + 7] = quat / np.linalg.norm(quat)
    return q
