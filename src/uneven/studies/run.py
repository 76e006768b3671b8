"""Run a scenario end to end: the Python API behind ``uneven run``.

Example::

    import uneven
    result = uneven.run("rotating-surface")
    result.trajectory.t          # [s]
    result.trajectory.com_x      # x_g [m]
    result.trajectory.phi        # foot angle [rad]
    result.summary["recovered"]
"""

from __future__ import annotations

import dataclasses
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uneven.controllers.base import Controller
from uneven.core.errors import ArgumentError, SimulationError
from uneven.model.planar import NB, XF
from uneven.scenarios.build import Setup, build
from uneven.scenarios.load import SCENARIO_ACCEPTED, load_scenario, with_overrides
from uneven.scenarios.overrides import check_overrides
from uneven.scenarios.schema import Scenario
from uneven.simulation.engine import CompiledPlant, notice, setup_unsupported, simulate_compiled
from uneven.simulation.metrics import nominal_posture, standing_of, summarize
from uneven.simulation.plants.base import Plant
from uneven.simulation.simulate import Trajectory, simulate


@dataclass
class RunResult:
    """A finished (or failed) run.

    Attributes:
        scenario: the validated scenario.
        setup: the objects the run was built from (model, support, controller).
        trajectory: the logged rows (partial if the run failed).
        summary: outcome metrics (:func:`uneven.simulation.metrics.summarize`).
        wall_time: wall-clock time of the simulation itself [s] (``simulate_wall_s`` in ``run.json``).
        error: the error that stopped the run, if any.
        plant: the plant the run was integrated on (e.g. its contact log); a
            :class:`~uneven.simulation.engine.CompiledPlant` on the compiled engine.
    """

    scenario: Scenario
    setup: Setup
    trajectory: Trajectory
    summary: dict[str, Any]
    wall_time: float
    error: SimulationError | None = None
    plant: Plant | None = None


def floor_relative(traj: Trajectory, setup: Setup) -> Trajectory:
    """``traj`` with its CoM relative to a moving floor (``x_g - s_x``, ``xdot_g - s_x'``): what the summary scores.

    The controller's targets are relative to the floor it stands on; without a
    ``support-motion`` on ``x`` this is ``traj`` itself.
    """
    motion = setup.support_motion
    if motion is None or not any(p.coordinate == "x" for p in motion.profiles):
        return traj
    s = np.array([motion.values(float(t)).get(XF, (0.0, 0.0)) for t in traj.t]).reshape(len(traj.t), 2)
    return dataclasses.replace(traj, com_x=traj.com_x - s[:, 0], com_xdot=traj.com_xdot - s[:, 1])


def make_plant(scenario: Scenario, setup: Setup) -> Plant:
    """The plant named by the scenario's ``plant`` key."""
    substeps = scenario.resolved["substeps"]
    if scenario.resolved["plant"] == "mujoco":
        from uneven.simulation.plants.mujoco_plant import MujocoContactPlant, MujocoPlant

        contact = scenario.resolved["contact"]
        if contact["model"] == "real":
            return MujocoContactPlant(setup.model, scenario.resolved["support"], contact, setup.pushes)
        return MujocoPlant(
            setup.model,
            scenario.resolved["support"],
            substeps,
            scenario.control_period,
            setup.pushes,
            setup.support_motion,
        )
    from uneven.simulation.plants.pinocchio_plant import PinocchioPlant

    return PinocchioPlant(setup.model, substeps, setup.pushes, setup.support_motion)


def simulate_setup(
    scenario: Scenario,
    setup: Setup,
    plant: Plant,
    controller: Controller | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Trajectory:
    """The Python engine's closed loop of a built scenario on ``plant``.

    Args:
        scenario: the scenario (its duration [s] and control period [s]).
        setup: what :func:`uneven.scenarios.build.build` made of it.
        plant: the plant to integrate (e.g. :func:`make_plant`'s).
        controller: the controller to run instead of ``setup.controller``.
        progress: called as ``progress(k, N)`` after each sample.
    """
    return simulate(
        setup.model,
        setup.controller if controller is None else controller,
        plant,
        setup.q0,
        setup.v0,
        setup.mode0,
        scenario.duration,
        scenario.control_period,
        setup.limits,
        progress,
        setup.falls,
    )


def run(
    scenario: str | Path | Scenario,
    overrides: list[str] | str | None = None,
    progress: Callable[[int, int], None] | None = None,
    raise_on_failure: bool = True,
) -> RunResult:
    """Load (if needed), build and simulate a scenario.

    Args:
        scenario: a built-in name, a path to a scenario file, or a loaded scenario.
        overrides: ``KEY=VALUE`` strings, as ``--set`` on the command line (one
            string is one override); applied to a loaded scenario too.
        progress: called as ``progress(k, N)`` after each control period.
        raise_on_failure: re-raise a :class:`SimulationError`; if False, return
            the partial run with ``error`` set and the failure in the summary.

    Raises:
        ArgumentError: an argument of the wrong type (also a :class:`TypeError`).
        InputError: a bad scenario file, key or value.
        SimulationError: the run stopped (if ``raise_on_failure``).
    """
    overrides = check_overrides("uneven.run", overrides)
    if isinstance(scenario, Scenario):
        scenario = with_overrides(scenario, overrides)
    elif isinstance(scenario, (str, os.PathLike)) and not isinstance(scenario, bool):
        scenario = load_scenario(scenario, overrides)
    else:
        raise ArgumentError("uneven.run", "scenario", scenario, SCENARIO_ACCEPTED + ", or a Scenario")
    if progress is not None and not callable(progress):
        raise ArgumentError("uneven.run", "progress", progress, "None or a function progress(k, N)")
    if not isinstance(raise_on_failure, bool):
        raise ArgumentError("uneven.run", "raise_on_failure", raise_on_failure, "True or False")
    if scenario.resolved.get("model") == "spatial":
        from uneven.studies.spatial_run import run_spatial

        return run_spatial(scenario, progress, raise_on_failure)  # type: ignore[return-value]
    setup = build(scenario)
    compiled = scenario.resolved.get("engine") == "compiled"
    if compiled and (why := setup_unsupported(setup)) is not None:  # e.g. a part added after this engine
        notice(why)
        compiled = False
        scenario.resolved["engine"] = "python"
    plant = CompiledPlant(scenario.resolved["substeps"]) if compiled else make_plant(scenario, setup)
    start = time.perf_counter()
    error: SimulationError | None = None
    try:
        if compiled:
            traj = simulate_compiled(
                setup, scenario.duration, scenario.control_period, scenario.resolved["substeps"], progress
            )
        else:
            traj = simulate_setup(scenario, setup, plant, progress=progress)
    except SimulationError as exc:
        if raise_on_failure:
            raise
        error, traj = exc, exc.trajectory
    wall = time.perf_counter() - start
    joint_names = [j.name for j in scenario.robot.joints]
    relative = floor_relative(traj, setup)
    nominal = nominal_posture(scenario.resolved["controller"], setup.q0[NB:], joint_names)
    summary = summarize(
        relative,
        scenario.resolved["controller"],
        joint_names,
        scenario.resolved["robot_options"]["torque_limits"],
        scenario.resolved["recovery"],
        standing_of(setup.model, relative, nominal, setup.limits),
    )
    return RunResult(scenario, setup, traj, summary, wall, error, plant)
