"""Spatial scenarios (``model = "spatial"``): parsing against the key registry, and building their objects.

A spatial scenario names a whole URDF robot (``[robot]``, :data:`~uneven.scenarios.keys.SPATIAL_ROBOT`),
a spatial support (``[support]``: ``board``, ``toes`` or ``deck``), the ``joint-pd`` controller, where the
CoM starts (``[initial]``) and the failure criteria (``[failure]``). :func:`parse_spatial` validates it (the
schema makes it a :class:`~uneven.scenarios.schema.Scenario` whose ``robot`` is a
:class:`~uneven.model.spatial.robot.SpatialRobot`); :func:`build_spatial` makes the scene, the initial
posture, the controller and the fall criteria.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from uneven.controllers.spatial_registry import DEFAULT_TYPE, SPATIAL_CONTROLLER_TYPES
from uneven.controllers.spatial_tasks import SpatialContext
from uneven.core import config as cfg
from uneven.core.fields import REQUIRED, Field
from uneven.core.files import read_time_table
from uneven.model.spatial.presets import PRESETS
from uneven.model.spatial.robot import GRAVITY, SpatialRobot, load_spatial_robot
from uneven.scenarios.files import input_file
from uneven.scenarios.keys import (
    DECK_MOTION,
    SPATIAL_CONTROLLERS,
    SPATIAL_FAILURE,
    SPATIAL_INITIAL,
    SPATIAL_PUSH,
    SPATIAL_ROBOT,
    SPATIAL_SUPPORTS,
    SUPPORTS,
    TOP,
)
from uneven.simulation.spatial.falls import SpatialFallCriteria
from uneven.simulation.spatial.setup import SpatialSetup, prepare
from uneven.simulation.spatial.simulate import SpatialPush
from uneven.supports.registry import SUPPORT_TYPES
from uneven.supports.spatial.base import top_placement

#: the top-level keys a spatial scenario may have (the planar path's plant, engine and max_steps do not apply)
SPATIAL_TOP = ("name", "description", "model", "duration", "control_period", "substeps", "max_samples")
#: the sections a spatial scenario may have
SECTIONS = {"robot", "support", "controller", "initial", "failure", "disturbance"}
#: keys of a board kind that apply only to that kind
ONLY_FOR_KIND = {"radius": "rolling"}


def _fields(source: cfg.Source, table: Any, prefix: str, fields: dict[str, Field]) -> dict[str, Any]:
    required = {k for k, f in fields.items() if f.default is REQUIRED}
    cfg.check_keys(source, table, prefix, set(fields), required)
    return {
        k: f.parse(source, cfg.join(prefix, k), table[k], 0)
        if k in table
        else (None if f.default is REQUIRED else f.default)
        for k, f in fields.items()
    }


def parse_spatial(data: dict[str, Any], source: cfg.Source) -> tuple[dict[str, Any], SpatialRobot]:
    """Validate a ``model = "spatial"`` scenario table: its resolved keys and its robot.

    Raises:
        InputError: an unknown or invalid key, a planar key or support on a spatial model, a support key that
            does not apply to its kind, a robot without the named sole frames, a lock on a missing joint.
    """
    for key in data:
        if key in TOP and key not in SPATIAL_TOP and key not in SECTIONS:
            raise cfg.fail(source, key, data[key], "a key of a planar scenario; model = 'spatial' has none")
    cfg.check_keys(source, data, "", set(SPATIAL_TOP) | SECTIONS, {"name", "duration", "robot", "support"})
    top = _fields(source, {k: v for k, v in data.items() if k in SPATIAL_TOP}, "", {k: TOP[k] for k in SPATIAL_TOP})
    ratio = top["duration"] / top["control_period"]
    if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio):
        raise cfg.fail(
            source, "duration", top["duration"], f"a whole multiple of control_period ({top['control_period']:g} s)"
        )
    if not ratio + 1 <= top["max_samples"]:
        raise cfg.fail(source, "duration", top["duration"], f"at most max_samples = {top['max_samples']} samples")

    robot_table = _fields(source, data["robot"], "robot", SPATIAL_ROBOT)
    robot = _robot(source, robot_table)

    support_table = data["support"]
    if not isinstance(support_table, dict):
        raise cfg.fail(source, "support", support_table, "a table")
    kind = support_table.get("type", "<missing>")
    if isinstance(kind, str) and kind in SUPPORTS:  # other values: refused by the choice below
        raise cfg.fail(
            source, "support.type", kind, f"a spatial support ({', '.join(SPATIAL_SUPPORTS)}): {kind} is planar"
        )
    kind = cfg.choice(source, "support.type", kind, list(SPATIAL_SUPPORTS))
    support = {
        "type": kind,
        **_fields(
            source, {k: v for k, v in support_table.items() if k != "type"}, "support", dict(SPATIAL_SUPPORTS[kind])
        ),
    }
    _check_support(source, support, support_table)

    ctrl_table = dict(data.get("controller", {}))
    ctype = cfg.choice(source, "controller.type", ctrl_table.pop("type", DEFAULT_TYPE), list(SPATIAL_CONTROLLERS))
    controller = {"type": ctype, **_fields(source, ctrl_table, "controller", SPATIAL_CONTROLLERS[ctype])}
    initial = _fields(source, data.get("initial", {}), "initial", SPATIAL_INITIAL)
    failure = _fields(source, data.get("failure", {}), "failure", SPATIAL_FAILURE)
    disturbance = _disturbances(source, data.get("disturbance", []), robot)
    resolved = {
        **top,
        "robot": {
            **robot_table,
            "feet": [s.frame for s in robot.feet],
            "soles": {s.frame: list(s.rectangle) for s in robot.feet},
            "locked": dict(robot.locked),
        },
        "support": support,
        "controller": controller,
        "initial": initial,
        "failure": failure,
        "disturbance": disturbance,
        "engine": "python",
        "plant": "pinocchio",
    }
    return resolved, robot


def _robot(source: cfg.Source, table: dict[str, Any]) -> SpatialRobot:
    urdf = table["urdf"]
    if not isinstance(urdf, str):
        raise cfg.fail(source, "robot.urdf", urdf, "a path or 'example-robot-data:NAME'")
    preset = PRESETS.get(urdf)
    feet = table["feet"]
    given = feet if feet is not None else {}
    cfg.check_keys(source, given, "robot.feet", {"left", "right"}, set() if preset is not None else {"left", "right"})
    feet = {"left": preset.feet[0], "right": preset.feet[1]} if preset is not None else {}
    feet.update(given)
    soles = dict(preset.soles) if preset is not None else {}
    for frame, rect in (table["soles"] or {}).items():
        soles[frame] = cfg.number_list(source, f"robot.soles.{frame}", rect, 4, "bound")
    lock = table["lock"]
    if isinstance(lock, dict):
        lock = {j: cfg.number(source, f"robot.lock.{j}", v) for j, v in lock.items()}
    elif not all(isinstance(j, str) for j in lock):
        raise cfg.fail(source, "robot.lock", lock, "a list of joint names or { JOINT = rad }")
    posture = table["posture"] if table["posture"] is not None else (preset.posture if preset else None)
    return load_spatial_robot(
        urdf,
        (feet["left"], feet["right"]),
        lock=lock,
        posture=posture,
        soles=soles,
        name=table["name"] or urdf.removeprefix("example-robot-data:"),
        base=_file_dir(source),
        where=source,
    )


def _disturbances(source: cfg.Source, tables: Any, robot: SpatialRobot) -> list[dict[str, Any]]:
    """``[[disturbance]]`` tables of a spatial scenario: pushes on a frame of the robot."""
    if not isinstance(tables, list):
        raise cfg.fail(source, "disturbance", tables, "an array of tables [[disturbance]]")
    out = []
    for i, table in enumerate(tables):
        prefix = f"disturbance[{i}]"
        if not isinstance(table, dict):
            raise cfg.fail(source, prefix, table, "a table")
        kind = cfg.choice(source, f"{prefix}.type", table.get("type", "<missing>"), ["push"])
        d = {"type": kind, **_fields(source, {k: v for k, v in table.items() if k != "type"}, prefix, SPATIAL_PUSH)}
        derived = {f"{side}_{part}" for side in ("left", "right") for part in ("sole", "toe", "heel")}
        if not robot.model.existFrame(d["frame"]) and d["frame"] not in derived:
            raise cfg.fail(
                source,
                f"{prefix}.frame",
                d["frame"],
                f"a frame of {robot.files.label} or left_sole, right_sole, left_toe, right_toe, left_heel, right_heel",
            )
        out.append(d)
    return out


def _file_dir(source: cfg.Source) -> Any:
    """The scenario file's directory (relative URDF paths start there), None when not read from a file."""
    from pathlib import Path

    for key in ("robot.urdf", "name"):
        label = cfg.where(source, key)
        if not label.startswith("--set ") and Path(label).is_file():
            return Path(label).parent
    return None


