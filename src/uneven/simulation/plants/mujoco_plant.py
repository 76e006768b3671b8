r"""MuJoCo plants: the same robot, integrated by an engine written by other people.

:class:`MujocoPlant` (idealised support) uses the scene of
:func:`uneven.model.planar_mjcf.ideal_mjcf` and the same hybrid integrator as the default
plant (:func:`uneven.simulation.integrate.integrate_period`: RK4, event location); only
the accelerations come from MuJoCo. At each evaluation ``mj_forward`` is called
with ``qpos = q``, ``qvel = v`` and ``qfrc_applied = [0, 0, tau]``:

- nothing locked: the accelerations are MuJoCo's ``qacc``;
- coordinates locked (the pivot's ``x_f``, the landed foot's ``phi``): the
  reduced equations of the free coordinates ``F``, from MuJoCo's mass matrix
  (``mj_fullM``) and smooth force ``qfrc_smooth = qfrc_applied - qfrc_bias``:

  .. math::

      M_{FF}\, \dot v_F = f_{smooth,F}, \qquad \dot v_L = 0

  This is exact: a locked coordinate has zero velocity, so the free rows of the
  full equations with ``vdot_L = 0`` are the locked chain's equations (no soft
  equality constraint, no Baumgarte terms).

The heel impact of a jointed toe is solved with MuJoCo's mass matrix and
MuJoCo's heel Jacobian (``mj_jacSite`` / ``mj_jac``) by the same impulse
equations (:func:`uneven.supports.impact.inelastic_impact`).

A moving support (``support-motion``) makes the locked coordinates P
prescribed: ``M_FF vdot_F = f_smooth,F - M_FP s''(t)`` from the same
``mj_fullM`` and ``qfrc_smooth`` at ``qpos = q, qvel = v`` (the prescribed
velocities included), the prescribed entries overwritten with their exact
values after every substep, the impulsive start and the heel strike on the
moving deck with MuJoCo's mass matrix
(:mod:`uneven.disturbances.support_motion`): an independent check of the
Pinocchio plant's rheonomic dynamics. The real-contact scene refuses it.

:class:`MujocoContactPlant` (real contact) steps MuJoCo itself (``mj_step``, an
integer number of steps per control period) on the scene of
:func:`uneven.model.planar_mjcf.contact_mjcf`, where the foot is free in the plane, and maps
MuJoCo's state back to ``uneven``'s: ``x_f`` is the x of the foot's contact
point (sole centre on the board, toe on the step), ``phi`` the foot vector's
angle, ``theta`` the joint angles; the foot's height is not part of it. It
logs the contact states every step (:class:`ContactLog`). Pushes go through
``xfrc_applied`` as in the ideal plant, set before each ``mj_step`` at that
step's configuration; a step that a push covers only in part gets the force
times the covered fraction of the step, so the impulse is exact while the step
grid stays that of the run without the push (:func:`step_fraction`).
"""

from __future__ import annotations

import collections
import math
from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import mujoco
import numpy as np
from scipy.optimize import brentq

from uneven.core.errors import DivergenceError, InputError
from uneven.core.timeline import EventRecord, split_period
from uneven.disturbances.push import Push, break_times, segments
from uneven.model.planar import NB, PHI, XF, PlanarModel, constrained_accelerations, plane_rotation
from uneven.model.planar_mjcf import BOARD, GROUND, HEEL, SOLE, STEP, contact_mjcf, ideal_mjcf
from uneven.simulation.integrate import integrate_period
from uneven.simulation.plants.base import PlantState
from uneven.supports.base import Event, Mode, Reset
from uneven.supports.contact import ContactForce, planar_contact_force
from uneven.supports.impact import inelastic_impact
from uneven.supports.jointed_toe import JointedToe

#: MuJoCo's warnings in this process, newest last. MuJoCo's default handler would append them to
#: MUJOCO_LOG.TXT in the working directory; ``uneven`` writes nothing outside its outputs, so it
#: keeps them here and puts the latest in the error of a run MuJoCo stopped.
WARNINGS: collections.deque[str] = collections.deque(maxlen=100)


def _keep_warning(message: str) -> None:
    WARNINGS.append(message.strip())


mujoco.set_mju_user_warning(_keep_warning)

#: deepest initial penetration searched for the foot's resting height [m]
MAX_PENETRATION = 0.005


