"""Which engine runs the closed loop, and the Python side of the compiled one.

Two engines run the same closed loop (:func:`uneven.simulation.simulate.simulate` with the
Pinocchio plant): ``python``, the readable reference, and ``compiled``, the
C++ extension ``uneven.simulation._engine`` (built by ``pip install .`` when a C++
compiler is present), which runs a whole run in one call with the GIL
released. The compiled engine has the same semantics: supports and their
events (the heel strike located by the same Brent method to the same
tolerance), controllers A and B natively with every option, any other
controller called from C++ once per control period with the same
:class:`~uneven.controllers.base.ControlInput`, zero-order hold, torque
saturation, joint ranges, pushes (``J^T f`` with the period split at their
start and stop as :func:`uneven.disturbances.push.segments` does), support
motion (the rheonomic locks of :mod:`uneven.disturbances.support_motion`:
sine and ramp evaluated in C++, a csv's spline from scipy's piecewise
polynomial; impulsive starts, the heel strike on a moving deck, and the
floor's frame for controllers A and B; any other controller takes it through
its :class:`~uneven.disturbances.measured.MeasuredController`) and the
same failures (reason, time, quantity,
where, detail). Its dynamics are a planar recursion checked against
Pinocchio's (``tests/test_compiled_kernel.py``).

The scenario key ``engine`` (and ``--engine``) selects one; by default
``compiled`` where it is built and can run the scenario, else ``python``
with a one-line notice on stderr saying why.
"""

from __future__ import annotations

import importlib.util
import math
import sys
from collections.abc import Callable
from typing import Any

import numpy as np

from uneven.controllers.base import ControlInput, Controller
from uneven.controllers.com_knee import ComKneeController
from uneven.controllers.inertial_coupling import InertialCouplingController
from uneven.core.errors import DivergenceError, SimulationError, SingularCouplingError
from uneven.core.timeline import MAX_EVENTS_PER_PERIOD, EventRecord
from uneven.disturbances.measured import MeasuredController
from uneven.model.planar import NB, PHI, XF, DynamicsTerms
from uneven.simulation.falls import check as check_fall
from uneven.simulation.falls import check_contact
from uneven.simulation.simulate import Trajectory
from uneven.supports.contact import ContactForce
from uneven.supports.jointed_toe import JointedToe
from uneven.supports.rotating_surface import RotatingSurface

ENGINES = ("compiled", "python")

UNAVAILABLE: str | None = None
if importlib.util.find_spec("uneven.simulation._engine") is None:  # no C++ compiler at install time, or a bare checkout
    _engine = None
    UNAVAILABLE = "the compiled engine is not built (no C++ compiler when uneven was installed)"
else:
    try:
        from uneven.simulation import _engine
    except ImportError as exc:  # built, but cannot be loaded here
        _engine = None
        UNAVAILABLE = f"the compiled engine cannot be loaded ({exc})"
    if _engine is not None and not hasattr(_engine, "CONTACT_FORCE"):  # an extension older than these sources
        _engine = None  # (it would ignore pushes, support motion or the contact criteria in its spec)
        UNAVAILABLE = "the compiled engine was built from older sources; reinstall uneven (pip install .) to rebuild it"

#: event names by the compiled engine's event index
EVENT_NAMES = ("heel_strike", "support_jump")
#: support-motion coordinates by their index in q (x_f, phi)
_COORDINATES = {XF: "x", PHI: "tilt"}
_SHAPES = {"sine": 0, "ramp": 1, "csv": 2}

_noticed: set[str] = set()


def notice(reason: str) -> None:
    """Say once per process, on stderr, why the Python engine runs."""
    if reason not in _noticed:
        _noticed.add(reason)
        print(f"uneven: running on the Python engine: {reason}", file=sys.stderr)


