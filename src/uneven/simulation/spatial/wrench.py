r"""Each foot's contact wrench and centre of pressure, from the constraint forces.

The constraint force of a sole's rows is the wrench the support exerts on the
foot, in the constrained frame's axes at its origin (the sole frame for a
flat foot; the toe frame, at the middle of the toe line, for a foot on its
toe, with no moment about the line). It is moved to the sole frame's origin,

.. math::

    f_s = f, \qquad m_s = m + r \times f

(``r``: the constrained frame's origin in the sole frame), and the centre of
pressure on the sole plane is

.. math::

    p_x = -m_{s,y} / f_{s,z}, \qquad p_y = m_{s,x} / f_{s,z}

[m, in the sole frame] (NaN when ``f_z = 0``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from uneven.model.spatial.constraints import TOE_ROWS, SoleOnSupport
from uneven.model.spatial.scene import Scene
from uneven.supports.spatial.base import SpatialMode


class FootWrench(NamedTuple):
    """One foot's contact wrench in its sole frame and its CoP.

    Attributes:
        force: ``(fx, fy, fz)`` [N].
        moment: ``(mx, my, mz)`` at the sole frame's origin [N m].
        cop: ``(x, y)`` on the sole plane [m].
        contact: ``flat``, ``toe`` or ``none`` (not in contact: all zero).
    """

    force: np.ndarray
    moment: np.ndarray
    cop: np.ndarray
    contact: str


def foot_wrenches(scene: Scene, mode: SpatialMode, force: np.ndarray) -> tuple[FootWrench, FootWrench]:
    """The left and right feet's wrenches from the stacked constraint forces of ``mode``."""
    slices = mode.constraints.slices()
    out = []
    for side, sole in zip(("left", "right"), scene.robot.feet, strict=True):
        c = next((c for c in mode.constraints.constraints if isinstance(c, SoleOnSupport) and c.name == side), None)
        if c is None:
            z = np.zeros(3)
            out.append(FootWrench(z, z.copy(), np.full(2, np.nan), "none"))
            continue
        w = np.zeros(6)
        w[list(c.selection)] = force[slices[side]]
        toe = c.selection == TOE_ROWS
        r = np.array([sole.toe_x, sole.centre[1], 0.0]) if toe else np.zeros(3)
        f, m = w[:3], w[3:] + np.cross(r, w[:3])
        with np.errstate(divide="ignore", invalid="ignore"):
            cop = np.array([-m[1] / f[2], m[0] / f[2]]) if f[2] != 0.0 else np.full(2, np.nan)
        out.append(FootWrench(f, m, cop, "toe" if toe else "flat"))
    return out[0], out[1]
