"""One point of ``uneven bound``: an optimal-control certificate of its own, or an outer argument, or "unknown".

For a scenario (one point of the grid) :func:`bound_point`:

1. builds the balance problem (:mod:`uneven.ocp.problem`) in the initial
   contact mode, with the scenario's torque limits, joint ranges, targets
   (``x_gd`` and, where the scenario's controller has one, ``phi_d``) and the
   contact's friction cone (``F_z >= 0``, ``|F_x| <= mu F_z`` with ``mu`` the
   scenario's ``failure.mu``, the closed loop's contact criterion), knots :data:`KNOT_PERIODS` control periods apart;
2. solves it with box-FDDP (the cone a barrier cost) from the seeds of :func:`_attempts`, in order: the
   solution at the next easier tilt (continuation: :func:`ladder`, from upright in steps of
   :data:`LADDER_STEP`; the hold of the initial state with its gravity torques at the first step); the run
   of the scenario's own controller (a seed only: the result must converge); then the longer horizons of
   :data:`HORIZONS`, each seeded by the previous horizon's best solution. Where a converged box-FDDP
   solution does not certify, mim-solvers' CSQP (the cone and the torque limits as constraints) runs
   from it for :data:`POLISH_ITER` iterations (``--solver box-fddp`` or ``csqp``: one of them alone);
3. runs uneven's own closed loop (same plant, period, saturation, joint
   ranges, fall criteria) with each *converged* solution's policy
   (:class:`~uneven.ocp.policy.PolicyController`) and stops at the first whose
   run is *recovered* in the scenario's strict sense and whose contact force
   pushes and stays in the friction cone at every sample (:func:`contact_check`).

The point is then ``recoverable``: certified by its own solution. A point no attempt certifies is
``unknown``: an unconverged or unverified solve is never evidence, and ``not recoverable`` needs a sound
outer argument, none of which was found to hold on this problem (docs/method.md, "The outer estimate",
says what was tried). A controller's run is never a certificate, only a seed, and the table names the
seed of the recorded attempt.
"""

from __future__ import annotations

import math
import os
import resource
import time
from collections.abc import Iterator
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from uneven.controllers.base import ControlInput
from uneven.core.errors import PostureError, SimulationError, UnevenError
from uneven.model.planar import NB, PHI
from uneven.ocp import require_crocoddyl
from uneven.ocp.chain import ModeChain, contact_force
from uneven.ocp.policy import PolicyController, stationary_lqr
from uneven.ocp.problem import Goal, Limits, Weights, action_models, balanced_posture, shooting_problem
from uneven.ocp.solve import Guess, Solution, hold_guess, solution_guess, solve, trajectory_guess
from uneven.scenarios.build import Setup, build
from uneven.scenarios.schema import Scenario
from uneven.simulation.metrics import summarize, targets
from uneven.studies.sweep.row import Column, Outcome, flatten
from uneven.studies.sweep.spec import Task

#: horizons tried, in order [s]; each longer one is seeded by the previous one's best solution
HORIZONS = (0.8, 1.6)
#: knot spacing in control periods (the 2-ms period: at 4 and 10 ms box-FDDP diverges from 92 deg; docs/method.md)
KNOT_PERIODS = 1
#: solver iterations per attempt
MAX_ITER = 60
#: CSQP iterations of the polish of a box-FDDP solution
POLISH_ITER = 10
#: step of the continuation in the initial tilt [deg] (the README grid's)
LADDER_STEP = 0.25
#: the weights of every attempt
WEIGHTS = Weights()
#: the solver settings ``uneven bound --solver`` knows: box-FDDP, then CSQP from its result where it stalls or
#: its policy breaks the contact (default); one of them alone
SOLVER_CHOICES = ("box-fddp+csqp", "box-fddp", "csqp")
#: the default solver
SOLVER = "box-fddp+csqp"
#: the three answers of the map
RECOVERABLE, NOT_RECOVERABLE, UNKNOWN = "recoverable", "not recoverable", "unknown"

