"""Validating a scenario table into a :class:`Scenario`: each section parsed against the key registry.

``--set KEY=VALUE`` overrides any key with the same validation as the file; the
value is read as TOML (``--set initial.theta_deg=[0,0,170]``), a bare word as a string.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uneven.controllers.base import ControllerContext
from uneven.controllers.registry import DEFAULT_TYPE, controller_type
from uneven.core import config as cfg
from uneven.core.errors import InputError
from uneven.core.fields import REQUIRED, Field, FieldProblem
from uneven.disturbances import support_motion
from uneven.disturbances.measured import controller_robot
from uneven.disturbances.registry import DISTURBANCE_TYPES
from uneven.model.planar import NB, PHI, PlanarModel
from uneven.model.robot import Robot
from uneven.scenarios.files import input_file, load_named_robot, reference_dir, scenario_dir
from uneven.scenarios.keys import (
    CONTACT,
    DISTURBANCES,
    FAILURE,
    INITIAL,
    RECOVERY,
    ROBOT_OPTIONS,
    SOLVE_KEYS,
    SPATIAL_SUPPORTS,
    SUPPORTS,
    TOP,
)
from uneven.simulation.engine import resolve_engine
from uneven.simulation.falls import default_max_torque
from uneven.supports.registry import make_support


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
    """Validate a scenario table (already carrying any ``--set`` overrides).

    ``model = "spatial"`` goes to :func:`uneven.scenarios.spatial.parse_spatial`.
    """
    if isinstance(data, dict) and "model" in data:
        cfg.choice(source, "model", data["model"], list(TOP["model"].options))
    if isinstance(data, dict) and data.get("model") == "spatial":
        from uneven.scenarios.spatial import parse_spatial

        resolved, robot = parse_spatial(data, source)
        return Scenario(resolved=resolved, robot=robot, source=cfg.where(source, "name"))  # type: ignore[arg-type]
    support_type = (
        data.get("support", {}).get("type")
        if isinstance(data, dict) and isinstance(data.get("support"), dict)
        else None
    )
    if isinstance(support_type, str) and support_type in SPATIAL_SUPPORTS:  # other values: refused below
        raise cfg.fail(
            source,
            "support.type",
            support_type,
            f"a planar support ({', '.join(SUPPORTS)}): {support_type} is spatial (set model = 'spatial')",
        )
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
        from uneven.model.urdf import robot_from_table

        robot = robot_from_table(top["robot"], cfg.where(source, "robot"), scenario_dir(source))
    else:
        robot = load_named_robot(source, top["robot"])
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
    _check_initial_range(source, initial, robot)

    disturbance = _parse_disturbances(source, data.get("disturbance", []), robot, top["control_period"])
    ctrl_robot = controller_robot(disturbance, robot)
    controller = _parse_controller(
        source, data.get("controller", {}), ctrl_robot, support, initial, top, tuple(disturbance)
    )

    contact = _parse_contact(source, data.get("contact", {}), top, n)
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


def _check_initial_range(source: cfg.Source, initial: dict[str, Any], robot: Robot) -> None:
    """Every initial joint angle (but those [initial.solve] frees) within its range: bad input, not a fall."""
    free = set(initial.get("solve", {}).get("free", []))
    for i, joint in enumerate(robot.joints):
        theta = math.radians(initial["theta_deg"][i])
        low = joint.lower is not None and theta < joint.lower
        high = joint.upper is not None and theta > joint.upper
        if joint.name in free or not (low or high):
            continue
        lo = "-inf" if joint.lower is None else f"{math.degrees(joint.lower):g}"
        hi = "inf" if joint.upper is None else f"{math.degrees(joint.upper):g}"
        raise cfg.fail(
            source,
            "initial.theta_deg",
            initial["theta_deg"],
            f"angles within each joint's range: entry {i} ({joint.name}) = {initial['theta_deg'][i]:g} deg is outside "
            f"[{lo}, {hi}] deg (the robot's range, or robot_options.angle_lower_deg / angle_upper_deg)",
        )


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
                d[key] = input_file(source, f"{prefix}.{key}", d[key])
        try:
            out.append(DISTURBANCE_TYPES[d["type"]].resolve(d, robot, period))
        except FieldProblem as exc:
            key = f"{prefix}.{exc.key}"
            name = exc.key.split("[")[0]
            # a key the table does not give (its computed default) is blamed on where the type came from
            origin = cfg.where(source, f"{prefix}.{name}" if name in table else f"{prefix}.type")
            raise InputError(origin, key, exc.value, exc.expected) from None
    return out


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
    if not isinstance(table, dict):
        raise cfg.fail(source, "controller", table, "a table")
    try:  # a built-in name, or a controller of the user's own (resolved relative to where the type was given)
        ctype = controller_type(table["type"], reference_dir(source, "controller.type"))
    except FieldProblem as exc:
        raise InputError(cfg.where(source, "controller.type"), "controller.type", exc.value, exc.expected) from None
    table = {**table, "type": ctype.name}
    controller = _parse_typed(source, table, "controller", {ctype.name: dict(ctype.keys)}, robot.n_joints)
    model = PlanarModel(robot)
    q0 = np.zeros(model.nv)
    q0[PHI] = math.radians(initial["phi_deg"])
    q0[NB:] = np.radians(initial["theta_deg"])
    context = ControllerContext(robot, model, q0, support, top["control_period"], disturbances=disturbances)
    try:
        resolved = ctype.resolve(controller, context)
    except FieldProblem as exc:
        key = f"controller.{exc.key}"
        # a default the type brought (the key is not written anywhere) is blamed on where the type came from
        origin = cfg.where(source, key if exc.key in table else "controller.type")
        raise InputError(origin, key, exc.value, exc.expected) from None
    except (OverflowError, FloatingPointError):
        resolved = None
    _check_computed(source, table, controller, resolved, dict(ctype.keys))
    return resolved


def _check_computed(
    source: cfg.Source, table: Any, given: dict[str, Any], resolved: dict[str, Any] | None, fields: dict[str, Any]
) -> None:
    """Every computed controller value (automatic gains) a finite number: derived quantities checked where computed.

    A computed value that overflowed is blamed on the key it was computed from
    (``natural_frequency``, or ``damping_ratio`` if that is the larger), as given.
    """
    bad = None
    if resolved is None:
        bad = "(the computation overflowed)"
    else:
        for key, value in resolved.items():
            if key in table or key not in fields or fields[key].allow_inf:
                continue
            values = value if isinstance(value, list) else [value]
            if any(isinstance(v, float) and not math.isfinite(v) for v in values):
                bad = f"({key} = {value!r})"
                break
    if bad is None:
        return
    wn = given.get("natural_frequency") or (resolved or {}).get("natural_frequency")
    zeta = given.get("damping_ratio")
    written = [
        k
        for k in ("natural_frequency", "damping_ratio")
        if k in table or cfg.where(source, f"controller.{k}") != cfg.where(source, "")
    ]
    key = "damping_ratio" if isinstance(zeta, float) and isinstance(wn, float) and zeta > wn else "natural_frequency"
    key = key if key in written else (written[0] if written else "type")
    origin = cfg.where(source, f"controller.{key}" if key in table else "controller.type")
    raise InputError(
        origin,
        f"controller.{key}",
        given.get(key),
        f"a value whose computed gains are finite numbers {bad}; lower it, or give the gains themselves",
    )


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