def _check_support(source: cfg.Source, support: dict[str, Any], table: dict[str, Any]) -> None:
    """Keys that do not apply to the chosen kind; the deck's motion tables."""
    if support["type"] == "board":
        for key, only in ONLY_FOR_KIND.items():
            if key in table and support["kind"] != only:
                raise cfg.fail(
                    source,
                    f"support.{key}",
                    table[key],
                    f"no such key for kind = {support['kind']!r}: {key} applies to kind = {only!r} only",
                )
        if support["kind"] == "rolling" and support["radius"] is None:
            raise cfg.fail(source, "support.radius", "<missing>", "a radius [m] for kind = 'rolling'")
        n = 2 if support["kind"] == "ball" else 1
        for key in ("tilt_deg", "tilt_rate_deg_s"):
            value = support[key]
            values = value if isinstance(value, list) else [value]
            if n == 2 and not isinstance(value, list) and value == 0.0:
                values = [0.0, 0.0]
            if len(values) != n:
                what = "two numbers [about x, about y]" if n == 2 else "one number"
                raise cfg.fail(source, f"support.{key}", value, f"{what} for kind = {support['kind']!r}")
            support[key] = values
    if support["type"] == "deck":
        for key in ("x", "y", "roll_deg", "pitch_deg"):
            if support[key] is None:
                continue
            m = _fields(source, support[key], f"support.{key}", DECK_MOTION)
            need = {"sine": ("amplitude", "frequency"), "ramp": ("rate",), "csv": ("file",)}[m["shape"]]
            for k in need:
                if m[k] is None:
                    raise cfg.fail(source, f"support.{key}.{k}", "<missing>", f"a value with shape = {m['shape']!r}")
            if m["shape"] == "csv":
                m["file"] = input_file(source, f"support.{key}.file", m["file"])
                read_time_table(m["file"])  # a bad table is bad input now, not an error while the run is built
            support[key] = m


