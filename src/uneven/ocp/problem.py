r"""The balance problem as a Crocoddyl shooting problem at the control period.

Dynamics: :class:`crocoddyl.DifferentialActionModelFreeFwdDynamics` (Pinocchio's
ABA on the mode's model, :mod:`uneven.ocp.chain`) integrated over one control
period by :class:`crocoddyl.IntegratedActionModelRK` (RK4) with the
zero-order-hold control parametrisation: the control of knot ``k`` is held
over ``[t_k, t_k + dt)``, as ``uneven``'s simulator holds a controller's torque.

Cost (running terms are integrated over time, Crocoddyl multiplies them by
``dt``; the terminal terms are multiplied by ``terminal``):

.. math::

    \ell = w_x (x_g - x_{gd})^2 + w_\phi (\phi - \phi_d)^2
         + w_\theta \lVert\theta - \theta_{ref}\rVert^2 + w_v \lVert v \rVert^2
         + w_\tau \lVert\tau\rVert^2 + w_{lim}\, b(\theta)

``b`` is Crocoddyl's quadratic barrier, zero inside each joint's range (shrunk
by :attr:`Weights.range_margin`) and inside the joint-speed bound, quadratic
outside. Torque limits are the
control bounds of box-FDDP (the passive channel bounded to 0). Balance is
``x_g = x_gd`` (the CoM over the contact), ``phi = phi_d`` (where the foot is
passive and the scenario has a foot target) and ``v = 0`` (joints at rest);
``theta_ref`` only regularises which of the balanced postures is reached.

Contact: the chain's contact point is held by a 2-D contact
(:mod:`uneven.ocp.chain`) whose force ``F = (F_x, F_z)`` the ground exerts on the robot must push and stay
in the friction cone:

.. math::

    F_z \ge 0, \qquad |F_x| \le \mu F_z

(:class:`crocoddyl.ResidualModelContactFrictionCone`, four facets, exact in the plane). With
``constrained=True`` (mim-solvers' CSQP) these are constraints of the problem at every running knot; for
box-FDDP, which takes only control bounds, they are a quadratic barrier cost (weight
:attr:`Weights.contact`), so its solutions may violate them slightly: uneven's simulator checks the force
of every verification run either way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uneven.core.lazy import lazy_module
from uneven.model.planar import NB, PHI, PlanarModel
from uneven.ocp import require_crocoddyl
from uneven.ocp.chain import ModeChain

pin = lazy_module("pinocchio")  # imported on first use

#: a bound that Crocoddyl's barrier treats as absent [rad]
_FAR = 1e6


@dataclass(frozen=True)
class Goal:
    """What balance means for the problem.

    Attributes:
        x_gd: CoM horizontal target [m].
        phi_d: foot-angle target [rad]; ``None``: the foot angle is free.
        theta_ref: joint posture the regularisation pulls towards [rad] (n); a balanced one
            (:func:`balanced_posture`), so that it does not compete with the targets.
    """

    x_gd: float
    phi_d: float | None
    theta_ref: tuple[float, ...]


@dataclass(frozen=True)
class Weights:
    """Cost weights; running weights are per second of the horizon.

    Attributes:
        com: CoM error weight [1/(m^2 s)].
        foot: foot-angle error weight [1/(rad^2 s)].
        posture: joint posture weight [1/(rad^2 s)].
        velocity: velocity weight (foot and joints) [s/rad^2].
        torque: torque weight [1/(N^2 m^2 s)].
        limits: joint-range barrier weight [1/(rad^2 s)].
        terminal: multiplier of the CoM, foot, posture and velocity weights at the last knot [s].
        range_margin: the barrier acts this far inside each joint range [rad].
        contact: weight of the friction-cone barrier where the cone is a cost (box-FDDP) [1/(N^2 s)].
    """

    com: float = 1e4
    foot: float = 3e3
    posture: float = 100.0
    velocity: float = 10.0
    torque: float = 1e-3
    limits: float = 1e5
    terminal: float = 100.0
    range_margin: float = field(default=math.radians(0.5))
    contact: float = 1e2

    def as_dict(self) -> dict[str, float]:
        """JSON form for ``bound.json``."""
        return {k: float(getattr(self, k)) for k in self.__dataclass_fields__}


#: fraction of a fall criterion's bound (joint speed, torque on an unlimited joint) the problem stays within
FALL_MARGIN = 0.8


@dataclass(frozen=True)
class Limits:
    """Torque limits, joint ranges and joint-speed bound the problem respects.

    Attributes:
        torque: per-joint symmetric torque bound [N m]; ``None``: unbounded.
        lower: per-joint lower angle [rad]; ``None``: none.
        upper: per-joint upper angle [rad]; ``None``: none.
        joint_speed: bound on every ``|dtheta_i|`` [rad/s] (a barrier, like the ranges); ``None``: none.
        friction: friction coefficient ``mu`` of the contact's cone [-]; ``None``: no contact-force bound.
    """

    torque: tuple[float | None, ...]
    lower: tuple[float | None, ...]
    upper: tuple[float | None, ...]
    joint_speed: float | None = None
    friction: float | None = None

    @staticmethod
    def of(joint_limits: Any, falls: Any = None, friction: float | None = None) -> Limits:
        """The limits of a run: its :class:`~uneven.simulation.simulate.JointLimits`, fall criteria and contact.

        A run that exceeds a fall criterion fails, so the problem keeps within
        :data:`FALL_MARGIN` of them: the joint speed bound, and the torque bound of
        joints without a torque limit.
        """
        torque = list(joint_limits.torque)
        speed = None
        if falls is not None:
            for i, bound in enumerate(falls.max_torque):
                if torque[i] is None and math.isfinite(bound):
                    torque[i] = FALL_MARGIN * bound
            if math.isfinite(falls.max_joint_speed):
                speed = FALL_MARGIN * falls.max_joint_speed
        return Limits(tuple(torque), tuple(joint_limits.lower), tuple(joint_limits.upper), speed, friction)


def balanced_posture(model: PlanarModel, q: np.ndarray, x_gd: float, phi_d: float | None) -> np.ndarray:
    """The joint angles nearest ``q``'s [rad] that put the CoM at ``x_gd`` [m] with the foot at ``phi_d``.

    Gauss-Newton on ``x_g(theta) = x_gd`` with the minimum-norm step (so the
    posture moves as little as possible); ``phi_d = None`` keeps ``q``'s foot angle.
    The posture cost pulls towards this posture, so it never competes with the CoM and foot targets.
    """
    q = np.array(q, dtype=float)
    if phi_d is not None:
        q[PHI] = phi_d
    for _ in range(50):
        x_g = model.com(q, np.zeros(model.nv))[0][0]
        if abs(x_g - x_gd) < 1e-12:
            break
        J = pin.jacobianCenterOfMass(model.model, model.data, q)[0, NB:]
        q[NB:] -= J * (x_g - x_gd) / (J @ J)
    return q[NB:].copy()


def _state_weights(chain: ModeChain, goal: Goal, w: Weights, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """Reference state and per-entry weights of the state cost."""
    nq = chain.nq
    xref = np.zeros(2 * nq)
    weights = np.zeros(2 * nq)
    for k, i in enumerate(chain.free, start=chain.offset):
        if i == PHI:
            if goal.phi_d is not None:
                xref[k], weights[k] = goal.phi_d, w.foot * scale
        elif i >= NB:
            xref[k], weights[k] = goal.theta_ref[i - NB], w.posture * scale
    weights[nq + chain.offset :] = w.velocity * scale
    return xref, weights


def value_residual(chain: ModeChain, x_goal: np.ndarray, P: np.ndarray) -> Any:
    """A residual ``r = L^T (x - x_goal)`` with ``L L^T = P``: its cost ``0.5 r^T r`` is a quadratic value function."""
    crocoddyl = require_crocoddyl()
    L = np.linalg.cholesky(P + 1e-9 * np.eye(len(P)))
    Lt = np.ascontiguousarray(L.T)
    goal = np.array(x_goal, dtype=float)

    class ValueResidual(crocoddyl.ResidualModelAbstract):
        def __init__(self) -> None:
            crocoddyl.ResidualModelAbstract.__init__(self, chain.state, len(goal), chain.nu, True, True, False)

        def calc(self, data: Any, x: np.ndarray, u: np.ndarray | None = None) -> None:
            data.r[:] = Lt @ (x - goal)

        def calcDiff(self, data: Any, x: np.ndarray, u: np.ndarray | None = None) -> None:  # noqa: N802
            data.Rx[:, :] = Lt

    return ValueResidual()


def _costs(
    chain: ModeChain,
    goal: Goal,
    w: Weights,
    limits: Limits,
    terminal: bool,
    value: tuple | None = None,
    cone: Any = None,
    constrained: bool = False,
) -> Any:
    crocoddyl = require_crocoddyl()
    state, nu = chain.state, chain.nu
    scale = w.terminal if terminal else 1.0
    costs = crocoddyl.CostModelSum(state, nu)
    if terminal and value is not None:
        residual = value_residual(chain, *value)
        costs.addCost(
            "value", crocoddyl.CostModelResidual(state, crocoddyl.ActivationModelQuad(len(value[0])), residual), 1.0
        )
        costs.residual_keepalive = residual  # the Python object must outlive the C++ cost
        return costs
    com = crocoddyl.ResidualModelCoMPosition(state, np.array([goal.x_gd, 0.0, 0.0]), nu)
    act = crocoddyl.ActivationModelWeightedQuad(np.array([1.0, 0.0, 0.0]))
    costs.addCost("com", crocoddyl.CostModelResidual(state, act, com), w.com * scale)
    xref, weights = _state_weights(chain, goal, w, scale)
    res = crocoddyl.ResidualModelState(state, xref, nu)
    costs.addCost("state", crocoddyl.CostModelResidual(state, crocoddyl.ActivationModelWeightedQuad(weights), res), 1.0)
    lb = np.full(2 * chain.nq, -_FAR)
    ub = np.full(2 * chain.nq, _FAR)
    for k, i in enumerate(chain.free, start=chain.offset):
        if i >= NB:
            lo, hi = limits.lower[i - NB], limits.upper[i - NB]
            if lo is not None:
                lb[k] = lo + w.range_margin
            if hi is not None:
                ub[k] = hi - w.range_margin
    if limits.joint_speed is not None:
        for k, i in enumerate(chain.free, start=chain.offset):
            if i >= NB:
                lb[chain.nq + k], ub[chain.nq + k] = -limits.joint_speed, limits.joint_speed
    if np.any(lb > -_FAR) or np.any(ub < _FAR):
        bounds = crocoddyl.ActivationBounds(lb, ub)
        barrier = crocoddyl.ActivationModelQuadraticBarrier(bounds)
        res = crocoddyl.ResidualModelState(state, np.zeros(2 * chain.nq), nu)
        costs.addCost("joint_range", crocoddyl.CostModelResidual(state, barrier, res), w.limits)
    if not terminal:
        costs.addCost("torque", crocoddyl.CostModelResidual(state, crocoddyl.ResidualModelControl(state, nu)), w.torque)
        if cone is not None and not constrained:
            bounds = crocoddyl.ActivationBounds(cone_lb(cone), cone_ub(cone))
            barrier = crocoddyl.ActivationModelQuadraticBarrier(bounds)
            costs.addCost(
                "contact", crocoddyl.CostModelResidual(state, barrier, friction_residual(chain, cone)), w.contact
            )
    return costs


def friction_cone(mu: float) -> Any:
    """The contact's cone: four facets about the world's ``z`` (exact in the x-z plane), ``F_z >= 0``."""
    crocoddyl = require_crocoddyl()
    return crocoddyl.FrictionCone(np.eye(3), float(mu), 4, False, 0.0, np.inf)


def cone_lb(cone: Any) -> np.ndarray:
    """Lower bounds of the cone's rows (finite: Crocoddyl's barrier needs them) [N]."""
    return np.maximum(np.array(cone.lb), -_FAR)


def cone_ub(cone: Any) -> np.ndarray:
    """Upper bounds of the cone's rows [N]."""
    return np.minimum(np.array(cone.ub), _FAR)


