r"""``joint-pd``: gravity-compensated joint-space PD holding the initial posture — what a user tries first.

.. math::

    \tau = g_l(q) + K_p(\theta_0 - \theta) - K_d\dot\theta

``theta_0`` is the initial joint angles (after ``[initial.solve]``). The
automatic gains give every joint the same natural frequency
:math:`\omega_n` and damping ratio :math:`\zeta` about the initial posture:
:math:`K_{p,i} = \omega_n^2 H_{l,ii}(q_0)`, :math:`K_{d,i} = 2\zeta\omega_n H_{l,ii}(q_0)`.
The law does not look at the foot: on a passive contact nothing holds the
robot over it (the measured runs say how far that gets).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from uneven.controllers import gains as auto
from uneven.controllers.base import ControlInput, ControllerContext, ControllerType, ControlOutput
from uneven.core.fields import NONNEG, Field
from uneven.model.planar import NB


@dataclass(frozen=True)
class JointPDGains:
    """Gains and posture of ``joint-pd``.

    Attributes:
        kp: joint stiffness, one per joint [N m/rad].
        kd: joint damping, one per joint [N m s/rad].
        theta_d: posture held [rad] (n).
    """

    kp: tuple[float, ...]
    kd: tuple[float, ...]
    theta_d: tuple[float, ...]


class JointPDController:
    """``tau = g_l + K_p (theta_0 - theta) - K_d thetadot``."""

    name = "joint-pd"

    def __init__(self, gains: JointPDGains) -> None:
        self.kp, self.kd = np.array(gains.kp), np.array(gains.kd)
        self.theta_d = np.array(gains.theta_d)

    def compute(self, inp: ControlInput) -> ControlOutput:
        """Torque by the PD law [N m]."""
        theta, thdot = inp.q[NB:], inp.v[NB:]
        tau = inp.terms.g_l + self.kp * (self.theta_d - theta) - self.kd * thdot
        nan = np.full(len(theta), np.nan)
        return ControlOutput(tau=tau, thdd_ref=nan, base_ref=np.full(NB, np.nan))


KEYS = {
    "kp": Field(
        "joint stiffness, one per joint [N m/rad] (default: omega_n^2 H_l,ii at the initial posture)",
        "joints",
        default=None,
        **NONNEG,
    ),
    "kd": Field(
        "joint damping, one per joint [N m s/rad] (default: 2 zeta omega_n H_l,ii at the initial posture)",
        "joints",
        default=None,
        **NONNEG,
    ),
    "x_gd": Field("CoM target the run is judged by [m] (the law does not use it)", default=0.0),
    "phi_d_deg": Field(
        "foot-angle target the run is judged by [deg] (the law does not use it; "
        "default: 90 on a rotating surface, none (no foot task) on a jointed toe)",
        default=None,
    ),
    **auto.rule_keys(),
}


def resolve(c: dict[str, Any], ctx: ControllerContext) -> dict[str, Any]:
    """Fill the automatic gains and the judged foot-angle target."""
    out = dict(c)
    if out["kp"] is None or out["kd"] is None:
        if out["natural_frequency"] is None:
            out["natural_frequency"] = auto.natural_frequency(ctx.model, ctx.q0, ctx.control_period)
        wn, zeta = out["natural_frequency"], out["damping_ratio"]
        inertia = np.diag(ctx.model.mass_matrix(ctx.q0))[NB:]
        if out["kp"] is None:
            out["kp"] = [float(wn**2 * x) for x in inertia]
        if out["kd"] is None:
            out["kd"] = [float(2.0 * zeta * wn * x) for x in inertia]
    if out["phi_d_deg"] is None:
        out["phi_d_deg"] = auto.foot_target_deg(ctx.support)
    return out


def make(c: dict[str, Any], ctx: ControllerContext) -> JointPDController:
    """The controller from its resolved keys, holding the initial joint angles."""
    return JointPDController(JointPDGains(tuple(c["kp"]), tuple(c["kd"]), tuple(float(x) for x in ctx.q0[NB:])))


TYPE = ControllerType("joint-pd", "gravity-compensated joint PD holding the initial posture", KEYS, make, resolve)
