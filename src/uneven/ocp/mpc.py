r"""``mpc``: receding-horizon balance control on Crocoddyl (box-FDDP), warm-started from the previous solution.

Every ``replan_period`` the controller sets the measured state as the
initial state of the balance problem of :mod:`uneven.ocp.problem` over
``horizon`` seconds (the same costs, torque limits as control bounds, joint
ranges as barriers, the passive foot channel bounded to 0 and the contact's
friction cone ``F_z >= 0``, ``|F_x| <= mu F_z`` as a barrier as
``uneven bound --solver box-fddp``; knots ``knot_periods`` control periods apart) and runs ``iterations``
box-FDDP iterations, warm-started from the previous solution shifted by the
time elapsed: its policy (feed-forward plus feedback, the last knot's past
its end) rolled out from the measured state, a feasible trajectory close to
the optimum. At every control period
in between it applies that solution's policy, feed-forward plus the
Riccati feedback of the problem linearised about it
(:func:`uneven.ocp.solve.riccati_gains`):

.. math::

    u_k = \bar u_k - K_k (x - \bar x_k)

(joint rows), computed at the first sample of each knot and held until the next, as the problem's
zero-order hold assumes; the simulator saturates it. The
first sample in a contact mode is a cold start (the measured state held with
its gravity torques, gaps allowed, ``first_iterations``); a change of contact mode (e.g. a heel strike)
rebuilds the problem for the new mode.

A locked coordinate that moves (the foot on a tilting deck: the controller
sees the measured foot angle and takes it to be at rest, as every controller
does) is followed at every solve without a cold start: its fixed placement in
the Crocoddyl model is set in place to the measured value (exactly the model
built at that value), and once it has moved more than :data:`LOCK_REBUILD`
from the value the problem's goal (balanced posture, terminal LQR value) was
built at, the problem is rebuilt at the measured value and warm-started from
the previous solution, replacing the old one (one problem per mode: memory stays flat).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from uneven.controllers.base import ControlInput, ControllerContext, ControllerType, ControlOutput
from uneven.core.errors import DivergenceError
from uneven.core.fields import POSITIVE, Field
from uneven.model.planar import NB, PlanarModel

#: how far a locked coordinate may move from the value its problem's goal was built at before the problem is
#: rebuilt (warm) at the measured value [m or rad]; below it only the model's fixed placement follows
LOCK_REBUILD = math.radians(0.5)


@dataclass(frozen=True)
class MpcSettings:
    """Settings of the ``mpc`` controller.

    Attributes:
        x_gd: CoM target [m].
        phi_d: foot-angle target [rad]; ``None``: the foot angle is free.
        horizon: length of the horizon [s].
        replan_period: time between solves; a whole number of control periods [s].
        iterations: box-FDDP iterations per solve [-].
        control_period: the control period (the knot spacing) [s].
        first_iterations: box-FDDP iterations of the cold start (first sample in a mode) [-].
        torque_weight: weight of the torque cost [1/(N^2 m^2 s)] (the other weights are ``uneven bound``'s).
        terminal_weight: multiplier of the CoM, foot, posture and velocity weights at the horizon's end [s]
            (with ``terminal = "weights"``).
        terminal: terminal cost: ``"lqr"``, the stationary LQR's value function at the goal (the cost-to-go
            of the infinite horizon, so a short horizon is not myopic), or ``"weights"``.
        knot_periods: knot spacing in control periods [-].
        friction: friction coefficient of the contact's cone the problem keeps to [-]; ``None``: no cone.
        contact_weight: weight of the friction-cone barrier [1/(N^2 s)].
        warm_start: ``"shift"``, the previous solution shifted by the time elapsed from the measured state
            (box-FDDP closes the gap), or ``"rollout"``, its policy rolled out from the measured state (feasible,
            one more pass over the horizon).
    """

    x_gd: float
    phi_d: float | None
    horizon: float
    replan_period: float
    iterations: int
    control_period: float
    first_iterations: int = 50
    torque_weight: float = 1e-3
    terminal_weight: float = 100.0
    terminal: str = "lqr"
    knot_periods: int = 5
    friction: float | None = 0.9
    warm_start: str = "rollout"
    contact_weight: float = 1e4

    @property
    def knot_dt(self) -> float:
        """Knot spacing [s]."""
        return self.control_period * self.knot_periods


class _ModeProblem:
    """The problem, solver and latest solution of one contact mode."""

    def __init__(self, model: PlanarModel, mode, q, settings: MpcSettings, limits, weights) -> None:
        from uneven.ocp import require_crocoddyl
        from uneven.ocp.chain import ModeChain
        from uneven.ocp.policy import stationary_lqr
        from uneven.ocp.problem import Goal, action_models, balanced_posture, shooting_problem

        crocoddyl = require_crocoddyl()
        self.chain = ModeChain(model, mode, q)
        theta = balanced_posture(model, q, settings.x_gd, settings.phi_d)
        goal = Goal(settings.x_gd, settings.phi_d, tuple(theta))
        self.knots = max(1, int(round(settings.horizon / settings.knot_dt)))
        x0 = self.chain.to_x(q, np.zeros(model.nv))
        value = None
        if settings.terminal == "lqr":
            from uneven.controllers.base import underactuated_torque

            qg = np.array(q, dtype=float)
            if settings.phi_d is not None and 1 not in mode.locked:
                qg[1] = settings.phi_d
            qg[NB:] = theta
            rest = np.zeros(model.nv)
            tau_g = underactuated_torque(model.terms(qg, rest), mode, np.zeros(model.n_joints))
            running, _ = action_models(self.chain, goal, weights, limits, settings.knot_dt)
            x_goal = self.chain.to_x(qg, rest)
            value = (x_goal, stationary_lqr(self.chain, running, x_goal, tau_g)[1])
        self.problem = shooting_problem(self.chain, x0, goal, weights, limits, settings.knot_dt, self.knots, value)
        self.solver = crocoddyl.SolverBoxFDDP(self.problem)
        #: the lock values the goal was built at [m, rad]
        self.built = dict(self.chain.lock_values)
        self.t_solved: float | None = None
        self.xs: np.ndarray | None = None
        self.us: np.ndarray | None = None
        self.K: np.ndarray | None = None

    def drift(self, q: np.ndarray) -> float:
        """How far ``q``'s locked entries are from the values the goal was built at [m or rad]."""
        return max((abs(float(q[i]) - v) for i, v in self.built.items()), default=0.0)

    def move_locks(self, q: np.ndarray) -> None:
        """Set the model's fixed placements to ``q``'s locked entries, in place (no-op when unchanged).

        The placements are copied from the Pinocchio model built at those values, so the Crocoddyl model
        is exactly the one a fresh build would give (the same joints, bodies and inertias).
        """
        values = {i: float(q[i]) for i in self.chain.lock_values}
        if values == self.chain.lock_values:
            return
        fresh = self.chain.build(values)
        for j in range(fresh.njoints):
            self.chain.pin_model.jointPlacements[j] = fresh.jointPlacements[j]
        self.chain.lock_values.update(values)

    def take_solution(self, other: _ModeProblem) -> None:
        """Continue ``other``'s solution (same mode, so the same state and control spaces): a warm start."""
        self.t_solved, self.xs, self.us, self.K = other.t_solved, other.xs, other.us, other.K

    def closed_loop_rollout(self, x: np.ndarray, shift: int) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """The previous solution's policy, shifted by ``shift`` knots, rolled out from ``x``: a feasible warm start.

        Knot ``k`` applies ``us[k + shift] - K[k + shift] (x_k - xs[k + shift])`` (clipped to the bounds);
        past the previous horizon, its last knot's policy.
        """
        models, datas = self.problem.runningModels, self.problem.runningDatas
        lb, ub = models[0].u_lb, models[0].u_ub
        xs, us = [x.copy()], []
        last = len(self.us) - 1
        for k in range(self.knots):
            j = min(k + shift, last)
            u = np.clip(self.us[j] - self.K[j] @ (xs[-1] - self.xs[j]), lb, ub)
            models[k].calc(datas[k], xs[-1], u)
            us.append(u)
            xs.append(np.array(datas[k].xnext))
        return xs, us

    def warm_controls(self, shift: int, tau_hold: np.ndarray) -> list[np.ndarray]:
        """The previous controls shifted by ``shift`` knots (the last held), or ``tau_hold`` [N m] throughout."""
        if self.us is None:
            return [self.chain.control(tau_hold) for _ in range(self.knots)]
        us = list(self.us[shift:]) + [self.us[-1]] * min(shift, self.knots)
        return [np.array(u) for u in us[: self.knots]]


