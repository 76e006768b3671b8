r"""``joint-pd`` on a whole robot: a joint PD holding the initial posture, gravity compensated through the contacts.

.. math::

    \tau = \tau_g(q) + K_p (q_{j,0} - q_j) - K_d \dot q_j

with the static contact-consistent gravity torque :math:`\tau_g`: the
constraint forces :math:`\lambda_g` of minimum norm that carry the base's
gravity rows, :math:`J_b^T \lambda_g = g_b` (``numpy.linalg.lstsq``; ``J`` the
current mode's constraint rows, ``b`` the base's six columns), then
:math:`\tau_g = g_j - J_j^T \lambda_g`. A robot at rest in a posture that its
contacts can carry is then in equilibrium with zero PD error. Automatic gains
give every joint the same natural frequency :math:`\omega_n` and damping ratio
:math:`\zeta`: :math:`K_{p,i} = \omega_n^2 I_i(q_0)`,
:math:`K_{d,i} = 2\zeta\omega_n I_i(q_0)`, with :math:`I_i` the inertia the
joint's torque meets with the initial contacts holding (:func:`constrained_inertia`).
On Talos on a board this puts every closed-loop mode of the linearised
constrained system between 0.25 and 2 :math:`\omega_n`. The law does nothing for the
board: on a passive support nothing brings the robot back over the axis
(that is issue 22's controllers).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from uneven.controllers.base import ControlOutput, SpatialControllerType
from uneven.core.fields import POSITIVE, Field
from uneven.model.spatial.constraints import FLAT_ROWS, ConstraintSet, SoleOnSupport
from uneven.model.spatial.model import SpatialModel
from uneven.supports.spatial.base import SpatialMode

#: default natural frequency of every joint [rad/s]
NATURAL_FREQUENCY = 20.0
#: default damping ratio [-]
DAMPING_RATIO = 1.0


class SpatialControlInput(NamedTuple):
    """One sample of a spatial run.

    Attributes:
        t: sample time [s].
        q: configuration (stage, base pose, joints) [m, -, rad].
        v: velocity (stage, base twist, joints) [m/s, rad/s].
        mode: contact mode.
        model: the model (terms, CoM, constraint rows at the state).
    """

    t: float
    q: np.ndarray
    v: np.ndarray
    mode: SpatialMode
    model: SpatialModel


@dataclass(frozen=True)
class SpatialPDGains:
    """Gains and posture.

    Attributes:
        kp: per joint [N m/rad].
        kd: per joint [N m s/rad].
        q_d: the posture held [rad] (n).
    """

    kp: tuple[float, ...]
    kd: tuple[float, ...]
    q_d: tuple[float, ...]


def constrained_inertia(model: SpatialModel, q0: np.ndarray, mode: SpatialMode) -> np.ndarray:
    r"""Per joint, the inertia [kg m^2] its torque meets with the contacts of ``mode`` holding, at ``q0``.

    With ``N`` a basis of the null space of the constraint Jacobian (SciPy), the constrained inverse inertia
    is :math:`M_c^{-1} = N (N^T M N)^{-1} N^T`; joint ``i`` meets :math:`I_i = 1 / (M_c^{-1})_{ii}`.
    (The diagonal of the floating-base ``H`` would give an ankle only its foot's inertia, and the inertia
    of the rigid part a joint moves overstates the legs' closed-chain modes: a 2-ms sampled PD on it diverges.)
    """
    import scipy.linalg

    rows = model.constraint_rows(q0, np.zeros(model.nv), mode.constraints)
    M = model.dynamics.mass_matrix(q0)
    N = scipy.linalg.null_space(rows.J) if rows.J.shape[0] else np.eye(model.nv)
    Minv = N @ np.linalg.solve(N.T @ M @ N, N.T)
    return 1.0 / np.diag(Minv)[list(model.actuated)]


def automatic_gains(
    model: SpatialModel,
    q0: np.ndarray,
    mode: SpatialMode,
    natural_frequency: float = NATURAL_FREQUENCY,
    damping_ratio: float = DAMPING_RATIO,
) -> SpatialPDGains:
    """``K_p = wn^2 I_i``, ``K_d = 2 zeta wn I_i`` with :func:`constrained_inertia`; the posture is ``q0``'s."""
    inertia = constrained_inertia(model, q0, mode)
    wn, z = natural_frequency, damping_ratio
    joints = q0[model.nq - model.n_joints :]
    return SpatialPDGains(tuple(wn * wn * inertia), tuple(2 * z * wn * inertia), tuple(float(x) for x in joints))


def gravity_torque(inp: SpatialControlInput) -> np.ndarray:
    """The contact-consistent static gravity torque ``tau_g`` [N m] (see the module docstring)."""
    m = inp.model
    g = m.terms(inp.q, np.zeros(m.nv)).g
    base = list(range(m.scene.base_v, m.scene.base_v + 6))
    joints = list(m.actuated)
    held = tuple(
        replace(c, selection=FLAT_ROWS) if isinstance(c, SoleOnSupport) else c for c in inp.mode.constraints.constraints
    )
    rows = m.constraint_rows(inp.q, inp.v, ConstraintSet(held), inp.t)
    if rows.J.shape[0] == 0:
        return g[joints]
    lam = np.linalg.lstsq(rows.J[:, base].T, g[base], rcond=None)[0]
    return g[joints] - rows.J[:, joints].T @ lam


class SpatialJointPD:
    """``tau = tau_g + K_p (q_d - q) - K_d dq`` on every joint."""

    name = "joint-pd"

    def __init__(self, gains: SpatialPDGains) -> None:
        self.kp, self.kd, self.q_d = np.array(gains.kp), np.array(gains.kd), np.array(gains.q_d)

    def compute(self, inp: SpatialControlInput) -> ControlOutput:
        """Torques [N m]."""
        n = len(self.q_d)
        q, dq = inp.q[-n:], inp.v[-n:]
        tau = gravity_torque(inp) + self.kp * (self.q_d - q) - self.kd * dq
        return ControlOutput(tau=tau, thdd_ref=np.full(n, np.nan), base_ref=np.full(0, np.nan))


#: its scenario keys
KEYS = {
    "natural_frequency": Field(
        "natural frequency of every joint's PD on the inertia it meets with the contacts holding [rad/s]",
        default=NATURAL_FREQUENCY,
        **POSITIVE,
    ),
    "damping_ratio": Field("damping ratio of every joint's PD [-]", default=DAMPING_RATIO, **POSITIVE),
}


def make(resolved: dict, setup) -> tuple[SpatialJointPD, dict]:
    """The controller with automatic gains at the setup's initial state, and its record for ``run.json``."""
    gains = automatic_gains(
        setup.model, setup.q0, setup.mode0, resolved["natural_frequency"], resolved["damping_ratio"]
    )
    record = {"kp": list(gains.kp), "kd": list(gains.kd), "units": {"kp": "N m/rad", "kd": "N m s/rad"}}
    return SpatialJointPD(gains), record


#: the registry entry (:mod:`uneven.controllers.spatial_registry`)
TYPE = SpatialControllerType(
    "joint-pd", "a joint PD holding the initial posture, gravity compensated through the contacts", KEYS, make
)
