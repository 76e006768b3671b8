"""Ideal against real contact for a spatial scenario: the same robot and controller on MuJoCo's soft contact.

The ideal run holds each sole on the board by a holonomic constraint
(:mod:`uneven.simulation.spatial`). The real-contact version exports the same
Pinocchio scene to MuJoCo with a rigid box under each sole and a box for the
board (:mod:`uneven.simulation.spatial_contact`: exact inertias, friction
``mu`` of the support, the board hinge's spring and damper as a MuJoCo joint
spring), starts from the same state and calls the same controller once per
control period with the state in Pinocchio's coordinates. The report says how
far soft contact departs from the ideal run (board tilt, CoM, base position and
orientation, largest over the samples) and each version's normal force per sole.

Boards on a hinge or a ball have a real-contact scene; a rolling seesaw, the toe
lines and a moving deck do not yet (refused with one line).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from uneven.core.errors import InputError
from uneven.core.lazy import lazy_module

pin = lazy_module("pinocchio")

#: the board kinds that have a real-contact scene
REAL_CONTACT_KINDS = ("hinge", "ball")


@dataclass
class SpatialValidation:
    """Both versions of a spatial scenario and how far they depart.

    Attributes:
        ideal: the ideal run (:class:`~uneven.studies.spatial_run.SpatialRunResult`).
        real: the real-contact trajectory (:class:`~uneven.simulation.spatial_contact.ContactTrajectory`).
        ideal_samples: the ideal run's samples in the real trajectory's form (board tilt, CoM, base pose).
        departure: the largest differences (:class:`~uneven.simulation.spatial_contact.Departure`).
    """

    ideal: Any
    real: Any
    ideal_samples: Any
    departure: Any


def board_tilt(scene: Any, q: np.ndarray) -> float:
    """Angle between the board's top normal and the world's ``z`` [rad]; on a hinge signed like the hinge angle."""
    model = scene.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    n = data.oMf[scene.top_frame].rotation[:, 2]
    angle = float(np.arctan2(np.linalg.norm(n[:2]), n[2]))
    if len(scene.stage.joints) == 1 and q[0] < 0.0:
        angle = -angle
    return angle


def ideal_samples(result: Any) -> Any:
    """The ideal run as the arrays :func:`~uneven.simulation.spatial_contact.departure` compares."""
    from types import SimpleNamespace

    scene, traj = result.setup.scene, result.trajectory
    b = scene.base_q
    return SimpleNamespace(
        t=np.asarray(traj.t),
        board_tilt=np.array([board_tilt(scene, q) for q in traj.q]),
        com=np.asarray(traj.com),
        base_position=np.asarray(traj.q)[:, b : b + 3],
        base_orientation=np.asarray(traj.q)[:, b + 3 : b + 7],
        normal_force=np.asarray(traj.force)[:, :, 2],
    )


def contact_scene(result: Any) -> Any:
    """The real-contact scene of an ideal spatial run: its model, soles, board, friction and hinge spring.

    Raises:
        InputError: the support has no real-contact scene yet.
    """
    from uneven.model.spatial.mjcf import JointSpring
    from uneven.simulation.spatial_contact import Board, ContactScene, Sole

    scene, support = result.setup.scene, result.setup.support
    kind = getattr(support, "kind", None)
    where = result.scenario.source
    if scene.stage.name != "board" or kind not in REAL_CONTACT_KINDS:
        what = "board" if scene.stage.name == "board" else scene.stage.name
        raise InputError(
            where,
            "support.type",
            f"{what}{'' if kind is None else f' ({kind})'}",
            f"a board on a {' or a '.join(REAL_CONTACT_KINDS)}: the real-contact scene of a rolling seesaw, the "
            "toe lines and a moving deck is not built yet",
        )
    soles = []
    for sole in scene.robot.feet:
        x0, x1, y0, y1 = sole.rectangle
        soles.append(Sole(sole.frame_name, x1 - x0, y1 - y0, (0.5 * (x0 + x1), 0.5 * (y0 + y1))))
    board = Board(
        joints=tuple(j.name for j in scene.stage.joints),
        frame="support_top",
        length=float(support.length),
        width=float(support.width),
        thickness=float(support.thickness),
    )
    spring = JointSpring(float(support.stiffness), float(support.damping), 0.0)
    return ContactScene(scene.model, tuple(soles), board, friction=float(support.mu), spring=spring)


def validate_spatial(result: Any) -> SpatialValidation:
    """Run the real-contact version of an ideal spatial run (same start, controller, period and duration)."""
    from uneven.controllers.spatial_joint_pd import SpatialControlInput
    from uneven.simulation.spatial_contact import departure, run_contact_scene

    scene = contact_scene(result)
    setup, controller = result.setup, result.build.controller
    period = float(result.scenario.resolved["control_period"])
    duration = float(result.trajectory.t[-1])

    def control(t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return np.asarray(controller.compute(SpatialControlInput(t, q, v, setup.mode0, setup.model)).tau)

    if hasattr(controller, "reset"):
        controller.reset()
    real = run_contact_scene(scene, setup.q0, setup.v0, control, duration, period)
    ideal = ideal_samples(result)
    n = min(len(real.t), len(ideal.t))  # an ideal run that stopped early: compare its samples

    def head(x: Any) -> Any:
        from types import SimpleNamespace

        return SimpleNamespace(
            **{
                k: np.asarray(getattr(x, k))[:n]
                for k in ("t", "board_tilt", "com", "base_position", "base_orientation")
            }
        )

    return SpatialValidation(result, real, ideal, departure(head(real), head(ideal)))


def spatial_report(v: SpatialValidation) -> dict[str, Any]:
    """``validation.json`` of a spatial scenario: the departure, each version's outcome and normal forces."""
    d = v.departure
    ideal_summary = v.ideal.summary
    return {
        "scenario": v.ideal.scenario.resolved,
        "ideal": {"status": ideal_summary.get("status"), "failure": ideal_summary.get("failure")},
        "real_contact": {
            "mujoco_steps": int(v.real.steps),
            "diverged_at_s": v.real.diverged_at,
            "normal_force_min_N": [float(x) for x in np.min(v.real.normal_force, axis=0)],
            "normal_force_max_N": [float(x) for x in np.max(v.real.normal_force, axis=0)],
        },
        "departure_over_s": float(v.real.t[-1]) if len(v.real.t) else 0.0,
        "departure": {
            "board_tilt_rad": d.board_tilt,
            "com_m": d.com,
            "base_position_m": d.base_position,
            "base_orientation_rad": d.base_orientation,
        },
        "units": {"board_tilt_rad": "rad", "com_m": "m", "base_position_m": "m", "base_orientation_rad": "rad"},
    }


