"""``model-error``: the controller's model differs from the plant's; the plant uses the true robot.

Per link ``i`` (the foot first) the controller's robot has mass
``mass_scale[i] x m_i``, inertia ``inertia_scale[i] x I_i`` and its CoM moved
by ``com_offset[i]`` along the link and ``com_normal_offset[i]`` along its
normal. The controller is built from that robot (its automatic gains, its own
models) and gets its dynamics terms and CoM from it at every sample.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from uneven.core.fields import N_LINKS, POSITIVE, Field, FieldProblem
from uneven.disturbances.base import DisturbanceType
from uneven.model.robot import BOUNDS, MINIMA, Robot

KEYS = {
    "mass_scale": Field(
        "per-link factor on the mass the controller assumes, foot first [-] (default: ones)",
        "joints",
        default=None,
        length=N_LINKS,
        **POSITIVE,
    ),
    "inertia_scale": Field(
        "per-link factor on the inertia about the CoM the controller assumes, foot first [-] (default: ones)",
        "joints",
        default=None,
        length=N_LINKS,
        **POSITIVE,
    ),
    "com_offset": Field(
        "per-link error of the assumed CoM along the link, foot first [m] (default: zeros)",
        "joints",
        default=None,
        length=N_LINKS,
    ),
    "com_normal_offset": Field(
        "per-link error of the assumed CoM along the link's normal, foot first [m] (default: zeros)",
        "joints",
        default=None,
        length=N_LINKS,
    ),
}
DEFAULTS = {"mass_scale": 1.0, "inertia_scale": 1.0, "com_offset": 0.0, "com_normal_offset": 0.0}


def scaled_robot(d: dict[str, Any], robot: Robot) -> Robot:
    """The robot the controller believes in."""
    links = tuple(
        replace(
            link,
            mass=link.mass * d["mass_scale"][i],
            inertia=link.inertia * d["inertia_scale"][i],
            com=link.com + d["com_offset"][i],
            com_normal=link.com_normal + d["com_normal_offset"][i],
        )
        for i, link in enumerate(robot.links)
    )
    return replace(robot, links=links, source=f"{robot.source} (model-error)")


def resolve(d: dict[str, Any], robot: Robot, period: float) -> dict[str, Any]:
    """Fill the per-link defaults; refuse values that take a link outside the robot bounds."""
    out = dict(d)
    for key, value in DEFAULTS.items():
        if out[key] is None:
            out[key] = [value] * len(robot.links)
    for i, link in enumerate(robot.links):
        checks = (
            ("mass_scale", link.mass * out["mass_scale"][i], MINIMA["mass"], BOUNDS["mass"], "kg"),
            ("inertia_scale", link.inertia * out["inertia_scale"][i], MINIMA["inertia"], BOUNDS["inertia"], "kg m^2"),
            ("com_offset", link.com + out["com_offset"][i], -BOUNDS["com"], BOUNDS["com"], "m"),
            ("com_normal_offset", link.com_normal + out["com_normal_offset"][i], -BOUNDS["com"], BOUNDS["com"], "m"),
        )
        for key, value, low, high, unit in checks:
            if key.endswith("_scale") and link.massless:
                continue
            if not low <= value <= high:
                expected = (
                    f"a value that keeps link {link.name!r} within [{low:g}, {high:g}] {unit} (it gives {value:g})"
                )
                raise FieldProblem(f"{key}[{i}]", out[key][i], expected)
    return out


TYPE = DisturbanceType(
    name="model-error",
    summary="the controller's model has scaled masses and inertias and offset CoMs (the plant the true robot)",
    keys=KEYS,
    identity=lambda d: all(d[k] == [v] * len(d[k]) for k, v in DEFAULTS.items()),
    resolve=resolve,
    controller_robot=scaled_robot,
)
