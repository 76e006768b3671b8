"""Scenarios: a TOML file that says robot, support, controller, initial state and timing.

Keys in SI units are bare; angle keys for people carry ``_deg`` (or ``_deg_s``
for angular velocities). Every key, its unit and its default is listed in
:data:`SCHEMA` (``uneven keys`` prints it). ``--set KEY=VALUE`` overrides any
key with the same validation as the file; the value is read as TOML
(``--set initial.theta_deg=[0,0,170]``), a bare word as a string.
"""

from __future__ import annotations

import copy
import math
import os
import re
import tomllib
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from uneven import config as cfg
from uneven.controllers.base import Controller, ControllerContext
from uneven.controllers.registry import CONTROLLER_TYPES, DEFAULT_TYPE
from uneven.disturbances import support_motion
from uneven.disturbances.measured import active, controller_robot, pushes, wrap
from uneven.disturbances.push import Push
from uneven.disturbances.registry import DISTURBANCE_TYPES
from uneven.dynamics import NB, PHI, XF, PlanarModel
from uneven.engine import ENGINES, resolve_engine
from uneven.errors import ArgumentError, FileSyntaxError, InputError, UnknownNameError
from uneven.falls import FallCriteria, default_max_torque
from uneven.fields import N_JOINTS, N_JOINTS_MINUS_1, NONNEG, POSITIVE, REQUIRED, Field, FieldProblem  # noqa: F401
from uneven.metrics import RECOVERY_DEFAULTS
from uneven.robot import Robot, builtin_robots, load_robot
from uneven.simulate import JointLimits
from uneven.supports import JointedToe, RotatingSurface
from uneven.supports.base import Mode, Support

#: defaults of the size guards max_samples and max_steps [-]
MAX_SAMPLES = 250_000
MAX_STEPS = 10_000_000

PLANTS = ["pinocchio", "mujoco"]

TOP = {
    "name": Field("scenario name", "text"),
    "description": Field("one line on what the scenario shows", "string", default=""),
    "robot": Field(
        "built-in robot name, path to a robot TOML file, or a URDF table "
        "{ urdf = PATH or 'example-robot-data:NAME', contact = FRAME, joints = [J1, ...], lock = { J = rad }, "
        "name = NAME } (paths relative to the scenario file)",
        "robot",
    ),
    "duration": Field("simulated time [s]; a whole number of control periods", **POSITIVE),
    "control_period": Field("control period; the torque is held over it [s]", default=0.002, **POSITIVE),
    "substeps": Field(
        "RK4 steps per control period [-] (10: states within 3e-10 of 64 steps on the built-in scenarios)",
        "integer",
        default=10,
        low=1,
    ),
    "plant": Field("engine that integrates the robot", "choice", default="pinocchio", options=tuple(PLANTS)),
    "engine": Field(
        "closed loop of the pinocchio plant: compiled (C++) or python (reference) "
        "(default: compiled where it is built and can run the scenario)",
        "choice",
        default=None,
        options=ENGINES,
    ),
    "max_samples": Field(
        "size guard: most control samples a run may have, duration / control_period + 1 [-] "
        "(each takes about 1 kB of memory and 0.3 kB of timeseries.csv)",
        "integer",
        default=MAX_SAMPLES,
        low=1,
    ),
    "max_steps": Field(
        "size guard: most integration steps a run may take, periods x substeps "
        "(x control_period / contact.timestep on MuJoCo's real contact) [-] (about 1e5 per second of wall time)",
        "integer",
        default=MAX_STEPS,
        low=1,
    ),
}
ROBOT_OPTIONS = {
    "foot_massless": Field("neglect the foot's mass and inertia (default: the robot file's)", "bool", default=None),
    "torque_limits": Field(
        "per-joint torque limit [N m]; inf = unlimited (default: the robot file's)",
        "joints",
        default=None,
        allow_inf=True,
        **POSITIVE,
    ),
    "angle_lower_deg": Field(
        "per-joint lower angle limit [deg]; -inf = none (default: the robot file's)",
        "joints",
        default=None,
        allow_inf=True,
    ),
    "angle_upper_deg": Field(
        "per-joint upper angle limit [deg]; inf = none (default: the robot file's)",
        "joints",
        default=None,
        allow_inf=True,
    ),
}
SUPPORTS: dict[str, dict[str, Field]] = {
    "rotating-surface": {},
    "jointed-toe": {
        "phi_flat_deg": Field("foot angle with the heel down [deg]", default=120.0),
        "heel_length": Field("toe-to-heel distance along the sole [m]", default=0.1, **POSITIVE),
    },
}
CONTROLLERS: dict[str, dict[str, Field]] = {name: t.keys for name, t in CONTROLLER_TYPES.items()}
#: [[disturbance]] tables (any number), by type
DISTURBANCES: dict[str, dict[str, Field]] = {name: t.keys for name, t in DISTURBANCE_TYPES.items()}
INITIAL = {
    "phi_deg": Field("initial foot angle phi [deg]"),
    "theta_deg": Field("initial joint angles (guesses for the solved ones) [deg]", "joints"),
    "dphi_deg_s": Field("initial foot angular velocity [deg/s]", default=0.0),
    "dtheta_deg_s": Field("initial joint velocities [deg/s] (default: zeros)", "joints", default=None),
}
SOLVE_KEYS = {"free", "com_x", "link_angles_deg"}
#: [contact]: MuJoCo's real-contact scene (plant = "mujoco", model = "real"); ignored by the ideal supports
CONTACT = {
    "model": Field(
        "support on the mujoco plant: ideal joints/locks, or real contact",
        "choice",
        default="ideal",
        options=("ideal", "real"),
    ),
    "friction": Field("Coulomb friction coefficient of every contact pair [-]", default=0.8, **POSITIVE),
    "solref_timeconst": Field(
        "contact softness: MuJoCo solref time constant [s]; >= 2 timestep", default=0.005, **POSITIVE
    ),
    "solref_dampratio": Field("contact damping: MuJoCo solref damping ratio [-]", default=1.0, **POSITIVE),
    "timestep": Field("mj_step time step [s]; a whole fraction of control_period", default=0.0002, **POSITIVE),
    "integrator": Field(
        "MuJoCo integrator of the real-contact scene",
        "choice",
        default="implicitfast",
        options=("implicitfast", "Euler", "RK4"),
    ),
    "sole_thickness": Field("rigid sole thickness [m]", default=0.005, **POSITIVE),
    "sole_length": Field("rocking board: sole length, centred on the contact [m]", default=0.1, **POSITIVE),
    "board_length": Field("rocking board: board length, hinged at its top-face centre [m]", default=0.4, **POSITIVE),
    "board_thickness": Field("rocking board: board thickness [m]", default=0.02, **POSITIVE),
    "board_mass": Field("rocking board: board mass [kg]", default=0.2, **POSITIVE),
    "step_height": Field(
        "step edge: ground under the heel below the step top, = heel block height [m]", default=0.02, **NONNEG
    ),
    "toe_to_edge": Field("step edge: step top behind the toe, toe to the step's edge [m]", default=0.01, **NONNEG),
    "heel_block_length": Field("step edge: length of the heel block along the sole [m]", default=0.02, **POSITIVE),
}

