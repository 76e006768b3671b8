"""Physical failure criteria: has the robot fallen? Checked at every control sample.

A run *falls* (it stops with reason ``fell``, distinct from ``diverged``, which
means a number became NaN or infinite) at the first control sample whose
logged row meets one of these criteria, checked in this order:

1. ``foot_angle``: the foot angle ``phi`` (not wrapped) is outside
   ``[phi_min, phi_max]``; default ``[0, 180]`` deg: the ankle is at or below
   the level of the contact, the foot lies on or passes through the ground.
2. ``com_height``: the CoM height above the contact, ``z_g``, is below
   ``com_height_fraction * max(z_g(0), 0)``; default fraction 0.5.
3. ``joint_speed``: some ``|dtheta_i| > max_joint_speed``; default 50 rad/s.
4. ``torque``: some ``|tau_i| > max_torque`` on a joint that has no torque
   limit (a limited joint is saturated, so it cannot exceed its limit);
   default ``10 M g L``: ten times the static torque of the whole robot
   (mass ``M``, every link's length summed to ``L``) held horizontal.
5. ``contact_normal``: the passive contact would have to pull: its normal force
   (the pivot's, the toe's, the flat foot's total; see :mod:`uneven.supports.contact`)
   is below ``min_normal_force``, default 0 N; with ``sole_cop = true`` also the flat
   foot's toe or heel share (the centre of pressure leaves the sole: the foot would
   tip). ``sole_cop`` is off by default: the foot lock of the ideal jointed toe holds a
   heel that carries no load, and the paper's jointed toe (CoM target over the toe)
   ends so, its heel force going to 0 and to -9e-5 N at 2.29 s.
6. ``contact_friction``: the contact would slip: ``|F_t| > mu F_n``; default
   ``mu = 1.0``.

The contact criteria (:func:`check_contact`) take the contact force of the
sample, computed by the plant from its constrained dynamics with the sample's
torque held; the plants without an ideal contact (MuJoCo's real contact) have none.

Every bound is a scenario key of the ``[failure]`` section (``uneven keys``);
``inf`` (``-inf`` for ``phi_min_deg``, 0 for ``com_height_fraction``) turns
one off, ``enabled = false`` turns all off. :func:`check` is a pure function
of one logged row, so that another engine can reproduce it exactly.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from uneven.core.errors import SimulationError
from uneven.supports.contact import ContactForce

#: gravity used for the default torque bound [m/s^2]
GRAVITY = 9.81
#: the default torque bound is this many times M g L [-]
TORQUE_FACTOR = 10.0
#: criteria in the order they are checked
CRITERIA = ("foot_angle", "com_height", "joint_speed", "torque", "contact_normal", "contact_friction")


class FellError(SimulationError):
    """The robot fell: a physical failure criterion was met at a control sample.

    Args:
        time: time of the sample [s].
        criterion: one of :data:`CRITERIA`.
        where: the coordinate or joint concerned (``phi``, ``com``, a joint name).
        value: the value that broke the bound [rad, m, rad/s or N m].
        bound: the bound it broke, same unit.
        detail: one sentence with the value, the bound and their units.
    """

    reason = "fell"

    def __init__(self, time: float, criterion: str, where: str, value: float, bound: float, detail: str) -> None:
        self.criterion = criterion
        self.value = float(value)
        self.bound = float(bound)
        super().__init__(time, criterion.replace("_", " "), where, detail)

    def as_dict(self) -> dict[str, Any]:
        """Structured form: the common fields plus ``criterion``, ``value`` and ``bound`` (SI)."""
        return {**super().as_dict(), "criterion": self.criterion, "value": self.value, "bound": self.bound}


@dataclass(frozen=True)
class FallCriteria:
    """The bounds of :func:`check`, resolved for one robot.

    Attributes:
        phi_min: lowest foot angle [rad] (may be -inf).
        phi_max: highest foot angle [rad] (may be inf).
        com_height_fraction: fraction of the initial CoM height below which the robot fell [-].
        max_joint_speed: bound on every ``|dtheta_i|`` [rad/s] (may be inf).
        max_torque: per-joint bound on ``|tau_i|`` [N m]; inf on joints with a torque limit.
        joint_names: names of the joints, for messages.
        min_normal_force: a passive contact's normal force below this pulls [N] (-inf: never).
        mu: friction coefficient of the passive contacts [-] (inf: never slips).
        sole_cop: on the flat foot, check the toe's and the heel's normal force each (the centre of pressure
            within the sole), not only their sum.
    """

    phi_min: float
    phi_max: float
    com_height_fraction: float
    max_joint_speed: float
    max_torque: tuple[float, ...]
    joint_names: tuple[str, ...]
    min_normal_force: float = 0.0
    mu: float = 1.0
    sole_cop: bool = False

    @staticmethod
    def from_resolved(
        failure: dict[str, Any], torque_limits: Sequence[float | None], names: Sequence[str]
    ) -> FallCriteria | None:
        """The criteria of a resolved ``[failure]`` section (None if ``enabled`` is false).

        Args:
            failure: the resolved section (``max_torque`` already a number [N m]).
            torque_limits: per-joint torque limit [N m], None or inf where unlimited.
            names: joint names.
        """
        if not failure["enabled"]:
            return None
        unlimited = [lim is None or math.isinf(lim) for lim in torque_limits]
        return FallCriteria(
            phi_min=math.radians(failure["phi_min_deg"]),
            phi_max=math.radians(failure["phi_max_deg"]),
            com_height_fraction=failure["com_height_fraction"],
            max_joint_speed=failure["max_joint_speed"],
            max_torque=tuple(failure["max_torque"] if u else math.inf for u in unlimited),
            joint_names=tuple(names),
            min_normal_force=failure["min_normal_force"],
            mu=failure["mu"],
            sole_cop=failure["sole_cop"],
        )


def default_max_torque(total_mass: float, total_length: float) -> float:
    """The default torque bound ``TORQUE_FACTOR * M g L`` [N m] (mass [kg], length [m])."""
    return TORQUE_FACTOR * total_mass * GRAVITY * total_length


def check(
    c: FallCriteria,
    t: float,
    phi: float,
    com_height: float,
    com_height_initial: float,
    theta_dot: np.ndarray,
    tau: np.ndarray,
) -> FellError | None:
    """The first criterion a logged row meets, or None (NaN meets none: that is divergence).

    Args:
        c: the criteria.
        t: sample time [s].
        phi: foot angle [rad].
        com_height: CoM height above the contact [m].
        com_height_initial: the CoM height of the first row [m].
        theta_dot: joint velocities [rad/s].
        tau: applied joint torques [N m].
    """
    if phi < c.phi_min or phi > c.phi_max:
        bound = c.phi_min if phi < c.phi_min else c.phi_max
        return FellError(
            t,
            "foot_angle",
            "phi",
            phi,
            bound,
            f"foot angle {math.degrees(phi):.3f} deg outside "
            f"[{math.degrees(c.phi_min):g}, {math.degrees(c.phi_max):g}] deg",
        )
    h_min = c.com_height_fraction * max(com_height_initial, 0.0)
    if com_height < h_min:
        return FellError(
            t,
            "com_height",
            "com",
            com_height,
            h_min,
            f"CoM height above the contact {com_height:.6g} m below {c.com_height_fraction:g} x its initial "
            f"{com_height_initial:.6g} m = {h_min:.6g} m",
        )
    speed = np.abs(theta_dot)
    over = np.flatnonzero(speed > c.max_joint_speed)
    if over.size:
        i = int(over[np.argmax(speed[over])])
        return FellError(
            t,
            "joint_speed",
            c.joint_names[i],
            speed[i],
            c.max_joint_speed,
            f"|dtheta| = {speed[i]:.6g} rad/s above {c.max_joint_speed:g} rad/s",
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


def check_contact(c: FallCriteria, t: float, force: ContactForce | None) -> FellError | None:
    """The contact criterion the sample's contact force meets, or None (NaN meets none: that is divergence).

    Args:
        c: the criteria.
        t: sample time [s].
        force: the contact force of the sample (:class:`~uneven.supports.contact.ContactForce`), or None.
    """
    if force is None:
        return None
    points = [(force.contact, force.normal)]
    if c.sole_cop and not math.isnan(force.heel_normal):  # the flat foot: the toe and the heel each push
        points += [("toe", force.toe_normal), ("heel", force.heel_normal)]
    for where, normal in points:
        if normal < c.min_normal_force:
            return FellError(
                t,
                "contact_normal",
                where,
                normal,
                c.min_normal_force,
                f"normal force {normal:.6g} N below {c.min_normal_force:g} N: the {where} would have to pull "
                f"the foot down",
            )
    limit = c.mu * force.normal
    if math.isfinite(c.mu) and abs(force.tangential) > limit:  # mu = inf: never slips
        return FellError(
            t,
            "contact_friction",
            force.contact,
            abs(force.tangential),
            limit,
            f"tangential force |F_t| = {abs(force.tangential):.6g} N above mu F_n = {c.mu:g} x "
            f"{force.normal:.6g} N = {limit:.6g} N: the {force.contact} would slip",
        )
    return None
