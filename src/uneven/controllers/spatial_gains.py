r"""Automatic gains of the spatial balance controllers: the planar rule (:mod:`uneven.controllers.gains`) carried over.

The robot, frozen in its initial posture on its support, is an inverted pendulum about the support's axis:
with :math:`M` the robot's mass, :math:`h` its CoM's height above the axis (a board's hinge, pivot or
floor contact; on toes and a deck: above the soles) and :math:`J` the inertia of robot and board, frozen,
about that axis — :math:`H_{\sigma\sigma}` of the reduction (:mod:`uneven.controllers.spatial_tasks`),
its smallest eigenvalue on a ball; :math:`M h^2` where the support has no tilt (toes, a deck) — it falls
at the rate

.. math::

    \lambda = \sqrt{M g h / J}

Then, as in the planar rule, :math:`\omega_n = \min(2\lambda, 0.1/\Delta t)` (``natural_frequency``),
:math:`\zeta` = ``damping_ratio`` (default 1), :math:`k_{p\phi} = k_{p,t} = \omega_n^2`,
:math:`k_{d\phi} = k_{d,t} = 2\zeta\omega_n` (the torso, and the CoM's height); the CoM's horizontal PD at
:math:`\omega_c = \min(\omega_n, \sqrt{g/h})` (:func:`com_frequency`: no faster than the pendulum of its
height, or the CoP it needs leaves the feet), :math:`k_{px} = \omega_c^2`, :math:`k_{dx} = 2\zeta\omega_c`;
:math:`k_{Lx} = \omega_n^3` (used by ``tilt_law = "pd"`` only); and the posture and self-motion loop at
:math:`\omega_p = \omega_n / 2`: :math:`k_{p,post} = \omega_p^2`, :math:`k_{d,post} = 2\zeta\omega_p`.

On a board (``tilt_law = "lqr"``, the default) the tilt and the CoM across the axis are not driven by
these PD gains but by the LQR feedback of :func:`tilt_model`: the robot and board linearised about level,
with the tilt and CoM accelerations as inputs and the momentum about the axis as a state, weighted so that
little is left to the reaction (a body turning against the rest). The PD law of eq. 3D-5 drives the board
level and the CoM over the axis at once, and the hinge's spring impulse over the levelling (about
15 N m s on ``talos-seesaw``) then has to be stored in the joints: the pelvis spins up and a foot tips at
0.29 s.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from uneven.controllers.gains import FREQUENCY_FACTOR, MAX_SAMPLING_PRODUCT, POSTURE_FACTOR
from uneven.controllers.spatial_tasks import com_terms, reduce, support_axis
from uneven.core.fields import POSITIVE, Field
from uneven.model.spatial.robot import GRAVITY


class AxisScales(NamedTuple):
    """The frozen robot about the support's axis: ``M`` [kg], ``h`` [m], ``J`` [kg m^2], ``lambda`` [rad/s]."""

    mass: float
    height: float
    inertia: float
    fall_rate: float


def axis_scales(setup: Any) -> AxisScales:
    """:class:`AxisScales` at the setup's initial state."""
    model, q0 = setup.model, setup.q0
    axis = support_axis(setup)
    red = reduce(model, setup.support, axis, q0, np.zeros(model.nv), setup.mode0, 0.0)
    c = com_terms(model, q0, np.zeros(model.nv))[0]
    if axis.kind == "feet":
        import pinocchio as pin

        pin.framesForwardKinematics(model.model, model.data, q0)
        soles = model.scene.sole_frames
        z0 = 0.5 * (model.data.oMf[soles[0]].translation[2] + model.data.oMf[soles[1]].translation[2])
    else:
        z0 = float(axis.origin[2])
    h = float(c[2] - z0)
    M = float(model.robot_mass)
    J = float(np.linalg.eigvalsh(red.H_ss).min()) if red.tilt_task else M * h * h
    return AxisScales(M, h, J, math.sqrt(M * GRAVITY * h / J))


def com_frequency(setup: Any) -> float:
    """``sqrt(g / h)`` [rad/s]: the CoM's horizontal loop at most this.

    A CoM loop faster than the pendulum of its height needs a CoP outside the feet (Talos: 3.3 rad/s; with the
    earlier ``3 omega_n^2`` = 134 s^-2 the first command on ``talos-deck`` put the CoP 17 cm ahead of the sole
    origin).
    """
    return math.sqrt(GRAVITY / axis_scales(setup).height)


def natural_frequency(setup: Any, period: float) -> float:
    """``min(2 lambda, 0.1 / period)`` [rad/s]."""
    return min(FREQUENCY_FACTOR * axis_scales(setup).fall_rate, MAX_SAMPLING_PRODUCT / period)