#: [failure]: physical failure criteria checked at every control sample (uneven.falls)
FAILURE = {
    "enabled": Field("check the failure criteria below at every control sample", "bool", default=True),
    "phi_min_deg": Field(
        "fell when the foot angle phi < this [deg] (0: the ankle at the contact's level); -inf: never",
        default=0.0,
        allow_inf=True,
    ),
    "phi_max_deg": Field("fell when the foot angle phi > this [deg]; inf: never", default=180.0, allow_inf=True),
    "com_height_fraction": Field(
        "fell when the CoM height above the contact < this x its initial height [-] (0: only below the contact)",
        default=0.5,
        low=0.0,
        high=1.0,
    ),
    "max_joint_speed": Field(
        "fell when some |joint velocity| > this [rad/s]; inf: never", default=50.0, allow_inf=True, **POSITIVE
    ),
    "max_torque": Field(
        "fell when |torque| > this on a joint with no torque limit [N m]; inf: never "
        "(default: 10 M g L, M the robot's mass, L its links' lengths summed, g = 9.81 m/s^2)",
        default=None,
        allow_inf=True,
        **POSITIVE,
    ),
}
#: [recovery]: what "recovered" requires of a completed run (uneven.metrics)
RECOVERY = {
    "x_g_tolerance": Field(
        "final |x_g - x_gd| at most this [m]", default=RECOVERY_DEFAULTS["x_g_tolerance"], allow_inf=True, **NONNEG
    ),
    "phi_tolerance_deg": Field(
        "final |phi - phi_d| at most this, if the controller has a foot-angle target [deg]",
        default=RECOVERY_DEFAULTS["phi_tolerance_deg"],
        allow_inf=True,
        **NONNEG,
    ),
    "joint_speed": Field(
        "final max |joint velocity| at most this [rad/s]",
        default=RECOVERY_DEFAULTS["joint_speed"],
        allow_inf=True,
        **NONNEG,
    ),
    "torque_change": Field(
        "max over joints of (max - min applied torque over the last window) at most this [N m]",
        default=RECOVERY_DEFAULTS["torque_change"],
        allow_inf=True,
        **NONNEG,
    ),
    "window": Field(
        "the end of the run over which torque_change (and steady torques) are taken [s]",
        default=RECOVERY_DEFAULTS["window"],
        **POSITIVE,
    ),
}