def spatial_plot(v: SpatialValidation, path: Any) -> None:
    """``validation.png``: board tilt, CoM height and each sole's normal force, ideal (solid) and real (dashed)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 7), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    ideal, real = v.ideal_samples, v.real
    axes[0].plot(ideal.t, np.degrees(ideal.board_tilt), label="ideal")
    axes[0].plot(real.t, np.degrees(real.board_tilt), "--", label="MuJoCo real contact")
    axes[0].set_ylabel("board tilt [deg]")
    axes[0].legend()
    axes[1].plot(ideal.t, ideal.com[:, 2], label="ideal")
    axes[1].plot(real.t, real.com[:, 2], "--", label="MuJoCo real contact")
    axes[1].set_ylabel("CoM height [m]")
    for side, colour in ((0, "tab:blue"), (1, "tab:green")):
        name = ("left", "right")[side]
        axes[2].plot(ideal.t, ideal.normal_force[:, side], color=colour, label=f"{name} ideal")
        axes[2].plot(real.t, real.normal_force[:, side], "--", color=colour, label=f"{name} real")
    axes[2].set_ylabel("normal force [N]")
    axes[2].set_xlabel("t [s]")
    axes[2].legend(ncol=2)
    from uneven.core.textsafe import figure_text

    fig.suptitle(figure_text(f"{v.ideal.scenario.name}: ideal support vs MuJoCo real contact"), fontsize=10)
    fig.savefig(path, dpi=100)
