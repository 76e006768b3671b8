"""Box-FDDP on the balance problem, from one or more initial guesses.

An initial guess is a state and control trajectory over the horizon; FDDP
accepts infeasible guesses (it closes the gaps between knots as it iterates),
so a guess may be a rough hold of the initial state or a recorded run of any
controller. :func:`guesses` makes the standard ones; :func:`solve` runs
box-FDDP from each and keeps every result.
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


def trajectory_guess(name: str, chain: ModeChain, traj: Trajectory, knots: int) -> Guess:
    """A recorded run as a guess: its rows (in ``chain``'s mode) then its last state held.

    Rows after the run left ``chain``'s mode, or after it stopped, are replaced by its last valid state
    with the last torque; FDDP closes the gap.
    """
    n = 0
    while n < len(traj.t) and n <= knots and traj.mode[n] == chain.mode.name:
        n += 1
    n = max(n, 1)
    xs = np.array([chain.to_x(traj.q[k], traj.v[k]) for k in range(n)])
    us = np.array([chain.control(traj.tau[k]) for k in range(min(n, knots))])
    if len(xs) < knots + 1:
        xs = np.vstack([xs, np.tile(xs[-1], (knots + 1 - len(xs), 1))])
    if len(us) < knots:
        us = np.vstack([us, np.tile(us[-1], (knots - len(us), 1))])
    return Guess(name, xs, us)


def solve(problem: Any, chain: ModeChain, guess: Guess, max_iter: int, dt: float) -> Solution:
    """Box-FDDP from ``guess`` for at most ``max_iter`` iterations."""
    crocoddyl = require_crocoddyl()
    solver = crocoddyl.SolverBoxFDDP(problem)
    xs = [np.asarray(x, dtype=float) for x in guess.xs]
    xs[0] = np.asarray(problem.x0, dtype=float)
    us = [np.asarray(u, dtype=float) for u in guess.us]
    converged = bool(solver.solve(xs, us, max_iter, False, 1e-9))
    gap = float(solver.ffeas)
    K = riccati_gains(solver)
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