#: every section: (dotted prefix, fields); the per-type sections are listed by type
SCHEMA: dict[str, dict[str, Field]] = {
    "": TOP,
    "robot_options": ROBOT_OPTIONS,
    **{f"support (type = {k!r})": v for k, v in SUPPORTS.items()},
    **{f"controller (type = {k!r})": v for k, v in CONTROLLERS.items()},
    **{f"disturbance (type = {k!r})": v for k, v in DISTURBANCES.items()},
    "initial": INITIAL,
    "contact": CONTACT,
    "failure": FAILURE,
    "recovery": RECOVERY,
}


def _parse_fields(
    source: cfg.Source, table: Any, prefix: str, fields: dict[str, Field], n: int, extra: set[str] = frozenset()
) -> dict[str, Any]:
    required = {k for k, f in fields.items() if f.default is REQUIRED}
    cfg.check_keys(source, table, prefix, set(fields) | set(extra), required)
    out: dict[str, Any] = {}
    for key, f in fields.items():
        if key in table:
            out[key] = f.parse(source, cfg.join(prefix, key), table[key], n)
        else:
            out[key] = None if f.default is REQUIRED else f.default
    return out


@dataclass(frozen=True)
class Scenario:
    """A validated scenario.

    Attributes:
        resolved: every key with its value (defaults filled in), as written to ``run.json``.
        robot: the robot with the scenario's robot options applied.
        source: the file the scenario came from.
    """

    resolved: dict[str, Any]
    robot: Robot
    source: str
    overrides: tuple[str, ...] = ()
    #: the file's table before any override (None if the scenario was not loaded from a file)
    data: dict[str, Any] | None = field(default=None, repr=False, compare=False)

    @property
    def label(self) -> str:
        """The file, and the ``--set`` options applied to it, for messages."""
        extra = "".join(f" --set {o}" for o in self.overrides)
        return f"{self.source}{extra}"

    @property
    def name(self) -> str:
        """Scenario name."""
        return self.resolved["name"]

    @property
    def duration(self) -> float:
        """Simulated time [s]."""
        return self.resolved["duration"]

    @property
    def control_period(self) -> float:
        """Control period [s]."""
        return self.resolved["control_period"]


def parse_scenario(data: Any, source: cfg.Source) -> Scenario:
    """Validate a scenario table (already carrying any ``--set`` overrides)."""
    sections = {"robot_options", "support", "controller", "initial", "contact", "failure", "recovery", "disturbance"}
    cfg.check_keys(
        source,
        data,
        "",
        set(TOP) | sections,
        {k for k, f in TOP.items() if f.default is REQUIRED} | {"support", "initial"},
    )
    top = _parse_fields(source, {k: v for k, v in data.items() if k in TOP}, "", TOP, 0)
    if isinstance(top["robot"], dict):
        from uneven.urdf import robot_from_table

        robot = robot_from_table(top["robot"], cfg.where(source, "robot"), _scenario_dir(source))
    else:
        robot = _load_named_robot(source, top["robot"])
    n = robot.n_joints
    ratio = top["duration"] / top["control_period"]  # may overflow to inf: checked against max_samples first
    if not ratio + 1 <= top["max_samples"]:
        key = _blame(source, "duration", "control_period")
        count = f"{round(ratio) + 1}" if ratio < 1e15 else f"{ratio + 1:.3g}"
        raise cfg.fail(
            source,
            key,
            top[key],
            f"at most max_samples = {top['max_samples']} control samples per run (this is "
            f"duration / control_period + 1 = {count}); raise the bound with --set max_samples=N",
        )
    if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio):
        if _blame(source, "duration", "control_period") == "control_period":
            expected = f"a whole fraction of duration ({top['duration']:g} s)"
            raise cfg.fail(source, "control_period", top["control_period"], expected)
        raise cfg.fail(
            source, "duration", top["duration"], f"a whole multiple of control_period ({top['control_period']:g} s)"
        )
    periods = round(ratio)

    opts = _parse_fields(source, data.get("robot_options", {}), "robot_options", ROBOT_OPTIONS, n)
    robot, opts = _apply_robot_options(source, robot, opts)

    support = _parse_typed(source, data["support"], "support", SUPPORTS, n)
    initial = _parse_fields(source, data["initial"], "initial", INITIAL, n, extra={"solve"})
    if initial["dtheta_deg_s"] is None:
        initial["dtheta_deg_s"] = [0.0] * n
    if "solve" in data["initial"]:
        initial["solve"] = _parse_solve(source, data["initial"]["solve"], robot)

    disturbance = _parse_disturbances(source, data.get("disturbance", []), robot, top["control_period"])
    ctrl_robot = controller_robot(disturbance, robot)
    controller = _parse_controller(
        source, data.get("controller", {}), ctrl_robot, support, initial, top, tuple(disturbance)
    )

    contact = _parse_contact(source, data.get("contact", {}), top, n)
    for i, d in enumerate(disturbance):
        if d["type"] == "push" and contact["model"] == "real":
            expected = "a disturbance the real-contact scene applies (push: the ideal supports only, for now)"
            raise cfg.fail(source, f"disturbance[{i}].type", "push", expected)
    if (problem := support_motion.check_tables(disturbance, make_support(support), contact["model"])) is not None:
        raise cfg.fail(source, *problem)
    top["engine"], why = resolve_engine(top["engine"], top["plant"], support["type"], n)
    if why is not None:
        raise cfg.fail(source, "engine", "compiled", f"'python' here: {why}")
    _check_steps(source, top, contact, periods)
    failure = _parse_failure(source, data.get("failure", {}), robot)
    recovery = _parse_fields(source, data.get("recovery", {}), "recovery", RECOVERY, n)
    resolved = {
        **top,
        "robot_options": opts,
        "support": support,
        "controller": controller,
        "initial": initial,
        "contact": contact,
        "failure": failure,
        "recovery": recovery,
        "disturbance": disturbance,
    }
    label = source if isinstance(source, str) else source("")
    return Scenario(resolved=resolved, robot=robot, source=label)