#: columns ``uneven bound`` adds to a sweep's
BOUND_COLUMNS = [
    Column("bound", "str", "-", "recoverable (own certificate) | unknown (no certificate; no outer argument holds)"),
    Column("recoverable", "bool", "-", "certified: a converged solution's policy recovered in uneven's closed loop"),
    Column(
        "solver",
        "str",
        "-",
        "solver of the recorded attempt: box-fddp | csqp (from box-FDDP's result: the seed is still named)",
    ),
    Column("solver_status", "str", "-", "how it stopped: converged | not converged | error"),
    Column("solver_iterations", "int", "-", "solver iterations of the recorded attempt"),
    Column("solver_cost", "float", "-", "final cost of the recorded attempt"),
    Column("solver_gap", "float", "-", "largest gap between knots (dynamic infeasibility) at the end"),
    Column("solver_violation", "float", "N", "largest contact-constraint violation at the end (csqp)"),
    Column(
        "seed", "str", "-", "initial guess of the recorded attempt: hold | tilt:<deg> | controller:<type> | horizon:<s>"
    ),
    Column("solver_horizon", "float", "s", "horizon of the recorded attempt"),
    Column("attempts", "int", "-", "(horizon, seed) attempts solved until one was certified"),
    Column(
        "verification",
        "str",
        "-",
        "the closed loop of the recorded attempt: recovered | not recovered | failed | contact | not run",
    ),
    Column("min_contact_fz", "float", "N", "smallest normal contact force of the verification run"),
    Column("max_friction_ratio", "float", "-", "largest |F_x| / F_z of the verification run"),
    Column("cpu_s", "float", "s", "CPU time of the point (process time of its worker)"),
]


def friction_of(scenario: Scenario) -> float | None:
    """The passive contact's friction coefficient [-]: the fall criterion's ``failure.mu`` (``None``: inf, no cone)."""
    mu = float(scenario.resolved["failure"]["mu"])
    return mu if math.isfinite(mu) else None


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


@dataclass
class Attempt:
    """One solve: its horizon [s], seed name, solution and policy (``None`` if the solve raised)."""

    horizon: float
    seed: str
    solution: Solution | None
    policy: PolicyController | None
    error: str | None = None


class Planner:
    """Solves the balance problem of one scenario and wraps solutions as policies.

    Args:
        scenario: the point.
        setup: its built objects.
        weights: the cost weights.
        solver: one of :data:`SOLVER_CHOICES`.
        knot_periods: knot spacing in control periods.
    """

    def __init__(
        self,
        scenario: Scenario,
        setup: Setup,
        weights: Weights = WEIGHTS,
        solver: str = SOLVER,
        knot_periods: int = KNOT_PERIODS,
    ) -> None:
        self.scenario = scenario
        self.setup = setup
        self.weights = weights
        self.solver = solver
        #: the solver of a first solve
        self.first = "csqp" if solver == "csqp" else "box-fddp"
        self.limits = Limits.of(setup.limits, setup.falls, friction_of(scenario))
        self.stride = knot_periods
        self.dt = scenario.control_period * knot_periods

    def knots(self, horizon: float) -> int:
        """Knots of a horizon [s]."""
        return max(1, int(round(horizon / self.dt)))

    def attempt(
        self,
        q: np.ndarray,
        v: np.ndarray,
        mode: Any,
        horizon: float,
        seed: str,
        guess: Guess | None = None,
        t0: float = 0.0,
        max_iter: int | None = None,
        method: str | None = None,
    ) -> tuple[Solution, PolicyController]:
        """Solve from ``(q, v)`` in ``mode`` over ``horizon`` [s] from ``guess`` (``None``: the hold).

        ``method``: the solver (default: the first of this planner's setting); ``max_iter``: default :data:`MAX_ITER`.
        """
        max_iter = MAX_ITER if max_iter is None else max_iter
        chain = ModeChain(self.setup.model, mode, q)
        x0 = chain.to_x(q, v)
        knots = self.knots(horizon)
        goal = goal_of(self.scenario, self.setup, q)
        method = self.first if method is None else method
        x_goal = goal_state(chain, q, goal)
        # the terminal cost is the stationary LQR's value function at the goal: the policy hands over to that
        # LQR after the last knot, so the plan ends where the LQR's cost-to-go is least
        running, _ = action_models(chain, goal, self.weights, self.limits, self.dt)
        P = stationary_lqr(chain, running, x_goal, _rest_torque(chain, x_goal))[1]
        problem = shooting_problem(
            chain, x0, goal, self.weights, self.limits, self.dt, knots, (x_goal, P), constrained=method == "csqp"
        )
        if guess is None:
            g = self.setup.model.terms(q, np.zeros_like(v)).g[NB:]
            guess = hold_guess(chain, x0, g, knots, self.limits.torque)
        solution = solve(problem, chain, replace(guess, name=seed), max_iter, self.dt, method)
        policy = PolicyController(solution, problem.runningModels[0], x_goal, replan=self.replan, t0=t0)
        return solution, policy

    def chain0(self) -> ModeChain:
        """The chain of the initial mode."""
        return ModeChain(self.setup.model, self.setup.mode0, self.setup.q0)

    def replan(self, inp: ControlInput) -> PolicyController:
        """A new policy from the sample after a mode change, in the new mode."""
        left = self.scenario.duration - inp.t
        horizon = max(self.dt, min(HORIZONS[0], left))
        return self.attempt(inp.q, inp.v, inp.mode, horizon, "hold", t0=inp.t)[1]


