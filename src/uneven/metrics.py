"""Outcome of a run: errors, settling times, peak torques, and whether it recovered.

Definitions (all documented in ``run.json`` under ``summary.definitions``):

- *error* of a signal: its value minus its target (``x_g - x_gd`` [m],
  ``phi - phi_d`` [rad], knee angle minus its target [rad]).
- *settling time* [s]: the first sample time after which the error stays
  within ``max(SETTLE_FRACTION * peak |error|, floor)`` to the end of the run;
  ``floor`` is :data:`SETTLE_FLOOR` (1e-6 m or rad). ``None`` if it never settles.
- *recovered*: the run completed (no divergence, singular coupling or joint
  leaving its range) and at its end ``|x_g - x_gd| <= RECOVERED_X`` and,
  where the controller has a foot-angle target, ``|phi - phi_d| <= RECOVERED_PHI``.
- *saturation time* per joint [s]: total time the commanded torque exceeded the limit.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from uneven.dynamics import NB
from uneven.simulate import Trajectory

SETTLE_FRACTION = 0.02
SETTLE_FLOOR = 1e-6
#: CoM tolerance of "recovered" [m]
RECOVERED_X = 1e-3
#: foot-angle tolerance of "recovered" [rad] (0.1 deg)
RECOVERED_PHI = math.radians(0.1)
#: window at the end of a run over which steady-state torques are averaged [s]
STEADY_WINDOW = 0.5

DEFINITIONS = {
    "error": (
        "value minus target: x_g - x_gd [m] (x_gd_landed where the foot is locked, if set), "
        "phi - phi_d [rad], knee - knee target [rad]"
    ),
    "settling_time": (
        f"first time after which |error| stays within max({SETTLE_FRACTION} * peak |error|, {SETTLE_FLOOR}) [s]"
    ),
    "recovered": (
        f"completed without failure, final |x_g - x_gd| <= {RECOVERED_X} m and, if the controller "
        f"has a foot-angle target, final |phi - phi_d| <= {math.degrees(RECOVERED_PHI):g} deg"
    ),
    "saturation_time": "time the commanded torque exceeded the joint's torque limit [s]",
    "steady_torque": f"mean applied torque over the last {STEADY_WINDOW} s [N m]",
    "torque_change_last": f"max - min applied torque over the last {STEADY_WINDOW} s [N m]",
}


def settling_time(t: np.ndarray, error: np.ndarray) -> float | None:
    """First time after which ``|error|`` stays within the settling band [s]."""
    if error.size == 0:
        return None
    mag = np.abs(error)
    band = max(SETTLE_FRACTION * float(mag.max()), SETTLE_FLOOR)
    outside = np.flatnonzero(mag > band)
    if outside.size == 0:
        return float(t[0])
    last = outside[-1]
    return None if last == len(t) - 1 else float(t[last + 1])


def targets(controller: dict[str, Any], joint_names: list[str]) -> dict[str, Any]:
    """Targets a controller tracks.

    Returns:
        ``x_gd`` [m], ``x_gd_landed`` [m] or None, ``phi_d`` [rad] or None,
        ``knee`` as (joint index, target [rad]) or None.
    """
    phi_d = math.radians(controller["phi_d_deg"]) if "phi_d_deg" in controller else None
    knee = None
    if "knee" in controller:
        knee = (joint_names.index(controller["knee"]), math.radians(controller["th2_d_deg"]))
    return {"x_gd": controller["x_gd"], "x_gd_landed": controller.get("x_gd_landed"), "phi_d": phi_d, "knee": knee}


def com_target(traj: Trajectory, tg: dict[str, Any]) -> np.ndarray | float:
    """The CoM target of every row [m]: ``x_gd``, or ``x_gd_landed`` where the foot is locked."""
    if tg.get("x_gd_landed") is None:
        return tg["x_gd"]
    return np.where(traj.foot_locked, tg["x_gd_landed"], tg["x_gd"])


def summarize(
    traj: Trajectory, controller: dict[str, Any], joint_names: list[str], torque_limits: list[float]
) -> dict[str, Any]:
    """The summary written to ``run.json`` and to a sweep's table (JSON-able)."""
    tg = targets(controller, joint_names)
    t = traj.t
    ex = traj.com_x - com_target(traj, tg)
    out: dict[str, Any] = {
        "completed": traj.complete,
        "failure": traj.failure,
        "duration_simulated": float(t[-1]) if t.size else 0.0,
        "final": {},
        "settling_time": {},
    }
    if t.size == 0:
        out["recovered"] = False
        return out
    out["final"]["x_g_error"] = float(ex[-1])
    out["max_abs_x_g_error"] = float(np.abs(ex).max())
    out["settling_time"]["x_g"] = settling_time(t, ex)
    ok = traj.complete and abs(ex[-1]) <= RECOVERED_X
    if tg["phi_d"] is not None:
        ephi = traj.phi - tg["phi_d"]
        out["final"]["phi_error"] = float(ephi[-1])
        out["settling_time"]["phi"] = settling_time(t, ephi)
        ok = ok and abs(ephi[-1]) <= RECOVERED_PHI
    else:
        out["final"]["phi_change"] = float(traj.phi[-1] - traj.phi[0])
    if tg["knee"] is not None:
        k, target = tg["knee"]
        eknee = traj.theta[:, k] - target
        out["final"]["knee_error"] = float(eknee[-1])
        out["settling_time"]["knee"] = settling_time(t, eknee)
    out["final"]["max_abs_joint_velocity"] = float(np.abs(traj.v[-1, NB:]).max())
    out["recovered"] = bool(ok)

    last = t >= t[-1] - STEADY_WINDOW - 1e-12
    per_joint: dict[str, dict[str, float]] = {}
    lim = np.array(torque_limits, dtype=float)
    over = np.abs(traj.tau_command[:-1]) > lim  # the last row's torque is not applied
    for i, name in enumerate(joint_names):
        per_joint[name] = {
            "peak_abs_tau": float(np.abs(traj.tau[:, i]).max()),
            "steady_torque": float(traj.tau[last, i].mean()),
            "torque_change_last": float(np.ptp(traj.tau[last, i])),
            "saturation_time": float(over[:, i].sum() * traj.period),
        }
    out["joints"] = per_joint
    return out