def _parse_contact(source: cfg.Source, table: Any, top: dict[str, Any], n: int) -> dict[str, Any]:
    contact = _parse_fields(source, table, "contact", CONTACT, n)
    if contact["model"] == "real" and top["plant"] != "mujoco":
        expected = f"'ideal' with plant {top['plant']!r} (real contact needs plant = 'mujoco')"
        raise cfg.fail(source, "contact.model", "real", expected)
    if contact["model"] != "real":
        return contact  # the timestep and solref keys are used by MuJoCo's real contact only
    steps = top["control_period"] / contact["timestep"]  # may overflow to inf
    if not steps <= top["max_steps"]:
        key = _blame(source, "contact.timestep", "control_period")
        raise cfg.fail(
            source,
            key,
            top[key] if key in top else contact["timestep"],
            f"at most max_steps = {top['max_steps']} integration steps per run (this is control_period / "
            f"contact.timestep = {steps:.3g} per control period); raise the bound with --set max_steps=N",
        )
    if abs(steps - round(steps)) > 1e-9 * steps:
        if _blame(source, "contact.timestep", "control_period") == "control_period":
            expected = f"a whole multiple of contact.timestep ({contact['timestep']:g} s, MuJoCo's real contact)"
            raise cfg.fail(source, "control_period", top["control_period"], expected)
        raise cfg.fail(
            source,
            "contact.timestep",
            contact["timestep"],
            f"a whole fraction of control_period ({top['control_period']:g} s)",
        )
    if contact["solref_timeconst"] < 2.0 * contact["timestep"]:
        if _blame(source, "contact.solref_timeconst", "contact.timestep") == "contact.timestep":
            half = contact["solref_timeconst"] / 2
            expected = f"<= contact.solref_timeconst / 2 ({half:g} s), or MuJoCo's contact is unstable"
            raise cfg.fail(source, "contact.timestep", contact["timestep"], expected)
        raise cfg.fail(
            source,
            "contact.solref_timeconst",
            contact["solref_timeconst"],
            f">= 2 x contact.timestep ({2.0 * contact['timestep']:g} s), or MuJoCo's contact is unstable",
        )
    return contact


def _scenario_dir(source: cfg.Source) -> Path | None:
    label = cfg.where(source, "robot")
    return Path(label).parent if Path(label).is_file() else None


def _load_named_robot(source: cfg.Source, ref: str) -> Robot:
    """A built-in robot or a robot TOML file (relative to the scenario file)."""
    path = _robot_path(ref, source)
    if ref.endswith(".urdf") or ref.startswith("example-robot-data:"):
        expected = (
            "a robot TOML file or built-in robot; a URDF needs its chain: "
            "robot = { urdf = ..., contact = FRAME, joints = [J1, ...] }"
        )
        raise cfg.fail(source, "robot", ref, expected)
    try:
        return load_robot(path)
    except UnknownNameError as exc:
        raise cfg.fail(source, "robot", ref, f"a built-in robot ({', '.join(exc.known)}) or a robot file") from None
    except FileSyntaxError as exc:
        raise FileSyntaxError(
            exc.source,
            exc.line,
            exc.column,
            f"{exc.problem} (the robot file of key 'robot' in {cfg.where(source, 'robot')})",
        ) from None
    except InputError as exc:
        if exc.key != "<file>":
            raise  # the robot file itself is invalid: the error names that file
        known = ", ".join(builtin_robots())
        expected = f"a built-in robot ({known}) or a readable robot file (looked for {path})"
        raise cfg.fail(source, "robot", ref, expected) from None


