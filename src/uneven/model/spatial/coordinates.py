r"""Pinocchio's ``(q, v, tau)`` against MuJoCo's ``(qpos, qvel, qfrc)``; both engines' terms in one set.

The MuJoCo model is one exported by :func:`uneven.model.spatial.mjcf.spatial_mjcf`
(joints matched by name). Coordinates (:class:`CoordinateMap`), per joint:

- free-flyer, top level (MuJoCo ``free``): Pinocchio's ``q = (p, x, y, z, w)``
  and MuJoCo's ``qpos = (p, w, x, y, z)`` (MuJoCo ignores a free body's
  default pose, so ``qpos`` is the world pose ``M_0 M(q)`` with ``M_0`` the
  joint placement). Pinocchio's velocity is the body twist in the body frame,
  ``v = (R^T \dot p, \omega_{body})``; MuJoCo's is
  ``qvel = (\dot p_{world}, \omega_{body})``. So
  ``qvel = T v`` with ``T = diag(R, I_3)``, ``R`` the body's rotation in the world.
- free-flyer below another joint (MuJoCo allows ``free`` only at the top): three
  ``slide`` joints along the body's default axes, then a ``ball``; the same
  ``qpos`` layout and ``T = diag(R_q, I_3)`` with ``R_q`` the joint's own rotation.
- spherical (``ball``): quaternion reordered as above; both velocities are the
  angular velocity in the child frame, ``T = I_3``.
- revolute, any axis (``hinge``), prismatic, any axis (``slide``): the same
  coordinate; an unbounded revolute (Pinocchio ``q = (cos, sin)``) is the angle
  ``atan2(sin, cos)``.

Forces follow from the power ``\tau^T v = f^T \dot q_{mj}``: ``\tau = T^T f``.
With ``\dot q_{mj} = T v``, ``\ddot q_{mj} = T \dot v + \dot T v``, so
Pinocchio's mass matrix and bias forces are MuJoCo's

.. math::

    M = T^T M_{mj} T, \qquad b = T^T (b_{mj} + M_{mj} \dot T v),

with ``\dot T v = ((R (\omega \times v_{lin})), 0)`` on a free-flyer block, zero elsewhere.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from uneven.core.errors import InputError
from uneven.model.spatial.mjcf import JOINT_KINDS, NESTED_FREE


@dataclass(frozen=True)
class JointSlot:
    """One Pinocchio joint and where its coordinates sit on both sides.

    Attributes:
        name: Pinocchio joint name.
        kind: the value of :data:`JOINT_KINDS` (``free``, ``ball``, ``hinge``, ``hinge-unbounded``, ``slide``).
        idx_q, nq, idx_v, nv: Pinocchio's configuration and velocity slices.
        qposadr, dofadr: MuJoCo's first ``qpos`` and ``qvel`` entries of the joint (contiguous).
        placement: the joint's placement in its parent (free-flyer at the top level: ``qpos`` is ``placement M(q)``).
        top_level: a free-flyer on the world (MuJoCo ``free``) rather than below another joint.
    """

    name: str
    kind: str
    idx_q: int
    nq: int
    idx_v: int
    nv: int
    qposadr: int
    dofadr: int
    placement: Any = field(repr=False)
    top_level: bool = True


@dataclass(frozen=True)
class CoordinateMap:
    """Maps between Pinocchio's ``(q, v, tau)`` and MuJoCo's ``(qpos, qvel, qfrc)`` of the same model.

    Build it with :meth:`between`; the formulas are in the module docstring.
    """

    slots: tuple[JointSlot, ...]
    nq: int
    nv: int
    mj_nq: int
    mj_nv: int

    def __post_init__(self) -> None:
        # vectorised paths: coordinates copied as they are (hinge, slide), velocities too (all but free-flyers)
        same_q = [s for s in self.slots if s.kind in ("hinge", "slide")]
        same_v = [s for s in self.slots if s.kind != "free"]
        for key, value in (
            ("_q_same", [i for s in same_q for i in range(s.idx_q, s.idx_q + s.nq)]),
            ("_qpos_same", [i for s in same_q for i in range(s.qposadr, s.qposadr + s.nq)]),
            ("_v_same", [i for s in same_v for i in range(s.idx_v, s.idx_v + s.nv)]),
            ("_dof_same", [i for s in same_v for i in range(s.dofadr, s.dofadr + s.nv)]),
        ):
            object.__setattr__(self, key, np.array(value, dtype=int))
        object.__setattr__(self, "_other_q", tuple(s for s in self.slots if s.kind not in ("hinge", "slide")))
        object.__setattr__(self, "_free", tuple(s for s in self.slots if s.kind == "free"))

    @classmethod
    def between(cls, model: Any, mj_model: Any) -> CoordinateMap:
        """The map between a Pinocchio model and a MuJoCo model exported from it (joints matched by name).

        Raises:
            InputError: a Pinocchio joint missing in the MuJoCo model, or MuJoCo joints the map does not cover.
        """
        import mujoco

        slots = []
        covered = set()
        for j in range(1, model.njoints):
            joint, name = model.joints[j], model.names[j]
            kind = JOINT_KINDS.get(joint.shortname())
            top = model.parents[j] == 0
            mj_name = name + NESTED_FREE[0] if (kind == "free" and not top) else name
            jid = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, mj_name)
            if kind is None or jid < 0:
                raise InputError("mujoco model", "joint", name, "a joint exported by spatial_mjcf from this model")
            parts = [name + s for s in NESTED_FREE] if (kind == "free" and not top) else [name]
            covered.update(parts)
            slots.append(
                JointSlot(
                    name,
                    kind,
                    joint.idx_q,
                    joint.nq,
                    joint.idx_v,
                    joint.nv,
                    int(mj_model.jnt_qposadr[jid]),
                    int(mj_model.jnt_dofadr[jid]),
                    model.jointPlacements[j],
                    top,
                )
            )
        extra = sorted(set(mj_model.joint(i).name for i in range(mj_model.njnt)) - covered)
        if extra:
            raise InputError("mujoco model", "joint", extra[0], "only joints of the Pinocchio model")
        return cls(tuple(slots), model.nq, model.nv, mj_model.nq, mj_model.nv)

    # -- configuration ---------------------------------------------------------------------------------------
    def to_qpos(self, q: np.ndarray) -> np.ndarray:
        """MuJoCo ``qpos`` of Pinocchio's ``q`` [m, rad, quaternions]."""
        import pinocchio as pin

        q = np.asarray(q, dtype=float)
        qpos = np.zeros(self.mj_nq)
        qpos[self._qpos_same] = q[self._q_same]
        for s in self._other_q:
            qs = q[s.idx_q : s.idx_q + s.nq]
            if s.kind == "free":
                x, y, z, w = qs[3:7]
                p, quat = qs[:3], pin.Quaternion(w, x, y, z)
                if s.top_level:  # the world pose placement * M(q), its quaternion's sign kept
                    p, quat = s.placement.act(p), pin.Quaternion(s.placement.rotation) * quat
                qpos[s.qposadr : s.qposadr + 7] = [*p, quat.w, quat.x, quat.y, quat.z]
            elif s.kind == "ball":
                qpos[s.qposadr : s.qposadr + 4] = [qs[3], qs[0], qs[1], qs[2]]
            elif s.kind == "hinge-unbounded":
                qpos[s.qposadr] = math.atan2(qs[1], qs[0])
            else:
                qpos[s.qposadr] = qs[0]
        return qpos

    def to_q(self, qpos: np.ndarray) -> np.ndarray:
        """Pinocchio's ``q`` of MuJoCo's ``qpos``."""
        import pinocchio as pin

        qpos = np.asarray(qpos, dtype=float)
        q = np.zeros(self.nq)
        q[self._q_same] = qpos[self._qpos_same]
        for s in self._other_q:
            qm = qpos[s.qposadr : s.qposadr + (7 if s.kind == "free" else 4 if s.kind == "ball" else 1)]
            if s.kind == "free":
                w, x, y, z = qm[3:7]
                p, quat = qm[:3], pin.Quaternion(w, x, y, z)
                if s.top_level:
                    p = s.placement.actInv(p)
                    quat = pin.Quaternion(s.placement.rotation).conjugate() * quat
                q[s.idx_q : s.idx_q + 7] = [*p, quat.x, quat.y, quat.z, quat.w]
            elif s.kind == "ball":
                q[s.idx_q : s.idx_q + 4] = [qm[1], qm[2], qm[3], qm[0]]
            elif s.kind == "hinge-unbounded":
                q[s.idx_q : s.idx_q + 2] = [math.cos(qm[0]), math.sin(qm[0])]
            else:
                q[s.idx_q] = qm[0]
        return q

    # -- velocity ----------------------------------------------------------------------------------------------
    def _rotation(self, s: JointSlot, q: np.ndarray) -> np.ndarray:
        """Rotation taking a free-flyer's body-frame linear velocity to MuJoCo's translational ``qvel``."""
        import pinocchio as pin

        x, y, z, w = q[s.idx_q + 3 : s.idx_q + 7]
        rotation = pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()
        return (s.placement.rotation @ rotation) if s.top_level else rotation

    def _apply(self, q: np.ndarray, x: np.ndarray, transpose: bool) -> np.ndarray:
        """``T x`` (Pinocchio's ``nv`` -> MuJoCo's), or ``T^T x`` (back) with ``transpose``."""
        q, x = np.asarray(q, dtype=float), np.asarray(x, dtype=float)
        out = np.zeros(self.nv if transpose else self.mj_nv)
        src, dst = (self._dof_same, self._v_same) if transpose else (self._v_same, self._dof_same)
        out[dst] = x[src]
        for s in self._free:
            R = self._rotation(s, q)
            i, d = (s.dofadr, s.idx_v) if transpose else (s.idx_v, s.dofadr)
            out[d : d + 3] = (R.T if transpose else R) @ x[i : i + 3]
            out[d + 3 : d + 6] = x[i + 3 : i + 6]
        return out

    def velocity_matrix(self, q: np.ndarray) -> np.ndarray:
        """``T(q)`` with ``qvel = T v`` (MuJoCo's ``nv`` rows, Pinocchio's ``nv`` columns)."""
        q = np.asarray(q, dtype=float)
        T = np.zeros((self.mj_nv, self.nv))
        for s in self.slots:
            block = np.eye(s.nv)
            if s.kind == "free":
                block[:3, :3] = self._rotation(s, q)
            T[s.dofadr : s.dofadr + s.nv, s.idx_v : s.idx_v + s.nv] = block
        return T

    def velocity_matrix_rate(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        r"""``\dot T v`` [MuJoCo ``qacc`` units]: ``R (\omega \times v_{lin})`` on each free-flyer's translation."""
        q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        out = np.zeros(self.mj_nv)
        for s in self.slots:
            if s.kind == "free":
                lin, ang = v[s.idx_v : s.idx_v + 3], v[s.idx_v + 3 : s.idx_v + 6]
                out[s.dofadr : s.dofadr + 3] = self._rotation(s, q) @ np.cross(ang, lin)
        return out

    def to_qvel(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """MuJoCo ``qvel`` of Pinocchio's ``v`` at ``q``."""
        return self._apply(q, v, transpose=False)

    def to_v(self, q: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """Pinocchio's ``v`` of MuJoCo's ``qvel`` at ``q`` (``T`` is orthogonal)."""
        return self._apply(q, qvel, transpose=True)

    def to_qacc(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        r"""MuJoCo ``qacc`` of Pinocchio's ``\dot v``: ``T a + \dot T v``."""
        return self._apply(q, a, transpose=False) + self.velocity_matrix_rate(q, v)

    # -- forces and dynamics terms -------------------------------------------------------------------------
    def force_to_pinocchio(self, q: np.ndarray, qfrc: np.ndarray) -> np.ndarray:
        """Pinocchio's generalised force of a MuJoCo ``qfrc`` [N, N m]: ``T^T f``."""
        return self._apply(q, qfrc, transpose=True)

    def force_to_mujoco(self, q: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """MuJoCo ``qfrc`` of a Pinocchio generalised force [N, N m]: ``T^{-T} tau = T tau``."""
        return self._apply(q, tau, transpose=False)

    def mass_matrix_to_pinocchio(self, q: np.ndarray, mass_matrix: np.ndarray) -> np.ndarray:
        """Pinocchio's mass matrix of MuJoCo's (``mj_fullM``): ``T^T M_mj T``."""
        T = self.velocity_matrix(q)
        return T.T @ np.asarray(mass_matrix, dtype=float) @ T

    def bias_to_pinocchio(self, q: np.ndarray, v: np.ndarray, mass_matrix: np.ndarray, bias: np.ndarray) -> np.ndarray:
        r"""Pinocchio's ``nle`` of MuJoCo's ``qfrc_bias``: ``T^T (b_mj + M_mj \dot T v)``."""
        T = self.velocity_matrix(q)
        return T.T @ (np.asarray(bias, dtype=float) + np.asarray(mass_matrix) @ self.velocity_matrix_rate(q, v))


class DynamicsTerms(NamedTuple):
    """Mass matrix [kg, kg m, kg m^2] and bias forces ``C v + g`` [N, N m] in Pinocchio's coordinates."""

    mass_matrix: np.ndarray
    bias: np.ndarray


def mujoco_terms(mj_model: Any, mj_data: Any, cmap: CoordinateMap, q: np.ndarray, v: np.ndarray) -> DynamicsTerms:
    """MuJoCo's mass matrix and bias forces at Pinocchio's ``(q, v)``, mapped into Pinocchio's coordinates.

    MuJoCo computes both (``mj_forward``, ``mj_fullM``, ``qfrc_bias``); only the maps are ``uneven``'s.
    """
    import mujoco

    mj_data.qpos[:] = cmap.to_qpos(q)
    mj_data.qvel[:] = cmap.to_qvel(q, v)
    mj_data.qfrc_applied[:] = 0.0
    mj_data.ctrl[:] = 0.0
    mujoco.mj_forward(mj_model, mj_data)
    full = np.zeros((mj_model.nv, mj_model.nv))
    mujoco.mj_fullM(mj_model, mj_data, full)
    return DynamicsTerms(cmap.mass_matrix_to_pinocchio(q, full), cmap.bias_to_pinocchio(q, v, full, mj_data.qfrc_bias))


def pinocchio_terms(model: Any, data: Any, q: np.ndarray, v: np.ndarray) -> DynamicsTerms:
    """Pinocchio's mass matrix (``crba``, symmetrised) and bias forces (``nonLinearEffects``) at ``(q, v)``."""
    import pinocchio as pin

    M = pin.crba(model, data, q).copy()
    M = np.triu(M) + np.triu(M, 1).T
    return DynamicsTerms(M, pin.nonLinearEffects(model, data, q, v).copy())
