"""The QP solve of the QP controllers: ProxQP through qpsolvers, failures as :class:`~uneven.core.errors.QPError`.

Problems are ``min 1/2 x^T P x + q^T x`` subject to ``A x = b``, ``G x <= h``
and ``lb <= x <= ub`` (qpsolvers' convention). Tolerances are tight
(:data:`EPS_ABS`, relaxed once if ProxQP cannot reach them) because the problems are tiny (a few variables) and the
answers are torques held for a whole control period. ProxSuite runs its plain
build (:mod:`uneven.core.proxsuite_build`), so the same problem gives the
same bits in every run.
"""

from __future__ import annotations

import numpy as np

from uneven.core import proxsuite_build
from uneven.core.errors import QPError

#: ProxQP's absolute stopping tolerances, tried in turn while it reports MAX_ITER_REACHED
#: [units of the problem's residuals]: tight for the small robots, looser for heavy ones
EPS_ABS = (1e-12, 1e-9)
#: ProxQP's outer-iteration limit [-]
MAX_ITER = 10_000


def _qpsolvers():  # noqa: ANN202
    """The qpsolvers module, once ProxSuite's plain build is loaded (before qpsolvers would import the AVX one)."""
    proxsuite_build.load()
    import qpsolvers

    return qpsolvers


def solve(
    P: np.ndarray,
    q: np.ndarray,
    *,
    t: float,
    what: str,
    A: np.ndarray | None = None,
    b: np.ndarray | None = None,
    G: np.ndarray | None = None,
    h: np.ndarray | None = None,
    lb: np.ndarray | None = None,
    ub: np.ndarray | None = None,
    initvals: np.ndarray | None = None,
) -> np.ndarray:
    """The minimiser, or :class:`QPError` naming the time [s], the problem and ProxQP's status.

    Never returns NaN: a non-finite problem or answer is an error too.
    """
    arrays = [x for x in (P, q, A, b, G, h) if x is not None]
    if not all(np.all(np.isfinite(x)) for x in arrays):
        raise QPError(t, "QP", what, "the problem has non-finite entries (state or model diverged)")
    qpsolvers = _qpsolvers()
    problem = qpsolvers.Problem(P, q, G, h, A, b, lb, ub)
    if initvals is not None and not np.all(np.isfinite(initvals)):
        initvals = None
    for eps in EPS_ABS:
        solution = qpsolvers.solve_problem(
            problem, solver="proxqp", initvals=initvals, eps_abs=eps, eps_rel=0.0, max_iter=MAX_ITER
        )
        info = solution.extras.get("info")
        if solution.found or info is None or "MAX_ITER" not in str(info.status):
            break
    if not solution.found or solution.x is None or not np.all(np.isfinite(solution.x)):
        status = solution.extras.get("info").status if solution.extras.get("info") is not None else "unknown"
        raise QPError(t, "QP", what, f"ProxQP found no solution (status {str(status).split('.')[-1]})")
    return np.asarray(solution.x, dtype=float)


def limits_array(limits: tuple[float | None, ...]) -> np.ndarray:
    """Torque limits as an array, ``inf`` where unlimited [N m]."""
    return np.array([np.inf if x is None else float(x) for x in limits])
