r"""``inertial-coupling`` on a whole robot: the paper's law on the constrained system (docs/method.md, eq. 3D-1-3D-8).

With the reduction of :mod:`uneven.controllers.spatial_tasks` (``wdot`` the actuated reduced
accelerations, :math:`H_{\sigma w}` the coupling inertia), the references

.. math::

    \ddot x_{g,ref} = k_{px}(x_{gd} - x_g) - k_{dx}\dot x_g,\qquad
    \ddot\sigma_{ref} = k_{p\phi}(0 - \phi) - k_{d\phi}\dot\phi

(CoM ``x, y`` over the support's axis; the board's tilt(s) to level) are met together through the
pseudo-inverse of

.. math::

    A = \begin{bmatrix} H_{\sigma w} \\ J_{g,xy} N Z \end{bmatrix},\qquad
    r = \begin{bmatrix} -(H_{\sigma\sigma}\ddot\sigma_{ref} + c_\sigma) \\
        \ddot x_{g,ref} - J_{g,xy}(N Y \ddot\sigma_{ref} + \dot v_p) - \dot J_{g,xy} v \end{bmatrix},\qquad
    \dot w_1 = A^+ r

(the first block is the passive rows with the tilt reference: the spatial eq. 14), then the torso's
orientation (the torso body's angular acceleration, :math:`k_{p,t} \log(R^T R_d) - k_{d,t}\omega`,
:func:`torso_joint`) and the
posture with the self-motion damper (:math:`k_{p,post}(q_d - q) - k_{d,post}\dot q`) in the remaining null
spaces (:func:`~uneven.controllers.spatial_tasks.task_solve`), and computed torque
(:func:`~uneven.controllers.spatial_tasks.inverse_dynamics`). Without a tilt (toes, a deck) the passive
rows are solved for the passive accelerations instead and the CoM is the first level.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from uneven.controllers import spatial_gains as auto
from uneven.controllers.base import ControlOutput, SpatialControllerType
from uneven.controllers.spatial_tasks import (
    SpatialContext,
    acceleration_map,
    accelerations,
    check_rank,
    com_target,
    com_terms,
    held,
    inverse_dynamics,
    reduce,
    support_axis,
    task_solve,
)
from uneven.core.fields import POSITIVE, Field
from uneven.core.lazy import lazy_module
from uneven.model.spatial.robot import GRAVITY

pin = lazy_module("pinocchio")  # imported on first use


#: the weight of the CoM height's row against the joints' in the posture level [rad/m]: 1 cm of height counts as
#: 0.1 rad of posture (a strict height task, with iCub's nearly straight legs, spun its hips and torso up against
#: each other until a sole tipped at 0.104 s; left to the posture alone, Talos's CoM rose 3 cm on the roll board)
HEIGHT_WEIGHT = 10.0


@dataclass(frozen=True)
class SpatialCouplingGains:
    """Gains of the spatial inertial-coupling laws [s^-2, s^-1].

    Attributes:
        kpx, kdx: CoM; kLx: CoM feedback on the momentum about the support's axis [s^-3]; kpphi, kdphi: tilt;
        kp_torso, kd_torso: torso orientation; kp_posture, kd_posture:
        posture and self-motion damper; rank_tol: the level-1 matrix counts as singular below it [-];
        tilt_feedback: on a board, the gain ``K`` (2u x 5u) of ``(sigma'', x'') = -K (sigma, sigma', x, x', ell)``
        (:func:`uneven.controllers.spatial_gains.tilt_model`), which then replaces kpphi, kdphi, kLx and the
        CoM gains across the axis (None: eq. 3D-5 with those gains).
    """

    kpx: float
    kdx: float
    kpphi: float
    kdphi: float
    kp_torso: float
    kd_torso: float
    kp_posture: float
    kd_posture: float
    kLx: float = 0.0
    rank_tol: float = 1e-8
    tilt_feedback: tuple[tuple[float, ...], ...] | None = None


class SpatialTasks:
    """The references and task rows both spatial inertial-coupling controllers use."""

    def __init__(self, gains: SpatialCouplingGains, setup: Any, period: float = 0.0) -> None:
        self.gains = gains
        self.setup = setup
        #: the control period [s]: the stage's spring and damper are taken at its middle (spatial_tasks.held)
        self.period = period
        self.model = setup.model
        self.axis = support_axis(setup)
        m = self.model
        self.act = list(m.actuated)
        q0 = setup.q0
        self.q_d = q0[m.nq - m.n_joints :].copy()
        self.torso = torso_joint(m)
        #: the CoM's initial height in the world [m]: a row of the posture level (:data:`HEIGHT_WEIGHT`)
        self.com_height = float(com_terms(m, q0, np.zeros(m.nv))[0][2])
        level = q0.copy()
        level[: m.scene.nq_stage] = 0.0
        pin.framesForwardKinematics(m.model, m.data, level)
        R_level = m.data.oMf[m.scene.top_frame].rotation.copy()
        pin.framesForwardKinematics(m.model, m.data, q0)
        R_top = m.data.oMf[m.scene.top_frame].rotation.copy()
        self.R_d = R_level @ R_top.T @ m.data.oMi[self.torso].rotation

    def levels(self, inp: Any, red: Any) -> tuple[list, Any, np.ndarray | None, dict]:
        """``(levels, affine map, tilt reference, references)``: the ranked ``(G, r)`` on ``wdot``."""
        g, m, q, v = self.gains, self.model, inp.q, inp.v
        tilts = list(self.axis.tilts)
        tilt_ref = None
        c, vc, Jg, dg = com_terms(m, q, v)
        x_d = com_target(self.axis, m, q)
        # on a support that moves by itself (a deck) the CoM is damped relative to the feet, which carry it
        v_d = feet_velocity(m, q, v) if self.axis.kind == "feet" else np.zeros(2)
        a_com = g.kpx * (x_d - c[:2]) + g.kdx * (v_d - vc[:2])
        p_s = None
        if red.tilt_task and g.tilt_feedback is not None:
            # the tilt and the CoM across the axis by the linear model's feedback (spatial_gains.tilt_model);
            # along the axis the CoM's PD stays
            n = self.axis.lever
            p_s = (red.N @ red.Y).T @ (red.M @ v)
            state = np.concatenate([q[tilts], v[tilts], n @ (c[:2] - x_d), n @ vc[:2], p_s / (m.robot_mass * GRAVITY)])
            u = -np.asarray(g.tilt_feedback) @ state
            k = len(tilts)
            tilt_ref = u[:k]
            a_com = a_com - n.T @ (n @ a_com) + n.T @ u[k:]
        elif red.tilt_task:
            tilt_ref = -g.kpphi * q[tilts] - g.kdphi * v[tilts]
        if tilt_ref is not None:
            a_stage = np.zeros(m.scene.nq_stage)
            a_stage[tilts] = tilt_ref
            red = held(red, self.setup.support, q, v, a_stage, self.period)
        aff = acceleration_map(red, tilt_ref)
        if red.tilt_task and g.kLx and g.tilt_feedback is None:
            # the momentum conjugate to each tilt, (N Y)^T M v: on a passive axis its rate is M g n . x_g (plus
            # the hinge's spring and damper), so the CoM's offset is what brings it, and the joints, to rest
            p_s = (red.N @ red.Y).T @ (red.M @ v)
            a_com = a_com - g.kLx * (self.axis.lever.T @ p_s) / (m.robot_mass * GRAVITY)
        a_height = g.kp_torso * (self.com_height - c[2]) - g.kd_torso * vc[2]
        G_com = Jg[:2] @ aff.B
        r_com = a_com - Jg[:2] @ aff.a0 - dg[:2]
        # the torso's angular acceleration in its own axes: J_t vdot + alpha_t(q, v, 0) (com_terms ran the
        # kinematics at zero acceleration)
        alpha0 = m.data.a[self.torso].angular.copy()
        R = m.data.oMi[self.torso].rotation.copy()
        J_t = pin.computeJointJacobian(m.model, m.data, q, self.torso)[3:]
        a_torso = g.kp_torso * pin.log3(R.T @ self.R_d) - g.kd_torso * (J_t @ v)
        joints = q[m.nq - m.n_joints :]
        a_post = g.kp_posture * (self.q_d - joints) - g.kd_posture * v[self.act]
        levels = []
        if tilt_ref is not None:
            levels.append(("tilt", red.H_sw, -(red.H_ss @ tilt_ref + red.c_s)))
        levels += [
            ("com", G_com, r_com),
            ("torso", J_t @ aff.B, a_torso - J_t @ aff.a0 - alpha0),
            (
                "posture",
                np.vstack([HEIGHT_WEIGHT * (Jg[2:] @ aff.B), aff.B[self.act]]),
                np.concatenate([HEIGHT_WEIGHT * ([a_height] - Jg[2:] @ aff.a0 - dg[2:]), a_post - aff.a0[self.act]]),
            ),
        ]
        refs = {
            "torso_jacobian": J_t,
            "torso_drift": alpha0,
            "com": a_com,
            "height": a_height,
            "tilt": tilt_ref,
            "torso": a_torso,
            "posture": a_post,
            "com_target": x_d,
            "momentum": p_s,
            "reduction": red,
        }
        return levels, aff, tilt_ref, refs


def feet_velocity(model: Any, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The soles' midpoint's horizontal velocity in the world [m/s] (2)."""
    out = np.zeros(2)
    pin.forwardKinematics(model.model, model.data, q, v)
    for f in model.scene.sole_frames:
        out += pin.getFrameVelocity(model.model, model.data, f, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).linear[:2]
    return 0.5 * out


