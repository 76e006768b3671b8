r"""``inertial-coupling-qp``: the paper's inertial-coupling law, torque-aware, as a lexicographic QP.

The tasks are the paper's (eq. 12-15) on the joint accelerations
:math:`\ddot\theta`, ranked:

.. math::

    1.\;& h_{fl1}\ddot\theta = M\ddot x_{g,ref} - c_{f1}
        && \text{(CoM: row 1 of } H_{fl}\ddot\theta = -(\tilde H_g\dot\nu_{g,ref} + c_f + g_f)) \\
    2.\;& h_{fl2}\ddot\theta = -h_{f22}\ddot\phi_{ref} - c_{f2} - g_{f2}
        && \text{(foot angle, only while the foot is passive)} \\
    3.\;& \ddot\theta = k_{p,post}(\theta_d - \theta) - K_{d\theta}\dot\theta
        && \text{(self-motion: damped, pulled to the initial posture)}

with :math:`\dot\nu_{g,ref}` from eq. 12, whose CoM row also feeds back the
angular momentum about the contact :math:`p_\phi = H_{\phi\cdot}\,v` while the foot
is passive:

.. math::

    \ddot x_{g,ref} = k_{px}(x_{gd} - x_g) - k_{dx}\dot x_g + k_{Lx}\,p_\phi / (M g)

On a passive contact :math:`\dot p_\phi = -M g x_g` (gravity is the only moment
about it), so a CoM loop without this term leaves :math:`p_\phi` wherever the
transient put it, and a robot at rest over the contact with :math:`p_\phi \ne 0`
must keep its joints moving. With :math:`k_{Lx} = 0` this is eq. 12. The torque is the exact inverse
dynamics of the chain in its mode, an affine map :math:`\tau = S\ddot\theta + s`
(:func:`~uneven.controllers.base.torque_map`), so the torque limits
:math:`|\tau_i| \le \bar\tau_i` are linear constraints. Level ``k`` minimises
its task's squared residual subject to the limits and to every earlier level
keeping its optimum (an equality); each level is a ProxQP problem in
:math:`\tau` (box constraints). When the unconstrained solution is within the
limits it is the answer, in closed form:

.. math::

    \ddot\theta = A^+ r + (I - A^+ A)\,p

(:math:`A, r` the rows of levels 1-2, :math:`p` level 3) — controller A with
the projected damper (and, with :math:`k_{p,post} = 0`, exactly it).

Every level also keeps within the joint ranges and the contact: the range
bounds of ``wbc-qp`` on the accelerations,
:math:`2(\theta_{lo} - \theta - \dot\theta T)/T^2 \le \ddot\theta \le 2(\theta_{hi} - \theta - \dot\theta T)/T^2`
(``range_horizon`` ``T``), and the passive contact's force pushing and inside the
friction cone, :math:`F_z \ge 0`, :math:`|F_x| \le \mu F_z` (``failure.mu``;
:func:`~uneven.controllers.base.contact_constraints`), all linear in
:math:`\tau` through :math:`\ddot\theta = S^{-1}(\tau - s)`. The closed form is the
answer only when it meets all of them. The
damper acts only in the null space of the balance tasks, at a rate
:math:`k_{d\theta}` the automatic gains keep at or below :math:`0.1/\Delta t`,
so it is stable at the control period whatever the robot. The controller
computes at the state predicted half a period ahead
(:class:`~uneven.controllers.base.MidPeriodPredictor`, ``prediction``), where
the held torque acts on average: without it the 70-kg ``human-4link`` on a
rotating surface oscillates with growing amplitude at the 2-ms period.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from uneven.controllers import gains as auto
from uneven.controllers import qp
from uneven.controllers.base import (
    ControlInput,
    ControllerContext,
    ControllerType,
    ControlOutput,
    MidPeriodPredictor,
    checked_pinv,
    contact_torque_constraints,
    torque_map,
)
from uneven.core.errors import QPError
from uneven.core.fields import NONNEG, POSITIVE, Field
from uneven.model.planar import GRAVITY, NB, PHI, PlanarModel


@dataclass(frozen=True)
class InertialCouplingQPGains:
    """Gains, targets and limits of ``inertial-coupling-qp``.

    Attributes:
        kpx: CoM stiffness [s^-2].
        kdx: CoM damping [s^-1].
        kLx: CoM feedback on the angular momentum about the contact [s^-3].
        kpphi: foot-angle stiffness [s^-2].
        kdphi: foot-angle damping [s^-1].
        kdtheta: self-motion damper, one per joint [s^-1].
        kp_posture: self-motion pull to ``theta_d``, one per joint [s^-2].
        x_gd: CoM target [m].
        phi_d: foot-angle target [rad], or ``None``: no foot task.
        theta_d: posture target [rad] (n).
        torque_limit: symmetric torque limits [N m] (n; ``inf``: none).
        rank_tol: the task rows count as singular when ``sigma_min < rank_tol * sigma_max`` [-].
        prediction: ``mid-period`` (compute at the predicted mid-period state) or ``none``.
        always_qp: solve the QPs even when the closed form is within the limits (for tests).
        lower: lower joint range limits [rad] (n; -inf: none).
        upper: upper joint range limits [rad] (n; inf: none).
        range_horizon: horizon ``T`` of the range bounds [s].
        mu: friction coefficient the contact force is kept within [-] (inf: no friction rows).
        range_margin: the range bounds keep this far inside each limit [rad].
    """

    kpx: float
    kdx: float
    kLx: float
    kpphi: float
    kdphi: float
    kdtheta: tuple[float, ...]
    kp_posture: tuple[float, ...]
    x_gd: float
    phi_d: float | None
    theta_d: tuple[float, ...]
    torque_limit: tuple[float, ...]
    rank_tol: float = 1e-6
    prediction: str = "mid-period"
    always_qp: bool = False
    lower: tuple[float, ...] = ()
    upper: tuple[float, ...] = ()
    range_horizon: float = 0.02
    mu: float = 1.0
    range_margin: float = 0.0


class InertialCouplingQPController:
    """Ranked CoM, foot-angle and self-motion tasks under torque limits."""

    name = "inertial-coupling-qp"

    def __init__(
        self,
        gains: InertialCouplingQPGains,
        predictor: MidPeriodPredictor | None = None,
        model: PlanarModel | None = None,
    ) -> None:
        self.gains = gains
        self.lim = np.array(gains.torque_limit, dtype=float)
        self.predictor = predictor
        self.model = model
        self._warm: np.ndarray | None = None
        self._sample: ControlInput | None = None

    def inequalities(self, inp: ControlInput, S: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(G, h)``: the joint ranges (at ``inp``) and the contact force (at the sample) as ``G tau <= h`` [N m]."""
        g = self.gains
        n = len(s)
        S_inv = np.linalg.inv(S)
        rows, rhs = [np.zeros((0, n))], [np.zeros(0)]
        if g.lower:
            theta, thdot, T = inp.q[NB:], inp.v[NB:], g.range_horizon
            lo = np.array(g.lower, dtype=float) + g.range_margin
            hi = np.array(g.upper, dtype=float) - g.range_margin
            lo_acc = 2.0 * (lo - theta - thdot * T) / T**2
            hi_acc = 2.0 * (hi - theta - thdot * T) / T**2
            for bound, sign in ((hi_acc, 1.0), (lo_acc, -1.0)):
                keep = np.isfinite(bound)
                rows.append(sign * S_inv[keep])
                rhs.append(sign * (bound[keep] + S_inv[keep] @ s))
        if self.model is not None:
            Gc, hc = contact_torque_constraints(self.model, self._sample or inp, g.mu)
            rows.append(Gc)
            rhs.append(hc)
        return np.vstack(rows), np.concatenate(rhs)

    def tasks(self, inp: ControlInput) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Rows ``A`` and targets ``r`` of levels 1-2, level 3's ``p`` [rad/s^2], and ``nu_gref``."""
        g, T = self.gains, inp.terms
        foot_task = PHI not in inp.mode.locked and g.phi_d is not None
        nu_ref = np.array(
            [
                g.kpx * (g.x_gd - inp.com_x) - g.kdx * inp.com_xdot,
                g.kpphi * (g.phi_d - inp.q[PHI]) - g.kdphi * inp.v[PHI] if foot_task else np.nan,
            ]
        )
        if PHI not in inp.mode.locked and g.kLx:
            nu_ref[0] += g.kLx * (T.H[PHI] @ inp.v) / (T.H_f[0, 0] * GRAVITY)
        r = np.array(
            [
                T.H_f[0, 0] * nu_ref[0] - T.c_f[0] - T.g_f[0],
                -T.H_f[1, 1] * nu_ref[1] - T.c_f[1] - T.g_f[1],
            ]
        )
        rows = [0, 1] if foot_task else [0]
        theta, thdot = inp.q[NB:], inp.v[NB:]
        p = np.asarray(g.kp_posture) * (np.asarray(g.theta_d) - theta) - np.asarray(g.kdtheta) * thdot
        return T.H_fl[rows], r[rows], p, nu_ref

    def compute(self, inp: ControlInput) -> ControlOutput:
        """Torques for the sample (at the predicted mid-period state, if set; the contact kept at the sample)."""
        self._sample = inp  # the contact is kept at the sample (solve() at the predicted state)
        try:
            if self.predictor is not None:
                inp = self.predictor.predict(inp, self._warm)
            return self.solve(inp)
        finally:
            self._sample = None

    def solve(self, inp: ControlInput) -> ControlOutput:
        """Closed form if within the limits, else the ranked QPs."""
        A, r, p, nu_ref = self.tasks(inp)
        A_pinv = checked_pinv(A, self.gains.rank_tol, inp.t, "H_fl (balance task rows)")
        thdd = A_pinv @ r + p - A_pinv @ (A @ p)
        S, s = torque_map(inp.terms, inp.mode)
        tau = S @ thdd + s
        G, h = self.inequalities(inp, S, s)
        outside = G.size and np.any(G @ tau > h + 1e-9 * np.maximum(1.0, np.abs(h)))
        if self.gains.always_qp or np.any(np.abs(tau) > self.lim) or outside:
            tau = self.ranked(inp.t, A, r, p, S, s, G, h)
            thdd = np.linalg.solve(S, tau - s)
        self._warm = tau
        return ControlOutput(tau=tau, thdd_ref=thdd, base_ref=nu_ref)

    def ranked(
        self,
        t: float,
        A: np.ndarray,
        r: np.ndarray,
        p: np.ndarray,
        S: np.ndarray,
        s: np.ndarray,
        G: np.ndarray | None = None,
        h: np.ndarray | None = None,
    ) -> np.ndarray:
        """The lexicographic solution in torque space [N m]: one ProxQP problem per level (``G tau <= h`` kept)."""
        n = len(s)
        S_inv = np.linalg.inv(S)
        levels = [(A[i : i + 1], r[i : i + 1]) for i in range(A.shape[0])] + [(np.eye(n), p)]
        names = ["CoM", "foot angle", "self-motion"] if A.shape[0] == 2 else ["CoM", "self-motion"]
        kept_rows: list[np.ndarray] = []
        kept_values: list[np.ndarray] = []
        tau = self._warm if self._warm is not None and self._warm.shape == (n,) else s
        tau = np.clip(tau, -self.lim, self.lim)
        for k, ((Ak, rk), name) in enumerate(zip(levels, names, strict=True)):
            B = Ak @ S_inv  # task residual: B tau - d
            d = rk + B @ s
            scale = 1.0 / max(1.0, float(np.abs(B).max()))
            B, d = B * scale, d * scale
            eq = {"A": np.vstack(kept_rows), "b": np.concatenate(kept_values)} if kept_rows else {}
            if G is not None and G.size:
                eq.update(G=G, h=h)
            try:
                found = qp.solve(
                    B.T @ B,
                    -B.T @ d,
                    t=t,
                    what=f"{self.name} level {name}",
                    lb=-self.lim,
                    ub=self.lim,
                    initvals=tau,
                    **eq,
                )
            except QPError:
                if k == 0:
                    raise
                break  # a later level's set is a point or a sliver: the earlier levels' answer stands
            tau = np.clip(found, -self.lim, self.lim)
            kept_rows.append(B)
            kept_values.append(B @ tau)
        return np.clip(tau, -self.lim, self.lim)