def friction_residual(chain: ModeChain, cone: Any) -> Any:
    """``A f``: the cone's rows applied to the contact force (within ``[lb, ub]`` inside the cone)."""
    crocoddyl = require_crocoddyl()
    return crocoddyl.ResidualModelContactFrictionCone(chain.state, chain.contact_id, cone, chain.nu)


def action_models(
    chain: ModeChain,
    goal: Goal,
    weights: Weights,
    limits: Limits,
    dt: float,
    value: tuple | None = None,
    constrained: bool = False,
) -> tuple[Any, Any]:
    """Running and terminal integrated action models at time step ``dt`` [s], with the control bounds set.

    ``value = (x_goal, P)`` replaces the terminal cost by the quadratic value function
    ``0.5 (x - x_goal)^T P (x - x_goal)`` (e.g. the stationary LQR's, for a short receding horizon).
    ``constrained``: the friction cone as constraints (for CSQP) rather than a barrier cost.
    """
    crocoddyl = require_crocoddyl()
    lb, ub = chain.control_bounds(limits.torque)
    cone = friction_cone(limits.friction) if (chain.contact and limits.friction is not None) else None
    models = []
    for terminal in (False, True):
        costs = _costs(chain, goal, weights, limits, terminal, value, cone, constrained)
        if chain.contact:
            args = [chain.state, chain.actuation, chain.contacts(), costs]
            if constrained and not terminal:
                # CSQP does not read the action models' control bounds: they are constraints too
                constraints = crocoddyl.ConstraintModelManager(chain.state, chain.nu)
                constraints.addConstraint(
                    "control",
                    crocoddyl.ConstraintModelResidual(
                        chain.state,
                        crocoddyl.ResidualModelControl(chain.state, chain.nu),
                        np.maximum(lb, -_FAR),
                        np.minimum(ub, _FAR),
                    ),
                )
            if cone is not None and constrained and not terminal:
                constraints.addConstraint(
                    "contact",
                    crocoddyl.ConstraintModelResidual(
                        chain.state, friction_residual(chain, cone), cone_lb(cone), cone_ub(cone)
                    ),
                )
            if constrained and not terminal:
                args.append(constraints)
            diff = crocoddyl.DifferentialActionModelContactFwdDynamics(*args, 0.0, True)
        else:
            diff = crocoddyl.DifferentialActionModelFreeFwdDynamics(chain.state, chain.actuation, costs)
        diff.u_lb, diff.u_ub = lb, ub
        control = crocoddyl.ControlParametrizationModelPolyZero(chain.nu)
        model = crocoddyl.IntegratedActionModelRK(diff, control, crocoddyl.RKType.four, 0.0 if terminal else dt)
        model.u_lb, model.u_ub = lb, ub
        models.append(model)
    return models[0], models[1]


def shooting_problem(
    chain: ModeChain,
    x0: np.ndarray,
    goal: Goal,
    weights: Weights,
    limits: Limits,
    dt: float,
    knots: int,
    value: tuple | None = None,
    constrained: bool = False,
) -> Any:
    """The problem from ``x0`` over ``knots`` knots ``dt`` [s] apart (``value``, ``constrained``: see action_models)."""
    crocoddyl = require_crocoddyl()
    running, terminal = action_models(chain, goal, weights, limits, dt, value, constrained)
    return crocoddyl.ShootingProblem(np.asarray(x0, dtype=float), [running] * knots, terminal)
