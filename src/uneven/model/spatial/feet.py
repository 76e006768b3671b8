r"""The soles: a frame on each foot and the rectangle of the sole in it.

A sole frame has its ``z`` axis normal to the sole, out of the foot (up when
the foot stands flat), its origin on the sole plane, and its ``x`` axis
forward. The sole is the rectangle ``x_min <= x <= x_max``,
``y_min <= y <= y_max`` [m] of that plane. Its toe line is the front edge
``x = x_max``, its heel line the back edge ``x = x_min``.

Where the URDF has collision **boxes** or **spheres** on the foot's rigid body
(the links welded to the link of the named frame), the sole is read from
them: every box corner and every sphere's lowest point, in the named frame;
the lowest of them along its ``z`` set the sole plane (points within
:data:`PLANE_TOL` of it are on the sole) and their bounding rectangle the
sole. Otherwise (mesh collisions, as Talos, iCub and Romeo ship) the
rectangle must be given, with the origin of the named frame on the sole plane.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uneven.core import config as cfg
from uneven.core.errors import InputError
from uneven.core.lazy import lazy_module

pin = lazy_module("pinocchio")  # imported on first use

#: collision points within this of the lowest one [m] lie on the sole plane
PLANE_TOL = 1e-6


@dataclass(frozen=True)
class Sole:
    """One sole.

    Attributes:
        side: ``left`` or ``right``.
        frame: the URDF frame it hangs from.
        offset: the sole frame's origin in that frame [m] (``(0, 0, z)``: the sole plane's height).
        rectangle: ``(x_min, x_max, y_min, y_max)`` in the sole frame [m].
        origin: where the rectangle came from (``given``, ``collision boxes``, ``collision spheres``).
    """

    side: str
    frame: str
    offset: tuple[float, float, float]
    rectangle: tuple[float, float, float, float]
    origin: str = "given"

    def __post_init__(self) -> None:
        x0, x1, y0, y1 = self.rectangle
        if not (x0 < x1 and y0 < y1) or not np.all(np.isfinite(self.rectangle)):
            raise ValueError(f"sole rectangle {self.rectangle}: x_min < x_max and y_min < y_max [m]")

    @property
    def frame_name(self) -> str:
        """Name of the sole frame in the scene model."""
        return f"{self.side}_sole"

    @property
    def placement(self) -> pin.SE3:
        """The sole frame in the named frame."""
        return pin.SE3(np.eye(3), np.array(self.offset))

    @property
    def centre(self) -> np.ndarray:
        """The rectangle's centre in the sole frame [m] (x, y)."""
        x0, x1, y0, y1 = self.rectangle
        return np.array([0.5 * (x0 + x1), 0.5 * (y0 + y1)])

    @property
    def toe_x(self) -> float:
        """The toe line's ``x`` in the sole frame [m]."""
        return self.rectangle[1]

    @property
    def heel_x(self) -> float:
        """The heel line's ``x`` in the sole frame [m]."""
        return self.rectangle[0]


def _floats(text: str | None, n: int) -> np.ndarray:
    return np.zeros(n) if text is None else np.array([float(x) for x in text.split()])


def _collision_points(urdf: Path, links: set[str]) -> tuple[list[tuple[str, np.ndarray]], bool]:
    """Lowest points of the boxes and spheres of ``links``, in each link's frame; and whether any is a box."""
    from uneven.core.files import read_input_text

    root = ET.fromstring(read_input_text(urdf, "urdf"))  # a bounded regular file, as every input
    points: list[tuple[str, np.ndarray]] = []
    boxes = False
    for link in root.findall("link"):
        if link.get("name") not in links:
            continue
        for col in link.findall("collision"):
            origin = col.find("origin")
            xyz = _floats(None if origin is None else origin.get("xyz"), 3)
            rpy = _floats(None if origin is None else origin.get("rpy"), 3)
            M = pin.SE3(pin.rpy.rpyToMatrix(*rpy), xyz)
            geom = col.find("geometry")
            box = None if geom is None else geom.find("box")
            sphere = None if geom is None else geom.find("sphere")
            if box is not None:
                half = 0.5 * _floats(box.get("size"), 3)
                for sx in (-1, 1):
                    for sy in (-1, 1):
                        for sz in (-1, 1):
                            points.append((link.get("name"), M.act(half * np.array([sx, sy, sz]))))
                boxes = True
            elif sphere is not None:
                r = float(sphere.get("radius"))
                points.append((link.get("name"), M.translation - np.array([0.0, 0.0, r])))
    return points, boxes


def sole_from_urdf(
    model: pin.Model, urdf: Path, frame: str, given: Sequence[float] | None, where: cfg.Source, side: str
) -> Sole:
    """The sole under ``frame``: the given rectangle, or the one the foot's collision boxes or spheres make.

    Raises:
        InputError: no rectangle given and no boxes or spheres on the foot.
    """
    fid = model.getFrameId(frame)
    joint = model.frames[fid].parentJoint
    to_frame = model.frames[fid].placement.inverse()
    links = {f.name for f in model.frames if f.parentJoint == joint and f.type == pin.FrameType.BODY}
    if given is not None:
        values = [float(x) for x in given]
        if len(values) != 4 or not (values[0] < values[1] and values[2] < values[3]):
            raise InputError(
                cfg.where(where, f"robot.soles.{frame}"),
                f"robot.soles.{frame}",
                list(given),
                "[x_min, x_max, y_min, y_max] [m] with min < max",
            )
        return Sole(side, frame, (0.0, 0.0, 0.0), tuple(values), "given")  # type: ignore[arg-type]
    raw, boxes = _collision_points(urdf, links)
    pts = []
    for link, p in raw:
        link_in_joint = model.frames[model.getFrameId(link)].placement
        pts.append((to_frame * link_in_joint).act(p))
    if len(pts) < 3:
        raise InputError(
            cfg.where(where, f"robot.soles.{frame}"),
            f"robot.soles.{frame}",
            "<missing>",
            f"a rectangle [x_min, x_max, y_min, y_max] [m] in frame {frame}: the URDF has no collision boxes "
            "or spheres on this foot",
        )
    P = np.array(pts)
    z0 = P[:, 2].min()
    on = P[P[:, 2] <= z0 + PLANE_TOL]
    rect = (float(on[:, 0].min()), float(on[:, 0].max()), float(on[:, 1].min()), float(on[:, 1].max()))
    return Sole(side, frame, (0.0, 0.0, float(z0)), rect, "collision boxes" if boxes else "collision spheres")
