"""Run a spatial scenario end to end (``uneven.run`` on ``model = "spatial"``).

The summary (``run.json``'s ``summary``): ``completed``, ``failure`` (reason,
time, criterion, value, bound, where), ``duration_simulated`` [s],
``final`` (stage coordinates [m, rad], the CoM in the support's top frame [m],
the largest joint speed [rad/s]), ``max_abs_tilt`` [rad], the drift
(``max_drift``: per constraint, the largest position [m or rad] and velocity
[m/s or rad/s] error of the logged states and before each projection), and
``status``: ``recovered`` (completed, and at the end every joint speed and
every stage rate at most :data:`REST_SPEED`, every board tilt within
:data:`TILT_TOLERANCE` of level and the CoM's ``x, y`` within
:data:`COM_TOLERANCE` of its target over the support's axis — a hinge's axis,
a ball's pivot, a rolling board's floor contact, the feet's midpoint without
a tilt: ``final.tilt_error`` [rad] and ``final.com_offset`` [m]; the planar
path's ``[recovery]`` defaults), ``not recovered`` (completed otherwise) or
``failed`` (stopped early); ``indicators``: the balance indicators' extremes
and final values (:func:`uneven.simulation.spatial.indicators.summarize`),
whose time series are :attr:`SpatialRunResult.indicators`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from uneven.controllers.spatial_tasks import com_target, support_axis
from uneven.core.errors import SimulationError
from uneven.scenarios.spatial import SpatialBuild, build_spatial
from uneven.simulation.metrics import RECOVERY_DEFAULTS
from uneven.simulation.spatial import indicators as balance
from uneven.simulation.spatial.simulate import SpatialTrajectory, simulate_spatial

#: joint speeds and stage rates at most this at the end [rad/s, m/s]: at rest
REST_SPEED = RECOVERY_DEFAULTS["joint_speed"]
#: a board's tilts at most this at the end [rad]: level
TILT_TOLERANCE = math.radians(RECOVERY_DEFAULTS["phi_tolerance_deg"])
#: the CoM's horizontal distance from its target over the support's axis at the end [m]
COM_TOLERANCE = RECOVERY_DEFAULTS["x_g_tolerance"]


@dataclass
class SpatialRunResult:
    """A finished (or failed) spatial run.

    Attributes:
        scenario: the validated scenario.
        build: its scene, setup, controller and failure criteria.
        trajectory: the logged rows (partial if the run stopped).
        summary: outcome (module docstring).
        wall_time: wall-clock time of the simulation [s].
        error: the error that stopped the run, if any.
        indicators: the balance indicators of every logged sample.
    """

    scenario: Any
    build: SpatialBuild
    trajectory: SpatialTrajectory
    summary: dict[str, Any]
    wall_time: float
    error: SimulationError | None = None
    indicators: balance.Indicators | None = None

    @property
    def setup(self) -> Any:
        """The spatial setup (scene, model, initial state)."""
        return self.build.setup


def summarize_spatial(
    traj: SpatialTrajectory, build: SpatialBuild, indicators: balance.Indicators | None = None
) -> dict[str, Any]:
    """The summary of a spatial run (module docstring)."""
    setup = build.setup
    ns = setup.scene.nq_stage
    out: dict[str, Any] = {
        "completed": traj.complete,
        "failure": traj.failure,
        "duration_simulated": float(traj.t[-1]) if traj.t.size else 0.0,
    }
    if traj.t.size == 0:
        out.update(status="failed", recovered=False)
        return out
    n = setup.model.n_joints
    joint_speed = float(np.abs(traj.v[-1, -n:]).max()) if n else 0.0
    stage_speed = float(np.abs(traj.v[-1, :ns]).max()) if ns else 0.0
    names = setup.scene.coordinate_names
    board_tilts = [i for i in range(ns) if "tilt" in names[i]]
    tilt_error = float(np.abs(traj.q[-1, board_tilts]).max()) if board_tilts else 0.0
    target = com_target(support_axis(setup), setup.model, traj.q[-1])
    com_offset = float(np.linalg.norm(traj.com[-1, :2] - target))
    out["final"] = {
        "stage": {names[i]: float(traj.q[-1, i]) for i in range(ns)},
        "com_in_top": traj.com_in_top[-1].tolist(),
        "max_abs_joint_velocity": joint_speed,
        "max_abs_stage_rate": stage_speed,
        "tilt_error": tilt_error,
        "com_offset": com_offset,
    }
    tilts = [i for i in range(ns) if "tilt" in names[i] or names[i] in ("deck_roll", "deck_pitch")]
    out["max_abs_tilt"] = float(np.abs(traj.q[:, tilts]).max()) if tilts else 0.0
    out["max_drift"] = {
        name: {
            "position": float(traj.drift_position[name].max()),
            "velocity": float(traj.drift_velocity[name].max()),
            "position_before_projection": float(traj.step_drift_position[name].max()),
            "velocity_before_projection": float(traj.step_drift_velocity[name].max()),
        }
        for name in traj.drift_position
        if name in {c.name for c in setup.mode0.constraints.constraints}
    }
    if indicators is not None:
        out["indicators"] = balance.summarize(traj.t, indicators)
    ok = (
        traj.complete
        and joint_speed <= REST_SPEED
        and stage_speed <= REST_SPEED
        and tilt_error <= TILT_TOLERANCE
        and com_offset <= COM_TOLERANCE
    )
    out["recovered"] = bool(ok)
    out["status"] = ("recovered" if ok else "not recovered") if traj.complete else "failed"
    return out


def run_spatial(
    scenario: Any, progress: Callable[[int, int], None] | None = None, raise_on_failure: bool = True
) -> SpatialRunResult:
    """Build and simulate a validated spatial scenario on the Python engine."""
    build = build_spatial(scenario)
    r = scenario.resolved
    start = time.perf_counter()
    error = None
    try:
        traj = simulate_spatial(
            build.setup,
            build.controller,
            r["duration"],
            r["control_period"],
            r["substeps"],
            falls=build.falls,
            progress=progress,
            pushes=build.pushes,
        )
    except SimulationError as exc:
        if raise_on_failure:
            raise
        error, traj = exc, exc.trajectory
    wall = time.perf_counter() - start
    ind = balance.indicators(build.setup.scene, traj, build.setup.support.mu)
    return SpatialRunResult(scenario, build, traj, summarize_spatial(traj, build, ind), wall, error, ind)