def _rest_torque(chain: ModeChain, x_goal: np.ndarray) -> np.ndarray:
    """The joint torques [N m] that hold the goal at rest (its gravity torques, the passive coordinates free)."""
    from uneven.controllers.base import underactuated_torque

    q, v = chain.from_x(x_goal)
    return underactuated_torque(chain.model.terms(q, v), chain.mode, np.zeros(len(chain.joints)))


def contact_check(setup: Setup, traj: Any, mu: float | None) -> tuple[float, float, str | None]:
    """The contact force along a run: smallest ``F_z`` [N], largest ``|F_x| / F_z``, and the first violation.

    At every sample, the force :func:`uneven.ocp.chain.contact_force` of the accelerations the plant's
    dynamics give with the torque applied over the period that starts there; a violation is ``F_z < 0``
    or ``|F_x| > mu F_z`` (``mu`` ``None``: no friction bound), named with its time. The closed loop stops
    a run on the same criteria (``failure.min_normal_force``, ``failure.mu``); this records the extremes.
    """
    model = setup.model
    fz_min, ratio_max, first = math.inf, 0.0, None
    for k in range(len(traj.tau)):
        q, v = traj.q[k], traj.v[k]
        tau = np.concatenate([np.zeros(NB), traj.tau[k]])
        locked = setup.mode0.locked if traj.mode[k] == setup.mode0.name else _mode_locked(setup, traj.mode[k])
        a = model.forward_dynamics(q, v, tau, locked)
        fx, fz = contact_force(model, q, v, a)
        fz_min = min(fz_min, fz)
        ratio = abs(fx) / fz if fz > 0 else math.inf
        ratio_max = max(ratio_max, ratio)
        if first is None and (fz < 0.0 or (mu is not None and abs(fx) > mu * fz)):
            first = f"t={traj.t[k]:.3f} s: F_x={fx:.2f} N, F_z={fz:.2f} N (mu={mu:g})"
    return fz_min, ratio_max, first


def _mode_locked(setup: Setup, name: str) -> tuple[int, ...]:
    flat = getattr(setup.support, "flat_mode", None)
    if flat is not None and flat().name == name:
        return flat().locked
    return setup.mode0.locked


def verify(
    scenario: Scenario, setup: Setup, policy: PolicyController
) -> tuple[dict[str, Any], dict | None, tuple[float, float, str | None]]:
    """Run uneven's closed loop with ``policy``: the summary, the failure (if it stopped) and the contact check."""
    from uneven.simulation.engine import setup_unsupported, simulate_compiled
    from uneven.simulation.simulate import simulate
    from uneven.studies.run import make_plant

    s = replace(setup, controller=policy)
    failure = None
    compiled = scenario.resolved.get("engine") == "compiled" and setup_unsupported(s) is None
    try:
        if compiled:
            traj = simulate_compiled(
                s, scenario.duration, scenario.control_period, scenario.resolved["substeps"], controller=policy
            )
        else:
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
    return summary, failure, contact_check(setup, traj, friction_of(scenario))


#: solutions of the continuation, per process: (scenario file, other overrides, horizon, solver, tilt) -> Solution
_LADDER: dict[tuple, Solution] = {}


def _tilt_overrides(scenario: Scenario) -> tuple[str, ...]:
    return tuple(o for o in scenario.overrides if not o.replace(" ", "").startswith("initial.phi_deg="))


def _ladder_key(scenario: Scenario, horizon: float, solver: str, tilt: float) -> tuple:
    return (str(scenario.source), _tilt_overrides(scenario), horizon, solver, round(tilt, 9))


