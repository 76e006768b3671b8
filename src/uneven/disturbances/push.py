"""``push``: a force [N] on a named link at a point, from ``start`` [s] for ``duration`` [s], or an impulse.

An impulse [N s] (``impulse_x``, ``impulse_z``) instead of a force is applied
as the force ``impulse / control_period`` over one control period from
``start``; the resolved table records that force and duration too.

The point is given from the link's proximal joint (the contact, for the foot)
along the link and along its counter-clockwise normal [m]; the force has world
``x`` and ``z`` components and keeps its direction while the link turns. The
plants add it to the dynamics as an external force: the Pinocchio plant as the
generalized force ``J(q)^T f`` of the point's Jacobian, the MuJoCo plant
through ``xfrc_applied`` on the link's body; both split the integration of a
control period at the push's start and stop (:func:`segments`). MuJoCo's
real-contact plant steps ``mj_step`` on a fixed grid and sets ``xfrc_applied``
before each step, scaled by the fraction of the step the push covers. The
compiled engine applies them natively, as ``J^T f`` of its own link-point
Jacobian, with the period split by the same rule (``cpp/engine.hpp``: ``segments``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from uneven.core.fields import NONNEG, POSITIVE, REQUIRED, Field, FieldProblem
from uneven.core.timeline import split_period
from uneven.disturbances.base import DisturbanceType
from uneven.model.robot import Robot

KEYS = {
    "link": Field("name of the pushed link (not a massless foot)", "string", default=REQUIRED),
    "force_x": Field("horizontal force (world x) [N]", default=0.0),
    "force_z": Field("vertical force (world z) [N]", default=0.0),
    "along": Field("point of application from the link's proximal joint, along the link [m]", default=0.0),
    "normal": Field("point of application, along the link's counter-clockwise normal [m]", default=0.0),
    "start": Field("time the push starts [s]", default=0.0, **NONNEG),
    "duration": Field(
        "how long the push lasts [s] (default with an impulse: one control period)", default=None, **POSITIVE
    ),
    "impulse_x": Field("horizontal impulse instead of a force, over one control period [N s]", default=0.0),
    "impulse_z": Field("vertical impulse instead of a force, over one control period [N s]", default=0.0),
}


@dataclass(frozen=True)
class Push:
    """A constant force on a point of a link over ``[start, stop)``.

    Attributes:
        link: index of the link (0 = foot).
        point: the point in the link frame ``(along, normal)`` [m].
        force: world force ``(f_x, f_z)`` [N].
        start: start time [s].
        stop: end time [s].
    """

    link: int
    point: tuple[float, float]
    force: tuple[float, float]
    start: float
    stop: float

    def active(self, t: float) -> bool:
        """Whether the push acts at time ``t`` [s]."""
        return self.start <= t < self.stop


def segments(t0: float, duration: float, substeps: int, pushes: tuple[Push, ...]) -> list[tuple[float, int, tuple]]:
    """The period ``[t0, t0 + duration)`` split at the pushes' start and stop times.

    Returns:
        ``(length [s], RK4 steps, pushes acting)`` per segment, in time order
        (:func:`uneven.core.timeline.split_period` at the pushes' :func:`break_times`).
    """
    parts = split_period(t0, duration, substeps, break_times(pushes))
    return [(s.length, s.steps, tuple(p for p in pushes if p.active(s.mid))) for s in parts]


def break_times(pushes: tuple[Push, ...]) -> list[float]:
    """The times [s] at which a push starts or stops."""
    return [t for p in pushes for t in (p.start, p.stop)]


#: ``timeseries.csv`` columns of a run with pushes: (name, unit, meaning)
COLUMNS = [
    ("push_force_x", "N", "horizontal push force acting at t (all push disturbances summed)"),
    ("push_force_z", "N", "vertical push force acting at t (all push disturbances summed)"),
]


def applied(pushes: tuple[Push, ...], t: np.ndarray) -> np.ndarray:
    """The summed world force ``(f_x, f_z)`` [N] acting at each time of ``t`` [s] (len(t) x 2)."""
    out = np.zeros((len(t), 2))
    for p in pushes:
        on = (p.start <= t) & (t < p.stop)
        out[on] += np.array(p.force)
    return out


def resolve(d: dict[str, Any], robot: Robot, period: float) -> dict[str, Any]:
    """Check the link name (one with mass); turn an impulse into its force over one period."""
    names = [link.name for link in robot.links]
    if d["link"] not in names:
        raise FieldProblem("link", d["link"], f"a link of robot {robot.name!r}: {', '.join(names)}")
    if robot.links[names.index(d["link"])].effective_mass == 0.0:
        raise FieldProblem(
            "link", d["link"], f"a link with mass (the foot is massless); one of: {', '.join(names[1:])}"
        )
    d = dict(d)
    impulse = d["impulse_x"] != 0.0 or d["impulse_z"] != 0.0
    if impulse:
        force = d["force_x"] != 0.0 or d["force_z"] != 0.0
        if force:
            key = "force_x" if d["force_x"] != 0.0 else "force_z"
            raise FieldProblem(key, d[key], "0 (not given) with an impulse: a push is a force or an impulse")
        if d["duration"] is not None and d["duration"] != period:
            raise FieldProblem(
                "duration", d["duration"], f"not given with an impulse (it acts over one period, {period:g} s)"
            )
        d["force_x"], d["force_z"], d["duration"] = d["impulse_x"] / period, d["impulse_z"] / period, period
    elif d["duration"] is None and (d["force_x"] != 0.0 or d["force_z"] != 0.0):
        raise FieldProblem("duration", None, "a duration > 0 [s] with a force (or give impulse_x / impulse_z instead)")
    elif d["duration"] is None:  # no force and no impulse (a sweep's zero point): a zero impulse, nothing acts
        d["duration"] = period
    return d


def make_push(d: dict[str, Any], robot: Robot) -> Push:
    """The push of a resolved ``push`` table."""
    index = [link.name for link in robot.links].index(d["link"])
    return Push(index, (d["along"], d["normal"]), (d["force_x"], d["force_z"]), d["start"], d["start"] + d["duration"])


TYPE = DisturbanceType(
    name="push",
    summary="a force on a link at a point over a time interval (both plants, both engines)",
    keys=KEYS,
    identity=lambda d: d["force_x"] == 0.0 and d["force_z"] == 0.0,
    resolve=resolve,
    push=make_push,
)
