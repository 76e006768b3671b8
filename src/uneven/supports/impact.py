r"""Perfectly inelastic impact: the impulse-momentum equations.

.. math::

    H (v^+ - v^-) = J^T \lambda, \qquad J v^+ = 0

solved as one symmetric (KKT) linear system. ``lambda`` is the impulse
[N s] of each constraint row. :func:`prescribed_impact` is the same impulse
balance when coordinates jump to given velocities (a support that starts
moving, a lock on a moving deck).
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


def prescribed_impact(H: np.ndarray, v_minus: np.ndarray, constrained: list[int], target: np.ndarray) -> ImpactResult:
    r"""The velocity after coordinates ``constrained`` jump to ``target``: the free rows' momentum is conserved.

    .. math::

        \Delta v_C = v_C^+ - v_C^-, \qquad \Delta v_F = -H_{FF}^{-1} H_{FC} \Delta v_C

    Args:
        H: joint-space inertia (nv x nv).
        v_minus: generalized velocity before.
        constrained: indices of the coordinates whose velocity is imposed.
        target: their velocities after [m/s, rad/s].

    Returns:
        ``v+`` and the impulse ``(H dv)_C`` [N s, N m s] on the constrained rows.
    """
    nv = len(v_minus)
    free = [i for i in range(nv) if i not in constrained]
    dv = np.zeros(nv)
    dv[constrained] = np.asarray(target) - v_minus[constrained]
    if free:
        dv[free] = -np.linalg.solve(H[np.ix_(free, free)], H[np.ix_(free, constrained)] @ dv[constrained])
    v_plus = v_minus + dv
    v_plus[constrained] = target
    return ImpactResult(v_plus=v_plus, impulse=(H @ dv)[constrained])