def ladder(scenario: Scenario, horizon: float, solver: str) -> tuple[str, Solution] | None:
    """The continuation's seed: the solution at the tilt one :data:`LADDER_STEP` easier than this point's.

    The ladder's tilts are ``phi_d + j LADDER_STEP`` [deg] (``j = 1, 2, ...``, on this point's side, short
    of its tilt): the first solved from the hold, each next one from the previous one's solution. Its
    solutions are kept for the process (a point on the ladder keeps its own tilt-seeded solution there
    too), so the points of a grid share them; the result is the same whichever point computed them
    first. ``None`` where this point is within one step of upright.
    """
    from uneven.scenarios.load import load_scenario

    phi_d = targets(scenario.resolved["controller"], [j.name for j in scenario.robot.joints])["phi_d"]
    if phi_d is None:
        return None
    target = float(scenario.resolved["initial"]["phi_deg"])
    upright = math.degrees(phi_d)
    side = math.copysign(1.0, target - upright)
    steps = int(math.ceil(abs(target - upright) / LADDER_STEP - 1e-9)) - 1
    if steps < 1:
        return None
    previous: Solution | None = None
    for k in range(1, steps + 1):
        tilt = round(upright + side * LADDER_STEP * k, 9)
        key = _ladder_key(scenario, horizon, solver, tilt)
        sol = _LADDER.get(key)
        if sol is None:
            sc = load_scenario(scenario.source, [*_tilt_overrides(scenario), f"initial.phi_deg={tilt}"])
            setup = build(sc)
            planner = Planner(sc, setup, solver=solver)
            x0 = planner.chain0().to_x(setup.q0, setup.v0)
            guess = None if previous is None else solution_guess("ladder", previous, x0, planner.knots(horizon))
            sol = planner.attempt(setup.q0, setup.v0, setup.mode0, horizon, "ladder", guess)[0]
            _LADDER[key] = sol
        previous = sol
    return f"tilt:{tilt:g}", previous


def _on_ladder(scenario: Scenario) -> float | None:
    """This point's tilt [deg] if it is one of the ladder's, else ``None``."""
    phi_d = targets(scenario.resolved["controller"], [j.name for j in scenario.robot.joints])["phi_d"]
    if phi_d is None:
        return None
    tilt = float(scenario.resolved["initial"]["phi_deg"])
    j = abs(tilt - math.degrees(phi_d)) / LADDER_STEP
    return tilt if abs(j - round(j)) < 1e-9 and round(j) >= 1 else None


def _own_run(scenario: Scenario) -> Any:
    from uneven.studies.run import run

    return run(scenario, raise_on_failure=False).trajectory


def _attempts(planner: Planner, scenario: Scenario, solved: list[Attempt]) -> Iterator[tuple[float, str, Any]]:
    """(horizon [s], seed name, guess or None for the hold), in the order tried; ``solved`` holds the results.

    The continuation's seed where there is one (else the hold), the scenario's own controller's run, then
    each longer horizon from the best solution of the previous one.
    """
    setup = planner.setup
    x0 = planner.chain0().to_x(setup.q0, setup.v0)
    h0 = HORIZONS[0]
    step = ladder(scenario, h0, planner.solver)
    if step is not None:
        yield h0, step[0], solution_guess(step[0], step[1], x0, planner.knots(h0))
    else:
        yield h0, "hold", None
    own = f"controller:{scenario.resolved['controller']['type']}"
    yield h0, own, trajectory_guess(own, planner.chain0(), _own_run(scenario), planner.knots(h0), planner.stride)
    for shorter, horizon in zip(HORIZONS, HORIZONS[1:], strict=False):
        done = [a for a in solved if a.solution is not None and a.horizon == shorter]
        if not done:
            continue
        best = min(done, key=lambda a: (not a.solution.converged, a.solution.cost))
        name = f"horizon:{shorter:g}"
        yield horizon, name, solution_guess(name, best.solution, x0, planner.knots(horizon))