def compile_mjcf(xml: str, robot_source: str) -> mujoco.MjModel:
    """MuJoCo's model of an MJCF text; a robot MuJoCo refuses is an :class:`InputError` naming the robot file."""
    try:
        return mujoco.MjModel.from_xml_string(xml)
    except ValueError as exc:
        problem = " ".join(str(exc).split())
        raise InputError(robot_source, "<robot>", "<as MJCF>", f"a robot MuJoCo can compile ({problem})") from None


def _make_support(support: Mapping[str, Any]) -> Any:
    from uneven.supports.registry import make_support

    return make_support(dict(support))


class MujocoPlant:
    """Idealised supports (locked coordinates, heel impact) with MuJoCo dynamics.

    Args:
        model: the robot's (controller's) model; its robot is exported to MJCF.
        support: the resolved ``[support]`` table of the scenario.
        substeps: RK4 steps per control period.
        period: control period [s], only written to the MJCF's ``timestep``
            (``period / substeps``); default 0.002 s.
        pushes: external forces on the links, or None.
        support_motion: the support's prescribed motion
            (:class:`~uneven.disturbances.support_motion.SupportMotion`), or None.
    """

    name = "mujoco"

    def __init__(
        self,
        model: PlanarModel,
        support: Mapping[str, Any],
        substeps: int,
        period: float = 0.002,
        pushes: tuple[Push, ...] | None = None,
        support_motion: Any = None,
    ) -> None:
        self.pushes = pushes or ()
        self.motion = support_motion
        self.model = model
        self.substeps = substeps
        self.support = _make_support(support)
        heel = self.support.heel_in_foot() if isinstance(self.support, JointedToe) else None
        self.xml = ideal_mjcf(model.robot, period / substeps, heel)
        self.mj = compile_mjcf(self.xml, model.robot.source)
        self.data = mujoco.MjData(self.mj)
        names = model.coordinate_names
        self.qadr = np.array([self.mj.joint(n).qposadr[0] for n in names])
        self.dadr = np.array([self.mj.joint(n).dofadr[0] for n in names])
        self._M = np.zeros((self.mj.nv, self.mj.nv))
        self._modes: dict[tuple[str, tuple[int, ...]], Mode] = {}
        self.inertia = self.inertia_at

    def inertia_at(self, q: np.ndarray) -> np.ndarray:
        """MuJoCo's mass matrix at ``q`` [kg, kg m, kg m^2], in ``uneven``'s order."""
        self.forward(q, np.zeros_like(q), np.zeros_like(q))
        return self.mass_matrix()

    # --- MuJoCo's dynamics, in uneven's coordinate order ----------------------------
    def forward(self, q: np.ndarray, v: np.ndarray, generalized: np.ndarray) -> None:
        """``mj_forward`` at ``(q, v)`` with generalized forces ``generalized`` [N, N m]."""
        d = self.data
        d.qpos[self.qadr] = q
        d.qvel[self.dadr] = v
        d.qfrc_applied[self.dadr] = generalized
        mujoco.mj_forward(self.mj, d)

    def mass_matrix(self) -> np.ndarray:
        """MuJoCo's ``M`` (``mj_fullM``) at the last :meth:`forward`, in ``uneven``'s order."""
        mujoco.mj_fullM(self.mj, self.data, self._M)
        return self._M[np.ix_(self.dadr, self.dadr)].copy()

    def bias(self) -> np.ndarray:
        """MuJoCo's ``qfrc_bias`` (Coriolis, centrifugal and gravity) [N, N m] at the last :meth:`forward`."""
        return self.data.qfrc_bias[self.dadr].copy()

    def accelerations(
        self,
        q: np.ndarray,
        v: np.ndarray,
        generalized: np.ndarray,
        locked: tuple[int, ...],
        a_locked: dict[int, float] | None = None,
    ) -> np.ndarray:
        """Accelerations [m/s^2, rad/s^2] with ``locked`` coordinates held, or moving on ``a_locked`` (prescribed)."""
        self.forward(q, v, generalized)
        if a_locked:
            return constrained_accelerations(self.mass_matrix(), self.data.qfrc_smooth[self.dadr], locked, a_locked)
        if not locked:
            return self.data.qacc[self.dadr].copy()
        free = [i for i in range(len(q)) if i not in locked]
        M = self.mass_matrix()
        f = self.data.qfrc_smooth[self.dadr]
        a = np.zeros(len(q))
        a[free] = np.linalg.solve(M[np.ix_(free, free)], f[free])
        return a

    # --- the heel impact, with MuJoCo's M and Jacobian -----------------------------
    def heel_jacobian_z(self) -> np.ndarray:
        """Row of the heel's vertical velocity (1 x nv) at the last :meth:`forward`."""
        m, d = self.mj, self.data
        jacp = np.zeros((3, m.nv))
        phi_joint = m.joint("phi")
        body = int(phi_joint.bodyid[0])
        if m.nsite:  # the foot has a body with a heel site
            mujoco.mj_jacSite(m, d, jacp, None, m.site("heel").id)
        else:  # massless foot: the heel moves with x_f and phi only
            heel = self.support.heel_in_foot()
            point = d.xanchor[phi_joint.id] + plane_rotation(float(d.qpos[self.qadr[PHI]])) @ np.array(
                [heel[0], 0.0, heel[1]]
            )
            mujoco.mj_jac(m, d, jacp, None, point, body)
            jacp[:, self.dadr[NB:]] = 0.0
        return jacp[2, self.dadr]

    def impact(self, q: np.ndarray, v: np.ndarray) -> Reset:
        """Inelastic heel impact of the jointed toe: rows ``x_f`` and heel ``z``."""
        q = q.copy()
        q[PHI] = self.support.phi_flat
        self.forward(q, np.zeros_like(v), np.zeros_like(v))
        J = np.vstack([np.eye(len(q))[XF], self.heel_jacobian_z()])
        result = inelastic_impact(self.mass_matrix(), J, v)
        info = {
            "impulse": {"toe_x": float(result.impulse[0]), "heel_z": float(result.impulse[1])},
            "impulse_unit": "N s",
        }
        return Reset(q=q, v=result.v_plus, mode=self.support.flat_mode(), info=info)

    def _plant_mode(self, mode: Mode) -> Mode:
        """The mode with MuJoCo's impact as the heel strike's reset (cached per mode name and lock)."""
        key = (mode.name, mode.locked)
        if key not in self._modes:
            events = tuple(
                Event(e.name, e.function, e.direction, self.impact) if e.name == "heel_strike" else e
                for e in mode.events
            )
            self._modes[key] = replace(mode, events=events)
        return self._modes[key]

    def apply_pushes(self, q: np.ndarray, acting: tuple[Push, ...]) -> None:
        """Set ``xfrc_applied`` for the pushes acting: each force at its point on its link's body, at ``q``."""
        m, d = self.mj, self.data
        d.xfrc_applied[:] = 0.0
        if not acting:
            return
        d.qpos[self.qadr] = q
        mujoco.mj_kinematics(m, d)
        for p in acting:
            body = m.body(self.model.robot.links[p.link].name).id
            point = d.xpos[body] + d.xmat[body].reshape(3, 3) @ np.array([p.point[0], 0.0, p.point[1]])
            force = np.array([p.force[0], 0.0, p.force[1]])
            d.xfrc_applied[body, :3] += force
            d.xfrc_applied[body, 3:] += np.cross(point - d.xipos[body], force)

    def contact_force(self, state: PlantState, tau: np.ndarray, t: float) -> ContactForce | None:
        """The ground force of the mode's passive contact at the sample ``t`` [s] under ``tau`` [N m] (or None).

        MuJoCo's accelerations at the sample and its reaction ``lambda = M a - qfrc_smooth`` on the locked rows
        (``qfrc_smooth``: torques, pushes, minus bias); the CoM's vertical acceleration from the model's kinematics
        at MuJoCo's ``a`` (:mod:`uneven.supports.contact`).
        """
        from uneven.simulation.plants.pinocchio_plant import sample_motion

        mode = state.mode
        if mode.contact is None:
            return None
        q, v = state.q, state.v
        acting = tuple(p for p in self.pushes if p.active(t))
        self.apply_pushes(q, acting)
        a_locked, tilt = sample_motion(self.motion, mode, t)
        a = self.accelerations(q, v, np.concatenate([np.zeros(NB), tau]), mode.locked, a_locked)
        reaction = self.mass_matrix() @ a - self.data.qfrc_smooth[self.dadr]
        self.data.xfrc_applied[:] = 0.0
        push_z = float(sum(p.force[1] for p in acting))
        return planar_contact_force(self.model, mode.contact, q, v, a, reaction, push_z, tilt)

    def advance(
        self, state: PlantState, tau: np.ndarray, t0: float, duration: float
    ) -> tuple[PlantState, list[EventRecord]]:
        """Integrate one period with ``tau`` [N m] held (zero-order hold), pushes through ``xfrc_applied``."""
        generalized = np.concatenate([np.zeros(NB), tau])
        if self.motion is not None:
            return self._advance_moving(state, generalized, t0, duration)
        q, v, mode, t, events = state.q, state.v, self._plant_mode(state.mode), t0, []
        parts = segments(t0, duration, self.substeps, self.pushes) if self.pushes else [(duration, self.substeps, ())]
        for length, steps, acting in parts:

            def accel(q: np.ndarray, v: np.ndarray, mode: Mode, acting: tuple[Push, ...] = acting) -> np.ndarray:
                if self.pushes:
                    self.apply_pushes(q, acting)
                return self.accelerations(q, v, generalized, mode.locked)

            q, v, mode, new = integrate_period(accel, q, v, mode, t, length, steps, self.model.coordinate_names)
            events += new
            t += length
        self.data.xfrc_applied[:] = 0.0
        return PlantState(q, v, mode), events

    def _advance_moving(
        self, state: PlantState, generalized: np.ndarray, t0: float, duration: float
    ) -> tuple[PlantState, list[EventRecord]]:
        """One period on a moving support: MuJoCo's M and ``qfrc_smooth`` in the rheonomic free rows."""
        from uneven.simulation.plants.pinocchio_plant import jump_records

        motion = self.motion
        q, v, mode, t, events = state.q, state.v, state.mode, t0, []
        for seg in split_period(t0, duration, self.substeps, break_times(self.pushes) + motion.break_times()):
            acting = tuple(p for p in self.pushes if p.active(seg.mid))
            on = motion.on(seg)
            v, jumps = jump_records(on, q, v, mode, seg, self.inertia)
            events += jumps

            def accel(q: np.ndarray, v: np.ndarray, mode: Mode, t: float, acting: tuple = acting, on=on) -> np.ndarray:
                self.apply_pushes(q, acting)
                return self.accelerations(q, v, generalized, mode.locked, on.accelerations(mode, t))

            plant_mode = on.mode(self._plant_mode(motion.support_mode(mode)), self.inertia)
            q, v, mode, new = integrate_period(
                accel,
                q,
                v,
                plant_mode,
                t,
                seg.length,
                seg.steps,
                self.model.coordinate_names,
                timed=True,
                exact=on.exact,
            )
            events += new
            t += seg.length
        self.data.xfrc_applied[:] = 0.0
        return PlantState(q, v, mode), events


