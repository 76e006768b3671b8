r"""Rigid-body dynamics of the planar chain, on Pinocchio.

Generalized coordinates, in the conventions of docs/method.md (``x`` forward, ``z`` up,
angles counter-clockwise positive seen with ``x`` to the right and ``z`` up,
i.e. about the world's ``-y`` axis)::

    q = [x_f, phi, theta_1, ..., theta_n]

``x_f`` [m] is the horizontal translation of the ground contact, ``phi`` [rad]
the absolute angle of the foot vector (contact -> ankle) from ``+x``, and
``theta_i`` [rad] the angle of link ``i`` relative to link ``i-1``. The model
always carries ``x_f`` so that the horizontal-momentum row of eq. 1 exists;
supports lock it in the plant.

The partitioned equation of motion (paper eq. 1) is

.. math::

    \begin{bmatrix} H_f & H_{fl} \\ H_{fl}^T & H_l \end{bmatrix}
    \begin{bmatrix} \dot\nu_f \\ \ddot\theta \end{bmatrix}
    + \begin{bmatrix} c_f \\ c_l \end{bmatrix}
    + \begin{bmatrix} g_f \\ g_l \end{bmatrix}
    = \begin{bmatrix} 0 \\ \tau \end{bmatrix}

All of it is computed by Pinocchio (CRBA, RNEA, ABA, centre of mass); this
module only partitions and wraps.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import NamedTuple

import numpy as np

from uneven.core.lazy import lazy_module
from uneven.model.robot import Link, Robot

pin = lazy_module("pinocchio")  # imported on first use (uneven keys, --help do not need it)

#: index of the contact's horizontal translation in ``q`` and ``v``
XF = 0
#: index of the foot angle in ``q`` and ``v``
PHI = 1
#: number of base coordinates (``x_f``, ``phi``)
NB = 2
#: out-of-plane axis: rotation about ``-y`` is counter-clockwise in the x-z plane
PLANE_AXIS = np.array([0.0, -1.0, 0.0])
#: gravitational acceleration [m/s^2], along ``-z``
GRAVITY = 9.81


class DynamicsTerms(NamedTuple):
    """The terms of eq. 1 at one state; all arrays over ``q = [x_f, phi, theta]``.

    Attributes:
        H: joint-space inertia matrix [kg, kg m, kg m^2] (nv x nv).
        c: Coriolis and centrifugal terms [N, N m] (nv).
        g: gravity terms [N, N m] (nv).
    """

    H: np.ndarray
    c: np.ndarray
    g: np.ndarray

    @property
    def H_f(self) -> np.ndarray:
        """Base inertia ``H_f`` (2 x 2); ``H_f[0, 0]`` is the total mass."""
        return self.H[:NB, :NB]

    @property
    def H_fl(self) -> np.ndarray:
        """Coupling inertia ``H_fl`` (2 x n)."""
        return self.H[:NB, NB:]

    @property
    def H_l(self) -> np.ndarray:
        """Link (joint-space) inertia ``H_l`` (n x n)."""
        return self.H[NB:, NB:]

    @property
    def c_f(self) -> np.ndarray:
        """Base velocity terms ``c_f`` (2)."""
        return self.c[:NB]

    @property
    def c_l(self) -> np.ndarray:
        """Joint velocity terms ``c_l`` (n)."""
        return self.c[NB:]

    @property
    def g_f(self) -> np.ndarray:
        """Base gravity terms ``g_f`` (2); ``g_f[0]`` is 0."""
        return self.g[:NB]

    @property
    def g_l(self) -> np.ndarray:
        """Joint gravity terms ``g_l`` (n)."""
        return self.g[NB:]


class PlanarModel:
    """Pinocchio model of a :class:`~uneven.model.robot.Robot` with its base coordinates.

    Args:
        robot: the validated link table.
    """

    #: the kind of model (:mod:`uneven.model.protocol`)
    kind = "planar"
    #: the passive base coordinates ``x_f`` (locked by most supports) and ``phi``
    passive = (XF, PHI)
    #: the contact with the ground (the foot's contact point)
    contact_frames = ("contact",)

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self.model = build_pinocchio_model(robot)
        self.data = self.model.createData()
        self.nv = self.model.nv
        self.n_joints = robot.n_joints
        self.coordinate_names = ["x_f", "phi"] + [j.name for j in robot.joints]
        self.total_mass = float(pin.computeTotalMass(self.model))
        self._locked: dict[tuple[tuple[int, float], ...], tuple[pin.Model, pin.Data, np.ndarray]] = {}

    # --- dynamics -----------------------------------------------------------
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia ``H(q)`` by CRBA, symmetric (nv x nv)."""
        H = pin.crba(self.model, self.data, q)
        return np.triu(H) + np.triu(H, 1).T

    def terms(self, q: np.ndarray, v: np.ndarray) -> DynamicsTerms:
        """Eq. 1 terms at ``(q, v)``: CRBA for ``H``, RNEA for ``c + g`` and ``g``."""
        H = self.mass_matrix(q)
        nle = pin.nonLinearEffects(self.model, self.data, q, v).copy()
        g = pin.computeGeneralizedGravity(self.model, self.data, q).copy()
        return DynamicsTerms(H=H, c=nle - g, g=g)

    def forward_dynamics(
        self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, locked: tuple[int, ...] = ()
    ) -> np.ndarray:
        """Accelerations [m/s^2, rad/s^2] for generalized forces ``tau`` with ``locked`` coordinates held.

        Pinocchio's ABA, on this model when nothing is locked, else on a model
        of the same chain in which the locked base coordinates are fixed
        placements at their current values (their velocity must be 0; their
        acceleration is 0). Those models are built once per set of locked
        values and cached.
        """
        if not locked:
            return pin.aba(self.model, self.data, q, v, tau).copy()
        key = tuple((i, float(q[i])) for i in sorted(locked))
        entry = self._locked.get(key)
        if entry is None:
            reduced = build_pinocchio_model(self.robot, fixed=dict(key))
            free = np.array([i for i in range(self.nv) if i not in locked])
            entry = self._locked[key] = (reduced, reduced.createData(), free)
        reduced, data, free = entry
        a = np.zeros(self.nv)
        a[free] = pin.aba(reduced, data, q[free], v[free], tau[free])
        return a

    def prescribed_dynamics(
        self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, locked: tuple[int, ...], a_locked: dict[int, float]
    ) -> np.ndarray:
        """Accelerations with ``locked`` coordinates moving on prescribed accelerations (a moving support).

        ``H_FF a_F = tau_F - n_F - H_FC a_C`` with ``H`` by CRBA and the
        nonlinear effects ``n = c + g`` by RNEA at ``(q, v)``, the locked
        coordinates' velocities included; ``a_C = a_locked`` (0 where not given).
        """
        H = self.mass_matrix(q)
        nle = pin.nonLinearEffects(self.model, self.data, q, v)
        return constrained_accelerations(H, tau - nle, locked, a_locked)

    def inverse_dynamics(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Generalized forces ``H a + c + g`` [N, N m] (RNEA)."""
        return pin.rnea(self.model, self.data, q, v, a).copy()

    # --- centre of mass and energy -----------------------------------------
    def com(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """CoM position [m] and velocity [m/s] in the world, as ``(x, z)`` pairs."""
        pin.centerOfMass(self.model, self.data, q, v)
        return self.data.com[0][[0, 2]].copy(), self.data.vcom[0][[0, 2]].copy()

    def com_acceleration(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """CoM acceleration [m/s^2] in the world, ``(x, z)``: ``J_g a + Jdot_g v`` (Pinocchio's ``centerOfMass``)."""
        pin.centerOfMass(self.model, self.data, q, v, a)
        return self.data.acom[0][[0, 2]].copy()

    def nonlinear_effects(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``c + g`` [N, N m] (RNEA at zero acceleration)."""
        return pin.nonLinearEffects(self.model, self.data, q, v).copy()

    def com_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Jacobian (2 x nv) of the world ``(x, z)`` CoM position (Pinocchio's ``jacobianCenterOfMass``)."""
        return pin.jacobianCenterOfMass(self.model, self.data, q)[[0, 2]].copy()

    @property
    def actuated(self) -> tuple[int, ...]:
        """Indices of the joints ``theta`` in ``v``."""
        return tuple(range(NB, self.nv))

    def kinetic_energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """Kinetic energy [J]."""
        return float(pin.computeKineticEnergy(self.model, self.data, q, v))

    def potential_energy(self, q: np.ndarray) -> float:
        """Gravitational potential energy [J] (zero at ``z = 0``)."""
        return float(pin.computePotentialEnergy(self.model, self.data, q))

    # --- kinematics ---------------------------------------------------------
    def chain_points(self, q: np.ndarray) -> np.ndarray:
        """World ``(x, z)`` [m] of the contact, every joint and the chain's tip ((n + 2) x 2)."""
        pin.forwardKinematics(self.model, self.data, q)
        pts = [self.data.oMi[j].translation[[0, 2]].copy() for j in range(2, self.model.njoints)]
        tip = self.data.oMi[self.model.njoints - 1].act(np.array([self.robot.links[-1].length, 0.0, 0.0]))
        pts.append(tip[[0, 2]])
        return np.array(pts)

    def link_angles(self, q: np.ndarray) -> np.ndarray:
        """Absolute angle of every link from ``+x`` [rad] (foot first)."""
        return q[PHI] + np.concatenate([[0.0], np.cumsum(q[NB:])])

    def link_point_jacobian(self, q: np.ndarray, link: int, point: np.ndarray) -> np.ndarray:
        """Jacobian (2 x nv) of the world ``(x, z)`` velocity of a point fixed on link ``link`` (0 = foot).

        Args:
            q: configuration.
            link: link index.
            point: the point in the link frame [m]: along the link from its proximal joint, and along its
                counter-clockwise normal.
        """
        name = "phi" if link == 0 else self.robot.joints[link - 1].name
        joint = self.model.getJointId(name)
        pin.computeJointJacobians(self.model, self.data, q)
        J = pin.getJointJacobian(self.model, self.data, joint, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        r = self.data.oMi[joint].rotation @ np.array([point[0], 0.0, point[1]])
        return (J[:3] - pin.skew(r) @ J[3:])[[0, 2]].copy()

    def foot_point_jacobian(self, q: np.ndarray, point_in_foot: np.ndarray) -> np.ndarray:
        """Jacobian (2 x nv) of the world ``(x, z)`` velocity of a point fixed on the foot.

        Args:
            q: configuration.
            point_in_foot: the point in the foot frame [m]: first component along
                the contact -> ankle vector, second along its normal (counter-clockwise).
        """
        foot = self.model.getJointId("phi")
        pin.computeJointJacobians(self.model, self.data, q)
        J = pin.getJointJacobian(self.model, self.data, foot, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        # foot frame: x along the foot vector; its counter-clockwise in-plane normal
        # is local +z, because rotation about -y takes +x towards +z.
        r = self.data.oMi[foot].rotation @ np.array([point_in_foot[0], 0.0, point_in_foot[1]])
        J_point = J[:3] - pin.skew(r) @ J[3:]
        return J_point[[0, 2]].copy()


def constrained_accelerations(
    H: np.ndarray, force: np.ndarray, locked: tuple[int, ...], a_locked: dict[int, float]
) -> np.ndarray:
    r"""Accelerations of a chain whose ``locked`` coordinates have prescribed accelerations.

    .. math::

        H_{FF}\, a_F = f_F - H_{FC}\, a_C

    Args:
        H: joint-space inertia (nv x nv).
        force: generalized force minus the nonlinear effects ``tau - c - g`` [N, N m].
        locked: the constrained coordinates C.
        a_locked: their accelerations [m/s^2, rad/s^2] (0 where not given).
    """
    nv = len(force)
    C = sorted(locked)
    free = [i for i in range(nv) if i not in locked]
    a = np.zeros(nv)
    for i, value in a_locked.items():
        a[i] = value
    rhs = force[free] - H[np.ix_(free, C)] @ a[C]
    a[free] = np.linalg.solve(H[np.ix_(free, free)], rhs)
    return a


def plane_rotation(angle: float) -> np.ndarray:
    """Rotation by ``angle`` [rad] counter-clockwise in the x-z plane (about ``-y``)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


def com_in_link(link: Link) -> np.ndarray:
    """CoM of a link in its frame [m]: ``(along, 0, normal)``; local ``+z`` is the counter-clockwise normal."""
    return np.array([link.com, 0.0, link.com_normal])


def build_pinocchio_model(robot: Robot, fixed: Mapping[int, float] | None = None) -> pin.Model:
    """Pinocchio model: prismatic ``x_f``, revolute foot ``phi``, then the joints.

    Every link frame has its ``x`` axis along the link and its ``z`` axis
    along the link's counter-clockwise in-plane normal (rotation about ``-y``
    takes ``+x`` towards ``+z``); the CoM sits at ``(com, 0, com_normal)``.
    Only the out-of-plane inertia matters for planar motion; the two in-plane
    components are set to the same value so that the inertia is a valid
    (triangle-inequality) rigid-body inertia in both engines.

    Args:
        robot: the link table.
        fixed: base coordinates (``XF``, ``PHI``) to build as fixed placements
            at the given values [m, rad] instead of joints.
    """
    fixed = fixed or {}
    model = pin.Model()
    model.name = robot.name
    model.gravity = pin.Motion(np.array([0.0, 0.0, -GRAVITY]), np.zeros(3))
    parent = 0
    if XF in fixed:
        placement = pin.SE3(np.eye(3), np.array([fixed[XF], 0.0, 0.0]))
    else:
        parent = model.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "x_f")
        placement = pin.SE3.Identity()
    append_links(model, parent, placement, robot, fixed)
    return model


def append_links(model: pin.Model, parent: int, placement: pin.SE3, robot: Robot, fixed: Mapping[int, float]) -> None:
    """The foot ``phi`` and the robot's joints, each with its link's body, below ``parent`` at ``placement``.

    Frames, inertias and placements as :func:`build_pinocchio_model` documents; ``fixed[PHI]`` [rad], if given,
    builds the foot as a fixed placement (a fixed foot belongs to the world: its inertia plays no part).
    """
    names = ["phi"] + [j.name for j in robot.joints]
    for i, (link, joint_name) in enumerate(zip(robot.links, names, strict=True)):
        if i == 0 and PHI in fixed:
            placement = placement * pin.SE3(plane_rotation(fixed[PHI]), np.zeros(3))
        else:
            parent = model.addJoint(parent, pin.JointModelRevoluteUnaligned(PLANE_AXIS), placement, joint_name)
            inertia = pin.Inertia(link.effective_mass, com_in_link(link), np.eye(3) * link.effective_inertia)
            model.appendBodyToJoint(parent, inertia, pin.SE3.Identity())
            placement = pin.SE3.Identity()
        placement = placement * pin.SE3(np.eye(3), np.array([link.length, 0.0, 0.0]))
