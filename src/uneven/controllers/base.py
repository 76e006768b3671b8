"""What a controller sees and returns, what it is built from, and the math the controllers share."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, NamedTuple, Protocol

import numpy as np

from uneven.core.errors import SingularCouplingError
from uneven.core.fields import Field
from uneven.model.planar import GRAVITY, NB, DynamicsTerms, PlanarModel
from uneven.model.robot import Robot
from uneven.supports.base import Mode


class ControlInput(NamedTuple):
    """One sample of the measured state, with the model's terms at it.

    Attributes:
        t: sample time [s].
        q: configuration ``[x_f, phi, theta]`` [m, rad].
        v: velocity [m/s, rad/s].
        mode: contact mode (a digital controller learns of an event at its next sample).
        terms: eq. 1 terms at ``(q, v)``.
        com_x: CoM horizontal position ``x_g`` [m].
        com_xdot: CoM horizontal velocity ``xdot_g`` [m/s].
    """

    t: float
    q: np.ndarray
    v: np.ndarray
    mode: Mode
    terms: DynamicsTerms
    com_x: float
    com_xdot: float


class ControlOutput(NamedTuple):
    """Joint torques and the references they were computed from.

    Attributes:
        tau: joint torques [N m] (n).
        thdd_ref: reference joint accelerations [rad/s^2] (n).
        base_ref: reference base accelerations ``[xdd_g, phidd]`` [m/s^2, rad/s^2];
            NaN where the controller does not command one.
    """

    tau: np.ndarray
    thdd_ref: np.ndarray
    base_ref: np.ndarray


class Controller(Protocol):
    """Maps a sample of the state (and the model's terms at it) to joint torques."""

    name: str

    def compute(self, inp: ControlInput) -> ControlOutput:
        """Torques to hold over the next control period."""
        ...


def checked_pinv(A: np.ndarray, rank_tol: float, t: float, what: str) -> np.ndarray:
    """Moore-Penrose pseudo-inverse of a wide matrix of full row rank.

    Raises:
        SingularCouplingError: when ``sigma_min < rank_tol * sigma_max``.
    """
    sigma = np.linalg.svd(A, compute_uv=False)
    if not np.all(np.isfinite(sigma)) or sigma[-1] < rank_tol * sigma[0]:
        raise SingularCouplingError(
            t,
            "coupling inertia",
            what,
            f"smallest singular value {sigma[-1]:.3e} < rank_tol {rank_tol:g} x largest {sigma[0]:.3e}",
        )
    return np.linalg.pinv(A)


def underactuated_torque(terms: DynamicsTerms, mode: Mode, thdd: np.ndarray) -> np.ndarray:
    r"""Exact inverse dynamics of the chain for joint accelerations ``thdd``.

    Locked coordinates have zero acceleration; the passive base rows
    :math:`H_{PP} a_P + H_{PJ} \ddot\theta + c_P + g_P = 0` are solved for the
    passive accelerations ``a_P``, and both go into the joint rows, so the
    plant's joints get exactly ``thdd``.
    """
    passive = [i for i in range(NB) if i not in mode.locked]
    H, bias = terms.H, terms.c + terms.g
    a_base = np.zeros(NB)
    if passive:
        rhs = -(H[np.ix_(passive, range(NB, H.shape[0]))] @ thdd + bias[passive])
        a_base[passive] = np.linalg.solve(H[np.ix_(passive, passive)], rhs)
    return terms.H_fl.T @ a_base + terms.H_l @ thdd + terms.c_l + terms.g_l


class ControllerContext(NamedTuple):
    """What a controller is built from, besides its own ``[controller]`` keys.

    Attributes:
        robot: the robot with the scenario's robot options (torque limits, ranges) applied.
        model: its dynamics model.
        q0: the initial configuration ``[x_f, phi, theta]`` [m, rad] (at parse time:
            the angles as written, before ``[initial.solve]``).
        support: the resolved ``[support]`` table (``type`` and its keys).
        control_period: the control period [s].
        falls: the run's fall criteria (:class:`uneven.simulation.falls.FallCriteria`; ``None``: disabled or not
            known yet, e.g. at parse time), for controllers that keep within them (``mpc``).
        disturbances: the resolved ``[[disturbance]]`` tables, for a controller that cannot run under
            some of them and says so.
    """

    robot: Robot
    model: PlanarModel
    q0: np.ndarray
    support: dict[str, Any]
    control_period: float
    falls: Any = None
    disturbances: tuple[dict[str, Any], ...] = ()


@dataclass(frozen=True)
class ControllerType:
    """One member of the controller family, as the registry knows it.

    Attributes:
        name: the ``controller.type`` string.
        summary: one line for ``uneven keys``.
        keys: its scenario keys (units and defaults in each field's doc).
        make: builds the controller from the resolved keys.
        resolve: fills the keys whose default is computed (automatic gains,
            targets from the support); the result is what ``run.json`` records.
            It may raise :class:`~uneven.core.fields.FieldProblem`.
        models: the kinds of model it serves (:data:`uneven.model.protocol.KINDS`); a scenario whose model is
            of another kind is refused with one line naming ``controller.type``.
    """

    name: str
    summary: str
    keys: Mapping[str, Field]
    make: Callable[[dict[str, Any], ControllerContext], Controller]
    resolve: Callable[[dict[str, Any], ControllerContext], dict[str, Any]] = field(default=lambda c, ctx: c)
    models: tuple[str, ...] = ("planar",)


def torque_map(terms: DynamicsTerms, mode: Mode) -> tuple[np.ndarray, np.ndarray]:
    r"""``(S, s)`` with ``tau = S thdd + s``: :func:`underactuated_torque` as an affine map.

    With ``P`` the passive base coordinates and ``J`` the joints,
    :math:`S = H_{JJ} - H_{JP} H_{PP}^{-1} H_{PJ}` (the Schur complement: symmetric
    positive definite) [kg m^2] and :math:`s = b_J - H_{JP} H_{PP}^{-1} b_P` [N m],
    ``b = c + g``.
    """
    passive = [i for i in range(NB) if i not in mode.locked]
    H, bias = terms.H, terms.c + terms.g
    S, s = terms.H_l.copy(), bias[NB:].copy()
    if passive:
        H_JP = H[NB:, passive]
        X = np.linalg.solve(H[np.ix_(passive, passive)], np.column_stack([H_JP.T, bias[passive]]))
        S -= H_JP @ X[:, :-1]
        s -= H_JP @ X[:, -1]
    return 0.5 * (S + S.T), s


def acceleration_map(terms: DynamicsTerms, mode: Mode) -> tuple[np.ndarray, np.ndarray]:
    r"""``(T, t)`` with ``a = T thdd + t``: every coordinate's acceleration from the joints' in mode ``mode``.

    Locked coordinates: 0; passive ones: their rows of eq. 1,
    :math:`a_P = -H_{PP}^{-1} (H_{PJ} \ddot\theta + b_P)`; the joints: ``thdd``.
    """
    nv, n = terms.H.shape[0], terms.H.shape[0] - NB
    passive = [i for i in range(NB) if i not in mode.locked]
    T = np.zeros((nv, n))
    t = np.zeros(nv)
    T[NB:] = np.eye(n)
    if passive:
        H, bias = terms.H, terms.c + terms.g
        X = np.linalg.solve(H[np.ix_(passive, passive)], np.column_stack([H[passive, NB:], bias[passive]]))
        T[passive] = -X[:, :-1]
        t[passive] = -X[:, -1]
    return T, t


def contact_constraints(
    model: PlanarModel, inp: ControlInput, mu: float, margin: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    r"""``(C, d)``: the passive contact pushes and sticks, ``C a <= d``, as rows over the accelerations ``a`` (nv).

    The contact force of :mod:`uneven.supports.contact` is affine in ``a`` (no push is known to the controller):
    :math:`F_x = H_{x_f} a + b_{x_f}` (the lock's reaction) and :math:`F_z = M (J_{g,z} a + \dot J_{g,z} v + g)`.
    The rows are :math:`-F_z \le -m`, :math:`\pm F_x - \mu F_z \le -\mu m` (``m``: a normal-force margin [N];
    the friction rows only for a finite ``mu``). Empty when ``x_f`` is not locked (no contact to keep).
    """
    if 0 not in inp.mode.locked or inp.mode.contact is None:
        return np.zeros((0, model.nv)), np.zeros(0)
    T = inp.terms
    M = T.H[0, 0]
    Jz = model.com_jacobian(inp.q)[1]
    jdz = float(model.com_acceleration(inp.q, inp.v, np.zeros(model.nv))[1])
    fx_row, fx0 = T.H[0], float(T.c[0] + T.g[0])
    fz_row, fz0 = M * Jz, M * (jdz + GRAVITY)
    rows, rhs = [-fz_row], [fz0 - margin]
    if np.isfinite(mu):
        rows += [fx_row - mu * fz_row, -fx_row - mu * fz_row]
        rhs += [-fx0 + mu * fz0 - mu * margin, fx0 + mu * fz0 - mu * margin]
    return np.array(rows), np.array(rhs)


#: the QP controllers keep the contact force this far inside its limits [-]: the normal force above this fraction of
#: the weight, the tangential one within (1 - this) mu F_n (on the limit itself, the solver's rounding would cross it)
CONTACT_SAFETY = 0.01


def contact_torque_constraints(model: PlanarModel, sample: ControlInput, mu: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`contact_constraints` as rows over the joint torques, ``G tau <= h``, at the sample itself.

    With the safety of :data:`CONTACT_SAFETY`: ``F_n >= CONTACT_SAFETY M g`` and
    ``|F_t| <= (1 - CONTACT_SAFETY) mu F_n``.

    The fall criteria check the contact force at the sample under the torque held from it, so a controller that
    computes at a predicted state keeps the force through the sample's own dynamics:
    ``a = T S^-1 (tau - s) + t`` (:func:`torque_map`, :func:`acceleration_map` at the sample).
    """
    weight = sample.terms.H[0, 0] * GRAVITY
    C, d = contact_constraints(model, sample, (1.0 - CONTACT_SAFETY) * mu, CONTACT_SAFETY * weight)
    n = model.nv - NB
    if not C.size:
        return np.zeros((0, n)), np.zeros(0)
    S, s = torque_map(sample.terms, sample.mode)
    Ta, ta = acceleration_map(sample.terms, sample.mode)
    G = C @ Ta @ np.linalg.inv(S)
    return G, d - C @ ta + G @ s


class MidPeriodPredictor:
    r"""The state half a control period ahead: where a zero-order-held torque acts on average.

    A torque held over ``[t, t + dt)`` gives the mean acceleration of the
    period, not the one at its start; on a robot with a light foot on a
    passive contact the two differ enough to destabilise a slow balance loop
    (the foot is a fast mode). So the QP controllers compute at

    .. math::

        q_m = q + \tfrac{dt}{2} v + \tfrac{dt^2}{8} a_0,\qquad v_m = v + \tfrac{dt}{2} a_0,

    with :math:`a_0` the forward dynamics (Pinocchio's ABA) at the sample under
    the previous period's torque, locked coordinates held.

    Args:
        robot: the robot (the predictor keeps its own model).
        period: the control period ``dt`` [s].
    """

    def __init__(self, robot: Robot, period: float) -> None:
        self.model = PlanarModel(robot)
        self.half = 0.5 * period

    def predict(self, inp: ControlInput, tau_prev: np.ndarray | None) -> ControlInput:
        """``inp`` with the state at ``t + dt/2`` (terms and CoM recomputed there); ``t`` stays the sample time."""
        m, h = self.model, self.half
        tau = np.zeros(m.n_joints) if tau_prev is None else tau_prev
        a = m.forward_dynamics(inp.q, inp.v, np.concatenate([np.zeros(NB), tau]), inp.mode.locked)
        locked = list(inp.mode.locked)
        a[locked] = 0.0
        q = inp.q + h * inp.v + 0.5 * h * h * a
        v = inp.v + h * a
        q[locked], v[locked] = inp.q[locked], inp.v[locked]
        com, vcom = m.com(q, v)
        return ControlInput(inp.t, q, v, inp.mode, m.terms(q, v), float(com[0]), float(vcom[0]))


@dataclass(frozen=True)
class SpatialControllerType:
    """One member of the spatial controller family.

    Attributes:
        name: the ``controller.type`` string.
        summary: one line for ``uneven keys``.
        keys: its scenario keys (units and defaults in each field's doc).
        make: the controller from the resolved keys and the run's
            :class:`~uneven.simulation.spatial.setup.SpatialSetup`-like object (``model``, ``q0``, ``mode0``);
            returns ``(controller, record)``, ``record`` being what ``run.json`` keeps of it (its gains).
    """

    name: str
    summary: str
    keys: Mapping[str, Field]
    make: Callable[[dict[str, Any], Any], tuple[Any, dict[str, Any]]]
