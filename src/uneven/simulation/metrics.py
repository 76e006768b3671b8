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
  ``window`` seconds; and the robot stands (:class:`Standing`): its CoM height
  above the contact within ``com_height_fraction`` of its initial height, no
  joint within ``limit_margin_deg`` of its range limit, and every joint within
  ``posture_tolerance_deg`` of the controller's nominal posture (its posture
  target: the initial joint angles, the knee at its target for ``com-knee``).
  The bounds are the scenario's ``[recovery]`` keys, with the defaults of
  :data:`RECOVERY_DEFAULTS`.
- *status*: ``recovered``, ``not recovered`` (completed, not recovered) or
  ``failed`` (stopped early; ``failure.reason`` says why: ``fell``,
  ``diverged``, ``singular_coupling``, ``joint_limit``, ``qp_failed``).
- *saturation time* per joint [s]: total time the commanded torque exceeded the limit.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from uneven.model.planar import NB
from uneven.simulation.simulate import Trajectory

SETTLE_FRACTION = 0.02
SETTLE_FLOOR = 1e-6
#: defaults of the scenario's [recovery] keys: x_g_tolerance [m], phi_tolerance_deg [deg],
#: joint_speed [rad/s], torque_change [N m], window [s]
#: com_height_fraction [-], limit_margin_deg [deg], posture_tolerance_deg [deg]
RECOVERY_DEFAULTS = {
    "x_g_tolerance": 1e-3,
    "phi_tolerance_deg": 0.1,
    "joint_speed": 1e-2,
    "torque_change": 1e-2,
    "window": 0.5,
    "com_height_fraction": 0.02,
    "limit_margin_deg": 1.0,
    "posture_tolerance_deg": 30.0,
}


class Standing(NamedTuple):
    """What "recovered" checks of the end posture, measured by the caller on the run's model.

    Attributes:
        com_height_initial: CoM height above the contact in the first row [m].
        com_height_final: CoM height above the contact in the last row [m].
        nominal: the controller's nominal joint angles [rad] (n).
        lower: lower range limits [rad] (n; -inf: none).
        upper: upper range limits [rad] (n; inf: none).
    """

    com_height_initial: float
    com_height_final: float
    nominal: np.ndarray
    lower: np.ndarray
    upper: np.ndarray


def standing_of(model: Any, traj: Trajectory, nominal: np.ndarray, limits: Any) -> Standing | None:
    """The :class:`Standing` of a run (None for a run without rows).

    Args:
        model: the run's model (its ``com(q, v)`` gives the CoM height above the contact at ``z = 0``).
        traj: the run.
        nominal: the controller's nominal joint angles [rad].
        limits: the joint limits (``lower``, ``upper`` per joint [rad], None: none).
    """
    if traj.t.size == 0:
        return None
    z0 = float(model.com(traj.q[0], traj.v[0])[0][1])
    z1 = float(model.com(traj.q[-1], traj.v[-1])[0][1])
    lower = np.array([-np.inf if x is None else x for x in limits.lower], dtype=float)
    upper = np.array([np.inf if x is None else x for x in limits.upper], dtype=float)
    return Standing(z0, z1, np.asarray(nominal, dtype=float), lower, upper)


def nominal_posture(controller: dict[str, Any], theta0: np.ndarray, joint_names: list[str]) -> np.ndarray:
    """The controller's nominal joint angles [rad]: the initial ones, the knee at its target for ``com-knee``."""
    nominal = np.array(theta0, dtype=float)
    knee = targets(controller, joint_names)["knee"]
    if knee is not None:
        nominal[knee[0]] = knee[1]
    return nominal


STATUSES = ("recovered", "not recovered", "failed")


def recovered_definition(recovery: dict[str, Any]) -> str:
    """The definition of "recovered" with the bounds of a resolved ``[recovery]`` section, in words."""
    r = recovery
    return (
        "completed (did not fall, diverge, lose the coupling inertia's rank or leave a joint range) and, at the end: "
        f"|x_g - x_gd| <= {r['x_g_tolerance']:g} m; if the controller has a foot-angle target, "
        f"|phi - phi_d| <= {r['phi_tolerance_deg']:g} deg; joints at rest: max |dtheta| <= {r['joint_speed']:g} rad/s "
        f"at the last sample and every joint's applied torque changes by at most {r['torque_change']:g} N m "
        f"(max - min) over the last {r['window']:g} s; standing: the CoM height within "
        f"{r['com_height_fraction']:g} x its initial height of it, no joint within {r['limit_margin_deg']:g} deg of "
        f"a range limit, every joint within {r['posture_tolerance_deg']:g} deg of the controller's nominal posture "
        "(the initial joint angles; the knee at its target for com-knee)"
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


def standing_checks(st: Standing, theta: np.ndarray, rec: dict[str, Any]) -> dict[str, tuple[float, float]]:
    """The standing conditions of "recovered" as (measured value, bound) pairs [-, rad].

    ``com_height``: ``|z_g(end) / z_g(0) - 1|`` against ``com_height_fraction``; ``joint_limit``: the smallest
    distance of a final joint angle *inside* its range from the range's nearest limit, as the margin's deficit
    ``margin - distance`` against 0 (a joint at or beyond its limit has deficit >= margin > 0); ``posture``: the
    largest ``|theta_i - theta_nominal,i|`` against ``posture_tolerance_deg``.
    """
    out: dict[str, tuple[float, float]] = {}
    z0 = st.com_height_initial
    ratio = abs(st.com_height_final / z0 - 1.0) if z0 > 0.0 else math.inf
    out["com_height"] = (float(ratio), float(rec["com_height_fraction"]))
    margin = math.radians(rec["limit_margin_deg"])
    distance = np.minimum(theta - st.lower, st.upper - theta)
    closest = float(distance.min()) if distance.size else math.inf
    out["joint_limit"] = (float(max(margin - closest, 0.0)) if math.isfinite(closest) else 0.0, 0.0)
    deviation = np.abs(theta - st.nominal)
    out["posture"] = (float(deviation.max()) if deviation.size else 0.0, math.radians(rec["posture_tolerance_deg"]))
    return out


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
    standing: Standing | None = None,
) -> dict[str, Any]:
    """The summary written to ``run.json`` and to a sweep's table (JSON-able).

    Args:
        traj: the logged run (partial if it stopped).
        controller: the resolved ``[controller]`` section (its targets).
        joint_names: names of the joints.
        torque_limits: per-joint torque limit [N m] (inf: none).
        recovery: the resolved ``[recovery]`` section (default: :data:`RECOVERY_DEFAULTS`).
        standing: the end posture's measures (:func:`standing_of`); None: the standing checks are not made
            (only for callers without a model; every run of :func:`uneven.run` makes them).
    """
    rec = {**RECOVERY_DEFAULTS, **(recovery or {})}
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
    if standing is not None:
        checks.update(standing_checks(standing, traj.theta[-1], rec))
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
