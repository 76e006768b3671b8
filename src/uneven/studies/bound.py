"""One point of ``uneven bound``: search for a recovering trajectory, then verify it in uneven's simulator.

For a scenario (one point of the grid) :func:`bound_point`:

1. builds the balance problem (:mod:`uneven.ocp.problem`) in the initial
   contact mode, with the scenario's torque limits, joint ranges and targets
   (``x_gd`` and, where the scenario's controller has one, ``phi_d``);
2. for each horizon of :data:`HORIZONS` and each initial guess (the initial
   state held with its gravity torques; the run of the scenario's own
   controller, as simulated), solves it with box-FDDP (at most
   :data:`MAX_ITER` iterations); then, if none verified, from the run of every
   other registered controller type (``mpc`` excepted) that recovers the
   point (a controller's recovery is a certificate the search must not
   miss): first its run as it is, over the whole duration, with the
   problem's Riccati gains about it (0 iterations: box-FDDP's backward pass
   only), then replayed as it is (its torques as a feed-forward policy, no
   feedback: status ``replay``; it recovers whenever the controller's run
   does, since both run on the same plant), and later optimised from it over
   each horizon of :data:`CERTIFICATE_HORIZONS`;
3. runs uneven's own simulator (same plant, period, saturation, joint
   ranges, fall criteria) with the solution's policy
   (:class:`~uneven.ocp.policy.PolicyController`), and stops at the first
   attempt whose run is *recovered* in the scenario's strict sense.

A point is **recoverable** only if such a verified run exists: a found
trajectory proves recoverability, a failed search proves nothing, so the
recoverable set is an inner estimate. When the robot changes contact mode
during the verification (the jointed toe's heel strike), the policy
re-plans from the state after the event in the new mode (hold guess, the
longest horizon, at most the time left).
"""

from __future__ import annotations

import os
import resource
import time
from collections.abc import Iterator
from dataclasses import replace
from typing import Any

import numpy as np

from uneven.controllers.base import ControlInput
from uneven.core.errors import PostureError, SimulationError, UnevenError
from uneven.model.planar import NB, PHI
from uneven.ocp import require_crocoddyl
from uneven.ocp.chain import ModeChain
from uneven.ocp.policy import PolicyController
from uneven.ocp.problem import Goal, Limits, Weights, balanced_posture, shooting_problem
from uneven.ocp.solve import Guess, Solution, hold_guess, solve, trajectory_guess
from uneven.scenarios.build import Setup, build
from uneven.scenarios.schema import Scenario
from uneven.simulation.metrics import summarize, targets
from uneven.studies.sweep.row import Column, Outcome, flatten
from uneven.studies.sweep.spec import Task

#: horizons tried, in order [s]
HORIZONS = (0.8, 1.6)
#: horizons tried from another controller's recovering run [s]
CERTIFICATE_HORIZONS = (1.6, 2.4)
#: box-FDDP iterations per attempt
MAX_ITER = 100
#: the weights of every attempt
WEIGHTS = Weights()

#: columns ``uneven bound`` adds to a sweep's
BOUND_COLUMNS = [
    Column("recoverable", "bool", "-", "a solution's policy recovered in uneven's simulator (inner estimate)"),
    Column("solver_status", "str", "-", "box-FDDP of the recorded attempt: converged | not converged | error"),
    Column("solver_iterations", "int", "-", "box-FDDP iterations of the recorded attempt"),
    Column("solver_cost", "float", "-", "final cost of the recorded attempt"),
    Column("solver_gap", "float", "-", "largest gap between knots (dynamic infeasibility) at the end"),
    Column("solver_guess", "str", "-", "initial guess of the recorded attempt: hold | controller:<type>"),
    Column("solver_horizon", "float", "s", "horizon of the recorded attempt"),
    Column("attempts", "int", "-", "(horizon, guess) attempts solved and verified until one recovered"),
    Column("verification", "str", "-", "status of the verification run: recovered | not recovered | failed"),
]


def _limits(setup: Setup) -> Limits:
    return Limits.of(setup.limits, setup.falls)


def goal_of(scenario: Scenario, setup: Setup, q: np.ndarray) -> Goal:
    """The balance targets of the scenario's controller, with the balanced posture nearest ``q``."""
    tg = targets(scenario.resolved["controller"], [j.name for j in scenario.robot.joints])
    theta = balanced_posture(setup.model, q, tg["x_gd"], tg["phi_d"])
    return Goal(x_gd=tg["x_gd"], phi_d=tg["phi_d"], theta_ref=tuple(theta))