def _check_steps(source: cfg.Source, top: dict[str, Any], contact: dict[str, Any], periods: int) -> None:
    """Refuse a run of more than ``max_steps`` integration steps, naming the key that makes it long."""
    if top["plant"] == "mujoco" and contact["model"] == "real":
        per_period, step_key = round(top["control_period"] / contact["timestep"]), "contact.timestep"
    else:
        per_period, step_key = top["substeps"], "substeps"
    if periods * per_period <= top["max_steps"]:
        return
    key = _blame(source, step_key, "duration")
    value = top[key] if key in top else contact["timestep"]
    raise cfg.fail(
        source,
        key,
        value,
        f"at most max_steps = {top['max_steps']} integration steps per run (this is {periods} periods x "
        f"{per_period} steps = {periods * per_period}); raise the bound with --set max_steps=N",
    )


def _blame(source: cfg.Source, key: str, other: str) -> str:
    """Which of two keys that conflict to name: ``other`` if only it was set by ``--set``, else ``key``."""

    def overridden(k: str) -> bool:
        return cfg.where(source, k).startswith("--set ")

    return other if overridden(other) and not overridden(key) else key


def _parse_failure(source: cfg.Source, table: Any, robot: Robot) -> dict[str, Any]:
    failure = _parse_fields(source, table, "failure", FAILURE, robot.n_joints)
    if not failure["phi_min_deg"] < failure["phi_max_deg"]:
        raise cfg.fail(
            source,
            "failure.phi_max_deg",
            failure["phi_max_deg"],
            f"greater than failure.phi_min_deg ({failure['phi_min_deg']:g})",
        )
    if failure["max_torque"] is None:
        failure["max_torque"] = default_max_torque(robot.total_mass, sum(link.length for link in robot.links))
    return failure


def _robot_path(ref: str, source: cfg.Source) -> str:
    """A robot path is relative to the scenario file that names it."""
    label = cfg.where(source, "robot")
    if ref.endswith(".toml") and not Path(ref).is_absolute() and Path(label).is_file():
        return str(Path(label).parent / ref)
    return ref


def _parse_typed(
    source: cfg.Source, table: Any, prefix: str, kinds: dict[str, dict[str, Field]], n: int
) -> dict[str, Any]:
    if not isinstance(table, dict):
        raise cfg.fail(source, prefix, table, "a table")
    type_key = f"{prefix}.type"
    kind = cfg.choice(source, type_key, table.get("type", "<missing>"), list(kinds))
    fields = kinds[kind]
    body = {k: v for k, v in table.items() if k != "type"}
    type_origin = cfg.where(source, type_key)
    if type_origin.startswith("--set "):
        # the type was chosen on the command line: the file's keys that this type does not have belong
        # to the file's own type and are left out (the resolved scenario shows what is used); keys given
        # with --set are all checked
        def kept(k: str) -> bool:
            return k in fields or cfg.where(source, cfg.join(prefix, k)).startswith("--set ")

        body = {k: v for k, v in body.items() if kept(k)}
        required = [k for k, f in fields.items() if f.default is REQUIRED]
        missing = [k for k in required if k not in body]
        if missing:
            optional = [k for k in fields if k not in required]
            raise cfg.fail(
                source,
                type_key,
                kind,
                f"a {prefix} type whose keys are given: {kind!r} needs {', '.join(required)}"
                + (f" (and accepts {', '.join(optional)})" if optional else "")
                + f"; missing: {', '.join(missing)}; add --set {prefix}.KEY=VALUE for each (see uneven keys)",
            )
    return {"type": kind, **_parse_fields(source, body, prefix, fields, n)}


def _parse_disturbances(source: cfg.Source, tables: Any, robot: Robot, period: float) -> list[dict[str, Any]]:
    """``[[disturbance]]``: any number of tables, each with its type's keys (``disturbance[i].KEY``)."""
    if not isinstance(tables, list) or not all(isinstance(t, dict) for t in tables):
        expected = f"an array of tables [[disturbance]], each with a type out of: {', '.join(DISTURBANCES)}"
        raise cfg.fail(source, "disturbance", tables, expected)
    out = []
    for i, table in enumerate(tables):
        prefix = f"disturbance[{i}]"
        d = _parse_typed(source, table, prefix, DISTURBANCES, robot.n_joints)
        for key in DISTURBANCE_TYPES[d["type"]].files:  # paths relative to the scenario file
            if d[key] is not None:
                d[key] = _input_file(source, f"{prefix}.{key}", d[key])
        try:
            out.append(DISTURBANCE_TYPES[d["type"]].resolve(d, robot, period))
        except FieldProblem as exc:
            key = f"{prefix}.{exc.key}"
            name = exc.key.split("[")[0]
            # a key the table does not give (its computed default) is blamed on where the type came from
            origin = cfg.where(source, f"{prefix}.{name}" if name in table else f"{prefix}.type")
            raise InputError(origin, key, exc.value, exc.expected) from None
    return out


