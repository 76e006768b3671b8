"""Outcome of a run: errors, settling times, peak torques, and whether it recovered.

Definitions (all documented in ``run.json`` under ``summary.definitions``):

- *error* of a signal: its value minus its target (``x_g - x_gd`` [m],
  ``phi - phi_d`` [rad], knee angle minus its target [rad]).
- *settling time* [s]: the first sample time after which the error stays
  within ``max(SETTLE_FRACTION * peak |error|, floor)`` to the end of the run;
  ``floor`` is :data:`SETTLE_FLOOR` (1e-6 m or rad). ``None`` if it never settles.
- *recovered*: the run completed (it did not fall, diverge, lose the rank of
  its coupling inertia or move a joint out of its range) and at its end
  ``|x_g - x_gd| <= x_g_tolerance``; where the controller has a foot-angle
  target, ``|phi - phi_d| <= phi_tolerance_deg``; the joints are at rest:
  ``max_i |dtheta_i| <= joint_speed`` at the last sample, and every joint's
  applied torque changes by at most ``torque_change`` (max - min) over the last
  ``window`` seconds. The bounds are the scenario's ``[recovery]`` keys, with
  the defaults of :data:`RECOVERY_DEFAULTS`.
- *status*: ``recovered``, ``not recovered`` (completed, not recovered) or
  ``failed`` (stopped early; ``failure.reason`` says why: ``fell``,
  ``diverged``, ``singular_coupling``, ``joint_limit``, ``qp_failed``).
- *saturation time* per joint [s]: total time the commanded torque exceeded the limit.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from uneven.model.planar import NB
from uneven.simulation.simulate import Trajectory

SETTLE_FRACTION = 0.02
SETTLE_FLOOR = 1e-6
#: defaults of the scenario's [recovery] keys: x_g_tolerance [m], phi_tolerance_deg [deg],
#: joint_speed [rad/s], torque_change [N m], window [s]
RECOVERY_DEFAULTS = {
    "x_g_tolerance": 1e-3,
    "phi_tolerance_deg": 0.1,
    "joint_speed": 1e-2,
    "torque_change": 1e-2,
    "window": 0.5,
}
STATUSES = ("recovered", "not recovered", "failed")


def recovered_definition(recovery: dict[str, Any]) -> str:
    """The definition of "recovered" with the bounds of a resolved ``[recovery]`` section, in words."""
    r = recovery
    return (
        "completed (did not fall, diverge, lose the coupling inertia's rank or leave a joint range) and, at the end: "
        f"|x_g - x_gd| <= {r['x_g_tolerance']:g} m; if the controller has a foot-angle target, "
        f"|phi - phi_d| <= {r['phi_tolerance_deg']:g} deg; joints at rest: max |dtheta| <= {r['joint_speed']:g} rad/s "
        f"at the last sample and every joint's applied torque changes by at most {r['torque_change']:g} N m "
        f"(max - min) over the last {r['window']:g} s"
    )


def definitions(recovery: dict[str, Any] | None = None) -> dict[str, str]:
    """Every summary quantity's definition, with the bounds of ``recovery`` (default: :data:`RECOVERY_DEFAULTS`)."""
    r = recovery or RECOVERY_DEFAULTS
    return {
        "error": (
            "value minus target: x_g - x_gd [m] (x_gd_landed where the foot is locked, if set), "
            "phi - phi_d [rad], knee - knee target [rad]"
        ),
        "settling_time": (
            f"first time after which |error| stays within max({SETTLE_FRACTION} * peak |error|, {SETTLE_FLOOR}) [s]"
        ),
        "recovered": recovered_definition(r),
        "status": "recovered | not recovered (completed) | failed (stopped early; failure.reason says why)",
        "failure": (
            "why and when the run stopped: reason fell (a physical failure criterion of [failure]: criterion, "
            "value, bound, SI units), diverged (a number became NaN or infinite), singular_coupling, joint_limit, "
            "qp_failed (a controller's QP has no solution)"
        ),
        "saturation_time": "time the commanded torque exceeded the joint's torque limit [s]",
        "steady_torque": f"mean applied torque over the last {r['window']:g} s [N m]",
        "torque_change_last": f"max - min applied torque over the last {r['window']:g} s [N m]",
    }


#: the definitions with the default [recovery] bounds
DEFINITIONS = definitions()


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
    phi_d = math.radians(controller["phi_d_deg"]) if controller.get("phi_d_deg") is not None else None
    knee = None
    if "knee" in controller:
        knee = (joint_names.index(controller["knee"]), math.radians(controller["th2_d_deg"]))
    # a controller without an x_gd key (a plug-in may have none) is judged against the CoM over the contact
    return {
        "x_gd": controller.get("x_gd", 0.0),
        "x_gd_landed": controller.get("x_gd_landed"),
        "phi_d": phi_d,
        "knee": knee,
    }


def com_target(traj: Trajectory, tg: dict[str, Any]) -> np.ndarray | float:
    """The CoM target of every row [m]: ``x_gd``, or ``x_gd_landed`` where the foot is locked."""
    if tg.get("x_gd_landed") is None:
        return tg["x_gd"]
    return np.where(traj.foot_locked, tg["x_gd_landed"], tg["x_gd"])


def summarize(
    traj: Trajectory,
    controller: dict[str, Any],
    joint_names: list[str],
    torque_limits: list[float],
    recovery: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The summary written to ``run.json`` and to a sweep's table (JSON-able).

    Args:
        traj: the logged run (partial if it stopped).
        controller: the resolved ``[controller]`` section (its targets).
        joint_names: names of the joints.
        torque_limits: per-joint torque limit [N m] (inf: none).
        recovery: the resolved ``[recovery]`` section (default: :data:`RECOVERY_DEFAULTS`).
    """
    rec = recovery or RECOVERY_DEFAULTS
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
        out["status"] = "failed"
        return out
    last = t >= t[-1] - rec["window"] - 1e-12
    out["final"]["x_g_error"] = float(ex[-1])
    out["max_abs_x_g_error"] = float(np.abs(ex).max())
    out["settling_time"]["x_g"] = settling_time(t, ex)
    # each condition of "recovered": (measured value, bound)
    checks: dict[str, tuple[float, float]] = {"x_g_error": (abs(float(ex[-1])), rec["x_g_tolerance"])}
    if tg["phi_d"] is not None:
        ephi = traj.phi - tg["phi_d"]
        out["final"]["phi_error"] = float(ephi[-1])
        out["settling_time"]["phi"] = settling_time(t, ephi)
        checks["phi_error"] = (abs(float(ephi[-1])), math.radians(rec["phi_tolerance_deg"]))
    else:
        out["final"]["phi_change"] = float(traj.phi[-1] - traj.phi[0])
    if tg["knee"] is not None:
        k, target = tg["knee"]
        eknee = traj.theta[:, k] - target
        out["final"]["knee_error"] = float(eknee[-1])
        out["settling_time"]["knee"] = settling_time(t, eknee)
    out["final"]["max_abs_joint_velocity"] = float(np.abs(traj.v[-1, NB:]).max())
    checks["joint_speed"] = (out["final"]["max_abs_joint_velocity"], rec["joint_speed"])
    checks["torque_change"] = (float(np.ptp(traj.tau[last], axis=0).max()), rec["torque_change"])
    ok = traj.complete and all(value <= bound for value, bound in checks.values())
    out["recovered"] = bool(ok)
    out["status"] = ("recovered" if ok else "not recovered") if traj.complete else "failed"
    out["recovery_checks"] = {
        k: {"value": value, "bound": bound, "ok": bool(value <= bound)} for k, (value, bound) in checks.items()
    }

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
