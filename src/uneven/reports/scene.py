"""What the ground under the robot looks like at each sample, for figures, animations and the viewer.

Ideal supports (Pinocchio or MuJoCo with ``contact.model = "ideal"``) have a
flat ground at ``z = 0`` with the contact on it. The real-contact MuJoCo
scenes add their support bodies (:func:`uneven.model.planar_mjcf.contact_mjcf`):

- rotating surface: a rocking board of ``board_length`` x ``board_thickness``
  [m] hinged at the origin on its top face, turned by the board angle MuJoCo
  logged (no ground is drawn); the foot's contact point sits on the board's
  top face, so the robot is drawn lifted by ``x_f tan(board angle)`` [m] (the
  foot's height is not part of ``q``);
- jointed toe: a step whose top (``z = 0``) ends ``toe_to_edge`` [m] behind
  the toe, and the lower ground ``step_height`` [m] below it.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

#: half length of the drawn ground lines [m]
FAR = 5.0


class Scene(NamedTuple):
    """The support drawn at each sample.

    Attributes:
        ground: static polylines ``(k, 2)`` of world ``(x, z)`` [m].
        board: board outline ``(N, 4, 2)`` [m] at each sample, or ``None``.
        lift: height [m] added to the robot's drawing at each sample (N).
    """

    ground: list[np.ndarray]
    board: np.ndarray | None
    lift: np.ndarray


def scene_of(resolved: dict[str, Any], t: np.ndarray, x_f: np.ndarray, plant: Any = None) -> Scene:
    """The scene of a run: its resolved scenario, sample times [s], contact x [m] and plant (for the board angle)."""
    n = len(t)
    flat = [np.array([[-FAR, 0.0], [FAR, 0.0]])]
    contact = resolved.get("contact", {})
    if resolved.get("plant") != "mujoco" or contact.get("model") != "real":
        return Scene(flat, None, np.zeros(n))
    if resolved["support"]["type"] == "jointed-toe":
        e, h = contact["toe_to_edge"], contact["step_height"]
        step = np.array([[FAR, 0.0], [-e, 0.0], [-e, -h], [-FAR, -h]])
        return Scene([step], None, np.zeros(n))
    length, thickness = contact["board_length"], contact["board_thickness"]
    log = getattr(plant, "log", None)
    angle = np.zeros(n)
    if log is not None and len(log.t):
        angle = np.interp(t, np.concatenate([[0.0], log.t]), np.concatenate([[0.0], log.board_angle]))
    half = 0.5 * length
    corners = np.array([[-half, 0.0], [half, 0.0], [half, -thickness], [-half, -thickness]])
    board = np.empty((n, 4, 2))
    for k, a in enumerate(angle):
        c, s = math.cos(a), math.sin(a)
        board[k] = corners @ np.array([[c, s], [-s, c]])
    return Scene([], board, np.asarray(x_f) * np.tan(angle))