def goal_state(chain: ModeChain, q: np.ndarray, goal: Goal) -> np.ndarray:
    """The goal as a Crocoddyl state of ``chain``: balanced posture, foot at its target, at rest."""
    qg = np.array(q, dtype=float)
    if goal.phi_d is not None and PHI not in chain.mode.locked:
        qg[PHI] = goal.phi_d
    qg[NB:] = goal.theta_ref
    return chain.to_x(qg, np.zeros_like(qg))


class Planner:
    """Solves the balance problem of one scenario and wraps solutions as policies."""

    def __init__(self, scenario: Scenario, setup: Setup, weights: Weights = WEIGHTS) -> None:
        self.scenario = scenario
        self.setup = setup
        self.weights = weights
        self.limits = _limits(setup)
        self.dt = scenario.control_period

    def attempt(
        self,
        q: np.ndarray,
        v: np.ndarray,
        mode: Any,
        horizon: float,
        guess: str,
        t0: float = 0.0,
        traj: Any = None,
        max_iter: int = MAX_ITER,
    ) -> tuple[Solution, PolicyController]:
        """Solve from ``(q, v)`` in ``mode`` over ``horizon`` [s] from guess ``hold`` or a recorded run."""
        chain = ModeChain(self.setup.model, mode, q)
        x0 = chain.to_x(q, v)
        knots = max(1, int(round(horizon / self.dt)))
        goal = goal_of(self.scenario, self.setup, q)
        problem = shooting_problem(chain, x0, goal, self.weights, self.limits, self.dt, knots)
        if traj is None:
            g = self.setup.model.terms(q, np.zeros_like(v)).g[NB:]
            initial: Guess = hold_guess(chain, x0, g, knots, self.limits.torque)
        else:
            initial = trajectory_guess(guess, chain, traj, knots)
        solution = solve(problem, chain, initial, max_iter, self.dt)
        policy = PolicyController(
            solution, problem.runningModels[0], goal_state(chain, q, goal), replan=self.replan, t0=t0
        )
        return solution, policy

    def replay(self, traj: Any, guess: str) -> tuple[Solution, PolicyController]:
        """A recorded run as a feed-forward policy (its torques, no feedback; 0 iterations, status ``replay``)."""
        setup = self.setup
        chain = ModeChain(setup.model, setup.mode0, setup.q0)
        knots = max(1, int(round(self.scenario.duration / self.dt)))
        initial = trajectory_guess(guess, chain, traj, knots)
        goal = goal_of(self.scenario, setup, setup.q0)
        problem = shooting_problem(chain, initial.xs[0], goal, self.weights, self.limits, self.dt, knots)
        # one knot more: the run's own torque at its last sample (the one it would apply next), so that the
        # replay's last row is the run's too
        last = chain.control(traj.tau[min(knots, len(traj.tau) - 1)])
        solution = Solution(
            chain=chain,
            guess=guess,
            xs=np.vstack([initial.xs, initial.xs[-1:]]),
            us=np.vstack([initial.us, last]),
            K=np.zeros((knots + 1, chain.nu, 2 * chain.nq)),
            converged=False,
            iterations=0,
            cost=float(problem.calc(list(initial.xs), list(initial.us))),
            gap=0.0,
            dt=self.dt,
            status_text="replay",
        )
        policy = PolicyController(solution, problem.runningModels[0], goal_state(chain, setup.q0, goal), t0=0.0)
        return solution, policy

    def replan(self, inp: ControlInput) -> PolicyController:
        """A new policy from the sample after a mode change, in the new mode."""
        left = self.scenario.duration - inp.t
        horizon = max(self.dt, min(max(HORIZONS), left))
        return self.attempt(inp.q, inp.v, inp.mode, horizon, "hold", t0=inp.t)[1]


def verify(scenario: Scenario, setup: Setup, policy: PolicyController) -> tuple[dict[str, Any], dict | None]:
    """Run uneven's simulator with ``policy``; the summary and the failure (if the run stopped)."""
    from uneven.simulation.simulate import simulate
    from uneven.studies.run import make_plant

    s = replace(setup, controller=policy)
    failure = None
    try:
        traj = simulate(
            s.model,
            s.controller,
            make_plant(scenario, s),
            s.q0,
            s.v0,
            s.mode0,
            scenario.duration,
            scenario.control_period,
            s.limits,
            None,
            s.falls,
        )
    except SimulationError as exc:
        traj, failure = exc.trajectory, exc.as_dict()
    summary = summarize(
        traj,
        scenario.resolved["controller"],
        [j.name for j in scenario.robot.joints],
        scenario.resolved["robot_options"]["torque_limits"],
        scenario.resolved["recovery"],
    )
    return summary, failure


