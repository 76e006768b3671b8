r"""Everything a spatial run needs, from a robot, a support and where the CoM should be.

:func:`prepare` composes the scene (:func:`~uneven.model.spatial.scene.build_scene`),
places the robot's reference posture on the support (its soles' midpoint at
the support's feet position, turned with the support's top), solves the
initial posture (:func:`~uneven.model.spatial.posture.solve_posture`: soles
on their targets, the CoM's ``x, y`` in the top frame where asked), builds the
first mode (dropping redundant constraint rows) and the initial velocity: the
stage's rates as the support gives them, the robot moving with it at the least
kinetic energy (``min 1/2 v_r^T M_rr v_r`` subject to the constraints).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from uneven.core.errors import InputError
from uneven.core.lazy import lazy_module
from uneven.model.spatial.contact import kkt
from uneven.model.spatial.model import SpatialModel
from uneven.model.spatial.posture import solve_posture
from uneven.model.spatial.robot import SpatialRobot
from uneven.model.spatial.scene import Scene, build_scene
from uneven.supports.spatial.base import SpatialMode, SpatialSupport, top_placement

pin = lazy_module("pinocchio")  # imported on first use


@dataclass(frozen=True, eq=False)
class SpatialSetup:
    """A spatial run's objects and initial state.

    Attributes:
        scene: the composed model.
        model: its :class:`SpatialModel`.
        support: the support.
        q0: initial configuration.
        v0: initial velocity.
        mode0: initial mode (its redundant rows dropped).
        posture_residuals: the posture solve's largest residual per target [m or rad].
    """

    scene: Scene
    model: SpatialModel
    support: SpatialSupport
    q0: np.ndarray
    v0: np.ndarray
    mode0: SpatialMode
    posture_residuals: dict[str, float]


def reference_configuration(scene: Scene, robot: SpatialRobot) -> np.ndarray:
    """The stage at zero and the robot in its reference posture (base at the origin)."""
    q = pin.neutral(scene.model)
    q[scene.base_q :] = robot.reference
    return q


def independent(mode: SpatialMode, model: SpatialModel, q: np.ndarray, v: np.ndarray) -> SpatialMode:
    """``mode`` keeping only independent constraint rows (at ``q``)."""
    cset = replace(mode.constraints, keep=None)
    rows = model.dynamics.rows(q, v, cset, 0.0)
    return replace(mode, constraints=cset.with_independent_rows(rows.J))


def prepare(
    robot: SpatialRobot, support: Any, com: tuple[float, float] | str | None = None, where: str = "scenario"
) -> SpatialSetup:
    """Scene, initial posture, mode and velocity (see the module docstring).

    Args:
        robot: the robot.
        support: a spatial support.
        com: the CoM's ``x, y`` in the support's top frame [m] (None: the support's default; ``"free"``: no CoM
            target, the joints stay as the posture has them).
        where: the scenario, for messages.

    Raises:
        InputError: the posture solve leaves a sole off its target (not flat) or misses the CoM.
    """
    scene = build_scene(robot, support.stage())
    model = SpatialModel(scene)
    q_ref = reference_configuration(scene, robot)
    n = scene.nq_stage
    q_stage, v_stage = support.initial_stage()
    q_guess = q_ref.copy()
    q_guess[:n] = q_stage
    targets = support.foot_targets(scene, q_guess, q_ref)
    # start from the reference posture carried onto the targets (midpoint of the soles)
    data = scene.model.createData()
    pin.framesForwardKinematics(scene.model, data, q_ref)
    mid_ref = 0.5 * sum(data.oMf[f].translation for f in scene.sole_frames)
    top = top_placement(scene, q_guess)
    mid_target = 0.5 * sum(t.placement.translation for t in targets)
    base_ref = pin.XYZQUATToSE3(q_ref[scene.base_q : scene.base_q + 7])
    # turned with the top, less the yaw between the left sole's target (in the top frame) and its reference: a
    # board whose axis is turned about z leaves the robot facing the way its feet targets say
    left_in_top = top.rotation.T @ targets[0].placement.rotation
    left_ref = data.oMf[scene.sole_frames[0]].rotation
    turn = float(np.arctan2(left_in_top[1, 0], left_in_top[0, 0]) - np.arctan2(left_ref[1, 0], left_ref[0, 0]))
    moved = (
        pin.SE3(top.rotation @ pin.rpy.rpyToMatrix(0.0, 0.0, turn), mid_target)
        * pin.SE3(np.eye(3), -mid_ref)
        * base_ref
    )
    q_guess[scene.base_q : scene.base_q + 7] = pin.SE3ToXYZQUAT(moved)
    if com is None:
        com = support.com_default(scene, q_guess, targets)
    result = solve_posture(scene, q_guess, targets, None if com == "free" else (scene.top_frame, com))
    if not result.converged:
        worst = max(result.residuals, key=lambda k: result.residuals[k])
        what = "the CoM not on its target" if worst == "com" else f"the {worst} not flat on the support"
        raise InputError(
            where,
            "initial",
            f"{worst} off by {result.residuals[worst]:.3g} m or rad",
            f"a posture whose soles are flat on the support and whose CoM is on its target after the posture "
            f"solve (residuals below 1e-10); it leaves {what}: unlock joints, move the CoM target or the feet",
        )
    q0 = result.q
    mode0 = independent(support.initial_mode(scene, q0, model.dynamics), model, q0, np.zeros(scene.model.nv))
    v0 = initial_velocity(model, q0, v_stage, mode0)
    return SpatialSetup(scene, model, support, q0, v0, mode0, result.residuals)


def initial_velocity(model: SpatialModel, q: np.ndarray, v_stage: np.ndarray, mode: SpatialMode) -> np.ndarray:
    """The initial velocity: stage rates given, the robot moving rigidly with its soles.

    The base twist by least squares, the joints at rest, then put on the constraints' tangent exactly (the
    velocity step of :meth:`~uneven.model.spatial.contact.SceneDynamics.project`).
    """
    n = len(v_stage)
    v = np.zeros(model.nv)
    v[:n] = v_stage
    if not np.any(v_stage):
        return v
    rows = model.dynamics.rows(q, v, mode.constraints, 0.0)
    base = list(range(model.scene.base_v, model.scene.base_v + 6))
    v[base] = np.linalg.lstsq(rows.J[:, base], -rows.velocity, rcond=None)[0]
    rows = model.dynamics.rows(q, v, mode.constraints, 0.0)
    M = model.dynamics.mass_matrix(q)[n:, n:]
    Jr = rows.J[:, n:]
    keep = np.flatnonzero(np.abs(Jr).sum(axis=1) > 0.0)  # rows on the stage alone (rolling) hold already
    x = np.linalg.solve(kkt(M, Jr[keep]), np.concatenate([np.zeros(model.nv - n), -rows.velocity[keep]]))
    v[n:] += x[: model.nv - n]
    return v
