"""Idealised support vs real contact: the same scenario, the same controller, two plants.

The *ideal* version is the scenario as it is (its ``plant``, default
Pinocchio). The *real-contact* version is the same scenario on
:class:`~uneven.simulation.plants.mujoco_plant.MujocoContactPlant` (``plant = "mujoco"``,
``contact.model = "real"``): the rotating surface becomes a rocking board, the
jointed toe a step edge. The controller is unchanged and computes with the
ideal model.

Per version (all in ``validation.json``, SI units):

- ``final_x_g_error`` [m]: ``x_g - x_gd`` at the end.
- ``final_foot_angle_error`` [rad]: ``phi - phi_d`` (rotating surface) or
  ``phi - phi_flat`` (jointed toe: the landed foot's angle) at the end.
- ``settling_time`` [s]: as in :mod:`uneven.simulation.metrics`.
- ``peak_abs_torque`` [N m] per joint.
- ``slipped`` / ``slip`` [m]: largest displacement of the contact point along
  its support (the sole along the board, the toe along the step) during the
  run; slipped means more than :data:`SLIP_LIMIT`.
- ``lifted`` / ``lift_time`` [s]: total time the sole lost contact with its
  support (board, or step under the toe); ``heel_lift_after_landing`` [s]: time
  the heel was off the ground after it first landed; ``heel_stayed_down`` if
  that is at most :data:`HEEL_LIFT_LIMIT`.
- ``landing_time`` [s]: heel strike (event time; first contact step for real contact).
- ``fell``: the run stopped, or at the end the CoM is more than
  :data:`FALL_COM_ERROR` from its target or :data:`FALL_COM_DROP` below its
  starting height, or the foot angle is more than :data:`FALL_FOOT_ANGLE` from
  its reference (the foot is tipping over), or the sole is off its support.

For the ideal version slip and lift are zero by construction (a pin does not slip).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uneven.core.errors import InputError
from uneven.scenarios.load import load_scenario
from uneven.scenarios.schema import Scenario
from uneven.simulation.metrics import settling_time, targets
from uneven.simulation.simulate import Trajectory
from uneven.studies.run import run

#: a sole that moved more than this along its support slipped [m]
SLIP_LIMIT = 1e-3
#: final CoM error beyond which the robot counts as fallen [m]
FALL_COM_ERROR = 0.05
#: CoM height loss beyond which the robot counts as fallen [m]
FALL_COM_DROP = 0.05
#: final foot-angle error beyond which the robot counts as fallen [rad]
FALL_FOOT_ANGLE = math.radians(5.0)
#: heel time off the ground after landing beyond which "the heel did not stay down" [s]
HEEL_LIFT_LIMIT = 0.01
#: supports with a real-contact scene
SCENES = {"rotating-surface": "rocking board", "jointed-toe": "step edge"}


@dataclass
class Version:
    """One side of the comparison: its scenario, trajectory, metrics, (real contact) contact log and run."""

    label: str
    scenario: Scenario
    trajectory: Trajectory
    metrics: dict[str, Any]
    log: dict[str, np.ndarray] | None
    result: Any = None


def _lost_time(t: np.ndarray, touching: np.ndarray, dt: float, start: float = -math.inf) -> float:
    """Time [s] without contact, counted in steps of ``dt`` after ``start``."""
    return float(np.count_nonzero(~touching & (t > start)) * dt)


def _metrics(
    scenario: Scenario, traj: Trajectory, plant: Any, summary: dict[str, Any]
) -> tuple[dict[str, Any], dict[str, np.ndarray] | None]:
    r = scenario.resolved
    joints = [j.name for j in scenario.robot.joints]
    tg = targets(r["controller"], joints)
    if r["support"]["type"] == "jointed-toe":
        phi_ref = math.radians(r["support"]["phi_flat_deg"])
    else:
        phi_ref = tg["phi_d"]
    landing = next((e.time for e in traj.events if e.name == "heel_strike"), None)
    out: dict[str, Any] = {
        "plant": plant.name,
        "completed": traj.complete,
        "failure": traj.failure,
        "final_x_g_error": summary["final"].get("x_g_error"),
        "final_foot_angle_error": float(traj.phi[-1] - phi_ref) if len(traj.t) else None,
        "foot_angle_reference": phi_ref,
        "settling_time": {**summary["settling_time"], "phi": settling_time(traj.t, traj.phi - phi_ref)},
        "peak_abs_torque": {n: float(np.abs(traj.tau[:, i]).max()) for i, n in enumerate(joints)},
        "max_abs_joint_velocity_final": summary["final"].get("max_abs_joint_velocity"),
        "landing_time": landing,
        "slipped": False,
        "slip": 0.0,
        "lifted": False,
        "lift_time": 0.0,
        "heel_lift_after_landing": 0.0,
        "heel_stayed_down": None if landing is None else True,
        "recovered": summary["recovered"],
    }
    log = None
    if hasattr(plant, "log") and len(plant.log.arrays()["t"]):  # empty if the run stopped at its first sample
        log = plant.log.arrays()
        dt = plant.timestep
        t = log["t"]
        out["slip"] = float(np.abs(log["slip"]).max())
        out["final_slip"] = float(log["slip"][-1])
        out["slipped"] = out["slip"] > SLIP_LIMIT
        out["lift_time"] = _lost_time(t[1:], log["support_contact"][1:], dt)
        out["lifted"] = out["lift_time"] > 0.0
        if landing is not None:
            out["heel_lift_after_landing"] = _lost_time(t[1:], log["heel_contact"][1:], dt, start=landing)
            out["heel_stayed_down"] = out["heel_lift_after_landing"] <= HEEL_LIFT_LIMIT
        out["com_height_drop"] = float(log["com_z"][0] - log["com_z"].min())
        if plant.board:
            tilt = traj_board = log["board_angle"]
            out["final_board_angle"] = float(traj_board[-1])
            out["max_sole_tilt_on_board"] = float(np.abs(np.interp(t, traj.t, traj.phi) - 0.5 * math.pi - tilt).max())
        fell = (
            not traj.complete
            or abs(out["final_x_g_error"] or math.inf) > FALL_COM_ERROR
            or out["com_height_drop"] > FALL_COM_DROP
            or not bool(log["support_contact"][-1])
            or abs(out["final_foot_angle_error"]) > FALL_FOOT_ANGLE
        )
    else:
        fell = (
            not traj.complete
            or abs(out["final_x_g_error"] or math.inf) > FALL_COM_ERROR
            or abs(out["final_foot_angle_error"]) > FALL_FOOT_ANGLE
        )
    out["fell"] = bool(fell)
    return out, log


def validate(
    scenario: str | Path,
    overrides: list[str] | None = None,
    progress: Callable[[str], Callable[[int, int], None] | None] | None = None,
    engine: str | None = None,
) -> dict[str, Version]:
    """Run the ideal and the real-contact version of a scenario.

    Args:
        scenario: built-in name or scenario file with a rotating-surface or jointed-toe support.
        overrides: ``KEY=VALUE`` strings applied to both versions (``--set``).
        progress: given a version's label, returns the ``progress(k, N)`` callback of its run.
        engine: closed-loop engine of the ideal run (``compiled`` or ``python``; default: the scenario's).

    Raises:
        InputError: when the support has no real-contact scene.
    """
    overrides = list(overrides or [])
    own = [f"engine={engine}"] if engine else []
    ideal = load_scenario(scenario, overrides + own)
    kind = ideal.resolved["support"]["type"]
    if kind not in SCENES:
        expected = f"a support with a real-contact scene: {', '.join(SCENES)}"
        raise InputError(ideal.source, "support.type", kind, expected)
    if ideal.resolved["contact"]["model"] == "real":
        ideal = load_scenario(scenario, overrides + own + ["contact.model=ideal"])
    real = load_scenario(scenario, overrides + ["plant=mujoco", "contact.model=real"])
    out: dict[str, Version] = {}
    for label, sc in (("ideal", ideal), ("real_contact", real)):
        result = run(sc, progress=progress(label) if progress else None, raise_on_failure=False)
        metrics, log = _metrics(sc, result.trajectory, result.plant, result.summary)
        out[label] = Version(label, sc, result.trajectory, metrics, log, result)
    return out


def comparison(versions: dict[str, Version]) -> dict[str, Any]:
    """Differences real contact - ideal over the common samples: x_g [m], phi [rad], torques [N m]."""
    a, b = versions["ideal"].trajectory, versions["real_contact"].trajectory
    k = min(len(a.t), len(b.t))
    return {
        "max_abs_x_g_difference": float(np.abs(b.com_x[:k] - a.com_x[:k]).max()),
        "max_abs_phi_difference": float(np.abs(b.phi[:k] - a.phi[:k]).max()),
        "max_abs_torque_difference": float(np.abs(b.tau[:k] - a.tau[:k]).max()),
        "compared_until": float(a.t[k - 1]),
    }


def verdict_lines(versions: dict[str, Version]) -> list[str]:
    """Plain sentences on the real-contact run: fell? slipped (how far)? lifted (how long)? landed when?"""
    m = versions["real_contact"].metrics
    ideal = versions["ideal"].metrics
    kind = versions["real_contact"].scenario.resolved["support"]["type"]
    lines = [f"real contact ({SCENES[kind]}): " + ("THE ROBOT FELL" if m["fell"] else "the robot stayed up")]
    for label, name in (("ideal", "ideal"), ("real_contact", "real contact")):
        f = versions[label].metrics["failure"]
        if f is not None:
            end = versions[label].scenario.duration
            lines.append(
                f"{name}: THE SIMULATION STOPPED at t = {f['time']:.4f} s of {end:g} s ({f['reason']}: {f['detail']})"
            )
    if m["slipped"]:
        lines.append(f"real contact: THE SOLE SLIPPED {m['slip'] * 1e3:.3f} mm (> {SLIP_LIMIT * 1e3:g} mm)")
    else:
        lines.append(f"real contact: no slip beyond {SLIP_LIMIT * 1e3:g} mm (largest {m['slip'] * 1e3:.4f} mm)")
    if m["lifted"]:
        lines.append(f"real contact: THE SOLE LIFTED OFF ITS SUPPORT for {m['lift_time']:.4f} s in total")
    else:
        lines.append("real contact: the sole never lost contact with its support")
    if ideal["landing_time"] is not None or m["landing_time"] is not None:

        def fmt(x: float | None) -> str:
            return "never" if x is None else f"{x:.4f} s"

        lines.append(f"landing: ideal {fmt(ideal['landing_time'])}, real contact {fmt(m['landing_time'])}")
        if m["landing_time"] is not None:
            after = versions["real_contact"].trajectory.t[-1] - m["landing_time"]
            lines.append(
                f"real contact: after landing the heel was off the ground {m['heel_lift_after_landing']:.4f} s of "
                f"{after:.4f} s" + (" -- THE HEEL DID NOT STAY DOWN" if not m["heel_stayed_down"] else "")
            )
    for label in ("ideal", "real_contact"):
        v = versions[label].metrics
        when = "final" if v["failure"] is None else f"stopped at t = {v['failure']['time']:.4f} s:"
        lines.append(
            f"{label:12s}: {when} x_g error {v['final_x_g_error']:+.3e} m, foot angle error "
            f"{math.degrees(v['final_foot_angle_error']):+.3e} deg, peak |tau| "
            + ", ".join(f"{k} {x:.3f}" for k, x in v["peak_abs_torque"].items())
            + " N m"
        )
    return lines


def report(versions: dict[str, Version]) -> dict[str, Any]:
    """The content of ``validation.json``."""
    real = versions["real_contact"].scenario
    return {
        "scenario": versions["ideal"].scenario.name,
        "scene": SCENES[real.resolved["support"]["type"]],
        "contact": real.resolved["contact"],
        "versions": {k: v.metrics for k, v in versions.items()},
        "comparison": comparison(versions),
        "verdict": verdict_lines(versions),
        "stopped": {k: v.metrics["failure"] for k, v in versions.items() if v.metrics["failure"] is not None},
        "definitions": {
            "slip": f"largest displacement of the contact point along its support [m]; slipped if > {SLIP_LIMIT} m",
            "lift_time": "total time the sole was off its support (board; step under the toe) [s]",
            "heel_lift_after_landing": "time the heel was off the ground after it first landed [s]",
            "heel_stayed_down": f"heel_lift_after_landing <= {HEEL_LIFT_LIMIT} s",
            "landing_time": "heel strike: located event (ideal), first mj_step with heel contact (real) [s]",
            "final_foot_angle_error": "phi - phi_d (rotating surface), phi - phi_flat (jointed toe) at the end [rad]",
            "final": "final_* values are at the last sample: for a version that stopped (completed false, "
            "failure set) that is the time it stopped, not the scenario's end",
            "stopped": "the versions whose simulation stopped before the end, with time [s], reason and detail; "
            "`uneven validate` exits with 1 if any did",
            "fell": (
                f"run stopped, or final |x_g - x_gd| > {FALL_COM_ERROR} m, or CoM dropped > {FALL_COM_DROP} m, "
                f"or |foot angle error| > {math.degrees(FALL_FOOT_ANGLE):g} deg, "
                "or sole off its support at the end"
            ),
        },
    }


def plot(versions: dict[str, Version], path: Path) -> None:
    """``validation.png``: x_g [mm], phi [deg] and torques [N m], ideal (solid) and real contact (dashed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    joints = [j.name for j in versions["ideal"].scenario.robot.joints]
    fig, axes = plt.subplots(1, 3, figsize=(14, 4), constrained_layout=True)
    styles = {"ideal": {"ls": "-", "lw": 1.6}, "real_contact": {"ls": "--", "lw": 1.4}}
    for label, v in versions.items():
        tr, st = v.trajectory, styles[label]
        name = "ideal" if label == "ideal" else "real contact"
        axes[0].plot(tr.t, tr.com_x * 1e3, color="C0" if label == "ideal" else "C3", label=name, **st)
        axes[1].plot(tr.t, np.degrees(tr.phi), color="C0" if label == "ideal" else "C3", label=name, **st)
        for i, j in enumerate(joints):
            axes[2].plot(tr.t, tr.tau[:, i], color=f"C{i}", label=f"{j} ({name})", **st)
        if v.metrics["landing_time"] is not None:
            for ax in axes:
                ax.axvline(v.metrics["landing_time"], color="0.5", lw=0.7, **{"ls": st["ls"]})
    axes[0].set_ylabel("CoM position $x_g$ [mm]")
    axes[1].set_ylabel(r"foot angle $\phi$ [deg]")
    axes[2].set_ylabel(r"joint torque $\tau$ [N m]")
    for ax in axes:
        ax.set_xlabel("t [s]")
        ax.grid(alpha=0.3)
    axes[0].legend()
    axes[1].legend()
    axes[2].legend(fontsize=7, ncol=2)
    real = versions["real_contact"]
    m = real.metrics
    heel = ""
    if m.get("heel_stayed_down") is False:
        heel = f", HEEL OFF {m['heel_lift_after_landing']:.2f} s after landing"
    fig.suptitle(
        f"{real.scenario.name}: ideal support (solid) vs real contact, "
        f"{SCENES[real.scenario.resolved['support']['type']]} (dashed)\n"
        f"real contact: slip {m['slip'] * 1e3:.3f} mm, sole lift {m['lift_time']:.3f} s{heel}, "
        f"{'FELL' if m['fell'] else 'stayed up'}"
    )
    fig.savefig(path, dpi=110)
    plt.close(fig)