def torso_joint(model: Any) -> int:
    """The torso: the deepest unlocked joint named ``*torso*`` (its body carries the upper body), else the base."""
    names = [n for n in model.joint_names if "torso" in n.lower()]
    if not names:
        return model.scene.model.getJointId("root_joint")
    return max(model.scene.model.getJointId(n) for n in names)


class SpatialInertialCoupling:
    """The closed form (module docstring)."""

    name = "inertial-coupling"

    def __init__(self, gains: SpatialCouplingGains, setup: Any, period: float = 0.0) -> None:
        self.tasks = SpatialTasks(gains, setup, period)
        self.last: dict[str, Any] = {}

    def compute(self, inp: Any) -> ControlOutput:
        """Torques [N m]."""
        tk = self.tasks
        red = reduce(tk.model, tk.setup.support, tk.axis, inp.q, inp.v, inp.mode, inp.t)
        levels, _aff, tilt_ref, refs = tk.levels(inp, red)
        red = refs["reduction"]
        first = [lv for lv in levels if lv[0] in ("tilt", "com")]
        A = np.vstack([lv[1] for lv in first])
        check_rank(A, tk.gains.rank_tol, inp.t, "CoM and tilt rows of the coupling inertia")
        ranked = [(A, np.concatenate([lv[2] for lv in first]))] + [
            (G, r) for name, G, r in levels if name not in ("tilt", "com")
        ]
        wdot = task_solve(ranked, red.Z.shape[1])
        vdot = accelerations(red, wdot)
        tau, lam = inverse_dynamics(tk.model, red, vdot)
        self.last = {"vdot": vdot, "force": lam, "wdot": wdot, "stage_force": red.f[: tk.model.scene.nq_stage]}
        base_ref = tilt_ref if tilt_ref is not None else np.zeros(0)
        return ControlOutput(tau=tau, thdd_ref=vdot[tk.act], base_ref=base_ref)


