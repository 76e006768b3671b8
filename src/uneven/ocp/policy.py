r"""A box-FDDP solution as an ``uneven`` controller, so uneven's own simulator verifies it.

At the sample ``t_k = k dt`` the controller measures ``x`` and returns the
joint rows of

.. math::

    u_k = \bar u_k - K_k (x - \bar x_k)

(feed-forward torque plus the solver's time-varying feedback gains). The
knots may be several control periods apart (``solution.dt``): the torque is
computed at the first sample of each knot and held until the next, as the
problem's zero-order hold assumes; the simulator saturates it at the torque
limits like any controller's. After the last knot the policy is the stationary LQR
of the running cost about the goal (the balanced posture at rest, held by
its gravity torques; the discrete algebraic Riccati equation of the mode's
Crocoddyl linearisation there, joint torques only), so that a run longer
than the horizon is brought the rest of the way to balance and kept there.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.linalg

from uneven.controllers.base import ControlInput, ControlOutput, underactuated_torque
from uneven.core.errors import SimulationError
from uneven.ocp.chain import ModeChain
from uneven.ocp.solve import Solution


class ModeMismatchError(SimulationError):
    """The policy was planned for another contact mode than the one the robot is in."""

    reason = "error"


def stationary_gain(chain: ModeChain, running_model: Any, x: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Infinite-horizon LQR gain on the joint torques at ``(x, tau)`` ((n, nx)), from the model's derivatives."""
    return stationary_lqr(chain, running_model, x, tau)[0]


def stationary_lqr(
    chain: ModeChain, running_model: Any, x: np.ndarray, tau: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Infinite-horizon LQR at ``(x, tau)``: the gain (n, nx) and the value matrix ``P`` (nx, nx).

    The running cost's second-order model is ``0.5 [dx; du]^T [[Q, S], [S^T, R]] [dx; du]`` and its
    cost-to-go ``0.5 dx^T P dx`` (joint torques only; the passive channel is not a control).
    """
    data = running_model.createData()
    u = chain.control(tau)
    running_model.calc(data, x, u)
    running_model.calcDiff(data, x, u)
    # the contact's coordinates (held: constant, neither controllable nor costed) are left out
    nx = len(x)
    keep = np.array([i for i in range(nx) if i % chain.nq >= chain.offset])
    A = np.array(data.Fx)[np.ix_(keep, keep)]
    B = np.array(data.Fu)[np.ix_(keep, chain.joints)]
    Q = np.array(data.Lxx)[np.ix_(keep, keep)]
    R = np.array(data.Luu)[np.ix_(chain.joints, chain.joints)]
    S = np.array(data.Lxu)[np.ix_(keep, chain.joints)]
    Q = 0.5 * (Q + Q.T) + 1e-12 * np.eye(len(keep))
    P_keep = scipy.linalg.solve_discrete_are(A, B, Q, R, s=S)
    K = np.zeros((len(chain.joints), nx))
    K[:, keep] = np.linalg.solve(R + B.T @ P_keep @ B, B.T @ P_keep @ A + S.T)
    P = np.zeros((nx, nx))
    P[np.ix_(keep, keep)] = 0.5 * (P_keep + P_keep.T)
    return K, P


class PolicyController:
    """Feed-forward plus feedback from a solution, then the stationary LQR.

    Args:
        solution: the box-FDDP solution (its knots spaced by the control period).
        running_model: the running action model of the problem (for the stationary LQR).
        goal_x: the balanced state the stationary LQR holds (Crocoddyl state of the chain; velocities ignored).
        replan: called with the sample when the robot is in another mode than the solution's;
            returns the controller to use from then on. ``None``: that is an error.
        t0: time of the solution's first knot [s].
    """

    name = "ocp-policy"

    def __init__(
        self,
        solution: Solution,
        running_model: Any,
        goal_x: np.ndarray,
        replan: Callable[[ControlInput], PolicyController] | None = None,
        t0: float = 0.0,
    ) -> None:
        self.solution = solution
        self.chain = solution.chain
        self.replan = replan
        self.t0 = t0
        q_goal, v_rest = self.chain.from_x(goal_x)
        v_rest[:] = 0.0
        terms = self.chain.model.terms(q_goal, v_rest)
        self.x_end = self.chain.to_x(q_goal, v_rest)
        self.tau_end = underactuated_torque(terms, self.chain.mode, np.zeros(len(self.chain.joints)))
        self.K_end = stationary_gain(self.chain, running_model, self.x_end, self.tau_end)
        self._next: PolicyController | None = None
        self._held: tuple[int, np.ndarray] | None = None

    def compute(self, inp: ControlInput) -> ControlOutput:
        """Joint torques [N m] of the policy at this sample."""
        if self._next is not None:
            return self._next.compute(inp)
        if inp.mode.locked != self.chain.mode.locked:
            if self.replan is None:
                raise ModeMismatchError(
                    inp.t, "contact mode", inp.mode.name, f"the policy was planned for mode {self.chain.mode.name!r}"
                )
            self._next = self.replan(inp)
            return self._next.compute(inp)
        sol = self.solution
        k = int(np.floor((inp.t - self.t0) / sol.dt + 1e-6))
        if self._held is not None and self._held[0] == k:
            tau = self._held[1]
        else:
            x = self.chain.to_x(inp.q, inp.v)
            if k < len(sol.us):
                u = sol.us[k] - sol.K[k] @ (x - sol.xs[k])
                tau = self.chain.joint_torque(u)
            else:
                tau = self.tau_end - self.K_end @ (x - self.x_end)
            self._held = (k, tau)
        n = len(self.chain.joints)
        return ControlOutput(tau=tau, thdd_ref=np.full(n, np.nan), base_ref=np.full(2, np.nan))
