r"""``support-motion``: the support moves on a prescribed trajectory (rheonomic constraints).

One table prescribes one coordinate (at most one table per coordinate):

- ``coordinate = "x"``: the horizontal displacement ``s_x(t)`` [m] of the
  contact (a pivot or toe on a moving floor): ``x_f(t) = x_f0 + s_x(t)`` in
  every mode where the support locks ``x_f`` (``x_f0`` its pinned value, 0);
- ``coordinate = "tilt"``: the tilt ``s_tilt(t)`` [deg in the file, rad in the
  code] of the floor about the contact, counter-clockwise positive, for a
  support with a foot lock (the jointed toe): ``phi(t) = phi_flat + s_tilt(t)``
  in the modes that lock ``phi`` (``flat``). In a mode where ``phi`` is free
  (``toe``) the deck turns about the toe contact, which does not move, so only
  the guards change: every guard is evaluated in the floor's frame,
  ``g(q - s(t), v - s'(t))`` with ``s`` the prescribed displacement of
  ``x_f`` and ``phi`` (the heel strike:
  ``q[phi] - (phi_flat + s_tilt(t))``, direction +1).

Shapes: ``sine`` ``s(t) = A [sin(2 pi f (t - start) + phase) - sin(phase)]``,
``ramp`` ``s(t) = rate (t - start)``, both 0 before ``start``; ``csv``: a file
(path relative to the scenario file; given with ``--set``, relative to the
current directory) with a header row ``t,value`` and at least two rows of
strictly increasing times [s] and values [m or deg], interpolated by
``scipy.interpolate.CubicSpline(t, value, bc_type="clamped")``, the first
value before the first time and the last after the last (``start`` is not
used: a csv's times are absolute; a non-zero ``start`` with a csv is refused).

Dynamics at ``(q, v, t)``, with P the prescribed coordinates of the mode, L
the locked ones that are not prescribed and F the free ones:
``a_P = s''(t)``, ``a_L = 0`` and

.. math::

    H_{FF}\, a_F = \tau_F - n_F(q, v) - H_{FP}\, a_P

(the plants: Pinocchio's CRBA and ``nonLinearEffects``; MuJoCo's ``mj_fullM``
and ``qfrc_smooth``). RK4 integrates the whole state; at the end of every
substep and after every reset the prescribed entries are overwritten with
``q_P = x_0 + s(t)``, ``v_P = s'(t)``.

Decisions the specification left open (the compiled engine follows them):

- *Break times* (:meth:`SupportMotion.break_times`): a sine's or ramp's
  ``start``; a csv's first and last times (where ``s''`` jumps; its velocity
  is continuous there). A control period is split at them
  (:func:`uneven.core.timeline.split_period`); a segment uses the piece of ``s``
  its midpoint lies in, at every time inside it, its ends included.
- *Impulsive start*: at a break time ``t_b > 0`` at the start of a segment,
  for every coordinate prescribed in the current mode whose exact velocity on
  the new piece ``s'(t_b+)`` differs from the state's ``v_P-``, the free
  velocities change by ``dv_F = -H_FF^{-1} H_FP (v_P+ - v_P-)`` (locked ones
  unchanged) and an event ``support_jump`` is logged (mode unchanged; info
  ``coordinate``, ``dv`` [m/s or rad/s] = ``v_P+ - v_P-``) when
  ``|v_P+ - v_P-| > 1e-12`` (:data:`JUMP_TOL`); a smaller difference (a
  csv's ends, a sine starting at a crest, up to rounding) only sets
  ``v_P = s'(t_b+)``, without an impulse or an event. A break at
  ``t = 0`` is no jump: the initial state already moves with the support
  (``q_P = x_0 + s(0)``, ``v_P = s'(0+)``). A coordinate not prescribed in the
  current mode (a tilt before the heel lands) makes no jump.
- *Heel strike on a moving deck*: the support's own reset gives the new mode
  and the values of its locks; then the coordinates the new mode locks take
  their exact velocities (``s'(t)`` if prescribed, else 0) and the free ones
  ``dv_F = -H_FF^{-1} H_FC (v_C+ - v_C-)`` (C: every locked coordinate). Its
  info reports ``p = H dv`` on the locked rows as ``toe_x = p[x_f]`` [N s]
  and ``heel_z = -p[phi] / heel_length`` [N s] (the heel's impulse normal to
  the deck: world z on a level deck, where this is exactly today's impact).
- *What the controller sees*: at a sample ``t_k``, ``s`` on the piece of the
  state (the left limit at a break, the right limit at ``t = 0``);
  ``q[x_f] - s_x``, ``v[x_f] - s_x'`` (the support's pinned value and 0
  exactly where ``x_f`` is locked), the CoM of the controller's model at that
  state (``com_x - s_x``, ``com_xdot - s_x'``), before any other disturbance
  stage. The foot angle is absolute.
- *Outputs*: ``support_x`` [m], ``support_dx`` [m/s] (x table),
  ``support_tilt`` [rad], ``support_dtilt`` [rad/s] (tilt table), on the same
  piece as the controller's.

A table that leaves the support at rest (amplitude or frequency 0, rate 0, a
csv of zeros) is not applied: the run is the undisturbed one bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from uneven.core.fields import NONNEG, REQUIRED, Field, FieldProblem
from uneven.core.timeline import Segment
from uneven.disturbances.base import DisturbanceType
from uneven.model.planar import PHI, XF
from uneven.model.robot import Robot
from uneven.supports.base import Event, Mode, Reset
from uneven.supports.impact import prescribed_impact

COORDINATES = {"x": XF, "tilt": PHI}
#: a velocity change at a break larger than this [m/s or rad/s] is an impulsive start (``support_jump``)
JUMP_TOL = 1e-12
SHAPES = ("sine", "ramp", "csv")
#: the keys each shape uses (besides coordinate, shape)
SHAPE_KEYS = {"sine": ("amplitude", "frequency", "phase_deg", "start"), "ramp": ("rate", "start"), "csv": ("file",)}

KEYS = {
    "coordinate": Field(
        "prescribed coordinate: 'x' (horizontal displacement of the contact [m]) or 'tilt' (tilt of the floor "
        "about the contact, counter-clockwise [deg]; a support with a foot lock)",
        "choice",
        default=REQUIRED,
        options=tuple(COORDINATES),
    ),
    "shape": Field("'sine', 'ramp' or 'csv' (a time series)", "choice", default=REQUIRED, options=SHAPES),
    "start": Field("time the motion starts (sine, ramp); at rest before [s]", default=0.0, **NONNEG),
    "amplitude": Field("sine amplitude [m for x, deg for tilt] (required with shape sine)", default=None),
    "frequency": Field("sine frequency [Hz] (required with shape sine)", default=None, **NONNEG),
    "phase_deg": Field("sine phase [deg]; s(t) = A [sin(2 pi f (t - start) + phase) - sin(phase)]", default=0.0),
    "rate": Field(
        "ramp rate [m/s for x, deg/s for tilt]; s(t) = rate (t - start) (required with shape ramp)", default=None
    ),
    "file": Field(
        "csv time series: header t,value; t [s] strictly increasing, value [m or deg]; "
        "path relative to the scenario file (required with shape csv)",
        "string",
        default=None,
    ),
}


@dataclass(frozen=True, eq=False)
class Profile:
    """The prescribed displacement ``s(t)`` of one coordinate, in SI units [m or rad].

    Attributes:
        coordinate: ``x`` or ``tilt``.
        index: its entry in ``q`` (``XF`` or ``PHI``).
        shape: ``sine``, ``ramp`` or ``csv``.
        breaks: the times [s] where ``s`` changes piece (sine, ramp: ``start``; csv: first and last time).
        amplitude: sine amplitude [m or rad].
        omega: sine angular frequency [rad/s].
        phase: sine phase [rad].
        rate: ramp rate [m/s or rad/s].
        spline: the csv's clamped cubic spline.
    """

    coordinate: str
    index: int
    shape: str
    breaks: tuple[float, ...]
    amplitude: float = 0.0
    omega: float = 0.0
    phase: float = 0.0
    rate: float = 0.0
    spline: Any = None  # scipy.interpolate.CubicSpline

    def piece(self, t: float) -> int:
        """The piece of ``s`` at time ``t`` [s] (the number of breaks at or before it)."""
        return sum(1 for b in self.breaks if b <= t)

    def at_rest(self, piece: int) -> bool:
        """Whether ``s`` is constant on ``piece`` (before a sine's or ramp's start; outside a csv's times)."""
        return piece != 1 if self.shape == "csv" else piece == 0

    def at(self, t: float, piece: int) -> tuple[float, float, float]:
        """``(s, s', s'')`` [m, m/s, m/s^2 or rad, ...] at ``t`` [s] on ``piece``."""
        if self.shape == "csv":
            sp = self.spline
            if piece == 1:
                return float(sp(t)), float(sp(t, 1)), float(sp(t, 2))
            end = sp.x[0] if piece == 0 else sp.x[-1]
            return float(sp(end)), 0.0, 0.0
        if piece == 0:
            return 0.0, 0.0, 0.0
        tau = t - self.breaks[0]
        if self.shape == "ramp":
            return self.rate * tau, self.rate, 0.0
        arg = self.omega * tau + self.phase
        a, w = self.amplitude, self.omega
        return a * (math.sin(arg) - math.sin(self.phase)), a * w * math.cos(arg), -a * w * w * math.sin(arg)


@dataclass(frozen=True, eq=False)
class SupportMotion:
    """The prescribed support motion of a run (one profile per coordinate).

    Attributes:
        profiles: the profiles, at most one per coordinate.
        origin: the support's pinned values ``{index: value}`` [m, rad] (``x_f0``; ``phi_flat`` for a foot lock).
        heel_length: the support's toe-to-heel distance [m] (impulse report), or None.
        tol: break-time tolerance [s] (``1e-9 x`` the RK4 step, as :func:`uneven.core.timeline.split_period`).
    """

    profiles: tuple[Profile, ...]
    origin: dict[int, float]
    heel_length: float | None
    tol: float
    #: (id of a support's mode, pieces, id of a plant's inertia) -> that mode on the moving floor;
    #: id of such a mode -> the support's
    _moving: dict[tuple[int, tuple[int, ...], int], tuple[Mode, Any]] = field(default_factory=dict, repr=False)
    _support_mode: dict[int, Mode] = field(default_factory=dict, repr=False)

    def support_mode(self, mode: Mode) -> Mode:
        """The support's own mode of ``mode`` (itself, unless it is one of :meth:`MotionOnSegment.mode`)."""
        return self._support_mode.get(id(mode), mode)

    def break_times(self) -> list[float]:
        """Every time [s] where a profile changes piece."""
        return [b for p in self.profiles for b in p.breaks]

    def sample_piece(self, p: Profile, t: float) -> int:
        """The piece the plant's state is on at a control sample ``t`` [s]: the left limit, the right one at 0."""
        return p.piece(t + self.tol) if t <= self.tol else p.piece(t - self.tol)

    def values(self, t: float) -> dict[int, tuple[float, float]]:
        """``{index: (s, s')}`` at a control sample ``t`` [s]."""
        return {p.index: p.at(t, self.sample_piece(p, t))[:2] for p in self.profiles}

    def prescribed(self, mode: Mode) -> tuple[Profile, ...]:
        """The profiles whose coordinate ``mode`` locks."""
        return tuple(p for p in self.profiles if p.index in mode.locked)

    def initial(self, q: np.ndarray, v: np.ndarray, mode: Mode) -> tuple[np.ndarray, np.ndarray]:
        """The initial state moving with the support: ``q_P += s(0)``, ``v_P = s'(0+)``."""
        q, v = q.copy(), v.copy()
        for p in self.prescribed(mode):
            s, ds, _ = p.at(0.0, self.sample_piece(p, 0.0))
            q[p.index] += s
            v[p.index] = ds
        return q, v

    def on(self, segment: Segment) -> MotionOnSegment:
        """The motion inside ``segment`` (every profile on the piece of its midpoint)."""
        return MotionOnSegment(self, tuple(p.piece(segment.mid) for p in self.profiles))

    def columns(self, t: np.ndarray) -> tuple[list[tuple[str, str, str]], np.ndarray]:
        """``timeseries.csv`` columns (name, unit, meaning) and their values at the row times ``t`` [s]."""
        cols, values = [], []
        for p in self.profiles:
            vals = np.array([p.at(float(tk), self.sample_piece(p, float(tk)))[:2] for tk in t]).reshape(len(t), 2)
            if p.coordinate == "x":
                cols += [
                    ("support_x", "m", "prescribed horizontal displacement of the support (support-motion)"),
                    ("support_dx", "m/s", "prescribed horizontal velocity of the support (support-motion)"),
                ]
            else:
                cols += [
                    ("support_tilt", "rad", "prescribed tilt of the floor, counter-clockwise (support-motion)"),
                    ("support_dtilt", "rad/s", "prescribed tilt rate of the floor (support-motion)"),
                ]
            values.append(vals)
        return cols, np.column_stack(values)


@dataclass(frozen=True, eq=False)
class MotionOnSegment:
    """A :class:`SupportMotion` inside one segment of a control period (each profile on a fixed piece).

    Attributes:
        motion: the motion.
        pieces: the piece of each profile.
    """

    motion: SupportMotion
    pieces: tuple[int, ...]

    def _each(self) -> zip:
        return zip(self.motion.profiles, self.pieces, strict=True)

    def accelerations(self, mode: Mode, t: float) -> dict[int, float]:
        """``{index: s''(t)}`` of the coordinates ``mode`` prescribes and that move on their piece.

        A coordinate at rest on its piece is an ordinary lock (at its exact value,
        velocity 0), so with none moving the plant takes its plain locked forward
        dynamics: a motion that has not started computes what the run without it does.
        """
        return {p.index: p.at(t, k)[2] for p, k in self._each() if p.index in mode.locked and not p.at_rest(k)}

    def still(self, mode: Mode, t: float) -> bool:
        """Whether every coordinate ``mode`` prescribes is at rest at displacement 0 at ``t`` [s] (no motion yet)."""
        return all(p.at_rest(k) and p.at(t, k)[0] == 0.0 for p, k in self._each() if p.index in mode.locked)

    def exact(self, q: np.ndarray, v: np.ndarray, mode: Mode, t: float) -> tuple[np.ndarray, np.ndarray]:
        """``(q, v)`` with the prescribed entries of ``mode`` at their exact values at ``t`` [s]."""
        todo = [(p, k) for p, k in self._each() if p.index in mode.locked]
        if not todo:
            return q, v
        q, v = q.copy(), v.copy()
        for p, k in todo:
            s, ds, _ = p.at(t, k)
            q[p.index] = self.motion.origin[p.index] + s
            v[p.index] = ds
        return q, v

    def relative(self, q: np.ndarray, v: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        """``(q - s(t), v - s'(t))``: the state in the floor's frame."""
        q, v = q.copy(), v.copy()
        for p, k in self._each():
            s, ds, _ = p.at(t, k)
            q[p.index] -= s
            v[p.index] -= ds
        return q, v

    def jump(
        self, q: np.ndarray, v: np.ndarray, mode: Mode, segment: Segment, inertia: Any
    ) -> tuple[np.ndarray, list[tuple[str, float]]]:
        """The velocity after the impulsive start of the motion at the start of ``segment`` (a break at t > 0).

        Args:
            q: configuration at the break.
            v: velocity just before it.
            mode: the current mode.
            segment: the segment starting at the break.
            inertia: ``inertia(q)``: the plant's joint-space inertia (nv x nv).

        Returns:
            the velocity after, and ``(coordinate, v_P+ - v_P-)`` of each coordinate that jumped.
        """
        if not segment.breaks or segment.start <= self.motion.tol:
            return v, []
        target, jumped = v.copy(), []
        for p, k in self._each():
            if p.index not in mode.locked or not any(abs(b - segment.start) <= self.motion.tol for b in p.breaks):
                continue
            ds = p.at(segment.start, k)[1]
            target[p.index] = ds
            if abs(ds - v[p.index]) > JUMP_TOL:
                jumped.append((p.coordinate, ds - float(v[p.index])))
        if not jumped:  # no jump (a csv's ends, a sine starting at a crest): the exact velocity, no impulse
            return target, []
        locked = sorted(mode.locked)
        result = prescribed_impact(inertia(q), v, locked, target[locked])
        return result.v_plus, jumped

    def mode(self, mode: Mode, inertia: Any) -> Mode:
        """``mode`` with its events on the moving floor: guards in the floor's frame, locks at the exact velocities.

        Args:
            mode: a mode of the support (or one this method returned).
            inertia: ``inertia(q)``: the plant's joint-space inertia (nv x nv); the same object for every call
                of one plant (it keys the cache).
        """
        mode = self.motion.support_mode(mode)
        if not mode.events:
            return mode
        key = (id(mode), self.pieces, id(inertia))
        if key not in self.motion._moving:
            moving = replace(mode, events=tuple(self._event(e, inertia) for e in mode.events))
            self.motion._moving[key] = (moving, inertia)  # (keeps the plant's inertia function alive: its id)
            self.motion._support_mode[id(moving)] = mode
        return self.motion._moving[key][0]

    def _event(self, event: Event, inertia: Any) -> Event:
        def guard(q: np.ndarray, v: np.ndarray, t: float) -> float:
            return event.value(*self.relative(q, v, t), t)

        def reset(q: np.ndarray, v: np.ndarray, t: float) -> Reset:
            base = event.reset(q, v, t) if event.timed else event.reset(q, v)
            new = base.mode
            if self.still(new, t):  # the support has not moved: the support's own impact, as without the motion
                return Reset(q=base.q, v=base.v, mode=self.mode(new, inertia), info=base.info)
            q1 = q.copy()
            q1[list(new.locked)] = base.q[list(new.locked)]
            target = np.zeros(len(v))
            q1, target = self.exact(q1, target, new, t)
            locked = sorted(new.locked)
            H = inertia(q1)
            result = prescribed_impact(H, v, locked, target[locked])
            info = dict(base.info)
            if "impulse" in info:
                p = dict(zip(locked, result.impulse, strict=True))
                impulse = {"toe_x": float(p.get(XF, 0.0))}
                if PHI in p and self.motion.heel_length:
                    impulse["heel_z"] = float(-p[PHI] / self.motion.heel_length)
                info["impulse"] = impulse
                info["on"] = "moving support (heel_z normal to the deck)"
            return Reset(q=q1, v=result.v_plus, mode=self.mode(new, inertia), info=info)

        return Event(event.name, guard, event.direction, reset, timed=True)


# --- the scenario table ------------------------------------------------------------
def _read_csv(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Times [s] and values of a support-motion csv (:func:`uneven.core.files.read_time_table`)."""
    from uneven.core.files import read_time_table

    return read_time_table(path)


def resolve(d: dict[str, Any], robot: Robot, period: float) -> dict[str, Any]:
    """Check that the shape has its keys and no other shape's; read and check a csv file."""
    shape = d["shape"]
    used = SHAPE_KEYS[shape]
    for key in ("amplitude", "frequency", "rate", "file"):
        if key in used and d[key] is None:
            raise FieldProblem(key, None, f"a value with shape {shape!r} (it uses: {', '.join(used)})")
        if key not in used and d[key] is not None:
            raise FieldProblem(key, d[key], f"not given with shape {shape!r} (it uses: {', '.join(used)})")
    for key in ("phase_deg", "start"):
        if key not in used and d[key] != 0.0:
            why = ": a csv's times are absolute" if shape == "csv" and key == "start" else ""
            raise FieldProblem(key, d[key], f"0 (not given) with shape {shape!r}{why} (it uses: {', '.join(used)})")
    if shape == "csv":
        _read_csv(Path(d["file"]))
    return d


def _identity(d: dict[str, Any]) -> bool:
    if d["shape"] == "sine":
        return d["amplitude"] == 0.0 or d["frequency"] == 0.0
    if d["shape"] == "ramp":
        return d["rate"] == 0.0
    return bool(np.all(_read_csv(Path(d["file"]))[1] == 0.0))


def profile(d: dict[str, Any]) -> Profile:
    """The profile of a resolved table, in SI units (tilt in rad)."""
    unit = math.pi / 180.0 if d["coordinate"] == "tilt" else 1.0
    index = COORDINATES[d["coordinate"]]
    if d["shape"] == "csv":
        t, value = _read_csv(Path(d["file"]))
        from scipy.interpolate import CubicSpline

        spline = CubicSpline(t, value * unit, bc_type="clamped")
        return Profile(d["coordinate"], index, "csv", (float(t[0]), float(t[-1])), spline=spline)
    if d["shape"] == "ramp":
        return Profile(d["coordinate"], index, "ramp", (d["start"],), rate=d["rate"] * unit)
    return Profile(
        d["coordinate"],
        index,
        "sine",
        (d["start"],),
        amplitude=d["amplitude"] * unit,
        omega=2.0 * math.pi * d["frequency"],
        phase=math.radians(d["phase_deg"]),
    )


def check_tables(tables: list[dict[str, Any]], support: Any, contact_model: str) -> tuple[str, Any, str] | None:
    """A problem between the support-motion tables and the scenario, as ``(key, value, expected)``, or None.

    Args:
        tables: the resolved ``[[disturbance]]`` tables.
        support: the support object (its ``lockable`` coordinates).
        contact_model: ``contact.model`` (``ideal`` or ``real``).
    """
    seen: dict[str, int] = {}
    for i, d in enumerate(tables):
        if d["type"] != TYPE.name:
            continue
        if contact_model == "real":
            return (
                f"disturbance[{i}].type",
                d["type"],
                "a disturbance the real-contact scene applies (support-motion: contact.model = 'ideal' only)",
            )
        c = d["coordinate"]
        if c in seen:
            return (
                f"disturbance[{i}].coordinate",
                c,
                f"a coordinate no other table prescribes (disturbance[{seen[c]}] prescribes {c!r}; "
                "one table per coordinate)",
            )
        seen[c] = i
        if COORDINATES[c] not in support.lockable:
            valid = ", ".join(repr(k) for k, j in COORDINATES.items() if j in support.lockable)
            return (
                f"disturbance[{i}].coordinate",
                c,
                f"a coordinate support {support.name!r} locks: {valid} ('tilt' needs a foot lock, e.g. jointed-toe)",
            )
    return None


def make(tables: list[dict[str, Any]], support: Any, step: float) -> SupportMotion | None:
    """The motion of the active support-motion tables, or None when the support stays at rest.

    Args:
        tables: the active resolved ``[[disturbance]]`` tables.
        support: the support object (pinned values, ``phi_flat``, ``heel_length``).
        step: the RK4 step ``control_period / substeps`` [s] (the break-time tolerance).
    """
    # x before tilt, whatever the order of the tables (the timeseries columns follow it)
    profiles = tuple(sorted((profile(d) for d in tables if d["type"] == TYPE.name), key=lambda p: p.index))
    if not profiles:
        return None
    origin = dict(support.pinned_coordinates())
    if hasattr(support, "phi_flat"):
        origin[PHI] = support.phi_flat
    return SupportMotion(profiles, origin, getattr(support, "heel_length", None), 1e-9 * step)


TYPE = DisturbanceType(
    name="support-motion",
    summary="the support moves on a prescribed trajectory: floor travel x or deck tilt (sine, ramp, csv)",
    keys=KEYS,
    identity=_identity,
    resolve=resolve,
    files=("file",),
)
