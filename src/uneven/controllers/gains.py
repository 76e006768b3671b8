r"""Automatic gains: a rule that sets every gain from the robot, so that any robot balances untuned.

The robot, rigid in its initial posture, is an inverted pendulum on its
contact. With :math:`M` its mass, :math:`h` the distance from the contact to
its CoM and :math:`J = h_{f22}` its inertia about the contact (the foot-angle
entry of ``H``, Pinocchio's CRBA), it falls away from upright at the rate

.. math::

    \lambda = \sqrt{M g h / J} \quad [\mathrm{rad/s}]

(:math:`\sqrt{g/h}` for a point mass). Two knobs face the user: the closed-loop
natural frequency :math:`\omega_n` (``natural_frequency``; default
:data:`FREQUENCY_FACTOR` :math:`\lambda`, capped at :data:`MAX_SAMPLING_PRODUCT`
/ control period so that the loop is slow next to the sampling) and the damping
ratio :math:`\zeta` (``damping_ratio``, default 1: critically damped). Then

.. math::

    k_{px} = k_{p\phi} = \omega_n^2,\quad k_{dx} = k_{d\phi} = 2\zeta\omega_n,\quad
    k_{p,post} = \omega_p^2,\quad k_{d\theta} = 2\zeta\omega_p,\quad \omega_p = \omega_n / 2

(:math:`\omega_p`: the slower posture / self-motion loop). A CoM loop that also
feeds back the angular momentum about the contact, :math:`p_\phi` (the QP
controllers), is third order, since :math:`\dot p_\phi = -M g x_g` on a passive
contact: its poles are placed at :math:`(s + \omega_n)(s^2 + 2\zeta\omega_n s +
\omega_n^2)`, i.e. :math:`k_{dx} = (1 + 2\zeta)\omega_n`, :math:`k_{px} = (1 +
2\zeta)\omega_n^2`, :math:`k_{Lx} = \omega_n^3`. For the built-in
robots (upright, massless foot where the scenario says so): ``tamegaya-table1``
:math:`\lambda` = 5.8 rad/s, ``human-4link`` 2.9 rad/s (``uneven keys`` shows
the rule; ``run.json`` records the gains it gave).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from uneven.core.fields import POSITIVE, Field, FieldProblem
from uneven.model.planar import GRAVITY, PHI, PlanarModel

#: default natural frequency, in units of the fall rate lambda [-]
FREQUENCY_FACTOR = 2.0
#: the default natural frequency is at most this over the control period [-]
MAX_SAMPLING_PRODUCT = 0.1
#: posture / self-motion loop frequency over the natural frequency [-]
POSTURE_FACTOR = 0.5


class PendulumScales(NamedTuple):
    """The robot as a rigid inverted pendulum on its contact.

    Attributes:
        mass: total mass ``M`` [kg].
        com_distance: contact to CoM ``h`` [m].
        inertia: inertia about the contact ``J`` [kg m^2].
        fall_rate: ``lambda = sqrt(M g h / J)`` [rad/s].
    """

    mass: float
    com_distance: float
    inertia: float
    fall_rate: float


def pendulum_scales(model: PlanarModel, q: np.ndarray) -> PendulumScales:
    """Mass, CoM distance, inertia about the contact and fall rate at ``q`` [kg, m, kg m^2, rad/s]."""
    com, _ = model.com(q, np.zeros(model.nv))
    h = float(np.hypot(com[0] - q[0], com[1]))
    J = float(model.mass_matrix(q)[PHI, PHI])
    M = model.total_mass
    return PendulumScales(M, h, J, math.sqrt(M * GRAVITY * h / J))


def natural_frequency(model: PlanarModel, q: np.ndarray, period: float) -> float:
    """The default ``omega_n`` [rad/s]: ``FREQUENCY_FACTOR * lambda``, at most ``MAX_SAMPLING_PRODUCT / period``."""
    return min(FREQUENCY_FACTOR * pendulum_scales(model, q).fall_rate, MAX_SAMPLING_PRODUCT / period)


def fill(c: dict[str, Any], model: PlanarModel, q: np.ndarray, period: float, rules: dict[str, str]) -> dict[str, Any]:
    """Fill the keys of ``c`` that are ``None`` by the rule named for each in ``rules``.

    Args:
        c: resolved controller keys; ``natural_frequency`` [rad/s] and ``damping_ratio`` [-] among them.
        model: the robot's model.
        q: the configuration the rule is evaluated at [m, rad].
        period: control period [s].
        rules: key -> ``kp`` (``omega_n^2``), ``kd`` (``2 zeta omega_n``), ``kp_post`` (``omega_p^2``),
            ``kd_post`` (``2 zeta omega_p``); for a CoM loop with angular-momentum feedback (third order)
            ``kp3`` (``(1 + 2 zeta) omega_n^2``), ``kd3`` (``(1 + 2 zeta) omega_n``), ``kL3``
            (``omega_n^3``); each optionally suffixed ``*n`` for one value per joint.
    """
    out = dict(c)
    if all(out.get(key) is not None for key in rules):
        return out
    if out.get("natural_frequency") is None:
        out["natural_frequency"] = natural_frequency(model, q, period)
    wn, zeta = out["natural_frequency"], out["damping_ratio"]
    wp = POSTURE_FACTOR * wn
    try:
        values = {
            "kp": wn**2,
            "kd": 2.0 * zeta * wn,
            "kp3": (1.0 + 2.0 * zeta) * wn**2,
            "kd3": (1.0 + 2.0 * zeta) * wn,
            "kL3": wn**3,
            "kp_post": wp**2,
            "kd_post": 2.0 * zeta * wp,
        }
    except OverflowError:
        values = {"kp": math.inf}
    if not all(math.isfinite(v) for v in values.values()):  # a derived quantity: checked where it is computed
        key = "damping_ratio" if zeta > wn else "natural_frequency"
        raise FieldProblem(
            key,
            out[key],
            f"a value whose automatic gains are finite numbers (omega_n^3 and (1 + 2 zeta) omega_n^2 overflow "
            f"here; omega_n = {wn:.3g} rad/s, zeta = {zeta:.3g})",
        )
    for key, rule in rules.items():
        if out.get(key) is None:
            base, _, per_joint = rule.partition("*")
            out[key] = [values[base]] * model.n_joints if per_joint else values[base]
    return out


def foot_target_deg(support: dict[str, Any]) -> float | None:
    """The foot angle a balance controller brings the foot to by default [deg], or ``None``: no foot task.

    Upright (90) on a rotating surface; none on a jointed toe, where the foot
    is left to drop onto its heel (as the paper's controller B does): a target
    at the heel-down angle is approached but never reached, so the heel would
    never land.
    """
    return None if support.get("type") == "jointed-toe" else 90.0


def rule_keys() -> dict[str, Field]:
    """The scenario keys of the rule, shared by every controller that uses it."""
    return {
        "natural_frequency": Field(
            "closed-loop natural frequency omega_n of the automatic gains [rad/s] "
            f"(default: {FREQUENCY_FACTOR:g} x the robot's fall rate sqrt(M g h / J), "
            f"at most {MAX_SAMPLING_PRODUCT:g} / control_period)",
            default=None,
            **POSITIVE,
        ),
        "damping_ratio": Field("damping ratio zeta of the automatic gains [-]", default=1.0, **POSITIVE),
    }