AUTO = "(default: automatic gains, see natural_frequency)"
KEYS = {
    "kpx": Field(f"CoM stiffness [s^-2] {AUTO}", default=None, **NONNEG),
    "kdx": Field(f"CoM damping [s^-1] {AUTO}", default=None, **NONNEG),
    "kLx": Field(
        f"CoM feedback on the angular momentum about the contact [s^-3]; 0: the paper's eq. 12 {AUTO}",
        default=None,
        **NONNEG,
    ),
    "kpphi": Field(f"foot-angle stiffness [s^-2] {AUTO}", default=None, **NONNEG),
    "kdphi": Field(f"foot-angle damping [s^-1] {AUTO}", default=None, **NONNEG),
    "kdtheta": Field(f"self-motion damper, one per joint [s^-1] {AUTO}", "joints", default=None, **NONNEG),
    "kp_posture": Field(
        f"self-motion pull to the initial posture, one per joint [s^-2] {AUTO}", "joints", default=None, **NONNEG
    ),
    "x_gd": Field("CoM target x_gd [m]", default=0.0),
    "phi_d_deg": Field(
        "foot-angle target phi_d [deg] (default: 90 on a rotating surface, none (no foot task) on a jointed toe)",
        default=None,
    ),
    "rank_tol": Field("task rows are singular when sigma_min < rank_tol * sigma_max [-]", default=1e-6, **POSITIVE),
    "range_horizon": Field(
        "horizon of the joint-range bounds on the accelerations [s]: a joint braking at the bound stops within it "
        "(default: the slower of 50 control periods and the posture loop's time constant 1 / kd_post)",
        default=None,
        **POSITIVE,
    ),
    "range_margin_deg": Field(
        "the joint-range bounds keep this far inside each range limit [deg] (recovery's limit_margin_deg is 1)",
        default=2.0,
        **NONNEG,
    ),
    "prediction": Field(
        "compute at the state predicted half a control period ahead (where the held torque acts on average), "
        "or at the sample",
        "choice",
        default="mid-period",
        options=("mid-period", "none"),
    ),
    **auto.rule_keys(),
}
RULES = {
    "kpx": "kp3",
    "kdx": "kd3",
    "kLx": "kL3",
    "kpphi": "kp",
    "kdphi": "kd",
    "kdtheta": "kd_post*n",
    "kp_posture": "kp_post*n",
}


