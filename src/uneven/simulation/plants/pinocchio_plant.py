"""The default plant: Pinocchio forward dynamics, RK4 with event location.

Pushes are added as ``J^T f``; a moving support (``support-motion``) makes
the locked coordinates prescribed: the free rows are
``H_FF a_F = tau_F - n_F - H_FP a_P`` (CRBA, RNEA), the prescribed entries
are overwritten with their exact values after every substep, and the period
is split at the motion's break times, where an impulsive start changes the
free velocities (:mod:`uneven.disturbances.support_motion`).
"""

from __future__ import annotations

import numpy as np

from uneven.core.timeline import EventRecord, Segment, split_period
from uneven.disturbances.push import Push, break_times, segments
from uneven.model.planar import NB, PHI, PlanarModel
from uneven.simulation.integrate import integrate_period
from uneven.simulation.plants.base import PlantState
from uneven.supports.base import Mode
from uneven.supports.contact import ContactForce, generalized_reaction, planar_contact_force


class PinocchioPlant:
    """Ideal supports (locked coordinates), Pinocchio dynamics.

    Args:
        model: the robot's model.
        substeps: RK4 steps per control period.
        pushes: external forces on the links, or None.
        support_motion: the support's prescribed motion
            (:class:`~uneven.disturbances.support_motion.SupportMotion`), or None.
    """

    name = "pinocchio"

    def __init__(
        self,
        model: PlanarModel,
        substeps: int,
        pushes: tuple[Push, ...] | None = None,
        support_motion: object = None,
    ) -> None:
        self.model = model
        self.substeps = substeps
        self.pushes = pushes or ()
        self.motion = support_motion
        self.inertia = model.mass_matrix

    def advance(
        self, state: PlantState, tau: np.ndarray, t0: float, duration: float
    ) -> tuple[PlantState, list[EventRecord]]:
        """Integrate one period with ``tau`` [N m] held (zero-order hold), pushes as ``J^T f``."""
        generalized = np.concatenate([np.zeros(NB), tau])
        if self.motion is not None:
            return self._advance_moving(state, generalized, t0, duration)
        if not self.pushes:

            def accel(q: np.ndarray, v: np.ndarray, mode: Mode) -> np.ndarray:
                return self.model.forward_dynamics(q, v, generalized, mode.locked)

            q, v, mode, events = integrate_period(
                accel, state.q, state.v, state.mode, t0, duration, self.substeps, self.model.coordinate_names
            )
            return PlantState(q, v, mode), events
        q, v, mode, t, events = state.q, state.v, state.mode, t0, []
        for length, steps, acting in segments(t0, duration, self.substeps, self.pushes):

            def pushed(q: np.ndarray, v: np.ndarray, mode: Mode, acting: tuple[Push, ...] = acting) -> np.ndarray:
                return self.model.forward_dynamics(q, v, self._force(q, generalized, acting), mode.locked)

            q, v, mode, new = integrate_period(pushed, q, v, mode, t, length, steps, self.model.coordinate_names)
            events += new
            t += length
        return PlantState(q, v, mode), events

    def contact_force(self, state: PlantState, tau: np.ndarray, t: float) -> ContactForce | None:
        """The ground force of the mode's passive contact at the sample ``t`` [s] under ``tau`` [N m] (or None).

        The accelerations are the plant's own at the sample (pushes acting at ``t``, a moving support on the
        sample's piece), the reaction ``lambda = H a + c + g - tau - J^T f`` (:mod:`uneven.supports.contact`).
        """
        mode = state.mode
        if mode.contact is None:
            return None
        q, v = state.q, state.v
        acting = tuple(p for p in self.pushes if p.active(t))
        f = self._force(q, np.concatenate([np.zeros(NB), tau]), acting)
        a_locked, tilt = sample_motion(self.motion, mode, t)
        if a_locked:
            a = self.model.prescribed_dynamics(q, v, f, mode.locked, a_locked)
        else:
            a = self.model.forward_dynamics(q, v, f, mode.locked)
        reaction = generalized_reaction(self.model.mass_matrix(q), self.model.nonlinear_effects(q, v), a, f)
        push_z = float(sum(p.force[1] for p in acting))
        return planar_contact_force(self.model, mode.contact, q, v, a, reaction, push_z, tilt)

    def _force(self, q: np.ndarray, generalized: np.ndarray, acting: tuple[Push, ...]) -> np.ndarray:
        f = generalized.copy()
        for p in acting:
            f += self.model.link_point_jacobian(q, p.link, np.array(p.point)).T @ np.array(p.force)
        return f

    def _advance_moving(
        self, state: PlantState, generalized: np.ndarray, t0: float, duration: float
    ) -> tuple[PlantState, list[EventRecord]]:
        """One period on a moving support (rheonomic locks), split at the pushes' and the motion's breaks."""
        motion = self.motion
        q, v, mode, t, events = state.q, state.v, state.mode, t0, []
        breaks = break_times(self.pushes) + motion.break_times()
        for seg in split_period(t0, duration, self.substeps, breaks):
            acting = tuple(p for p in self.pushes if p.active(seg.mid))
            on = motion.on(seg)
            v, jumps = jump_records(on, q, v, mode, seg, self.inertia)
            events += jumps

            def accel(q: np.ndarray, v: np.ndarray, mode: Mode, t: float, acting: tuple = acting, on=on) -> np.ndarray:
                f = self._force(q, generalized, acting)
                a_locked = on.accelerations(mode, t)
                if not a_locked:
                    return self.model.forward_dynamics(q, v, f, mode.locked)
                return self.model.prescribed_dynamics(q, v, f, mode.locked, a_locked)

            q, v, mode, new = integrate_period(
                accel,
                q,
                v,
                on.mode(mode, self.inertia),
                t,
                seg.length,
                seg.steps,
                self.model.coordinate_names,
                timed=True,
                exact=on.exact,
            )
            events += new
            t += seg.length
        return PlantState(q, v, mode), events