def _input_file(source: cfg.Source, key: str, ref: str) -> str:
    """An existing file named by ``key``: relative to the scenario file (to the current directory with --set)."""
    origin = cfg.where(source, key)
    path = Path(ref).expanduser()
    if not path.is_absolute() and Path(origin).is_file():
        path = Path(origin).parent / path
    if not path.is_file():
        raise InputError(origin, key, ref, f"an existing file (looked for {path.resolve()})")
    return str(path.resolve())


def _parse_controller(
    source: cfg.Source,
    table: Any,
    robot: Robot,
    support: dict[str, Any],
    initial: dict[str, Any],
    top: dict[str, Any],
    disturbances: tuple[dict[str, Any], ...] = (),
) -> dict[str, Any]:
    """``[controller]``: its type (default :data:`DEFAULT_TYPE` when absent), its keys, then the computed defaults.

    Computed defaults (automatic gains, targets from the support) are evaluated
    at the initial angles as written (before ``[initial.solve]``).
    """
    if isinstance(table, dict) and "type" not in table:
        table = {"type": DEFAULT_TYPE, **table}
    controller = _parse_typed(source, table, "controller", CONTROLLERS, robot.n_joints)
    model = PlanarModel(robot)
    q0 = np.zeros(model.nv)
    q0[PHI] = math.radians(initial["phi_deg"])
    q0[NB:] = np.radians(initial["theta_deg"])
    context = ControllerContext(robot, model, q0, support, top["control_period"], disturbances=disturbances)
    try:
        return CONTROLLER_TYPES[controller["type"]].resolve(controller, context)
    except FieldProblem as exc:
        key = f"controller.{exc.key}"
        # a default the type brought (the key is not written anywhere) is blamed on where the type came from
        origin = cfg.where(source, key if exc.key in table else "controller.type")
        raise InputError(origin, key, exc.value, exc.expected) from None


def _apply_robot_options(source: cfg.Source, robot: Robot, opts: dict[str, Any]) -> tuple[Robot, dict[str, Any]]:
    if opts["foot_massless"] is None:
        opts["foot_massless"] = robot.links[0].massless
    robot = robot.with_foot_massless(opts["foot_massless"])

    def given(key: str, from_robot: list[float | None], unit: float, missing: float) -> list[float]:
        if opts[key] is None:
            return [missing if x is None else x / unit for x in from_robot]
        return opts[key]

    deg = math.pi / 180.0
    opts["torque_limits"] = given("torque_limits", [j.torque_limit for j in robot.joints], 1.0, math.inf)
    opts["angle_lower_deg"] = given("angle_lower_deg", [j.lower for j in robot.joints], deg, -math.inf)
    opts["angle_upper_deg"] = given("angle_upper_deg", [j.upper for j in robot.joints], deg, math.inf)
    for i, (lo, hi) in enumerate(zip(opts["angle_lower_deg"], opts["angle_upper_deg"], strict=True)):
        if not lo < hi:
            raise cfg.fail(
                source, f"robot_options.angle_upper_deg[{i}]", hi, f"greater than angle_lower_deg[{i}] ({lo:g})"
            )

    def finite(x: float, unit: float = 1.0) -> float | None:
        return None if math.isinf(x) else x * unit

    robot = robot.with_joint_limits(
        tuple(finite(x) for x in opts["torque_limits"]),
        tuple(finite(x, deg) for x in opts["angle_lower_deg"]),
        tuple(finite(x, deg) for x in opts["angle_upper_deg"]),
    )
    return robot, opts


def _parse_solve(source: cfg.Source, table: Any, robot: Robot) -> dict[str, Any]:
    prefix = "initial.solve"
    cfg.check_keys(source, table, prefix, SOLVE_KEYS, {"free"})
    joints = [j.name for j in robot.joints]
    links = [link.name for link in robot.links]
    free = table["free"]
    if not isinstance(free, list) or not free or any(f not in joints for f in free) or len(set(free)) != len(free):
        raise cfg.fail(source, f"{prefix}.free", free, f"a list of distinct joint names out of: {', '.join(joints)}")
    out: dict[str, Any] = {"free": list(free)}
    if "com_x" in table:
        out["com_x"] = cfg.number(source, f"{prefix}.com_x", table["com_x"])
    angles = table.get("link_angles_deg", {})
    cfg.check_keys(source, angles, f"{prefix}.link_angles_deg", set(links))
    out["link_angles_deg"] = {k: cfg.number(source, f"{prefix}.link_angles_deg.{k}", v) for k, v in angles.items()}
    return out


# --- loading -----------------------------------------------------------------
def builtin_scenarios() -> list[str]:
    """Names of the scenarios shipped with the package."""
    files = resources.files("uneven.scenarios").iterdir()
    return sorted(p.name.removesuffix(".toml") for p in files if p.name.endswith(".toml"))