def unsupported(plant: str, support_type: str, n_joints: int) -> str | None:
    """Why the compiled engine cannot run a scenario, or ``None`` if it can."""
    if UNAVAILABLE is not None:
        return UNAVAILABLE
    if plant != "pinocchio":
        return f"plant {plant!r} runs its own loop (the compiled engine is the pinocchio plant)"
    if support_type not in ("rotating-surface", "jointed-toe"):
        return f"support {support_type!r} has no compiled version"
    if n_joints + NB > _engine.MAX_NV:
        return f"{n_joints} joints: the compiled engine takes at most {_engine.MAX_NV - NB}"
    return None


def resolve_engine(requested: str | None, plant: str, support_type: str, n_joints: int) -> tuple[str, str | None]:
    """The engine to use and, if the request cannot be met, why.

    Args:
        requested: ``compiled``, ``python`` or ``None`` (the default).
        plant: the scenario's ``plant``.
        support_type: the scenario's ``support.type``.
        n_joints: the robot's number of joints.

    Returns:
        ``(engine, reason)``: ``reason`` is set when ``compiled`` was asked for
        but cannot run (the caller reports it as an input error), or when the
        default falls back to ``python`` (the caller prints it as a notice).
    """
    if requested == "python":
        return "python", None
    why = unsupported(plant, support_type, n_joints)
    if why is None:
        return "compiled", None
    if requested == "compiled":
        return "compiled", why
    if plant == "pinocchio":
        notice(why)
    return "python", None


#: the parts of a :class:`uneven.scenarios.build.Setup` the compiled engine runs
KNOWN_SETUP = ("model", "support", "controller", "q0", "v0", "mode0", "limits", "falls", "pushes", "support_motion")


def setup_unsupported(setup: Any) -> str | None:
    """Why the compiled engine cannot run a built setup (a part it does not know), or ``None``."""
    import dataclasses

    if getattr(setup.model, "kind", "planar") != "planar":
        return f"the compiled engine runs planar models (this one is {setup.model.kind})"
    for f in dataclasses.fields(setup):
        if f.name not in KNOWN_SETUP and getattr(setup, f.name) is not None:
            return f"the compiled engine does not run Setup.{f.name}"
    if not isinstance(setup.support, JointedToe | RotatingSurface):
        return f"support {type(setup.support).__name__} has no compiled version"
    return None


#: controllers the compiled engine runs natively (any other is called back in Python once per period)
NATIVE_CONTROLLERS = (InertialCouplingController, ComKneeController)


def native(setup: Any) -> bool:
    """Whether the compiled engine runs a built setup without calling Python (the GIL released the whole run)."""
    if _engine is None or setup_unsupported(setup) is not None:
        return False
    c = setup.controller
    return type(c) in NATIVE_CONTROLLERS or (_floor_only(c, setup) and type(c.inner) in NATIVE_CONTROLLERS)


# --- running on the compiled engine ---------------------------------------------
class CompiledPlant:
    """What :class:`uneven.studies.run.RunResult` holds as the plant of a compiled run.

    Attributes:
        name: ``pinocchio``: the same ideal plant as the Python engine's.
        engine: ``compiled``.
        substeps: RK4 steps per control period.
    """

    name = "pinocchio"
    engine = "compiled"

    def __init__(self, substeps: int) -> None:
        self.substeps = substeps


