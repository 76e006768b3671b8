r"""The initial posture: soles on their targets and the CoM where asked, by Gauss-Newton on Pinocchio's kinematics.

Unknowns: the base pose and every robot joint (the stage's coordinates are
given). Equations: each sole frame (or toe frame) at its target placement
(6 rows each: translation [m] and rotation vector [rad] of the error
:math:`{}^{o}M_{target}^{-1}\, {}^{o}M_{A}`), and, if asked, the CoM's
``x, y`` in the support's top frame [m]. Steps are minimum-norm least squares (``numpy.linalg.lstsq``: the
pseudo-inverse, which also serves redundant rows such as two welded feet on
rigid legs)

.. math::

    \delta q = -J^{+} e

from the reference posture (so the solution is the one nearest to it), with
``pinocchio.integrate``; the solve is accepted when every residual is below
:data:`TOLERANCE` [m or rad].
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from uneven.core.lazy import lazy_module
from uneven.model.spatial.contact import normalized
from uneven.model.spatial.scene import Scene

pin = lazy_module("pinocchio")  # imported on first use

#: largest residual of an accepted posture [m or rad]
TOLERANCE = 1e-10
#: Gauss-Newton iterations at most
ITERATIONS = 100
#: singular values below this times the largest are dropped from the least-squares steps [-]
RCOND = 1e-12


class FrameTarget(NamedTuple):
    """A frame's required placement in the world.

    Attributes:
        name: for messages (``left sole``...).
        frame: frame id.
        placement: its placement in the world.
    """

    name: str
    frame: int
    placement: pin.SE3


class PostureResult(NamedTuple):
    """A solved posture.

    Attributes:
        q: the configuration.
        residuals: the largest residual of each target (and ``com``) [m or rad].
        converged: every residual below :data:`TOLERANCE`.
    """

    q: np.ndarray
    residuals: dict[str, float]
    converged: bool


def _residuals(scene: Scene, data: pin.Data, q: np.ndarray, targets: Sequence[FrameTarget], com):
    model = scene.model
    pin.framesForwardKinematics(model, data, q)
    pin.computeJointJacobians(model, data, q)
    errs, jacs, named = [], [], {}
    for t in targets:
        M = t.placement.inverse() * data.oMf[t.frame]
        e = pin.log6(M).vector
        J = pin.Jlog6(M) @ pin.getFrameJacobian(model, data, t.frame, pin.ReferenceFrame.LOCAL)
        errs.append(e)
        jacs.append(J)
        named[t.name] = float(np.abs(e).max())
    if com is not None:
        frame, xy = com
        c = pin.centerOfMass(model, data, q)
        Jc = pin.jacobianCenterOfMass(model, data, q)
        R, p = data.oMf[frame].rotation, data.oMf[frame].translation
        e = (R.T @ (c - p))[:2] - np.asarray(xy)
        errs.append(e)
        jacs.append((R.T @ Jc)[:2])
        named["com"] = float(np.abs(e).max())
    return np.concatenate(errs), np.vstack(jacs), named


def solve_posture(
    scene: Scene,
    q_guess: np.ndarray,
    targets: Sequence[FrameTarget],
    com: tuple[int, Sequence[float]] | None = None,
) -> PostureResult:
    """Solve for the base and the joints (the stage's coordinates stay as in ``q_guess``).

    Args:
        scene: the scene.
        q_guess: the start (the reference posture placed on the support).
        targets: frames and their required placements.
        com: ``(frame id, [x, y])``: the CoM's ``x, y`` in that frame [m], or None.
    """
    model = scene.model
    data = model.createData()
    free = np.arange(scene.base_v, model.nv)
    q = normalized(q_guess, scene.base_q)
    named: dict[str, float] = {}
    for _ in range(ITERATIONS):
        e, J, named = _residuals(scene, data, q, targets, com)
        if np.abs(e).max() < 1e-13:
            break
        step = np.linalg.lstsq(J[:, free], -e, rcond=RCOND)[0]
        dq = np.zeros(model.nv)
        dq[free] = step
        q = normalized(pin.integrate(model, q, dq), scene.base_q)
    e, _, named = _residuals(scene, data, q, targets, com)
    return PostureResult(q, named, bool(np.abs(e).max() < TOLERANCE))