def parse_override(text: str) -> tuple[str, Any]:
    """Split ``KEY=VALUE``; the value is read as TOML, else kept as a string."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not key or any(not part for part in key.split(".")):
        raise InputError(f"--set {text}", "<option>", text, "KEY=VALUE with a dotted KEY, e.g. controller.kpx=1000")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return key, value


def apply_overrides(data: dict[str, Any], overrides: list[str]) -> dict[str, str]:
    """Apply ``--set`` overrides in place; return which key came from which option."""
    origin: dict[str, str] = {}
    for text in overrides:
        key, value = parse_override(text)
        parts = key.split(".")
        node = data
        for i, part in enumerate(parts[:-1]):
            if (entry := _ARRAY_ENTRY.match(part)) is not None:  # disturbance[0].KEY: an entry of [[disturbance]]
                node = _array_entry(node, entry["name"], int(entry["index"]), text, ".".join(parts[:i]))
                continue
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise InputError(
                    f"--set {text}", ".".join(parts[: i + 1]), child, "a table (it is a value, not a section)"
                )
            node = child
        node[parts[-1]] = value
        origin[key] = f"--set {text}"
    return origin


_ARRAY_ENTRY = re.compile(r"^(?P<name>[A-Za-z_][A-Za-z0-9_]*)\[(?P<index>[0-9]+)\]$")


def _array_entry(node: dict[str, Any], name: str, index: int, text: str, above: str) -> dict[str, Any]:
    """Entry ``index`` of the array of tables ``name`` for ``--set name[i].KEY`` (``i`` = its length appends one)."""
    array = node.setdefault(name, [])
    key = cfg.join(above, name)
    if not isinstance(array, list) or not all(isinstance(t, dict) for t in array):
        raise InputError(f"--set {text}", key, array, "an array of tables (e.g. [[disturbance]])")
    if index > len(array):
        raise InputError(
            f"--set {text}",
            f"{key}[{index}]",
            index,
            f"an index within 0..{len(array)} ({len(array)} tables; {len(array)} adds one)",
        )
    if index == len(array):
        array.append({})
    return array[index]


def _new_controller_type(data: dict[str, Any], overrides: list[str]) -> None:
    """``--set controller.type=T`` naming another type than the file's starts a fresh ``[controller]`` table.

    The file's gains belong to its own type; the new type gets its defaults
    (automatic gains), and any ``--set controller.KEY`` applies on top.
    """
    for text in overrides:
        key, value = parse_override(text)
        table = data.get("controller")
        if key == "controller.type" and isinstance(table, dict) and table.get("type", DEFAULT_TYPE) != value:
            data["controller"] = {}


SCENARIO_ACCEPTED = (
    "a built-in scenario name (str, see uneven list), a path to a scenario TOML file (str or os.PathLike)"
)
OVERRIDES_ACCEPTED = "None, one 'KEY=VALUE' string, or a list or tuple of 'KEY=VALUE' strings (as --set)"


def check_overrides(function: str, overrides: Any) -> list[str]:
    """The ``overrides`` argument of an API function as a list of strings.

    Raises:
        ArgumentError: it is not None, a string or a list/tuple of strings.
    """
    if overrides is None:
        return []
    if isinstance(overrides, str):
        return [overrides]
    if not isinstance(overrides, (list, tuple)):
        raise ArgumentError(function, "overrides", overrides, OVERRIDES_ACCEPTED)
    for i, text in enumerate(overrides):
        if not isinstance(text, str):
            raise ArgumentError(function, f"overrides[{i}]", text, "a 'KEY=VALUE' string, e.g. 'controller.kpx=1000'")
    return list(overrides)


def load_scenario(name_or_path: str | os.PathLike, overrides: list[str] | str | None = None) -> Scenario:
    """Load a built-in scenario by name or a scenario file by path, then apply ``--set`` overrides.

    Args:
        name_or_path: a built-in scenario name, or a path to a scenario TOML file.
        overrides: ``KEY=VALUE`` strings as ``--set`` (one string is one override).

    Raises:
        ArgumentError: an argument of the wrong type.
        UnknownNameError: no such built-in scenario or file.
        InputError: the file, a key or a value is invalid.
    """
    if isinstance(name_or_path, bool) or not isinstance(name_or_path, (str, os.PathLike)):
        raise ArgumentError("uneven.load_scenario", "name_or_path", name_or_path, SCENARIO_ACCEPTED)
    overrides = check_overrides("uneven.load_scenario", overrides)
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        label, data = str(path), cfg.read_toml(path)
    elif str(name_or_path) in builtin_scenarios():
        res = resources.files("uneven.scenarios") / f"{name_or_path}.toml"
        with resources.as_file(res) as p:
            label, data = str(p), cfg.read_toml(p)
    else:
        raise UnknownNameError("scenario", str(name_or_path), builtin_scenarios())
    return _from_data(label, data, overrides)


def _from_data(label: str, data: dict[str, Any], overrides: list[str]) -> Scenario:
    base = copy.deepcopy(data)
    _new_controller_type(data, overrides)
    origin = apply_overrides(data, overrides)

    def source(key: str) -> str:
        for k, opt in origin.items():
            if key == k or key.startswith(k + ".") or key.startswith(k + "[") or k.startswith(key + "."):
                return opt
        return label

    scenario = parse_scenario(data, source if origin else label)
    return replace(scenario, overrides=tuple(overrides), data=base)


def with_overrides(scenario: Scenario, overrides: list[str] | str | None, function: str = "uneven.run") -> Scenario:
    """A loaded scenario with more ``--set`` overrides applied (validated as if given on the command line).

    Raises:
        ArgumentError: ``overrides`` is of the wrong type, or ``scenario`` was not loaded from a file
            (then its original table is unknown: pass the overrides to :func:`load_scenario`).
    """
    extra = check_overrides(function, overrides)
    if not extra:
        return scenario
    if scenario.data is None:
        raise ArgumentError(
            function,
            "overrides",
            extra,
            "None for a Scenario not loaded by uneven.load_scenario (pass the overrides to it instead)",
        )
    return _from_data(scenario.source, copy.deepcopy(scenario.data), [*scenario.overrides, *extra])


# --- building the objects of a run ---------------------------------------------
@dataclass(frozen=True)
class Setup:
    """Everything :func:`uneven.simulate.simulate` needs, built from a scenario."""

    model: PlanarModel
    support: Support
    controller: Controller
    q0: np.ndarray
    v0: np.ndarray
    mode0: Mode
    limits: JointLimits
    falls: FallCriteria | None = None
    #: external forces on the links (``push`` disturbances), applied by the plants; None: none
    pushes: tuple[Push, ...] | None = None
    #: the prescribed motion of the support (``support-motion`` disturbances); None: at rest
    support_motion: support_motion.SupportMotion | None = None


def make_support(resolved: dict[str, Any]) -> Support:
    """The support object of a resolved ``[support]`` table."""
    if resolved["type"] == "rotating-surface":
        return RotatingSurface()
    return JointedToe(phi_flat=math.radians(resolved["phi_flat_deg"]), heel_length=resolved["heel_length"])


def make_controller(resolved: dict[str, Any], context: ControllerContext) -> Controller:
    """The controller object of a resolved ``[controller]`` table (through the registry)."""
    return CONTROLLER_TYPES[resolved["type"]].make(resolved, context)


def build(scenario: Scenario) -> Setup:
    """Model, support, controller and initial state of a scenario."""
    from uneven.posture import solve_posture

    model = PlanarModel(scenario.robot)
    support = make_support(scenario.resolved["support"])
    init = scenario.resolved["initial"]
    q0 = np.zeros(model.nv)
    for i, value in support.pinned_coordinates().items():
        q0[i] = value
    q0[PHI] = math.radians(init["phi_deg"])
    q0[NB:] = np.radians(init["theta_deg"])
    if "solve" in init:
        q0 = solve_posture(model, q0, init["solve"], where=f"{scenario.label}: initial.solve")
    v0 = np.zeros(model.nv)
    v0[PHI] = math.radians(init["dphi_deg_s"])
    v0[NB:] = np.radians(init["dtheta_deg_s"])
    v0[XF] = 0.0
    mode0 = support.initial_mode(model)
    disturbance = scenario.resolved.get("disturbance", [])
    step = scenario.control_period / scenario.resolved["substeps"]
    motion = support_motion.make(active(disturbance), support, step)
    q_start, v_start = (q0, v0) if motion is None else motion.initial(q0, v0, mode0)  # moving with the support
    falls = FallCriteria.from_resolved(
        scenario.resolved["failure"],
        [j.torque_limit for j in scenario.robot.joints],
        [j.name for j in scenario.robot.joints],
    )
    # the controller believes in its own robot (model-error) and sees the measured state (floor frame,
    # sensor noise, delay)
    robot = controller_robot(disturbance, scenario.robot)
    cmodel = model if robot is scenario.robot else PlanarModel(robot)
    context = ControllerContext(robot, cmodel, q0, scenario.resolved["support"], scenario.control_period, falls)
    controller = make_controller(scenario.resolved["controller"], context)
    return Setup(
        model=model,
        support=support,
        controller=wrap(controller, disturbance, robot, model.n_joints, scenario.control_period, motion),
        q0=q_start,
        v0=v_start,
        mode0=mode0,
        limits=JointLimits.from_model(model),
        falls=falls,
        pushes=pushes(disturbance, scenario.robot),
        support_motion=motion,
    )