AUTO = "(default: automatic gains, see natural_frequency)"
KEYS = {
    "kpx": Field(f"CoM stiffness [s^-2] {AUTO}", default=None, low=0.0),
    "kdx": Field(f"CoM damping [s^-1] {AUTO}", default=None, low=0.0),
    "kLx": Field(
        "CoM feedback on the momentum about the support's axis [s^-3] (0: eq. 12 alone; without it the momentum "
        f"a transient leaves in the robot keeps its joints turning) {AUTO}",
        default=None,
        low=0.0,
    ),
    "kpphi": Field(f"board tilt stiffness [s^-2] {AUTO}", default=None, low=0.0),
    "kdphi": Field(f"board tilt damping [s^-1] {AUTO}", default=None, low=0.0),
    "kp_torso": Field(f"torso (base) orientation stiffness [s^-2] {AUTO}", default=None, low=0.0),
    "kd_torso": Field(f"torso (base) orientation damping [s^-1] {AUTO}", default=None, low=0.0),
    "kp_posture": Field(f"posture stiffness [s^-2] {AUTO}", default=None, low=0.0),
    "kd_posture": Field(f"posture damping, the self-motion damper [s^-1] {AUTO}", default=None, low=0.0),
    "rank_tol": Field(
        "the CoM and tilt rows are singular when sigma_min < rank_tol * sigma_max [-]", default=1e-8, **POSITIVE
    ),
    "tilt_law": Field(
        "on a board, how the tilt and the CoM across its axis are driven: lqr (the feedback of the robot and "
        "board linearised about level, which keeps what the reaction must absorb small: spatial_gains.tilt_model) "
        "or pd (eq. 3D-5 with kpphi, kdphi, kpx, kdx, kLx)",
        "choice",
        default="lqr",
        options=("lqr", "pd"),
    ),
    **auto.rule_keys(),
}


def gains_of(c: dict[str, Any]) -> SpatialCouplingGains:
    """The gains of resolved keys."""
    names = ("kpx", "kdx", "kpphi", "kdphi", "kp_torso", "kd_torso", "kp_posture", "kd_posture", "kLx")
    K = c.get("tilt_feedback")
    return SpatialCouplingGains(
        *(float(c[k]) for k in names),
        rank_tol=float(c["rank_tol"]),
        tilt_feedback=None if K is None else tuple(tuple(float(x) for x in row) for row in K),
    )


def resolve(c: dict[str, Any], ctx: SpatialContext) -> dict[str, Any]:
    """Fill the automatic gains (:mod:`uneven.controllers.spatial_gains`).

    On a board with ``tilt_law = "lqr"`` also the tilt feedback ``tilt_feedback`` (``K``, recorded in
    ``run.json``).
    """
    out = auto.fill(c, ctx.setup, ctx.control_period)
    out["tilt_feedback"] = None
    if out.get("tilt_law", "lqr") == "lqr":
        tm = auto.tilt_model(ctx.setup)
        if tm is not None:
            out["tilt_feedback"] = tm.K.tolist()
    return out


def record(c: dict[str, Any]) -> dict[str, Any]:
    """What ``run.json`` keeps: the resolved keys (the automatic gains filled in)."""
    return {k: v for k, v in c.items() if k != "type"}


def make(c: dict[str, Any], ctx: SpatialContext) -> tuple[SpatialInertialCoupling, dict[str, Any]]:
    """The controller from its keys (automatic gains filled), and its record."""
    c = resolve(dict(c), ctx)
    return SpatialInertialCoupling(gains_of(c), ctx.setup, ctx.control_period), record(c)


TYPE = SpatialControllerType(
    "inertial-coupling",
    "the paper's law on a whole robot: CoM and board tilt through the coupling inertia, torso and posture below",
    KEYS,
    make,
)
