"""Posture solver: complete a partial description of the initial posture.

Given the foot angle, the joint angles that are fixed, and constraints on the
posture (the CoM's x position, absolute angles of named links), solve the
``free`` joint angles by least squares on Pinocchio's kinematics. A request
is met when every residual is below 1e-10 (m or rad); otherwise
:class:`~uneven.core.errors.PostureError` says which constraint is not met and by
how much.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from uneven.core.errors import PostureError
from uneven.model.planar import NB, PlanarModel
from uneven.model.protocol import require_kind

#: a constraint counts as met below this residual [m or rad]
POSTURE_TOL = 1e-10


def solve_posture(
    model: PlanarModel, q_guess: np.ndarray, request: dict[str, Any], where: str = "posture"
) -> np.ndarray:
    """Configuration that meets ``request``, starting from ``q_guess``.

    Args:
        model: the robot's model.
        q_guess: configuration whose non-free entries are kept [m, rad].
        request: ``free`` (joint names to solve), optional ``com_x`` [m] and
            ``link_angles_deg`` (link name -> absolute angle from +x [deg]).
        where: label for error messages.

    Raises:
        PostureError: when the constraints cannot all be met.
    """
    require_kind(model, "planar", "the planar posture solve")
    joint_names = [j.name for j in model.robot.joints]
    link_names = [link.name for link in model.robot.links]
    free = [NB + joint_names.index(name) for name in request["free"]]
    labels: list[str] = []
    targets: list[float] = []
    if "com_x" in request:
        labels.append(f"com_x = {request['com_x']:g} m")
        targets.append(request["com_x"])
    link_targets = [(link_names.index(k), math.radians(v), k, v) for k, v in request.get("link_angles_deg", {}).items()]
    for _, _, name, deg in link_targets:
        labels.append(f"absolute angle of {name} = {deg:g} deg")
    if not labels:
        raise PostureError(f"{where}: no constraint given (com_x or link_angles_deg)")
    if len(labels) < len(free):
        raise PostureError(
            f"{where}: {len(free)} free joints but only {len(labels)} constraints; the posture is not unique"
        )

    def residual(x: np.ndarray) -> np.ndarray:
        q = q_guess.copy()
        q[free] = x
        out = []
        if "com_x" in request:
            out.append(model.com(q, np.zeros(model.nv))[0][0] - request["com_x"])
        angles = model.link_angles(q)
        for index, target, _, _ in link_targets:
            out.append(_wrap(angles[index] - target))
        return np.array(out)

    sol = least_squares(residual, q_guess[free], xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=2000)
    r = residual(sol.x)
    worst = int(np.argmax(np.abs(r)))
    if abs(r[worst]) > POSTURE_TOL:
        unit = "m" if labels[worst].startswith("com_x") else "rad"
        raise PostureError(
            f"{where}: cannot meet {labels[worst]} with free joints {', '.join(request['free'])}: "
            f"closest posture misses it by {abs(r[worst]):.3g} {unit}"
        )
    q = q_guess.copy()
    q[free] = sol.x
    return q


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi
