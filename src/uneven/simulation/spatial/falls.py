r"""Physical failure criteria of a spatial run, checked at every control sample in this order.

On each foot in contact (left first), from its wrench (:mod:`.wrench`):

1. ``normal_force``: ``f_z < 0`` [N]: the support would have to pull, the foot lifts.
2. ``friction``: :math:`\sqrt{f_x^2 + f_y^2} > \mu f_z` [N]: the foot slips (``mu`` a support key).
3. ``cop``: the centre of pressure leaves the sole rectangle (a foot on its toe:
   leaves the toe line's extent) [m]: the foot tips.

Then, as on the planar path (:mod:`uneven.falls`): ``com_height`` (the CoM's
height above the support's top frame below ``com_height_fraction`` times its
initial value), ``joint_speed``, ``torque`` (on a joint without torque limit).
A met criterion stops the run as ``fell`` (:class:`uneven.falls.FellError`)
naming the foot (or joint), the criterion, the value and the bound.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uneven.model.spatial.feet import Sole
from uneven.simulation.falls import FellError
from uneven.simulation.spatial.wrench import FootWrench

#: criteria in the order they are checked
CRITERIA = ("normal_force", "friction", "cop", "com_height", "joint_speed", "torque")


@dataclass(frozen=True)
class SpatialFallCriteria:
    """The bounds of :func:`check`.

    Attributes:
        mu: friction coefficient [-] (inf: no friction criterion).
        com_height_fraction: fraction of the initial CoM height above the top frame [-].
        max_joint_speed: bound on every ``|dq_i|`` [rad/s].
        max_torque: per-joint bound on ``|tau_i|`` [N m] (inf where the joint has a torque limit).
        joint_names: the joints, for messages.
        cop: check the CoP criterion.
        normal_force: check the lift criterion.
    """

    mu: float
    com_height_fraction: float
    max_joint_speed: float
    max_torque: tuple[float, ...]
    joint_names: tuple[str, ...]
    cop: bool = True
    normal_force: bool = True


def check_feet(
    c: SpatialFallCriteria, t: float, wrenches: tuple[FootWrench, FootWrench], soles: tuple[Sole, Sole]
) -> FellError | None:
    """The first contact criterion a sample meets, or None."""
    for w, sole in zip(wrenches, soles, strict=True):
        if w.contact == "none":
            continue
        where = f"{sole.side} foot"
        fx, fy, fz = (float(x) for x in w.force)
        if c.normal_force and fz < 0.0:
            return FellError(t, "normal_force", where, fz, 0.0, f"normal force {fz:.6g} N < 0 N: the foot lifts")
        tangential = math.hypot(fx, fy)
        if tangential > c.mu * fz:
            return FellError(
                t,
                "friction",
                where,
                tangential,
                c.mu * fz,
                f"tangential force {tangential:.6g} N > mu f_z = {c.mu:g} x {fz:.6g} N: the foot slips",
            )
        if c.cop:
            x0, x1, y0, y1 = sole.rectangle
            if w.contact == "toe":
                x0 = x1 = sole.toe_x
            px, py = (float(x) for x in w.cop)
            for axis, value, lo, hi in (("x", px, x0, x1), ("y", py, y0, y1)):
                if w.contact == "toe" and axis == "x":
                    continue
                if not lo <= value <= hi:
                    bound = lo if value < lo else hi
                    return FellError(
                        t,
                        "cop",
                        where,
                        value,
                        bound,
                        f"centre of pressure {axis} = {value:.6g} m outside the sole [{lo:g}, {hi:g}] m: the foot tips",
                    )
    return None


def check_body(
    c: SpatialFallCriteria,
    t: float,
    com_height: float,
    com_height_initial: float,
    joint_speed: np.ndarray,
    tau: np.ndarray,
) -> FellError | None:
    """CoM height, joint speed and torque, as :func:`uneven.falls.check`."""
    h_min = c.com_height_fraction * max(com_height_initial, 0.0)
    if com_height < h_min:
        return FellError(
            t,
            "com_height",
            "com",
            com_height,
            h_min,
            f"CoM height above the support {com_height:.6g} m below {c.com_height_fraction:g} x its initial "
            f"{com_height_initial:.6g} m = {h_min:.6g} m",
        )
    speed = np.abs(joint_speed)
    over = np.flatnonzero(speed > c.max_joint_speed)
    if over.size:
        i = int(over[np.argmax(speed[over])])
        return FellError(
            t,
            "joint_speed",
            c.joint_names[i],
            speed[i],
            c.max_joint_speed,
            f"|dq| = {speed[i]:.6g} rad/s above {c.max_joint_speed:g} rad/s",
        )
    mag = np.abs(tau)
    over = np.flatnonzero(mag > np.asarray(c.max_torque))
    if over.size:
        i = int(over[np.argmax(mag[over])])
        return FellError(
            t,
            "torque",
            c.joint_names[i],
            mag[i],
            c.max_torque[i],
            f"|tau| = {mag[i]:.6g} N m above {c.max_torque[i]:g} N m (a joint with no torque limit)",
        )
    return None