def resolve(c: dict[str, Any], ctx: ControllerContext) -> dict[str, Any]:
    """Fill the automatic gains and the foot-angle target."""
    out = auto.fill(c, ctx.model, ctx.q0, ctx.control_period, RULES)
    if out["phi_d_deg"] is None:
        out["phi_d_deg"] = auto.foot_target_deg(ctx.support)
    if out["range_horizon"] is None:
        out["range_horizon"] = 50.0 * ctx.control_period
    return out


def make(c: dict[str, Any], ctx: ControllerContext) -> InertialCouplingQPController:
    """The controller from its resolved keys; posture target: the initial joint angles; limits, ranges: the robot's."""
    gains = InertialCouplingQPGains(
        kpx=c["kpx"],
        kdx=c["kdx"],
        kLx=c["kLx"],
        kpphi=c["kpphi"],
        kdphi=c["kdphi"],
        kdtheta=tuple(c["kdtheta"]),
        kp_posture=tuple(c["kp_posture"]),
        x_gd=c["x_gd"],
        phi_d=None if c["phi_d_deg"] is None else math.radians(c["phi_d_deg"]),
        theta_d=tuple(float(x) for x in ctx.q0[NB:]),
        torque_limit=tuple(qp.limits_array(tuple(j.torque_limit for j in ctx.robot.joints))),
        rank_tol=c["rank_tol"],
        prediction=c["prediction"],
        lower=tuple(-math.inf if j.lower is None else j.lower for j in ctx.robot.joints),
        upper=tuple(math.inf if j.upper is None else j.upper for j in ctx.robot.joints),
        range_horizon=c["range_horizon"],
        mu=1.0 if ctx.falls is None else ctx.falls.mu,
        range_margin=math.radians(c["range_margin_deg"]),
    )
    predictor = MidPeriodPredictor(ctx.robot, ctx.control_period) if c["prediction"] == "mid-period" else None
    return InertialCouplingQPController(gains, predictor, ctx.model)


TYPE = ControllerType(
    "inertial-coupling-qp",
    "the paper's tasks ranked CoM > foot > self-motion, as QPs under the torque limits",
    KEYS,
    make,
    resolve,
)