def _spec(setup: Any, duration: float, period: float, substeps: int) -> dict[str, Any]:
    robot = setup.model.robot
    support = setup.support
    spec: dict[str, Any] = {
        "links": [
            [link.effective_mass, link.length, link.com, link.effective_inertia, link.com_normal]
            for link in robot.links
        ],
        "support_kind": 0,
        "phi_flat": 0.0,
        "heel_length": 0.0,
        "torque_limit": [math.inf if x is None else float(x) for x in setup.limits.torque],
        "lower": [-math.inf if x is None else float(x) for x in setup.limits.lower],
        "upper": [math.inf if x is None else float(x) for x in setup.limits.upper],
        "n_periods": int(round(duration / period)),
        "period": float(period),
        "substeps": int(substeps),
    }
    falls = getattr(setup, "falls", None)
    spec["falls"] = falls is not None
    if falls is not None:
        spec.update(
            phi_min=float(falls.phi_min),
            phi_max=float(falls.phi_max),
            com_height_fraction=float(falls.com_height_fraction),
            max_joint_speed=float(falls.max_joint_speed),
            max_torque=[float(x) for x in falls.max_torque],
            min_normal_force=float(falls.min_normal_force),
            mu=float(falls.mu),
            sole_cop=bool(falls.sole_cop),
        )
    pushes = getattr(setup, "pushes", None) or ()
    if pushes:  # forces on link points, J^T f; the period is split at their start and stop (push.segments)
        spec["pushes"] = [
            [float(p.link), float(p.point[0]), float(p.point[1]), float(p.force[0]), float(p.force[1]), p.start, p.stop]
            for p in pushes
        ]
    motion = getattr(setup, "support_motion", None)
    if motion is not None:  # rheonomic locks; the period is split at the profiles' breaks too
        spec["motions"] = [_motion_spec(p) for p in motion.profiles]
        spec["x_f0"] = float(motion.origin.get(XF, 0.0))
        spec["motion_tol"] = float(motion.tol)
        spec["floor_frame"] = False
    if isinstance(support, JointedToe):
        spec.update(support_kind=1, phi_flat=float(support.phi_flat), heel_length=float(support.heel_length))
    elif not isinstance(support, RotatingSurface):
        raise TypeError(f"the compiled engine has no support {type(support).__name__}")
    c = setup.controller
    if _floor_only(c, setup):  # the floor's frame alone: applied natively before A, B or the callback
        spec["floor_frame"] = True
        c = c.inner
    if type(c) is InertialCouplingController:
        g = c.gains
        spec["controller"] = 0
        spec["a"] = {
            "kpx": g.kpx,
            "kdx": g.kdx,
            "kpphi": g.kpphi,
            "kdphi": g.kdphi,
            "x_gd": g.x_gd,
            "phi_d": g.phi_d,
            "rank_tol": g.rank_tol,
            "kdtheta": [float(x) for x in g.kdtheta],
            "projected": g.damper == "projected",
        }
    elif type(c) is ComKneeController:
        g = c.gains
        spec["controller"] = 1
        spec["b"] = {
            "kpx": g.kpx,
            "kdx": g.kdx,
            "kpth2": g.kpth2,
            "kdth2": g.kdth2,
            "x_gd": g.x_gd,
            "th2_d": g.th2_d,
            "rank_tol": g.rank_tol,
            "kdtheta13": [float(x) for x in g.kdtheta13],
            "knee": int(g.knee),
            "paper_sign": g.sign == "paper",
            "has_landed": g.x_gd_landed is not None,
            "x_gd_landed": 0.0 if g.x_gd_landed is None else float(g.x_gd_landed),
        }
    else:
        spec["controller"] = 2  # any other controller: called back from C++ once per period
    return spec


def _floor_only(c: Any, setup: Any) -> bool:
    """Whether ``c`` only takes the sample to the moving floor's frame (no other measurement stage).

    The engine then applies that frame itself, before controller A or B natively or
    before the callback to any other controller (the inner one), so the controller
    gets the engine's own terms: a motion that has not started changes nothing.
    """
    return (
        isinstance(c, MeasuredController)
        and c.floor is not None
        and not c.stages
        and not c.logs_errors
        and c.model.robot == setup.model.robot
    )


def _motion_spec(p: Any) -> dict[str, Any]:
    """A support-motion profile (:class:`~uneven.disturbances.support_motion.Profile`) for the engine."""
    spec: dict[str, Any] = {
        "coordinate": int(p.index),
        "shape": _SHAPES[p.shape],
        "start": float(p.breaks[0]),
        "amplitude": float(p.amplitude),
        "omega": float(p.omega),
        "phase": float(p.phase),
        "rate": float(p.rate),
    }
    if p.shape == "csv":  # the clamped cubic spline as its piecewise polynomial, evaluated in C++
        sp = p.spline
        spec.update(
            x=[float(x) for x in sp.x],
            c=[float(x) for x in np.ascontiguousarray(sp.c).ravel()],
            first=float(sp(sp.x[0])),
            last=float(sp(sp.x[-1])),
        )
    return spec