class ContactLog:
    """Per-``mj_step`` record of a real-contact run.

    Attributes:
        t: time after each step [s].
        support_contact: whether the sole touches its support (board, or step under the toe).
        heel_contact: whether the heel touches the lower ground (step scene only).
        slip: displacement of the contact point along the support since the start [m].
        com_z: CoM height (MuJoCo's subtree CoM of the robot) [m].
        board_angle: board angle [rad] (rocking board only).
        landing_time: first time the heel touched the lower ground [s], or None.
    """

    def __init__(self) -> None:
        self.t: list[float] = []
        self.support_contact: list[bool] = []
        self.heel_contact: list[bool] = []
        self.slip: list[float] = []
        self.com_z: list[float] = []
        self.board_angle: list[float] = []
        self.landing_time: float | None = None

    def arrays(self) -> dict[str, np.ndarray]:
        """The records as arrays."""
        keys = ("t", "support_contact", "heel_contact", "slip", "com_z", "board_angle")
        return {k: np.array(getattr(self, k)) for k in keys}


def step_fraction(push: Push, t: float, h: float) -> float:
    """The fraction [-] of the time step ``[t, t + h)`` [s] that ``push`` acts over (1.0 exactly when it covers it)."""
    if push.start <= t and t + h <= push.stop:
        return 1.0
    return max(0.0, min(push.stop, t + h) - max(push.start, t)) / h