#: key -> rule: ``kp`` = wn^2, ``kd`` = 2 zeta wn, ``kp_post`` = wp^2, ``kd_post`` = 2 zeta wp; the CoM loop with
#: the momentum feedback is third order: ``kp3`` = (1 + 2 zeta) wn^2, ``kd3`` = (1 + 2 zeta) wn, ``kL3`` = wn^3
RULES = {
    "kpx": "kpc",
    "kdx": "kdc",
    "kLx": "kL3",
    "kpphi": "kp",
    "kdphi": "kd",
    "kp_torso": "kp",
    "kd_torso": "kd",
    "kp_posture": "kp_post",
    "kd_posture": "kd_post",
}


def fill(c: dict[str, Any], setup: Any, period: float, rules: dict[str, str] = RULES) -> dict[str, Any]:
    """The keys of ``c`` that are ``None`` by :data:`RULES` (``natural_frequency`` filled first)."""
    out = dict(c)
    if all(out.get(k) is not None for k in rules):
        return out
    if out.get("natural_frequency") is None:
        out["natural_frequency"] = natural_frequency(setup, period)
    wn, zeta = float(out["natural_frequency"]), float(out["damping_ratio"])
    wp = POSTURE_FACTOR * wn
    wc = min(wn, com_frequency(setup))
    values = {
        "kp": wn * wn,
        "kd": 2.0 * zeta * wn,
        "kp3": (1.0 + 2.0 * zeta) * wn * wn,
        "kd3": (1.0 + 2.0 * zeta) * wn,
        "kL3": wn**3,
        "kpc": wc * wc,
        "kdc": 2.0 * zeta * wc,
        "kp_post": wp * wp,
        "kd_post": 2.0 * zeta * wp,
    }
    for key, rule in rules.items():
        if out.get(key) is None:
            out[key] = values[rule]
    return out


#: scales of the tilt feedback's cost (:func:`tilt_feedback`): the tilt [rad], the CoM's offset across the
#: axis [m], and the reaction momentum as a fraction of ``M x_s sqrt(g h)`` (the momentum of the CoM moving
#: ``x_s`` in a pendulum's time) [-]
TILT_SCALE = math.radians(1.0)
COM_SCALE = 0.01
MOMENTUM_FRACTION = 0.1