@dataclass(frozen=True, eq=False)
class SpatialBuild:
    """A built spatial scenario.

    Attributes:
        setup: the scene, initial state and mode.
        controller: the controller.
        controller_record: what ``run.json`` keeps of it (its gains).
        falls: the failure criteria (None: disabled).
        pushes: the ``[[disturbance]]`` pushes.
    """

    setup: SpatialSetup
    controller: Any
    controller_record: dict[str, Any]
    falls: SpatialFallCriteria | None
    pushes: tuple[SpatialPush, ...] = ()


def build_spatial(scenario: Any) -> SpatialBuild:
    """Scene, posture, controller (through :mod:`uneven.controllers.spatial_registry`) and failure criteria."""
    r = scenario.resolved
    support = SUPPORT_TYPES[r["support"]["type"]].make(dict(r["support"]))
    com = None if r["initial"]["com"] is None else tuple(r["initial"]["com"])
    setup = prepare(scenario.robot, support, com, where=scenario.label)
    ctx = SpatialContext(setup, r["control_period"], r["support"])
    controller, record = SPATIAL_CONTROLLER_TYPES[r["controller"]["type"]].make(r["controller"], ctx)
    f = r["failure"]
    falls = None
    if f["enabled"]:
        com0, _ = setup.model.com(setup.q0, setup.v0)
        height = float(top_placement(setup.scene, setup.q0).actInv(com0)[2])
        bound = f["max_torque"] if f["max_torque"] is not None else 10.0 * scenario.robot.mass * GRAVITY * height
        falls = SpatialFallCriteria(
            mu=support.mu if f["friction"] else math.inf,
            com_height_fraction=f["com_height_fraction"],
            max_joint_speed=f["max_joint_speed"],
            max_torque=tuple([bound] * setup.model.n_joints),
            joint_names=tuple(setup.model.joint_names),
            cop=f["cop"],
            normal_force=f["normal_force"],
        )
    pushes = tuple(SpatialPush(d["frame"], tuple(d["force"]), d["start"], d["duration"]) for d in r["disturbance"])
    return SpatialBuild(setup, controller, {"type": r["controller"]["type"], **record}, falls, pushes)
