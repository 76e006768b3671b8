r"""``wbc-qp``: a whole-body QP in the style of TSID / mc_rtc, on ProxQP through qpsolvers.

Variables :math:`x = [\ddot q, \tau]` (``q = [x_f, phi, theta]``). Weighted tasks:

.. math::

    \min_x\; & w_{com}\,\big((H_{x\cdot}\ddot q + c_x)/M - \ddot x_{g,ref}\big)^2 / h^2
      + w_{foot}\,(\ddot\phi - \ddot\phi_{ref})^2
      + w_{post}\,\lVert\ddot\theta - p\rVert^2 + w_\tau\,\lVert\tau\rVert^2 / (M g h)^2 \\
    \text{s.t. } & H_{P\cdot}\ddot q + b_P = 0 \;\text{(passive base rows)},\quad
      \ddot q_L = 0 \;\text{(locked base coordinates)},\quad
      H_{J\cdot}\ddot q + b_J = \tau, \\
    & -\bar\tau \le \tau \le \bar\tau,\quad
      \underline a \le \ddot\theta \le \bar a,\quad
      F_z \ge 0,\; |F_x| \le \mu F_z

with :math:`M\ddot x_g = H_{x\cdot}\ddot q + c_x` (the horizontal-momentum row,
eq. 7), ``h`` the CoM distance from the contact at the start (it makes the CoM
task an angular acceleration), the CoM and foot references of
``inertial-coupling-qp`` (eq. 12 with angular-momentum feedback),
:math:`p = k_{p,post}(\theta_0 - \theta) - K_{d\theta}\dot\theta`, and the joint
ranges as acceleration bounds: with horizon ``T``,
:math:`\bar a = 2(\theta_{max} - \theta - \dot\theta T)/T^2` (likewise
:math:`\underline a`), so that a joint braking at the bound stops inside its
range; the passive contact's force (:func:`~uneven.controllers.base.contact_constraints`, linear in
:math:`\ddot q`) pushes and stays inside the friction cone (``failure.mu``).
An infeasible problem (range and torque bounds in conflict) is a
:class:`~uneven.core.errors.QPError`. Without active bounds the answer is the
equality-constrained least-squares solution (:meth:`WbcQPController.closed_form`).
Like ``inertial-coupling-qp`` it computes at the predicted mid-period state.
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
    contact_torque_constraints,
)
from uneven.controllers.inertial_coupling_qp import KEYS as IC_KEYS
from uneven.controllers.inertial_coupling_qp import RULES as IC_RULES
from uneven.core.fields import POSITIVE, Field
from uneven.model.planar import GRAVITY, NB, PHI, PlanarModel


@dataclass(frozen=True)
class WbcQPGains:
    """Gains, weights, targets and limits of ``wbc-qp``.

    Attributes:
        kpx, kdx, kLx: CoM stiffness [s^-2], damping [s^-1], angular-momentum feedback [s^-3].
        kpphi, kdphi: foot-angle stiffness [s^-2] and damping [s^-1].
        kdtheta: posture damping, one per joint [s^-1].
        kp_posture: posture stiffness, one per joint [s^-2].
        w_com, w_foot, w_posture, w_torque: task weights [-].
        x_gd: CoM target [m].
        phi_d: foot-angle target [rad], or ``None``: no foot task.
        theta_d: posture target [rad] (n).
        torque_limit: symmetric torque limits [N m] (n; ``inf``: none).
        lower, upper: joint ranges [rad] (n; ``-inf`` / ``inf``: none).
        range_horizon: horizon ``T`` of the range bounds [s].
        com_distance: ``h`` [m].
        mass: ``M`` [kg].
        mu: friction coefficient the contact force is kept within [-] (inf: no friction rows).
    """

    kpx: float
    kdx: float
    kLx: float
    kpphi: float
    kdphi: float
    kdtheta: tuple[float, ...]
    kp_posture: tuple[float, ...]
    w_com: float
    w_foot: float
    w_posture: float
    w_torque: float
    x_gd: float
    phi_d: float | None
    theta_d: tuple[float, ...]
    torque_limit: tuple[float, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    range_horizon: float
    com_distance: float
    mass: float
    mu: float = 1.0


class WbcQPController:
    """Weighted CoM, foot-angle, posture and torque tasks; dynamics, torque and range constraints."""

    name = "wbc-qp"

    def __init__(
        self, gains: WbcQPGains, predictor: MidPeriodPredictor | None = None, model: PlanarModel | None = None
    ) -> None:
        self.gains = gains
        self.model = model
        self._sample: ControlInput | None = None
        self.n = len(gains.theta_d)
        self.predictor = predictor
        self._warm: np.ndarray | None = None

    def problem(self, inp: ControlInput) -> dict[str, Any]:
        """The QP of this sample: ``P, q, A, b, lb, ub`` (qpsolvers' names) and the base references."""
        g, T, n = self.gains, inp.terms, self.n
        nv = NB + n
        M = T.H_f[0, 0]
        bias = T.c + T.g
        foot_free = PHI not in inp.mode.locked
        xdd_ref = g.kpx * (g.x_gd - inp.com_x) - g.kdx * inp.com_xdot
        if foot_free and g.kLx:
            xdd_ref += g.kLx * (T.H[PHI] @ inp.v) / (M * GRAVITY)
        foot_task = foot_free and g.phi_d is not None
        phidd_ref = g.kpphi * (g.phi_d - inp.q[PHI]) - g.kdphi * inp.v[PHI] if foot_task else np.nan
        theta, thdot = inp.q[NB:], inp.v[NB:]
        p = np.asarray(g.kp_posture) * (np.asarray(g.theta_d) - theta) - np.asarray(g.kdtheta) * thdot
        # least-squares rows: sqrt(w) (R x - t)
        rows, targets = [], []
        com = np.concatenate([T.H[0] / M, np.zeros(n)])
        rows.append(math.sqrt(g.w_com) / g.com_distance * com)
        targets.append(math.sqrt(g.w_com) / g.com_distance * (xdd_ref - T.c[0] / M))
        if foot_task:
            rows.append(math.sqrt(g.w_foot) * np.eye(nv + n)[PHI])
            targets.append(math.sqrt(g.w_foot) * phidd_ref)
        R = np.vstack([np.array(rows), math.sqrt(g.w_posture) * np.eye(nv + n)[NB:nv]])
        R = np.vstack([R, math.sqrt(g.w_torque) / (M * GRAVITY * g.com_distance) * np.eye(nv + n)[nv:]])
        t = np.concatenate([np.array(targets), math.sqrt(g.w_posture) * p, np.zeros(n)])
        # equalities: base rows (passive: dynamics; locked: zero acceleration), joint rows
        A_rows, b_rows = [], []
        for i in range(NB):
            if i in inp.mode.locked:
                A_rows.append(np.eye(nv + n)[i])
                b_rows.append(0.0)
            else:
                A_rows.append(np.concatenate([T.H[i], np.zeros(n)]))
                b_rows.append(-bias[i])
        joint = np.hstack([T.H[NB:], -np.eye(n)])
        A = np.vstack([np.array(A_rows), joint])
        b = np.concatenate([np.array(b_rows), -bias[NB:]])
        # bounds: accelerations from the ranges, torques from the limits
        h = g.range_horizon
        lo = np.where(np.isfinite(g.lower), 2.0 * (np.array(g.lower) - theta - thdot * h) / h**2, -np.inf)
        hi = np.where(np.isfinite(g.upper), 2.0 * (np.array(g.upper) - theta - thdot * h) / h**2, np.inf)
        lim = np.array(g.torque_limit)
        lb = np.concatenate([np.full(NB, -np.inf), lo, -lim])
        ub = np.concatenate([np.full(NB, np.inf), hi, lim])
        base_ref = np.array([xdd_ref, phidd_ref])
        out = {"P": R.T @ R, "q": -R.T @ t, "A": A, "b": b, "lb": lb, "ub": ub, "base_ref": base_ref}
        if self.model is not None:  # the contact at the sample, under the torque held from it
            Gc, hc = contact_torque_constraints(self.model, self._sample or inp, g.mu)
            if Gc.size:
                out.update(G=np.hstack([np.zeros((Gc.shape[0], nv)), Gc]), h=hc)
        return out

    def closed_form(self, inp: ControlInput) -> np.ndarray:
        """The minimiser without the bounds: the KKT system of the equality-constrained problem."""
        pr = self.problem(inp)
        m = pr["A"].shape[0]  # (the inequalities are left out, as the bounds are)
        K = np.block([[pr["P"], pr["A"].T], [pr["A"], np.zeros((m, m))]])
        return np.linalg.solve(K, np.concatenate([-pr["q"], pr["b"]]))[: pr["P"].shape[0]]

    def compute(self, inp: ControlInput) -> ControlOutput:
        """Torques for the sample (at the predicted mid-period state, if set)."""
        self._sample = inp  # the contact is kept at the sample (problem() at the predicted state)
        try:
            if self.predictor is not None:
                inp = self.predictor.predict(inp, None if self._warm is None else self._warm[NB + self.n :])
            return self.solve(inp)
        finally:
            self._sample = None

    def solve(self, inp: ControlInput) -> ControlOutput:
        """Solve this sample's QP."""
        pr = self.problem(inp)
        base_ref = pr.pop("base_ref")
        x = qp.solve(t=inp.t, what="wbc-qp", initvals=self._warm, **pr)
        self._warm = x
        nv = NB + self.n
        tau = np.clip(x[nv:], -np.array(self.gains.torque_limit), np.array(self.gains.torque_limit))
        return ControlOutput(tau=tau, thdd_ref=x[NB:nv], base_ref=base_ref)


KEYS = {
    **{k: v for k, v in IC_KEYS.items() if k != "rank_tol"},  # same gains, targets, prediction
    "w_com": Field("weight of the CoM task (as an angular acceleration, over h) [-]", default=1.0, **POSITIVE),
    "w_foot": Field("weight of the foot-angle task [-]", default=1.0, **POSITIVE),
    "w_posture": Field("weight of the posture task [-]", default=1e-6, **POSITIVE),
    "w_torque": Field("weight of the torque regularisation (torques over M g h) [-]", default=1e-6, **POSITIVE),
    "range_horizon": Field(
        "horizon of the joint-range acceleration bounds [s] (default: 10 control periods)", default=None, **POSITIVE
    ),
}


def resolve(c: dict[str, Any], ctx: ControllerContext) -> dict[str, Any]:
    """Fill the automatic gains, the foot-angle target and the range horizon."""
    out = auto.fill(c, ctx.model, ctx.q0, ctx.control_period, IC_RULES)
    if out["phi_d_deg"] is None:
        out["phi_d_deg"] = auto.foot_target_deg(ctx.support)
    if out["range_horizon"] is None:
        out["range_horizon"] = 10.0 * ctx.control_period
    return out


def make(c: dict[str, Any], ctx: ControllerContext) -> WbcQPController:
    """The controller from its resolved keys; posture: the initial joint angles; limits and ranges: the robot's."""
    joints = ctx.robot.joints
    scales = auto.pendulum_scales(ctx.model, ctx.q0)
    gains = WbcQPGains(
        kpx=c["kpx"],
        kdx=c["kdx"],
        kLx=c["kLx"],
        kpphi=c["kpphi"],
        kdphi=c["kdphi"],
        kdtheta=tuple(c["kdtheta"]),
        kp_posture=tuple(c["kp_posture"]),
        w_com=c["w_com"],
        w_foot=c["w_foot"],
        w_posture=c["w_posture"],
        w_torque=c["w_torque"],
        x_gd=c["x_gd"],
        phi_d=None if c["phi_d_deg"] is None else math.radians(c["phi_d_deg"]),
        theta_d=tuple(float(x) for x in ctx.q0[NB:]),
        torque_limit=tuple(qp.limits_array(tuple(j.torque_limit for j in joints))),
        lower=tuple(-math.inf if j.lower is None else j.lower for j in joints),
        upper=tuple(math.inf if j.upper is None else j.upper for j in joints),
        range_horizon=c["range_horizon"],
        com_distance=max(scales.com_distance, 1e-3),
        mass=scales.mass,
        mu=1.0 if ctx.falls is None else ctx.falls.mu,
    )
    predictor = MidPeriodPredictor(ctx.robot, ctx.control_period) if c["prediction"] == "mid-period" else None
    return WbcQPController(gains, predictor, ctx.model)


TYPE = ControllerType(
    "wbc-qp", "whole-body QP (TSID style): weighted tasks, dynamics, torque and range constraints", KEYS, make, resolve
)
