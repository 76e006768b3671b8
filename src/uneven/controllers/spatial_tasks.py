r"""The spatial balance tasks on the constrained system: the coupling inertia of a whole robot on its support.

At a sample ``(q, v)`` with the mode's constraint rows :math:`J_c \dot v + \gamma = 0` (the soles, the
rolling row, a deck's prescribed motion) and the equation of motion
:math:`M \dot v + b = f + S^T \tau + J_c^T \lambda` (``b = c + g``, ``f`` the stage's spring and damper,
``S`` the selection of the joints), :class:`Reduction` takes

- :math:`N` (nv x k) an orthonormal basis of :math:`\ker J_c` and :math:`\dot v_p = -J_c^+ \gamma`, so the
  accelerations that keep the constraints are :math:`\dot v = N \dot\nu + \dot v_p`;
- :math:`Y` (k x u) a basis of :math:`\ker (S N)`: the motions with every joint still, the robot rigid on
  its support (the board tilting with the robot frozen on it, a foot line pivoting). These are the
  **passive coordinates**; on a board with a tilt task ``Y`` is scaled so that the tilts move at unit rate
  (:math:`E N Y = I`, ``E`` the tilt rows of ``v``) and the actuated part is :math:`Z = \ker(E N)` (the
  board still); otherwise ``Z`` is the orthogonal complement of ``Y``;
- with :math:`\dot\nu = Y \dot\sigma + Z \dot w`, the passive rows :math:`Y^T N^T (\cdot)` of the dynamics,
  where :math:`\tau` and :math:`\lambda` drop out (:math:`S N Y = 0`, :math:`J_c N = 0`):

  .. math::

      H_{\sigma\sigma} \ddot\sigma + H_{\sigma w} \dot w + c_\sigma = 0,\quad
      H_{\sigma\sigma} = Y^T N^T M N Y,\ H_{\sigma w} = Y^T N^T M N Z,\
      c_\sigma = Y^T N^T (M \dot v_p + b - f)

  (docs/method.md, eq. 3D-1 to 3D-4): :math:`H_{\sigma w}` is the **coupling inertia**, the spatial
  :math:`H_{fl}`; :math:`H_{\sigma\sigma}` is the inertia of robot and board, frozen, about the support's
  axis.

Every task (CoM, tilt, torso, posture) is an acceleration :math:`J_i \dot v + d_i`, hence affine in
:math:`\dot w`. :func:`inverse_dynamics` turns the chosen accelerations into joint torques and the
constraint forces of least norm.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from uneven.core.errors import SingularCouplingError
from uneven.core.lazy import lazy_module
from uneven.model.spatial.model import SpatialModel

pin = lazy_module("pinocchio")  # imported on first use

#: a singular value below this times the largest counts as zero in the null-space bases [-]
NULL_TOL = 1e-10


def null_basis(A: np.ndarray, cols: int | None = None) -> np.ndarray:
    """An orthonormal basis of ``ker A`` (SVD; ``cols``: the width of ``A`` when it has no rows)."""
    n = A.shape[1] if cols is None else cols
    if A.shape[0] == 0:
        return np.eye(n)
    _, s, Vt = np.linalg.svd(A)
    rank = int(np.sum(s > NULL_TOL * max(s[0], 1e-300))) if s.size else 0
    return Vt[rank:].T.copy()


class SpatialContext:
    """What a spatial controller is built from: the run's setup, with the control period and the support table.

    Attribute access falls through to the setup (``model``, ``q0``, ``mode0``, ``support``, ...), so a factory
    of :class:`~uneven.controllers.base.SpatialControllerType` that takes a setup takes this too.

    Args:
        setup: the run's :class:`~uneven.simulation.spatial.setup.SpatialSetup`.
        control_period: [s].
        support_table: the resolved ``[support]`` table.
    """

    def __init__(self, setup: Any, control_period: float, support_table: dict[str, Any] | None = None) -> None:
        self.setup = setup
        self.control_period = control_period
        self.support_table = dict(support_table or {})

    def __getattr__(self, name: str) -> Any:
        return getattr(self.__dict__["setup"], name)


@dataclass(frozen=True)
class SupportAxis:
    """Where a support's passive axis is and which coordinates are its tilts.

    Attributes:
        tilts: entries of ``v`` of the tilts a tilt task drives to level (none on toes and a deck).
        kind: ``hinge`` (the CoM over the axis across it, over the feet along it), ``ball`` (over the pivot),
            ``rolling`` (over the floor contact) or ``feet`` (over the feet's midpoint: toes, deck).
        axis: the hinge's direction in the world (x, y) at level.
        origin: the axis point in the world at rest [m].
        roll: rolling: entry of ``q`` of the slide (the contact moves by it along ``roll_dir``).
        roll_dir: rolling: the slide's direction in the world.
        lever: per tilt, the horizontal direction ``n`` in which the CoM's offset ``x`` gives the tilt's
            gravity moment ``M g n . x`` (the axis turned by -90 deg about z) (tilts x 2).
    """

    tilts: tuple[int, ...]
    kind: str
    axis: np.ndarray
    origin: np.ndarray
    roll: int = -1
    roll_dir: np.ndarray | None = None
    lever: np.ndarray | None = None


def support_axis(setup: Any) -> SupportAxis:
    """The :class:`SupportAxis` of a setup's support (a board: its tilts; anything else: the feet)."""
    support, stage = setup.support, setup.scene.stage
    origin = np.array(stage.placement.translation)
    R = stage.placement.rotation
    if getattr(support, "name", "") == "board" and hasattr(support, "tilt_indices"):
        axes = [R @ np.array(stage.joints[i].axis) for i in support.tilt_indices]
        lever = np.array([[a[1], -a[0]] for a in axes])
        if support.kind == "rolling":
            return SupportAxis(support.tilt_indices, "rolling", R[:2, 1], origin, 0, R[:2, 0], lever)
        return SupportAxis(support.tilt_indices, support.kind, R[:2, 1], origin, lever=lever)
    return SupportAxis((), "feet", np.array([0.0, 1.0]), origin)


class Reduction(NamedTuple):
    """The constrained system at one sample (module docstring).

    Attributes:
        M: mass matrix; b: ``c + g``; f: stage forces (nv).
        Jc: constraint Jacobian (kept rows); gamma: its drift.
        N: null-space basis of ``Jc``; ap: ``-Jc^+ gamma``.
        Y: passive basis (k x u); Z: actuated basis (k x r).
        H_ss: ``Y^T N^T M N Y`` (u x u) [kg m^2]; H_sw: the coupling inertia (u x r); c_s: passive bias (u).
        tilt_task: whether ``Y`` is scaled to the tilts (a tilt task can be set).
    """

    M: np.ndarray
    b: np.ndarray
    f: np.ndarray
    Jc: np.ndarray
    gamma: np.ndarray
    N: np.ndarray
    ap: np.ndarray
    Y: np.ndarray
    Z: np.ndarray
    H_ss: np.ndarray
    H_sw: np.ndarray
    c_s: np.ndarray
    tilt_task: bool


def reduce(
    model: SpatialModel, support: Any, axis: SupportAxis, q: np.ndarray, v: np.ndarray, mode: Any, t: float
) -> Reduction:
    """The :class:`Reduction` at ``(q, v, t)`` in ``mode``."""
    M = model.dynamics.mass_matrix(q)
    b = pin.nonLinearEffects(model.model, model.data, q, v).copy()
    f = np.zeros(model.nv)
    ns = model.scene.nq_stage
    f[:ns] = support.stage_force(q, v)
    rows = model.constraint_rows(q, v, mode.constraints, t)
    Jc, gamma = rows.J, rows.gamma
    N = null_basis(Jc, model.nv)
    ap = -np.linalg.lstsq(Jc, gamma, rcond=None)[0] if Jc.shape[0] else np.zeros(model.nv)
    act = list(model.actuated)
    SN = N[act]
    Y = null_basis(SN)
    k = N.shape[1]
    tilt_task = False
    if axis.tilts and Y.shape[1] == len(axis.tilts):
        EN = N[list(axis.tilts)]
        C = EN @ Y
        if np.linalg.svd(C, compute_uv=False).min() > NULL_TOL:
            Y = Y @ np.linalg.inv(C)
            Z = null_basis(EN)
            tilt_task = True
    if not tilt_task:
        Z = null_basis(Y.T, k) if Y.shape[1] else np.eye(k)
    MN = M @ N
    NY = N @ Y
    H_ss = NY.T @ MN @ Y
    H_sw = NY.T @ MN @ Z
    c_s = NY.T @ (M @ ap + b - f)
    return Reduction(M, b, f, Jc, gamma, N, ap, Y, Z, 0.5 * (H_ss + H_ss.T), H_sw, c_s, tilt_task)


def held(
    red: Reduction, support: Any, q: np.ndarray, v: np.ndarray, stage_acceleration: np.ndarray, period: float
) -> Reduction:
    r"""``red`` with the stage's spring and damper taken at the middle of the control period.

    The torque is held over the period while the board moves; a stiff hinge spring on the light part the held
    torques leave free (board and feet) changes the tilt's acceleration within the period (Talos on
    ``talos-seesaw``: from -0.50 to +0.30 rad/s^2 in one 2-ms period at 0.3 s), so a torque that gives the
    wanted accelerations at the sample misses them on average, by about
    :math:`	frac12 \Delta t\,K \dot\sigma / J` — a negative tilt damping. Taken at
    :math:`q + 	frac12\Delta t\,\dot q`, :math:`\dot q + 	frac12\Delta t\,\ddot q_{ref}` (stage rows), the
    spring and damper are those of the period's middle, where the accelerations are then the wanted ones to first
    order in :math:`\Delta t`.

    Args:
        red: the reduction at the sample.
        support: the support (its ``stage_force``).
        q: the sample's configuration.
        v: the sample's velocity.
        stage_acceleration: the stage rows' wanted accelerations [rad/s^2, m/s^2].
        period: the control period [s] (0: ``red`` unchanged).
    """
    ns = len(stage_acceleration)
    if period <= 0.0 or ns == 0:
        return red
    q_mid, v_mid = q.copy(), v.copy()
    q_mid[:ns] = q[:ns] + 0.5 * period * v[:ns]
    v_mid[:ns] = v[:ns] + 0.5 * period * stage_acceleration
    f = np.zeros_like(red.f)
    f[:ns] = support.stage_force(q_mid, v_mid)
    NY = red.N @ red.Y
    return red._replace(f=f, c_s=red.c_s + NY.T @ (red.f - f))


class Affine(NamedTuple):
    """``vdot = B wdot + a0``: the accelerations as the actuated reduced accelerations give them."""

    B: np.ndarray
    a0: np.ndarray


def acceleration_map(red: Reduction, tilt_ref: np.ndarray | None) -> Affine:
    r"""``vdot`` in terms of ``wdot``.

    With a tilt reference the passive accelerations are the reference (the passive rows become a task of
    ``wdot``: :math:`H_{\sigma w}\dot w = -(H_{\sigma\sigma}\ddot\sigma_{ref} + c_\sigma)`); without one they
    follow from the passive rows, :math:`\ddot\sigma = -H_{\sigma\sigma}^{-1}(H_{\sigma w}\dot w + c_\sigma)`.
    """
    NZ, NY = red.N @ red.Z, red.N @ red.Y
    if tilt_ref is not None:
        return Affine(NZ, NY @ tilt_ref + red.ap)
    if red.Y.shape[1] == 0:
        return Affine(NZ, red.ap.copy())
    X = np.linalg.solve(red.H_ss, np.column_stack([red.H_sw, red.c_s]))
    return Affine(NZ - NY @ X[:, :-1], red.ap - NY @ X[:, -1])


def passive_acceleration(red: Reduction, wdot: np.ndarray) -> np.ndarray:
    """The passive accelerations ``sigma''`` that the dynamics give for ``wdot``."""
    if red.Y.shape[1] == 0:
        return np.zeros(0)
    return -np.linalg.solve(red.H_ss, red.H_sw @ wdot + red.c_s)


def accelerations(red: Reduction, wdot: np.ndarray) -> np.ndarray:
    """``vdot = N (Y sigma'' + Z wdot) + vdot_p`` with the physical ``sigma''``."""
    return red.N @ (red.Y @ passive_acceleration(red, wdot) + red.Z @ wdot) + red.ap


def passive_rows(model: SpatialModel) -> list[int]:
    """Entries of ``v`` without a torque: the stage's and the base's."""
    return list(model.passive)


def inverse_dynamics(model: SpatialModel, red: Reduction, vdot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r"""``(tau, lambda)`` realising ``vdot``.

    :math:`\lambda` of least norm carrying the passive rows :math:`J_{c,p}^T\lambda = (M\dot v + b - f)_p`,
    then :math:`\tau = (M\dot v + b - f)_j - J_{c,j}^T\lambda`.
    """
    h = red.M @ vdot + red.b - red.f
    p, j = passive_rows(model), list(model.actuated)
    if red.Jc.shape[0] == 0:
        return h[j], np.zeros(0)
    lam = np.linalg.lstsq(red.Jc[:, p].T, h[p], rcond=None)[0]
    return h[j] - red.Jc[:, j].T @ lam, lam


def com_terms(
    model: SpatialModel, q: np.ndarray, v: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    r"""The robot's CoM (the board excluded): position, velocity, Jacobian (3 x nv) and drift (world).

    Units [m, m/s, m, m/s^2]; the drift is :math:`\dot J v`.

    The drift sums every body's CoM point acceleration at zero ``vdot``,
    :math:`R(a + \alpha \times c + \omega \times (v + \omega \times c))` (body twist ``(v, omega)``
    and acceleration ``(a, alpha)`` in the joint frame, ``c`` the body's CoM in it), weighted by mass.
    """
    root = model.scene.model.getJointId("root_joint")
    data = model.data
    pin.forwardKinematics(model.model, data, q, v, np.zeros(model.nv))
    c, vc, ac, m = np.zeros(3), np.zeros(3), np.zeros(3), 0.0
    for j in range(root, model.model.njoints):
        inertia = model.model.inertias[j]
        R, lever = data.oMi[j].rotation, inertia.lever
        tw, acc = data.v[j], data.a[j]
        w = tw.angular
        vp = tw.linear + np.cross(w, lever)
        c += inertia.mass * data.oMi[j].act(lever)
        vc += inertia.mass * (R @ vp)
        ac += inertia.mass * (R @ (acc.linear + np.cross(acc.angular, lever) + np.cross(w, vp)))
        m += inertia.mass
    J = pin.jacobianSubtreeCenterOfMass(model.model, data, q, root).copy()
    return c / m, vc / m, J, ac / m


def com_target(axis: SupportAxis, model: SpatialModel, q: np.ndarray) -> np.ndarray:
    """Where the CoM's ``x, y`` should be [m]: over the support's axis (:class:`SupportAxis`)."""
    pin.framesForwardKinematics(model.model, model.data, q)
    soles = model.scene.sole_frames
    feet = 0.5 * (model.data.oMf[soles[0]].translation[:2] + model.data.oMf[soles[1]].translation[:2])
    if axis.kind == "feet":
        return feet
    point = axis.origin[:2].copy()
    if axis.kind == "ball":
        return point
    if axis.kind == "rolling":
        point = point + q[axis.roll] * axis.roll_dir
    a = axis.axis / np.linalg.norm(axis.axis)
    return point + a * float(a @ (feet - point))


def task_solve(levels: list[tuple[np.ndarray, np.ndarray]], dim: int, rcond: float = 1e-10) -> np.ndarray:
    r"""Ranked tasks by null-space projection.

    :math:`x_k = x_{k-1} + (G_k P_{k-1})^+ (r_k - G_k x_{k-1})`,
    :math:`P_k = P_{k-1} - (G_k P_{k-1})^+ (G_k P_{k-1})` (each level the least-squares optimum in the null
    space of the ones above it). A singular value of :math:`G_k P_{k-1}` counts as zero below ``rcond`` times
    the largest of :math:`G_k` itself: where the levels above leave no freedom, the rounding left in
    :math:`P_{k-1}` is not inverted (G1 on ``g1-seesaw``: CoM, tilt and base orientation take all six, and a
    cut-off relative to the projected matrix turned the posture level's 1e-16 into 1e16 rad/s^2).
    """
    x = np.zeros(dim)
    P = np.eye(dim)
    for G, r in levels:
        GP = G @ P
        scale = np.linalg.norm(G, 2) if G.size else 0.0
        U, sv, Vt = np.linalg.svd(GP, full_matrices=False)
        keep = sv > rcond * max(scale, 1e-300)
        GPp = (Vt[keep].T / sv[keep]) @ U[:, keep].T
        x = x + GPp @ (r - G @ x)
        P = P - GPp @ GP
    return x


def check_rank(A: np.ndarray, rank_tol: float, t: float, what: str) -> None:
    """:class:`SingularCouplingError` when ``A`` (wide) loses row rank."""
    if A.shape[0] == 0:
        return
    s = np.linalg.svd(A, compute_uv=False)
    if not np.all(np.isfinite(s)) or s[-1] < rank_tol * s[0]:
        raise SingularCouplingError(
            t,
            "coupling inertia",
            what,
            f"smallest singular value {s[-1]:.3e} < rank_tol {rank_tol:g} x largest {s[0]:.3e}",
        )