class MpcController:
    """Receding-horizon box-FDDP with Riccati feedback between solves (see the module docstring).

    Args:
        settings: horizon, iterations and targets.
        model: the robot's model.
        limits: the run's :class:`~uneven.simulation.simulate.JointLimits`.
        falls: the run's fall criteria (the problem keeps within them), or ``None``.
    """

    name = "mpc"

    def __init__(self, settings: MpcSettings, model: PlanarModel, limits, falls=None) -> None:
        from uneven.ocp import require_crocoddyl
        from uneven.ocp.problem import Limits, Weights

        require_crocoddyl()
        self.settings = settings
        self.model = model
        self.limits = Limits.of(limits, falls, settings.friction)
        self.weights = replace(
            Weights(),
            torque=settings.torque_weight,
            terminal=settings.terminal_weight,
            contact=settings.contact_weight,
        )
        self.every = max(1, int(round(settings.replan_period / settings.knot_dt)))  # in knots
        self._problems: dict[tuple, _ModeProblem] = {}
        self._active: _ModeProblem | None = None
        #: box-FDDP iterations of each solve (for benchmarks)
        self.iterations_run: list[int] = []
        self._held: tuple[int, np.ndarray] | None = None

    def _problem(self, inp: ControlInput) -> _ModeProblem:
        """The problem of this sample's mode (its locked coordinates), built at the measured lock values."""
        key = tuple(sorted(inp.mode.locked))
        p = self._problems.get(key)
        if p is None or (p is not self._active and (p.drift(inp.q) > 0.0 or p.chain.lock_values != p.built)):
            p = self._problems[key] = self._build(inp)
        return p

    def _build(self, inp: ControlInput) -> _ModeProblem:
        """A new problem for this sample's mode, its locks and goal at the measured values."""
        return _ModeProblem(self.model, inp.mode, inp.q, self.settings, self.limits, self.weights)

    def _follow_locks(self, p: _ModeProblem, inp: ControlInput) -> _ModeProblem:
        """The active problem at the measured lock values: moved in place, or rebuilt warm past LOCK_REBUILD."""
        if p.drift(inp.q) <= LOCK_REBUILD:
            p.move_locks(inp.q)
            return p
        fresh = self._build(inp)
        fresh.take_solution(p)
        self._problems[tuple(sorted(inp.mode.locked))] = self._active = fresh
        return fresh

    def _solve(self, p: _ModeProblem, inp: ControlInput, x: np.ndarray) -> None:
        from uneven.ocp.solve import riccati_gains

        cold = p is not self._active or p.us is None
        if cold:
            p.us = None
            shift = 0
        else:
            shift = int(round((inp.t - p.t_solved) / self.settings.knot_dt))
        lb, ub = p.chain.control_bounds(self.limits.torque)
        tau_hold = np.clip(inp.terms.g[NB:], lb[p.chain.joints], ub[p.chain.joints])
        us = p.warm_controls(shift, tau_hold)
        p.problem.x0 = x
        if cold:  # the measured state held (infeasible; FDDP closes the gaps): a rollout of a hold would fall
            p.solver.solve([x.copy() for _ in range(p.knots + 1)], us, self.settings.first_iterations, False, 1e-9)
        elif self.settings.warm_start == "rollout":
            xs, us = p.closed_loop_rollout(x, shift)
            p.solver.solve(xs, us, self.settings.iterations, True, 1e-9)
        else:  # "shift": the previous trajectory shifted, from the measured state (FDDP closes the gap at knot 0)
            xs = list(p.xs[shift:]) + [p.xs[-1]] * min(shift, p.knots)
            xs = [x.copy(), *(np.array(v) for v in xs[1 : p.knots + 1])]
            p.solver.solve(xs, us, self.settings.iterations, False, 1e-9)
        p.xs, p.us = np.array(p.solver.xs), np.array(p.solver.us)
        # the solver's own gains where its last backward pass ran at the smallest regularisation (the usual
        # case of a warm start); recomputed without regularisation otherwise (riccati_gains)
        p.K = np.array(p.solver.K) if p.solver.preg <= p.solver.reg_min else riccati_gains(p.solver)
        p.t_solved = inp.t
        self._active = p
        self.iterations_run.append(int(p.solver.iter))

    def compute(self, inp: ControlInput) -> ControlOutput:
        """Joint torques [N m]: re-solve when due, then the current solution's policy at this sample."""
        p = self._problem(inp)
        x = p.chain.to_x(inp.q, inp.v)
        k = 0 if p.t_solved is None else int(np.floor((inp.t - p.t_solved) / self.settings.knot_dt + 1e-6))
        if p is not self._active or p.us is None or k >= self.every or k >= p.knots:
            if p is self._active:
                p = self._follow_locks(p, inp)
            self._solve(p, inp, x)
            k = 0
            self._held = None
        if self._held is not None and self._held[0] == k:
            tau = self._held[1]
        else:
            u = p.us[k] - p.K[k] @ (x - p.xs[k])
            tau = p.chain.joint_torque(u)
            self._held = (k, tau)
        if not np.all(np.isfinite(tau)):
            raise DivergenceError(inp.t, "torque", "mpc", f"box-FDDP returned {tau}")
        n = len(tau)
        return ControlOutput(tau=tau, thdd_ref=np.full(n, np.nan), base_ref=np.full(2, np.nan))