def _event_info(kind: int, a: float, b: float, moving: bool) -> dict[str, Any]:
    """The ``info`` of an event as the Python plant records it."""
    if kind == 1:
        coordinate = _COORDINATES[int(a)]
        return {"coordinate": coordinate, "dv": b, "dv_unit": "m/s" if coordinate == "x" else "rad/s"}
    impulse = {"toe_x": a} if math.isnan(b) else {"toe_x": a, "heel_z": b}
    info: dict[str, Any] = {"impulse": impulse, "impulse_unit": "N s"}
    if moving:
        info["on"] = "moving support (heel_z normal to the deck)"
    return info


def _modes(setup: Any) -> list[Any]:
    modes = [setup.mode0]
    if isinstance(setup.support, JointedToe):
        modes.append(setup.support.flat_mode())
    return modes


def _failure(
    code: int,
    t: float,
    index: int,
    a: float,
    b: float,
    setup: Any,
    row_q: np.ndarray,
    row_v: np.ndarray,
    row_tau: np.ndarray,
    row_contact: ContactForce | None = None,
) -> SimulationError:
    """The exception the Python engine raises for the same failure (same class and message)."""
    names = setup.model.coordinate_names
    if code == 1:
        what = "position" if b == 0.0 else "velocity"
        return DivergenceError(t, what, names[index], f"{what} became {a}")
    if code == 2:
        return DivergenceError(t, "torque", names[NB + index], f"controller returned {a}")
    if code == 3:
        tol = setup.controller.gains.rank_tol
        return SingularCouplingError(
            t, "coupling inertia", "H_fl", f"smallest singular value {a:.3e} < rank_tol {tol:g} x largest {b:.3e}"
        )
    if code == 4:
        tol = setup.controller.gains.rank_tol
        return SingularCouplingError(
            t,
            "coupling inertia",
            "h_gl = H_fl[0, CoM joints]",
            f"|h_gl| = {a:.3e} < rank_tol {tol:g} x |h_fl1| = {b:.3e}",
        )
    if code == 5:
        try:
            setup.limits.check_angles(t, row_q[NB:], names[NB:])
        except SimulationError as exc:
            return exc
        raise AssertionError("the compiled engine reported a joint limit the Python check does not see")
    if code == 6:
        return SimulationError(
            t,
            "events",
            EVENT_NAMES[index],
            f"more than {MAX_EVENTS_PER_PERIOD} events in one control period (chattering)",
        )
    if code == 10:
        label = ("H", "c", "g", "CoM", "CoM velocity")[index]
        return DivergenceError(t, "dynamics terms", label, "became NaN or infinite")
    if code == 11:  # numpy's message for the Python plant's failed solve (np.linalg.solve's LinAlgError)
        return DivergenceError(t, "plant", "linear algebra", "Singular matrix")
    if code == 9:
        fell = check_fall(setup.falls, t, row_q[PHI], a, b, row_v[NB:], row_tau)
        if fell is None and index >= 4:
            fell = check_contact(setup.falls, t, row_contact)
        if fell is None:
            raise AssertionError("the compiled engine reported a fall the Python check does not see")
        return fell
    raise RuntimeError(f"the compiled engine stopped at t = {t} s with code {code} (event not located)")


