r"""Perfectly inelastic impact: the impulse-momentum equations.

.. math::

    H (v^+ - v^-) = J^T \lambda, \qquad J v^+ = 0

solved as one symmetric (KKT) linear system. ``lambda`` is the impulse
[N s] of each constraint row.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class ImpactResult(NamedTuple):
    """Velocities after the impact and the impulse of each constraint row.

    Attributes:
        v_plus: generalized velocity after the impact.
        impulse: constraint impulses ``lambda`` [N s] (one per row of ``J``).
    """

    v_plus: np.ndarray
    impulse: np.ndarray


def inelastic_impact(H: np.ndarray, J: np.ndarray, v_minus: np.ndarray) -> ImpactResult:
    """Solve the impact equations for ``v+`` and ``lambda``.

    Args:
        H: joint-space inertia at the impact configuration (nv x nv).
        J: constraint Jacobian (m x nv) of full row rank.
        v_minus: generalized velocity before the impact.
    """
    nv, m = H.shape[0], J.shape[0]
    kkt = np.zeros((nv + m, nv + m))
    kkt[:nv, :nv] = H
    kkt[:nv, nv:] = -J.T
    kkt[nv:, :nv] = J
    rhs = np.concatenate([H @ v_minus, np.zeros(m)])
    sol = np.linalg.solve(kkt, rhs)
    return ImpactResult(v_plus=sol[:nv], impulse=sol[nv:])