def push_wrench(m: mujoco.MjModel, d: mujoco.MjData, body: int, point: tuple[float, float], force: np.ndarray) -> None:
    """Add to ``xfrc_applied`` the world ``force`` [N] (3) at ``point`` (along, normal in the body frame) [m].

    MuJoCo applies ``xfrc_applied`` at the body's centre of mass ``xipos``: the
    force there plus the moment ``(p - xipos) x f`` [N m]. Needs the kinematics
    (``xpos``, ``xmat``, ``xipos``) at the current configuration.
    """
    p = d.xpos[body] + d.xmat[body].reshape(3, 3) @ np.array([point[0], 0.0, point[1]])
    d.xfrc_applied[body, :3] += force
    d.xfrc_applied[body, 3:] += np.cross(p - d.xipos[body], force)


class MujocoContactPlant:
    """Real contact: MuJoCo steps the robot standing on a rocking board or a step edge.

    Args:
        model: the plant's (true) model; its robot is exported.
        support: the resolved ``[support]`` table (the scene: rotating surface -> rocking
            board, jointed toe -> step edge).
        contact: the resolved ``[contact]`` table (friction, softness, time step, geometry).
        pushes: forces on links over time intervals, applied through ``xfrc_applied``.
    """

    name = "mujoco-contact"

    def __init__(
        self,
        model: PlanarModel,
        support: Mapping[str, Any],
        contact: Mapping[str, Any],
        pushes: tuple[Push, ...] | None = None,
    ) -> None:
        self.pushes = pushes or ()
        self.model = model
        self.support_table = dict(support)
        self.support = _make_support(support)
        self.contact = dict(contact)
        self.timestep = float(contact["timestep"])
        self.xml = contact_mjcf(model.robot, support, contact, self.timestep)
        self.mj = compile_mjcf(self.xml, model.robot.source)
        self.data = mujoco.MjData(self.mj)
        m = self.mj
        self.qadr = np.array([m.joint(n).qposadr[0] for n in model.coordinate_names])
        self.dadr = np.array([m.joint(n).dofadr[0] for n in model.coordinate_names])
        self.z_adr = m.joint("z_f").qposadr[0]
        self.foot_body = m.body(model.robot.links[0].name).id
        self.board = support["type"] == "rotating-surface"
        names = (SOLE, HEEL, BOARD, STEP, GROUND)
        geom = {name: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name) for name in names}
        if self.board:
            self.board_adr = m.joint("board").qposadr[0]
            self.board_body = m.body("board").id
            self._support_pair = {geom[SOLE], geom[BOARD]}
            self._heel_pair: set[int] | None = None
        else:
            self._support_pair = {geom[SOLE], geom[STEP]}
            heel = geom[HEEL] if geom[HEEL] >= 0 else geom[SOLE]
            self._heel_pair = {heel, geom[GROUND]}
        self.log = ContactLog()
        self._push_bodies = [m.body(model.robot.links[p.link].name).id for p in self.pushes]
        self._last_q: np.ndarray | None = None
        self._mode: Mode | None = None
        self._slip0 = 0.0

    def _slip_coordinate(self) -> float:
        """Contact point along the support [m]: world x on the step, x in the board's frame on the board."""
        d = self.data
        p = d.xpos[self.foot_body]
        if self.board:
            R = d.xmat[self.board_body].reshape(3, 3)
            return float((R.T @ (p - d.xpos[self.board_body]))[0])
        return float(p[0])

    def reset(self, state: PlantState, tau: np.ndarray) -> None:
        """Put MuJoCo at ``uneven``'s state, the sole resting on its support.

        The board lies under the sole (board angle ``phi - 90 deg``). The foot's
        height ``z_f`` is the contact's static penetration: the root in
        ``[-MAX_PENETRATION, 0]`` of MuJoCo's vertical foot acceleration with
        ``tau`` [N m] applied (``brentq`` on ``qacc``), so the run does not start
        with a drop onto the support (the ideal pin holds from ``t = 0``).
        """
        m, d = self.mj, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[self.qadr] = state.q
        d.qvel[self.dadr] = state.v
        d.qfrc_applied[self.dadr[NB:]] = tau
        if self.board:
            d.qpos[self.board_adr] = state.q[PHI] - 0.5 * math.pi  # the sole lies flat on the board
            d.qvel[self.board_adr] = state.v[PHI]
        z_dof = m.joint("z_f").dofadr[0]

        def vertical_acceleration(z: float) -> float:
            d.qpos[self.z_adr] = z
            mujoco.mj_forward(m, d)
            return float(d.qacc[z_dof])

        if vertical_acceleration(-MAX_PENETRATION) > 0.0 > vertical_acceleration(0.0):
            brentq(vertical_acceleration, -MAX_PENETRATION, 0.0, xtol=1e-12)
        else:
            vertical_acceleration(0.0)
        self.log = ContactLog()
        self._slip0 = self._slip_coordinate()
        self._mode = state.mode
        self._record()

    def _pairs(self) -> list[set[int]]:
        d = self.data
        return [set(g) for g in d.contact.geom[: d.ncon].tolist()]

    def _record(self) -> None:
        d, log = self.data, self.log
        pairs = self._pairs()
        log.t.append(float(d.time))
        log.support_contact.append(self._support_pair in pairs)
        log.heel_contact.append(self._heel_pair in pairs if self._heel_pair is not None else False)
        log.slip.append(self._slip_coordinate() - self._slip0)
        log.com_z.append(float(d.subtree_com[self.foot_body][2]))
        log.board_angle.append(float(d.qpos[self.board_adr]) if self.board else math.nan)

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """``uneven``'s ``(q, v)`` of MuJoCo's current state."""
        return self.data.qpos[self.qadr].copy(), self.data.qvel[self.dadr].copy()

    def apply_pushes(self, t: float) -> None:
        """Set ``xfrc_applied`` for the step ``[t, t + timestep)`` [s] at MuJoCo's current configuration.

        Each push acting in the step adds its force times the fraction of the
        step it covers (:func:`step_fraction`), at its point on its link's body.
        """
        m, d, h = self.mj, self.data, self.timestep
        d.xfrc_applied[:] = 0.0
        acting = [(p, b, step_fraction(p, t, h)) for p, b in zip(self.pushes, self._push_bodies, strict=True)]
        acting = [(p, b, f) for p, b, f in acting if f > 0.0]
        if not acting:
            return
        mujoco.mj_kinematics(m, d)
        for p, body, fraction in acting:
            push_wrench(m, d, body, p.point, fraction * np.array([p.force[0], 0.0, p.force[1]]))

    def advance(
        self, state: PlantState, tau: np.ndarray, t0: float, duration: float
    ) -> tuple[PlantState, list[EventRecord]]:
        """``mj_step`` over one period with ``tau`` [N m] held on the joints, pushes through ``xfrc_applied``.

        The plant keeps MuJoCo's full state (foot height, board angle, contact
        forces' warm start) between periods; it re-initialises from ``state``
        when a run starts (``t0 = 0``) or ``state`` is not the one it returned.
        """
        if t0 == 0.0 or self._last_q is None or not np.array_equal(state.q, self._last_q):
            self.reset(state, tau)
        m, d = self.mj, self.data
        d.qfrc_applied[:] = 0.0
        d.qfrc_applied[self.dadr[NB:]] = tau
        n_steps = int(round(duration / self.timestep))
        events: list[EventRecord] = []
        bad = [mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQVEL, mujoco.mjtWarning.mjWARN_BADQPOS]
        for k in range(n_steps):
            q_before, v_before = self.state()
            if self.pushes:
                self.apply_pushes(t0 + k * self.timestep)
            mujoco.mj_step(m, d)
            if any(d.warning[w].number > 0 for w in bad) or not np.all(np.isfinite(d.qpos)):
                # MuJoCo has reset its data (autoreset): the time is ours, not d.time
                raise DivergenceError(
                    t0 + (k + 1) * self.timestep,
                    "state",
                    "mujoco",
                    "MuJoCo's state or accelerations became NaN, infinite or huge "
                    "(its 'simulation is unstable' warning" + (f": {WARNINGS[-1]})" if WARNINGS else ")"),
                )
            self._record()
            if self.log.heel_contact[-1] and self.log.landing_time is None:
                self.log.landing_time = float(d.time)
                flat = self.support.flat_mode()
                q_after, v_after = self.state()
                events.append(
                    EventRecord(
                        time=float(d.time),
                        name="heel_strike",
                        mode_before=self._mode.name,
                        mode_after=flat.name,
                        q_before=q_before,
                        v_before=v_before,
                        q_after=q_after,
                        v_after=v_after,
                        info={"detected_by": "contact", "timestep": self.timestep},
                    )
                )
                self._mode = flat  # the foot's angle is locked in the controller's model from now on
        d.xfrc_applied[:] = 0.0
        q, v = self.state()
        self._last_q = q
        return PlantState(q, v, self._mode), events
