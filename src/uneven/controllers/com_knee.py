r"""Controller B: CoM balance and knee straightening on a jointed toe (paper §3).

.. math::

    \ddot\theta_{2,ref} &= k_{p\theta2}(\theta_{2d} - \theta_2) - k_{d\theta2}\dot\theta_2 && (17) \\
    \ddot x_{g,ref} &= k_{px}(x_{gd} - x_g) - k_{dx}\dot x_g                               && (19) \\
    \ddot\theta_{13,ref} &= h_{gl}^+(h_{f11}\ddot x_{g,ref} - h_{fl12}\ddot\theta_{2,ref} - c_{f1} - g_{f1})
                           - K_{d\theta13}\dot\theta_{13}                                   && (18)

with :math:`h_{gl} = [h_{fl11}, h_{fl13}]`; eq. 18 as corrected in docs/method.md
(``sign = "paper"`` selects the printed form, whose CoM loop has positive
feedback; it exists to document that). The foot angle is not controlled.
Torque: exact inverse dynamics of the chain in its current mode (passive foot
row solved for ``phidd`` before the heel lands; fixed base after).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from uneven.controllers import gains as auto
from uneven.controllers.base import (
    ControlInput,
    ControllerContext,
    ControllerType,
    ControlOutput,
    underactuated_torque,
)
from uneven.core.errors import SingularCouplingError
from uneven.core.fields import N_JOINTS_MINUS_1, NONNEG, POSITIVE, Field, FieldProblem
from uneven.model.planar import NB, PHI


@dataclass(frozen=True)
class ComKneeGains:
    """Gains and targets of controller B.

    Attributes:
        kpx: CoM stiffness [s^-2].
        kdx: CoM damping [s^-1].
        kpth2: knee stiffness [s^-2].
        kdth2: knee damping [s^-1].
        kdtheta13: self-motion damper on the CoM joints [s^-1] (n - 1).
        x_gd: CoM target [m].
        th2_d: knee target [rad].
        knee: index of the knee among the joints (0-based).
        sign: ``"corrected"`` (docs/method.md) or ``"paper"`` (printed eq. 18).
        rank_tol: ``h_gl`` counts as singular when its norm is below this
            fraction of the norm of the first row of ``H_fl`` [-].
        x_gd_landed: CoM target once the foot is locked (heel down) [m];
            ``None``: ``x_gd`` throughout. Not in the paper: with ``x_gd = 0``
            the CoM sits over the toe, the edge of the support, so a real heel
            carries no load (see ``uneven validate jointed-toe``).
    """

    kpx: float
    kdx: float
    kpth2: float
    kdth2: float
    kdtheta13: tuple[float, ...]
    x_gd: float
    th2_d: float
    knee: int = 1
    sign: str = "corrected"
    rank_tol: float = 1e-6
    x_gd_landed: float | None = None


class ComKneeController:
    """Paper eq. 17, 18 (corrected), 19."""

    name = "com-knee"

    def __init__(self, gains: ComKneeGains, n_joints: int) -> None:
        self.gains = gains
        self.others = [i for i in range(n_joints) if i != gains.knee]
        self.K_dth13 = np.diag(gains.kdtheta13)

    def compute(self, inp: ControlInput) -> ControlOutput:
        """Reference accelerations by eq. 17-19, torque by exact inverse dynamics."""
        g, T = self.gains, inp.terms
        theta, thdot = inp.q[NB:], inp.v[NB:]
        k = g.knee
        thdd2 = g.kpth2 * (g.th2_d - theta[k]) - g.kdth2 * thdot[k]
        landed = g.x_gd_landed is not None and PHI in inp.mode.locked
        x_target = g.x_gd_landed if landed else g.x_gd
        xdd_gref = g.kpx * (x_target - inp.com_x) - g.kdx * inp.com_xdot
        row = T.H_fl[0]
        h_gl = row[self.others]
        if not np.linalg.norm(h_gl) >= g.rank_tol * np.linalg.norm(row):
            raise SingularCouplingError(
                inp.t,
                "coupling inertia",
                "h_gl = H_fl[0, CoM joints]",
                f"|h_gl| = {np.linalg.norm(h_gl):.3e} < rank_tol {g.rank_tol:g} x |h_fl1| = {np.linalg.norm(row):.3e}",
            )
        h_gl_pinv = h_gl / (h_gl @ h_gl)  # pseudo-inverse of a non-zero row
        if g.sign == "corrected":
            target = T.H_f[0, 0] * xdd_gref - row[k] * thdd2 - T.c_f[0] - T.g_f[0]
        else:  # as printed in the paper
            target = -(xdd_gref + row[k] * thdd2 + T.c_f[0] + T.g_f[0])
        thdd = np.empty(len(theta))
        thdd[k] = thdd2
        thdd[self.others] = h_gl_pinv * target - self.K_dth13 @ thdot[self.others]
        tau = underactuated_torque(T, inp.mode, thdd)
        return ControlOutput(tau=tau, thdd_ref=thdd, base_ref=np.array([xdd_gref, np.nan]))


AUTO = "(default: automatic gains, see natural_frequency)"
KEYS = {
    "kpx": Field(f"CoM stiffness [s^-2] {AUTO}", default=None, **NONNEG),
    "kdx": Field(f"CoM damping [s^-1] {AUTO}", default=None, **NONNEG),
    "kpth2": Field(f"knee stiffness [s^-2] {AUTO}", default=None, **NONNEG),
    "kdth2": Field(f"knee damping [s^-1] {AUTO}", default=None, **NONNEG),
    "kdtheta13": Field(
        f"self-motion damper on the CoM joints (all but the knee) [s^-1] {AUTO}",
        "joints",
        default=None,
        length=N_JOINTS_MINUS_1,
        **NONNEG,
    ),
    "x_gd": Field("CoM target x_gd [m]", default=0.0),
    "th2_d_deg": Field("knee target [deg]", default=0.0),
    "x_gd_landed": Field(
        "CoM target once the heel is down and the foot locked [m] (not in the paper; default: x_gd)", default=None
    ),
    "knee": Field("name of the knee joint", "text", default="knee"),
    "sign": Field(
        "eq. 18 as corrected (docs/method.md), or as printed",
        "choice",
        default="corrected",
        options=("corrected", "paper"),
    ),
    "rank_tol": Field("h_gl is singular when |h_gl| < rank_tol * |h_fl1| [-]", default=1e-6, **POSITIVE),
    **auto.rule_keys(),
}
RULES = {"kpx": "kp", "kdx": "kd", "kpth2": "kp", "kdth2": "kd"}


def resolve(c: dict[str, Any], ctx: ControllerContext) -> dict[str, Any]:
    """Check the knee names a joint; fill the automatic gains."""
    names = [j.name for j in ctx.robot.joints]
    if c["knee"] not in names:
        raise FieldProblem("knee", c["knee"], f"a joint of robot {ctx.robot.name!r}: {', '.join(names)}")
    out = auto.fill(c, ctx.model, ctx.q0, ctx.control_period, {**RULES, "kdtheta13": "kd_post"})
    if c["kdtheta13"] is None:
        out["kdtheta13"] = [out["kdtheta13"]] * (ctx.robot.n_joints - 1)
    return out


def make(c: dict[str, Any], ctx: ControllerContext) -> ComKneeController:
    """Controller B from its resolved keys."""
    knee = [j.name for j in ctx.robot.joints].index(c["knee"])
    gains = ComKneeGains(
        kpx=c["kpx"],
        kdx=c["kdx"],
        kpth2=c["kpth2"],
        kdth2=c["kdth2"],
        kdtheta13=tuple(c["kdtheta13"]),
        x_gd=c["x_gd"],
        th2_d=math.radians(c["th2_d_deg"]),
        knee=knee,
        sign=c["sign"],
        rank_tol=c["rank_tol"],
        x_gd_landed=c["x_gd_landed"],
    )
    return ComKneeController(gains, ctx.robot.n_joints)


TYPE = ControllerType("com-knee", "the paper's controller B (eq. 17-19)", KEYS, make, resolve)