def sample_motion(motion: object, mode: Mode, t: float) -> tuple[dict[int, float], float]:
    """A moving support at a control sample ``t`` [s], on the piece of the sample's state (the left limit).

    Returns:
        the prescribed accelerations of the coordinates ``mode`` locks and that move ``{index: s''}``
        [m/s^2, rad/s^2], and the floor's tilt [rad] (0 without a tilt profile).
    """
    if motion is None:
        return {}, 0.0
    from uneven.disturbances.support_motion import MotionOnSegment

    pieces = tuple(motion.sample_piece(p, t) for p in motion.profiles)
    on = MotionOnSegment(motion, pieces)
    tilt = 0.0
    for p, k in zip(motion.profiles, pieces, strict=True):
        if p.index == PHI:
            tilt = float(p.at(t, k)[0])
    return on.accelerations(mode, t), tilt


def jump_records(
    on: object, q: np.ndarray, v: np.ndarray, mode: Mode, seg: Segment, inertia: object
) -> tuple[np.ndarray, list[EventRecord]]:
    """The velocity after an impulsive start of the support at the start of ``seg``, and its ``support_jump`` events.

    Args:
        on: the motion on the segment (:class:`~uneven.disturbances.support_motion.MotionOnSegment`).
        q: configuration at the segment's start.
        v: velocity just before it.
        mode: the current mode.
        seg: the segment.
        inertia: the plant's ``inertia(q)``.
    """
    v_after, jumped = on.jump(q, v, mode, seg, inertia)
    records = [
        EventRecord(
            time=seg.start,
            name="support_jump",
            mode_before=mode.name,
            mode_after=mode.name,
            q_before=q,
            v_before=v,
            q_after=q,
            v_after=v_after,
            info={"coordinate": c, "dv": dv, "dv_unit": "m/s" if c == "x" else "rad/s"},
        )
        for c, dv in jumped
    ]
    return v_after, records