#: the scenario keys of ``controller.type = "mpc"``
KEYS = {
    "x_gd": Field("CoM target x_gd [m]", default=0.0),
    "phi_d_deg": Field(
        "foot-angle target phi_d [deg] (default: 90 on a rotating surface, none - the foot free - on a jointed toe)",
        default=None,
    ),
    "horizon": Field("receding horizon; knots knot_periods control periods apart [s]", default=0.3, **POSITIVE),
    "replan_period": Field(
        "time between solves (the policy in between); a whole number of knots (knot_periods control periods) [s]",
        default=0.01,
        **POSITIVE,
    ),
    "iterations": Field("box-FDDP iterations per solve [-]", "integer", default=1, low=1),
    "knot_periods": Field(
        "knot spacing of the horizon, in control periods (the torque is held over a knot) [-]",
        "integer",
        default=5,
        low=1,
    ),
    "contact_weight": Field(
        "weight of the barrier that keeps the contact force in its cone [1/(N^2 s)]", default=1e4, **POSITIVE
    ),
    "warm_start": Field(
        "warm start of a solve: the previous solution shifted (gaps closed by box-FDDP), or its policy rolled out",
        "choice",
        default="rollout",
        options=("rollout", "shift"),
    ),
    "friction": Field(
        "friction coefficient mu of the contact's cone F_z >= 0, |F_x| <= mu F_z (a barrier cost; 0.9: inside the "
        "closed loop's default failure.mu = 1) [-]",
        default=0.9,
        **POSITIVE,
    ),
    "first_iterations": Field(
        "box-FDDP iterations of the cold start, the first sample in a contact mode [-]",
        "integer",
        default=50,
        low=1,
    ),
    "torque_weight": Field("weight of the torque cost [1/(N^2 m^2 s)]", default=1e-3, **POSITIVE),
    "terminal_weight": Field(
        "multiplier of the CoM, foot, posture and velocity weights at the horizon's end [s] "
        "(only with terminal = weights)",
        default=100.0,
        **POSITIVE,
    ),
    "terminal": Field(
        "terminal cost: the stationary LQR's value function at the goal, or the weighted state terms",
        "choice",
        default="lqr",
        options=("lqr", "weights"),
    ),
}