def simulate_compiled(
    setup: Any,
    duration: float,
    period: float,
    substeps: int,
    progress: Callable[[int, int], None] | None = None,
    controller: Controller | None = None,
) -> Trajectory:
    """:func:`uneven.simulation.simulate.simulate` with the Pinocchio plant, on the compiled engine.

    Args:
        setup: the objects of the run (:class:`uneven.scenarios.build.Setup`).
        duration: simulated time [s]; a whole number of periods.
        period: control period [s].
        substeps: RK4 steps per control period.
        progress: called as ``progress(k, N)`` for every period (after the run:
            the run itself is one call).
        controller: run this controller instead of ``setup.controller``; one
            that is not A or B is called from the engine once per period.

    Raises:
        SimulationError: as the Python engine, with ``trajectory`` holding the rows so far.
    """
    if _engine is None:
        raise RuntimeError(UNAVAILABLE)
    if controller is not None:
        from dataclasses import replace

        setup = replace(setup, controller=controller)
    spec = _spec(setup, duration, period, substeps)
    model = setup.model
    nv, n = model.nv, model.n_joints
    rows = spec["n_periods"] + 1
    q, v = np.empty((rows, nv)), np.empty((rows, nv))
    tau, tau_cmd = np.empty((rows, n)), np.empty((rows, n))
    com_x, com_xdot = np.empty(rows), np.empty(rows)
    mode = np.empty(rows, dtype=np.int32)
    contact = np.empty((rows, 4))
    modes = _modes(setup)
    raised: list[BaseException] = []
    hook = None
    if spec["controller"] == 2:
        ctrl = setup.controller.inner if spec.get("floor_frame") else setup.controller  # the frame applied in C++

        def hook(k, t, qk, vk, m, H, nle, g, cx, cxd):  # noqa: ANN001, ANN202 - called from C++
            terms = DynamicsTerms(H=H, c=nle - g, g=g)
            try:
                out = ctrl.compute(ControlInput(t, qk, vk, modes[m], terms, cx, cxd))
            except SimulationError as exc:
                raised.append(exc)
                return None
            except np.linalg.LinAlgError as exc:  # as the Python engine's loop reports it
                raised.append(DivergenceError(t, "controller", "linear algebra", str(exc)))
                return None
            return np.ascontiguousarray(out.tau, dtype=float)

    q0 = np.ascontiguousarray(setup.q0, dtype=float)
    v0 = np.ascontiguousarray(setup.v0, dtype=float)
    k, (code, t_fail, index, a, b), events = _engine.run(
        spec, q0, v0, 0, q, v, tau, tau_cmd, com_x, com_xdot, mode, contact, hook
    )
    if progress is not None:
        for i in range(k):
            progress(i, spec["n_periods"])
    records = [
        EventRecord(
            time=e[0],
            name=EVENT_NAMES[e[1]],
            mode_before=modes[e[2]].name,
            mode_after=modes[e[3]].name,
            q_before=np.array(e[4]),
            v_before=np.array(e[5]),
            q_after=np.array(e[6]),
            v_after=np.array(e[7]),
            info=_event_info(e[1], e[8], e[9], e[10] != 0.0),
        )
        for e in events
    ]

    def trajectory(complete: bool, failure: dict | None = None) -> Trajectory:
        names = [modes[i].name for i in mode[:k]]
        return Trajectory(
            t=np.arange(k) * period,
            q=q[:k].copy(),
            v=v[:k].copy(),
            tau=tau[:k].copy(),
            tau_command=tau_cmd[:k].copy(),
            com_x=com_x[:k].copy(),
            com_xdot=com_xdot[:k].copy(),
            mode=names,
            foot_locked=np.array([PHI in modes[i].locked for i in mode[:k]], dtype=bool),
            events=records,
            coordinate_names=model.coordinate_names,
            period=period,
            complete=complete,
            failure=failure,
            contact=contact[:k].copy(),
        )

    if code == 0:
        return trajectory(True)
    if code == 7:
        exc = raised[0]
    else:
        # a joint-limit failure is seen on the row not kept (row k); a fall on the last row kept (k - 1)
        row = k - 1 if code == 9 else min(k, rows - 1)
        force = None
        if code == 9 and index >= 4:
            force = ContactForce(modes[mode[row]].contact.name, *contact[row])
        exc = _failure(code, t_fail, index, a, b, setup, q[row], v[row], tau[row], force)
    exc.trajectory = trajectory(False, exc.as_dict())
    raise exc
