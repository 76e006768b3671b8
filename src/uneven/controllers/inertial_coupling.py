r"""Controller A: inertial-coupling balance on a rotating surface (paper §2).

.. math::

    \dot\nu_{g,ref} &= [k_{px}(x_{gd} - x_g) - k_{dx}\dot x_g,\;
                        k_{p\phi}(\phi_d - \phi) - k_{d\phi}\dot\phi]      && (12) \\
    \ddot\theta_{ref} &= -H_{fl}^+(\tilde H_g \dot\nu_{g,ref} + c_f + g_f) - K_{d\theta}\dot\theta && (14) \\
    \tilde H_g &= \mathrm{diag}(-h_{f11}, h_{f22})                          && (15) \\
    \tau &= H_{lg}\dot\nu_{g,ref} + H_l \ddot\theta_{ref} + c_l + g_l,\quad H_{lg} = [0,\ h_{fl2}^T] && (16)

Eq. 16 as corrected in docs/method.md (the printed damping term does not conform).
With ``damper = "projected"`` the damper is
:math:`-(I - H_{fl}^+ H_{fl}) K_{d\theta}\dot\theta`, which leaves the base
accelerations untouched.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from uneven.controllers import gains as auto
from uneven.controllers.base import ControlInput, ControllerContext, ControllerType, ControlOutput, checked_pinv
from uneven.core.fields import NONNEG, POSITIVE, Field
from uneven.model.planar import NB, PHI


@dataclass(frozen=True)
class InertialCouplingGains:
    """Gains and targets of controller A.

    Attributes:
        kpx: CoM stiffness [s^-2].
        kdx: CoM damping [s^-1].
        kpphi: foot-angle stiffness [s^-2].
        kdphi: foot-angle damping [s^-1].
        kdtheta: self-motion damper ``K_dth`` diagonal [s^-1] (n).
        x_gd: CoM target ``x_gd`` [m].
        phi_d: foot-angle target [rad].
        damper: ``"unprojected"`` (paper) or ``"projected"`` (null space of ``H_fl``).
        rank_tol: ``H_fl`` counts as singular when ``sigma_min < rank_tol * sigma_max`` [-].
    """

    kpx: float
    kdx: float
    kpphi: float
    kdphi: float
    kdtheta: tuple[float, ...]
    x_gd: float
    phi_d: float
    damper: str = "unprojected"
    rank_tol: float = 1e-6


class InertialCouplingController:
    """Paper eq. 12, 14, 15, 16."""

    name = "inertial-coupling"

    def __init__(self, gains: InertialCouplingGains) -> None:
        self.gains = gains
        self.K_dth = np.diag(gains.kdtheta)

    def base_reference(self, inp: ControlInput) -> np.ndarray:
        """``nudot_gref = [xdd_gref, phidd_ref]`` (eq. 12) [m/s^2, rad/s^2]."""
        g = self.gains
        return np.array(
            [
                g.kpx * (g.x_gd - inp.com_x) - g.kdx * inp.com_xdot,
                g.kpphi * (g.phi_d - inp.q[PHI]) - g.kdphi * inp.v[PHI],
            ]
        )

    def compute(self, inp: ControlInput) -> ControlOutput:
        """Torques by eq. 14-16."""
        T = inp.terms
        H_fl_pinv = checked_pinv(T.H_fl, self.gains.rank_tol, inp.t, "H_fl")
        nu_ref = self.base_reference(inp)
        Ht_g = np.diag([-T.H_f[0, 0], T.H_f[1, 1]])
        thdot = inp.v[NB:]
        damping = self.K_dth @ thdot
        if self.gains.damper == "projected":
            damping = damping - H_fl_pinv @ (T.H_fl @ damping)
        thdd_ref = -H_fl_pinv @ (Ht_g @ nu_ref + T.c_f + T.g_f) - damping
        tau = T.H_fl[1] * nu_ref[1] + T.H_l @ thdd_ref + T.c_l + T.g_l
        return ControlOutput(tau=tau, thdd_ref=thdd_ref, base_ref=nu_ref)


AUTO = "(default: automatic gains, see natural_frequency)"
KEYS = {
    "kpx": Field(f"CoM stiffness [s^-2] {AUTO}", default=None, **NONNEG),
    "kdx": Field(f"CoM damping [s^-1] {AUTO}", default=None, **NONNEG),
    "kpphi": Field(f"foot-angle stiffness [s^-2] {AUTO}", default=None, **NONNEG),
    "kdphi": Field(f"foot-angle damping [s^-1] {AUTO}", default=None, **NONNEG),
    "kdtheta": Field(f"self-motion damper K_dth, one per joint [s^-1] {AUTO}", "joints", default=None, **NONNEG),
    "x_gd": Field("CoM target x_gd [m]", default=0.0),
    "phi_d_deg": Field("foot-angle target phi_d [deg]", default=90.0),
    "damper": Field("self-motion damper form", "choice", default="unprojected", options=("unprojected", "projected")),
    "rank_tol": Field("H_fl is singular when sigma_min < rank_tol * sigma_max [-]", default=1e-6, **POSITIVE),
    **auto.rule_keys(),
}
RULES = {"kpx": "kp", "kdx": "kd", "kpphi": "kp", "kdphi": "kd", "kdtheta": "kd_post*n"}


def resolve(c: dict[str, Any], ctx: ControllerContext) -> dict[str, Any]:
    """Fill the automatic gains."""
    return auto.fill(c, ctx.model, ctx.q0, ctx.control_period, RULES)


def make(c: dict[str, Any], ctx: ControllerContext) -> InertialCouplingController:
    """Controller A from its resolved keys."""
    gains = InertialCouplingGains(
        kpx=c["kpx"],
        kdx=c["kdx"],
        kpphi=c["kpphi"],
        kdphi=c["kdphi"],
        kdtheta=tuple(c["kdtheta"]),
        x_gd=c["x_gd"],
        phi_d=math.radians(c["phi_d_deg"]),
        damper=c["damper"],
        rank_tol=c["rank_tol"],
    )
    return InertialCouplingController(gains)


TYPE = ControllerType("inertial-coupling", "the paper's controller A (eq. 12-16)", KEYS, make, resolve)