def _controller_runs(scenario: Scenario) -> Iterator[tuple[str, Any]]:
    """The recovering runs of every other registered controller type on this point (slowest last, mpc never)."""
    from uneven.controllers.registry import CONTROLLER_TYPES
    from uneven.scenarios.load import load_scenario
    from uneven.studies.run import run

    own = scenario.resolved["controller"]["type"]
    for name in CONTROLLER_TYPES:
        if name in (own, "mpc"):
            continue
        try:
            # on the Python engine, the one the verification runs on, so that a replay is exact
            overrides = [*scenario.overrides, f"controller.type={name}", "engine=python"]
            other = load_scenario(scenario.source, overrides)
            result = run(other, raise_on_failure=False)
        except UnevenError:
            continue
        if result.summary.get("recovered"):
            yield f"controller:{name}", result.trajectory


def _attempts(scenario: Scenario, own: Any) -> Iterator[tuple[float, str, Any, int]]:
    """(horizon [s], guess name, trajectory or None, iterations), in the order tried."""
    own_name = f"controller:{scenario.resolved['controller']['type']}"
    yield HORIZONS[0], "hold", None, MAX_ITER
    yield HORIZONS[0], own_name, own, MAX_ITER
    # every point another controller recovers is a certificate: its run itself with the problem's
    # Riccati gains about it (0 iterations, the whole run), then (below) optimised from it
    certificates = list(_controller_runs(scenario))
    for name, traj in certificates:
        yield scenario.duration + scenario.control_period, name, traj, 0  # one knot past the last sample
        yield scenario.duration, name.replace("controller:", "replay:"), traj, -1
    for horizon in HORIZONS[1:]:
        yield horizon, "hold", None, MAX_ITER
        yield horizon, own_name, own, MAX_ITER
    for name, traj in certificates:
        for horizon in CERTIFICATE_HORIZONS:
            yield horizon, name, traj, MAX_ITER


def bound_point(scenario: Scenario) -> dict[str, Any]:
    """Search and verify one point; the row's metric columns (those of the recorded verification run)."""
    from uneven.studies.run import run

    setup = build(scenario)
    planner = Planner(scenario, setup)
    own = run(scenario, raise_on_failure=False).trajectory
    record: dict[str, Any] = {}
    attempts = 0
    for horizon, name, traj, max_iter in _attempts(scenario, own):
        attempts += 1
        try:
            if max_iter < 0:
                solution, policy = planner.replay(traj, name)
            else:
                solution, policy = planner.attempt(
                    setup.q0, setup.v0, setup.mode0, horizon, name, traj=traj, max_iter=max_iter
                )
        except (ValueError, np.linalg.LinAlgError, RuntimeError, require_crocoddyl().Exception) as exc:
            record = {
                **flatten({}, None),
                "solver_status": "error",
                "solver_guess": name,
                "solver_horizon": horizon,
                "verification": f"not run: {type(exc).__name__}: {exc}"[:200],
            }
            continue
        summary, failure = verify(scenario, setup, policy)
        metrics = flatten(summary, failure)
        record = {
            **metrics,
            "solver_status": solution.status,
            "solver_iterations": solution.iterations,
            "solver_cost": solution.cost,
            "solver_gap": solution.gap,
            "solver_guess": name,
            "solver_horizon": horizon,
            "verification": metrics["status"],
        }
        if metrics["status"] == "recovered":
            record["recoverable"] = True
            record["attempts"] = attempts
            return record
    record["recoverable"] = False
    record["attempts"] = attempts
    return record


def bound_task(task: Task) -> Outcome:
    """One point of ``uneven bound`` (a sweep task): :func:`bound_point` on the task's scenario."""
    from uneven.scenarios.load import load_scenario

    start = time.perf_counter()
    try:
        metrics = bound_point(load_scenario(task.scenario, list(task.overrides)))
    except PostureError as exc:
        metrics = {
            **flatten(
                {},
                {
                    "reason": "posture",
                    "time": 0.0,
                    "quantity": "initial posture",
                    "where": "initial.solve",
                    "detail": str(exc),
                },
            ),
            "recoverable": False,
            "verification": "not run",
        }
    except UnevenError as exc:
        metrics = {
            **flatten(
                {}, {"reason": "error", "time": 0.0, "quantity": type(exc).__name__, "where": "", "detail": str(exc)}
            ),
            "recoverable": False,
            "verification": "not run",
        }
    wall = time.perf_counter() - start
    row = {"run_index": task.index, **task.values, **metrics}
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    return Outcome(row, os.getpid(), wall, None, peak)


__all__ = ["BOUND_COLUMNS", "HORIZONS", "MAX_ITER", "Planner", "bound_point", "bound_task", "goal_of", "verify"]
