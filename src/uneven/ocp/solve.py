"""The balance problem's solvers, from an initial guess (a seed).

An initial guess is a state and control trajectory over the horizon; both
solvers accept infeasible guesses (they close the gaps between knots as they
iterate), so a guess may be a rough hold of the initial state, a recorded run
of any controller, or another problem's solution (a neighbouring point, a
shorter horizon). :func:`solve` runs one of :data:`SOLVERS`:

- ``csqp``: mim-solvers' CSQP (an SQP whose QP subproblems are solved by
  ADMM), on the problem with the contact's friction cone as constraints
  (``shooting_problem(..., constrained=True)``); converged when the KKT
  residual is below :data:`CSQP_TOLERANCE`;
- ``box-fddp``: Crocoddyl's box-FDDP (control bounds only; the cone is a barrier cost).

Both report how they stopped; the feedback gains of either are the Riccati
gains of the problem linearised about the solution (:func:`riccati_gains`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from uneven.ocp import require_crocoddyl
from uneven.ocp.chain import ModeChain
from uneven.simulation.simulate import Trajectory


@dataclass(frozen=True)
class Guess:
    """An initial guess for the solver.

    Attributes:
        name: what it is, e.g. ``hold`` or ``controller:inertial-coupling``.
        xs: states over the horizon (knots + 1, nx).
        us: controls over the horizon (knots, nu) [N m].
    """

    name: str
    xs: np.ndarray
    us: np.ndarray


@dataclass(frozen=True)
class Solution:
    """A box-FDDP result.

    Attributes:
        chain: the mode's Crocoddyl chain.
        guess: name of the initial guess it started from.
        xs: optimised states (knots + 1, nx).
        us: optimised controls (knots, nu) [N m]; the passive channel is exactly 0.
        K: feedback gains (knots, nu, nx): the policy is ``u = us[k] - K[k] (x - xs[k])``.
        converged: whether the solver met its stopping criterion.
        iterations: iterations run.
        cost: final cost [-].
        gap: largest dynamic infeasibility (gap between knots) at the end [-].
        dt: knot spacing [s].
        status_text: overrides :attr:`status`.
        method: the solver, one of :data:`SOLVERS`.
        violation: largest violation of the contact constraints at the end (CSQP; 0 for box-FDDP) [N].
    """

    chain: ModeChain
    guess: str
    xs: np.ndarray
    us: np.ndarray
    K: np.ndarray
    converged: bool
    iterations: int
    cost: float
    gap: float
    dt: float
    status_text: str | None = None
    method: str = "box-fddp"
    violation: float = 0.0

    @property
    def status(self) -> str:
        """``converged`` or ``not converged`` (also when stopped by regularisation), or ``replay``."""
        if self.status_text is not None:
            return self.status_text
        return "converged" if self.converged else "not converged"


def hold_guess(chain: ModeChain, x0: np.ndarray, tau: np.ndarray, knots: int, torque_limits: Any) -> Guess:
    """The initial state held, with torques ``tau`` [N m] (clipped to the limits) at every knot."""
    lb, ub = chain.control_bounds(torque_limits)
    u = np.clip(chain.control(tau), lb, ub)
    return Guess("hold", np.tile(x0, (knots + 1, 1)), np.tile(u, (knots, 1)))


def trajectory_guess(name: str, chain: ModeChain, traj: Trajectory, knots: int, stride: int = 1) -> Guess:
    """A recorded run as a guess: its rows in ``chain``'s mode, every ``stride``-th, then its last state held.

    The knots are ``stride`` control periods apart. Rows after the run left ``chain``'s mode, or after it
    stopped, are replaced by its last valid state with the last torque; the solver closes the gap.
    """
    rows = []
    k = 0
    while k < len(traj.t) and len(rows) <= knots and traj.mode[k] == chain.mode.name:
        rows.append(k)
        k += stride
    rows = rows or [0]
    xs = np.array([chain.to_x(traj.q[k], traj.v[k]) for k in rows])
    us = np.array([chain.control(traj.tau[k]) for k in rows[:knots]])
    if len(xs) < knots + 1:
        xs = np.vstack([xs, np.tile(xs[-1], (knots + 1 - len(xs), 1))])
    if len(us) < knots:
        us = np.vstack([us, np.tile(us[-1], (knots - len(us), 1))])
    return Guess(name, xs, us)


def solution_guess(name: str, solution: Solution, x0: np.ndarray, knots: int) -> Guess:
    """Another problem's solution (a neighbouring point, a shorter horizon) as a guess from ``x0``.

    Its knots, then its last state held with its last control; the first state is replaced by ``x0``.
    """
    xs = np.array(solution.xs[: knots + 1])
    us = np.array(solution.us[:knots])
    if len(xs) < knots + 1:
        xs = np.vstack([xs, np.tile(xs[-1], (knots + 1 - len(xs), 1))])
    if len(us) < knots:
        us = np.vstack([us, np.tile(us[-1], (knots - len(us), 1))])
    xs[0] = x0
    return Guess(name, xs, us)


#: the solvers :func:`solve` knows
SOLVERS = ("csqp", "box-fddp")
#: CSQP's stopping tolerance on the KKT residual (stationarity and constraint violation) [-]
CSQP_TOLERANCE = 1e-4
#: CSQP's ADMM iterations per QP subproblem
CSQP_QP_ITERATIONS = 200


def require_mim_solvers():  # noqa: ANN201 - returns the module
    """Import and return :mod:`mim_solvers` (CSQP), or raise naming the extra."""
    from uneven.ocp import MissingExtraError

    require_crocoddyl()  # mim-solvers' extension needs libcrocoddyl loaded first
    try:
        import mim_solvers
    except ImportError:
        raise MissingExtraError("the csqp solver needs mim-solvers: pip install 'uneven[ocp]'") from None
    return mim_solvers


def solve(problem: Any, chain: ModeChain, guess: Guess, max_iter: int, dt: float, solver: str = "box-fddp") -> Solution:
    """``solver`` (one of :data:`SOLVERS`) from ``guess`` for at most ``max_iter`` iterations."""
    crocoddyl = require_crocoddyl()
    xs = [np.asarray(x, dtype=float) for x in guess.xs]
    xs[0] = np.asarray(problem.x0, dtype=float)
    us = [np.asarray(u, dtype=float) for u in guess.us]
    solver_name, violation = solver, 0.0
    if solver not in SOLVERS:
        raise ValueError(f"solver {solver!r}: one of {', '.join(SOLVERS)}")
    if solver == "csqp":
        s = require_mim_solvers().SolverCSQP(problem)
        s.termination_tolerance = CSQP_TOLERANCE
        s.max_qp_iters = CSQP_QP_ITERATIONS
        converged = bool(s.solve(xs, us, max_iter, False))
        gap = float(s.gap_norm)
        violation = float(s.constraint_norm)
        gains_solver = crocoddyl.SolverBoxFDDP(problem)  # its backward pass keeps the passive channels at 0
        gains_solver.setCandidate(s.xs, s.us, True)
        gains_solver.reg_min = s.reg_min
    else:
        s = gains_solver = crocoddyl.SolverBoxFDDP(problem)
        converged = bool(s.solve(xs, us, max_iter, False, 1e-9))
        gap = float(s.ffeas)
    K = riccati_gains(gains_solver)
    solver = s
    return Solution(
        chain=chain,
        guess=guess.name,
        xs=np.array(solver.xs),
        us=np.array(solver.us),
        K=K,
        converged=converged,
        iterations=int(solver.iter),
        cost=float(solver.cost),
        gap=gap,
        dt=dt,
        method=solver_name,
        violation=violation,
    )


def riccati_gains(solver: Any) -> np.ndarray:
    """Feedback gains of the solver's current trajectory, without the line search's regularisation.

    The gains of the last iteration carry its regularisation (it grows when the
    line search stalls, and shrinks the gains towards 0, which makes a policy
    diverge): they are recomputed at the solution with the smallest regularisation
    that keeps ``Quu`` positive definite (``reg_min``, then 1e-6, 1e-3; else the
    last iteration's), so the policy has the Riccati gains of the problem
    linearised about its solution. The solver's trajectory is declared feasible.
    """
    crocoddyl = require_crocoddyl()
    K = np.array(solver.K)
    solver.setCandidate(solver.xs, solver.us, True)
    solver.calcDiff()
    for reg in (solver.reg_min, 1e-6, 1e-3):
        solver.preg = solver.dreg = reg
        try:
            solver.backwardPass()
        except crocoddyl.Exception:  # Quu not positive definite at this regularisation
            continue
        return np.array(solver.K)
    return K