class TiltModel(NamedTuple):
    """The robot on its board, linearised about level, with the tilt and CoM accelerations as inputs.

    State ``s = (sigma, sigma', x, x', ell)`` (each of ``u`` entries: the tilts [rad], their rates, the CoM's
    offset across each tilt's axis ``n_i . (x_g - x_gd)`` [m], its rate, and ``ell = p_sigma / (M g)`` [m s]),
    input ``(sigma'', x'')``; ``s' = A s + B u``; ``w = C s`` is the reaction momentum [N m s] (module
    docstring).

    Attributes:
        A, B: the linear model; C: the reaction momentum's row(s); K: the feedback ``u = -K s``.
        stiffness: ``K_sigma`` [N m/rad]; damping: ``C_sigma`` [N m s/rad]; inertia: ``H_ss`` [kg m^2];
        lean: ``R = dx/dsigma`` of the robot frozen on its board [m/rad]; arm: the CoM's height above the point
        the momentum is taken about [m].
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    K: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    inertia: np.ndarray
    lean: np.ndarray
    arm: float


def tilt_offsets(setup: Any, axis: Any, q: np.ndarray) -> np.ndarray:
    """The CoM's offset across each tilt's axis, ``n_i . (x_g - x_gd)`` [m] (u)."""
    from uneven.controllers.spatial_tasks import com_target

    c = com_terms(setup.model, q, np.zeros(setup.model.nv))[0]
    return axis.lever @ (c[:2] - com_target(axis, setup.model, q))


def tilt_model(setup: Any, eps: float = 1e-5) -> TiltModel | None:
    r"""The :class:`TiltModel` of a setup on a board (None without a tilt task), and its LQR feedback.

    The passive rows give :math:`\dot p_\sigma = M g\,x - K_\sigma \sigma - C_\sigma \dot\sigma` (the
    gravity moment of the CoM's offset across the axis, less the board's spring, damper and gravity):
    :math:`K_\sigma = M g R - \partial(-c_\sigma)/\partial\sigma` from a central difference of
    :math:`c_\sigma` along the rigid tilt ``N Y`` (``R`` the CoM's offset per tilt of the frozen robot),
    :math:`C_\sigma = -(NY)^T \partial f/\partial v\,(NY)`. What the tilt and CoM accelerations leave to the
    reaction (a body turning against the rest) is :math:`w = p_\sigma - H_{\sigma\sigma}\dot\sigma -
    M a (\dot x - R\dot\sigma)` (``a`` the arm). The feedback minimises
    :math:`\int (\sigma/\sigma_s)^2 + (x/x_s)^2 + (w/w_s)^2 + (\ddot\sigma/\ddot\sigma_s)^2 +
    (\ddot x/\ddot x_s)^2\,dt` with :math:`\sigma_s` = :data:`TILT_SCALE`, :math:`x_s` = :data:`COM_SCALE`,
    :math:`\ddot\sigma_s = g\sigma_s/a`, :math:`\ddot x_s = g x_s/a` (what a CoP ``x_s`` from the CoM
    gives a pendulum of length ``a``) and :math:`w_s` = :data:`MOMENTUM_FRACTION` :math:`M x_s\sqrt{g a}`.
    """
    import pinocchio as pin
    import scipy.linalg

    from uneven.controllers.spatial_tasks import reduce

    model, q0 = setup.model, setup.q0
    axis = support_axis(setup)
    zero = np.zeros(model.nv)
    red = reduce(model, setup.support, axis, q0, zero, setup.mode0, 0.0)
    if not red.tilt_task or axis.lever is None:
        return None
    u = len(axis.tilts)
    NY = red.N @ red.Y
    Mg = float(model.robot_mass) * GRAVITY
    D = np.zeros((u, u))
    R = np.zeros((u, u))
    for j in range(u):
        qp = pin.integrate(model.model, q0, eps * NY[:, j])
        qm = pin.integrate(model.model, q0, -eps * NY[:, j])
        cp = reduce(model, setup.support, axis, qp, zero, setup.mode0, 0.0).c_s
        cm = reduce(model, setup.support, axis, qm, zero, setup.mode0, 0.0).c_s
        D[:, j] = -(cp - cm) / (2 * eps)
        R[:, j] = (tilt_offsets(setup, axis, qp) - tilt_offsets(setup, axis, qm)) / (2 * eps)
    ns = model.scene.nq_stage
    Cd = np.zeros((u, u))
    for j in range(u):
        df = setup.support.stage_force(q0, NY[:ns, j]) - setup.support.stage_force(q0, np.zeros(ns))
        Cd[:, j] = -(NY[:ns].T @ df)
    Ks = Mg * R - D
    c = com_terms(model, q0, zero)[0]
    floor = float(axis.origin[2]) - (float(setup.support.radius) if axis.kind == "rolling" else 0.0)
    arm = float(c[2] - floor)
    M = float(model.robot_mass)
    eye, nil = np.eye(u), np.zeros((u, u))
    A = np.block(
        [
            [nil, eye, nil, nil, nil],
            [nil, nil, nil, nil, nil],
            [nil, nil, nil, eye, nil],
            [nil, nil, nil, nil, nil],
            [-Ks / Mg, -Cd / Mg, eye, nil, nil],
        ]
    )
    B = np.block([[nil, nil], [eye, nil], [nil, nil], [nil, eye], [nil, nil]])
    Cw = np.hstack([nil, -red.H_ss + M * arm * R, nil, -M * arm * eye, Mg * eye])
    ws = MOMENTUM_FRACTION * M * COM_SCALE * math.sqrt(GRAVITY * arm)
    Q = np.diag(np.concatenate([np.full(u, TILT_SCALE**-2), np.zeros(u), np.full(u, COM_SCALE**-2), np.zeros(2 * u)]))
    Q = Q + Cw.T @ Cw / ws**2
    accel_scales = np.concatenate([np.full(u, GRAVITY * TILT_SCALE / arm), np.full(u, GRAVITY * COM_SCALE / arm)])
    Rw = np.diag(accel_scales**-2)
    P = scipy.linalg.solve_continuous_are(A, B, Q, Rw)
    K = np.linalg.solve(Rw, B.T @ P)
    return TiltModel(A, B, Cw, K, Ks, Cd, red.H_ss, R, arm)


def rule_keys() -> dict[str, Field]:
    """``natural_frequency`` and ``damping_ratio`` of the spatial rule."""
    return {
        "natural_frequency": Field(
            "closed-loop natural frequency omega_n of the automatic gains [rad/s] "
            f"(default: {FREQUENCY_FACTOR:g} x the fall rate sqrt(M g h / J) of the robot frozen on its "
            f"support about the support's axis, at most {MAX_SAMPLING_PRODUCT:g} / control_period)",
            default=None,
            **POSITIVE,
        ),
        "damping_ratio": Field("damping ratio zeta of the automatic gains [-]", default=1.0, **POSITIVE),
    }