def make(c: dict[str, Any], ctx: ControllerContext) -> MpcController:
    """The controller from its resolved keys (needs the ``ocp`` extra)."""
    from uneven.simulation.simulate import JointLimits

    phi_d = None if c["phi_d_deg"] is None else math.radians(c["phi_d_deg"])
    settings = MpcSettings(
        c["x_gd"],
        phi_d,
        c["horizon"],
        c["replan_period"],
        c["iterations"],
        ctx.control_period,
        c["first_iterations"],
        c["torque_weight"],
        c["terminal_weight"],
        c["terminal"],
        c["knot_periods"],
        c["friction"],
        c["warm_start"],
        c["contact_weight"],
    )
    return MpcController(settings, ctx.model, JointLimits.from_model(ctx.model), ctx.falls)


def resolve(c: dict[str, Any], ctx: ControllerContext) -> dict[str, Any]:
    """Fill the foot-angle target from the support, as the other balance controllers do."""
    from uneven.controllers.gains import foot_target_deg

    out = dict(c)
    if out["phi_d_deg"] is None:
        out["phi_d_deg"] = foot_target_deg(ctx.support)
    return out


TYPE = ControllerType("mpc", "receding-horizon box-FDDP on Crocoddyl (the ocp extra)", KEYS, make, resolve)