def bound_point(scenario: Scenario, solver: str = SOLVER) -> dict[str, Any]:
    """Certify one point, or bound it from outside, or leave it unknown; the row's columns."""
    start = time.process_time()
    setup = build(scenario)
    planner = Planner(scenario, setup, solver=solver)
    record: dict[str, Any] = {}
    solved: list[Attempt] = []
    for horizon, seed, guess in _attempts(planner, scenario, solved):
        try:
            solution, policy = planner.attempt(setup.q0, setup.v0, setup.mode0, horizon, seed, guess)
        except (ValueError, np.linalg.LinAlgError, RuntimeError, require_crocoddyl().Exception) as exc:
            solved.append(Attempt(horizon, seed, None, None, f"{type(exc).__name__}: {exc}"))
            if not record:
                record = {
                    **_solver_columns(None, planner.first, seed, horizon),
                    "verification": "not run: solver error",
                }
            continue
        solved.append(Attempt(horizon, seed, solution, policy))
        if seed.startswith("tilt:") and _on_ladder(scenario) is not None:
            _LADDER[_ladder_key(scenario, horizon, solver, _on_ladder(scenario))] = solution
        candidates = [(solution, policy)]
        while candidates:
            solution, policy = candidates.pop()
            if solution.converged:
                row = _verified(scenario, setup, solution, policy, seed, horizon)
                record = row
                if row["verification"] == "recovered":
                    break
            elif not record or record.get("verification", "").startswith("not run"):
                record = {
                    **flatten({}, None),
                    **_solver_columns(solution, solution.method, seed, horizon),
                    "verification": "not run: not converged",
                }
            if solver == "box-fddp+csqp" and solution.method == "box-fddp" and solution.converged:
                # the constrained solver from box-FDDP's solution, whose policy did not certify (e.g. it broke
                # the contact: the cone is only a barrier for box-FDDP)
                x0 = solution.xs[0]
                polish = solution_guess(seed, solution, x0, len(solution.us))
                try:
                    candidates.append(
                        planner.attempt(
                            setup.q0, setup.v0, setup.mode0, horizon, seed, polish, max_iter=POLISH_ITER, method="csqp"
                        )
                    )
                except (ValueError, np.linalg.LinAlgError, RuntimeError, require_crocoddyl().Exception):
                    pass
        if record.get("verification") == "recovered":
            break
    record["attempts"] = len(solved)
    certified = record.get("verification") == "recovered"
    record["recoverable"] = certified
    # no sound argument that proves a point of this problem not recoverable was found (docs/method.md,
    # "The outer estimate"): a point without a certificate is unknown
    record["bound"] = RECOVERABLE if certified else UNKNOWN
    record["cpu_s"] = time.process_time() - start
    return record


def _verified(
    scenario: Scenario, setup: Setup, solution: Solution, policy: PolicyController, seed: str, horizon: float
) -> dict[str, Any]:
    """The row of a converged solution's verification run."""
    summary, failure, (fz_min, ratio, violation) = verify(scenario, setup, policy)
    metrics = flatten(summary, failure)
    return {
        **metrics,
        **_solver_columns(solution, solution.method, seed, horizon),
        "verification": metrics["status"] if violation is None else f"contact: {violation}",
        "min_contact_fz": fz_min,
        "max_friction_ratio": ratio,
    }


def _solver_columns(solution: Solution | None, solver: str, seed: str, horizon: float) -> dict[str, Any]:
    if solution is None:
        return {"solver": solver, "solver_status": "error", "seed": seed, "solver_horizon": horizon}
    return {
        "solver": solution.method,
        "solver_status": solution.status,
        "solver_iterations": solution.iterations,
        "solver_cost": solution.cost,
        "solver_gap": solution.gap,
        "solver_violation": solution.violation,
        "seed": seed,
        "solver_horizon": horizon,
    }


def bound_task(task: Task, solver: str = SOLVER) -> Outcome:
    """One point of ``uneven bound`` (a sweep task): :func:`bound_point` on the task's scenario."""
    from uneven.scenarios.load import load_scenario

    start = time.perf_counter()
    try:
        metrics = bound_point(load_scenario(task.scenario, list(task.overrides)), solver)
    except UnevenError as exc:
        reason = "posture" if isinstance(exc, PostureError) else "error"
        metrics = {
            **flatten(
                {},
                {"reason": reason, "time": 0.0, "quantity": type(exc).__name__, "where": "", "detail": str(exc)},
            ),
            "recoverable": False,
            "bound": UNKNOWN,
            "verification": "not run",
        }
    wall = time.perf_counter() - start
    row = {"run_index": task.index, **task.values, **metrics}
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    return Outcome(row, os.getpid(), wall, None, peak)


__all__ = [
    "BOUND_COLUMNS",
    "HORIZONS",
    "MAX_ITER",
    "NOT_RECOVERABLE",
    "RECOVERABLE",
    "UNKNOWN",
    "Planner",
    "bound_point",
    "bound_task",
    "contact_check",
    "goal_of",
    "verify",
]
