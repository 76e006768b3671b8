"""What the 3D replay shows, computed in Python: shapes, their pose at every frame, overlays.

A :class:`Scene3D` is built from a Pinocchio model, a geometry model (the
URDF's visuals, else its collision geometry, else capsules from the links'
inertias: :func:`geometry_with_fallback`) and the configurations of the run;
Pinocchio's ``updateGeometryPlacements`` gives each shape's pose, so the page
does no kinematics. Meshes are decimated (quadric decimation,
``fast_simplification``) to a face budget so the page stays small.
Coordinates: metres, the world's ``z`` up; quaternions ``(x, y, z, w)``.
"""

from __future__ import annotations

import base64
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uneven.core.lazy import lazy_module

pin = lazy_module("pinocchio")

#: faces kept in the whole robot at most: each mesh gets a share in proportion to its own face count
MAX_FACES = 24_000
#: faces kept per mesh at least (small meshes are never decimated below this)
MIN_FACES_PER_MESH = 60
#: frames shown at most (a longer run is subsampled, keeping its last sample)
MAX_FRAMES = 400
#: shape colour when the geometry gives none (RGBA in 0..1)
DEFAULT_COLOR = (0.72, 0.74, 0.78, 1.0)


def f32(array: np.ndarray) -> str:
    """Base64 of little-endian float32 values (what the page decodes)."""
    return base64.b64encode(np.ascontiguousarray(array, dtype="<f4").tobytes()).decode("ascii")


def u32(array: np.ndarray) -> str:
    """Base64 of little-endian uint32 values."""
    return base64.b64encode(np.ascontiguousarray(array, dtype="<u4").tobytes()).decode("ascii")


@dataclass(frozen=True)
class Overlay:
    """A point drawn at every frame (CoM, its ground projection, a CoP): positions [m] (frames x 3)."""

    name: str
    xyz: np.ndarray
    color: tuple[float, float, float]
    radius: float = 0.015


@dataclass(frozen=True)
class Arrow:
    """An arrow drawn at every frame (a contact force): origin [m] and vector (frames x 3), ``scale`` m per unit."""

    name: str
    origin: np.ndarray
    vector: np.ndarray
    color: tuple[float, float, float]
    scale: float = 0.002


@dataclass(frozen=True)
class Scene3D:
    """Everything the 3D page draws.

    Attributes:
        shapes: one dict per shape (``type``: mesh, box, sphere, cylinder, capsule, with its size [m]).
        colors: RGBA of each shape.
        names: each shape's name (the geometry object's).
        t: the frames' times [s].
        poses: each shape's world pose at each frame (frames x shapes x 7: position [m], quaternion x, y, z, w).
        geometry_source: what is shown (visual meshes, collision geometry, capsules from inertias).
        points: overlay points; arrows: overlay arrows; events: ``(time [s], label)``.
    """

    shapes: list[dict[str, Any]]
    colors: list[tuple[float, float, float, float]]
    names: list[str]
    t: np.ndarray
    poses: np.ndarray
    geometry_source: str
    points: list[Overlay] = field(default_factory=list)
    arrows: list[Arrow] = field(default_factory=list)
    events: list[tuple[float, str]] = field(default_factory=list)

    def payload(self, title: str) -> dict[str, Any]:
        """The page's data (JSON-ready)."""
        lo = self.poses[:, :, :3].reshape(-1, 3).min(axis=0)
        hi = self.poses[:, :, :3].reshape(-1, 3).max(axis=0)
        target = 0.5 * (lo + hi)
        size = float(max(np.max(hi - lo), 0.5))
        return {
            "title": title,
            "geometry_source": self.geometry_source,
            "t": [round(float(x), 6) for x in self.t],
            "geometries": [
                {"name": n, "shape": s, "color": list(c)}
                for n, s, c in zip(self.names, self.shapes, self.colors, strict=True)
            ],
            "poses": f32(self.poses),
            "points": [
                {"name": p.name, "xyz": f32(p.xyz), "color": list(p.color), "radius": p.radius} for p in self.points
            ],
            "arrows": [
                {
                    "name": a.name,
                    "origin": f32(a.origin),
                    "vector": f32(a.vector),
                    "color": list(a.color),
                    "scale": a.scale,
                }
                for a in self.arrows
            ],
            "events": [{"time": float(t), "label": label} for t, label in self.events],
            "camera": {
                "target": [float(x) for x in target],
                "position": [
                    float(target[0] + 2.2 * size),
                    float(target[1] - 2.6 * size),
                    float(target[2] + 0.9 * size),
                ],
            },
        }


def frame_rows(n: int, max_frames: int = MAX_FRAMES) -> np.ndarray:
    """Indices of the samples shown: all of them, or evenly spaced ones with the last kept."""
    if n <= max_frames:
        return np.arange(n)
    return np.unique(np.concatenate([np.linspace(0, n - 1, max_frames).round().astype(int), [n - 1]]))


def collada_y_up(mesh_path: str) -> bool:
    """Whether a mesh file is a Collada file declaring ``<up_axis>Y_UP</up_axis>`` (read from its first 4 kB)."""
    if not mesh_path.lower().endswith(".dae"):
        return False
    from uneven.core.files import read_head

    head = read_head(mesh_path, 4096)  # a regular file only: a FIFO or device named by a URDF is not read
    return head is not None and b"<up_axis>Y_UP</up_axis>" in head


def shape_of(geometry: Any, scale: np.ndarray, max_faces: int = MAX_FACES, y_up: bool = False) -> dict[str, Any] | None:
    """The page's description of one coal geometry (a mesh decimated to ``max_faces``), or None if not drawable.

    ``y_up``: the mesh came from a Collada file declaring Y up. The mesh loader behind Pinocchio's
    geometry rotates such a file's vertices from Y up to Z up, while the URDF places the mesh as
    written (as ROS tools read it): the rotation is undone here, ``(x, y, z) -> (x, -z, y)``, or the
    links of such a robot (iCub) are drawn rotated about their frames.
    """
    kind = type(geometry).__name__
    if kind == "Box":
        return {"type": "box", "size": [float(2 * x) for x in geometry.halfSide]}
    if kind == "Sphere":
        return {"type": "sphere", "radius": float(geometry.radius)}
    if kind == "Cylinder":
        return {"type": "cylinder", "radius": float(geometry.radius), "length": float(2 * geometry.halfLength)}
    if kind == "Capsule":
        return {"type": "capsule", "radius": float(geometry.radius), "length": float(2 * geometry.halfLength)}
    if hasattr(geometry, "vertices") and hasattr(geometry, "tri_indices") and geometry.num_tris > 0:
        vertices = np.array(geometry.vertices(), dtype=float).reshape(-1, 3)
        if y_up:
            vertices = np.column_stack([vertices[:, 0], -vertices[:, 2], vertices[:, 1]])
        vertices = vertices * scale
        faces = np.array(
            [[t[0], t[1], t[2]] for t in (geometry.tri_indices(i) for i in range(geometry.num_tris))], dtype=np.int64
        )
        vertices, faces = decimate(vertices, faces, max_faces)
        return {"type": "mesh", "vertices": f32(vertices), "faces": u32(faces), "faces_count": len(faces)}
    return None


def decimate(vertices: np.ndarray, faces: np.ndarray, max_faces: int) -> tuple[np.ndarray, np.ndarray]:
    """The mesh with at most ``max_faces`` faces (quadric decimation; unchanged if it has fewer)."""
    if len(faces) <= max_faces:
        return vertices, faces
    import fast_simplification

    reduction = 1.0 - max_faces / len(faces)
    v, f = fast_simplification.simplify(vertices.astype(np.float32), faces.astype(np.int32), target_reduction=reduction)
    return np.asarray(v, dtype=float), np.asarray(f, dtype=np.int64)


def capsules_from_inertias(model: Any) -> Any:
    """A geometry model of one capsule per joint with mass: from the joint to its CoM, radius from the inertia."""
    import coal

    geometry = pin.GeometryModel()
    for j in range(1, model.njoints):
        inertia = model.inertias[j]
        if inertia.mass <= 1e-6:
            continue
        com = np.array(inertia.lever)
        length = float(np.linalg.norm(com)) * 2.0
        # radius of a solid cylinder with the link's mass and its smallest principal moment
        moments = np.linalg.eigvalsh(inertia.inertia)
        radius = float(np.clip(np.sqrt(2.0 * max(moments[0], 1e-9) / inertia.mass), 0.01, 0.12))
        axis = com / np.linalg.norm(com) if np.linalg.norm(com) > 1e-6 else np.array([0.0, 0.0, 1.0])
        z = np.array([0.0, 0.0, 1.0])
        rotation = pin.Quaternion.FromTwoVectors(z, axis).matrix()
        placement = pin.SE3(rotation, com)
        frame = model.getFrameId(model.names[j])
        capsule = coal.Capsule(radius, max(length, 1e-3) / 2)
        obj = pin.GeometryObject(f"capsule_{model.names[j]}", j, frame, placement, capsule)
        geometry.addGeometryObject(obj)
    return geometry


def geometry_with_fallback(model: Any, visual: Any | None, collision: Any | None) -> tuple[Any, str]:
    """The geometry to draw and what it is: the visual meshes, else the collision geometry, else capsules."""
    for geometry, label in ((visual, "visual meshes"), (collision, "collision geometry")):
        if geometry is not None and geometry.ngeoms > 0:
            return geometry, label
    return capsules_from_inertias(model), "capsules from the link inertias (the URDF has no geometry)"


def scene_from_pinocchio(
    model: Any,
    geometry: Any,
    qs: np.ndarray,
    t: np.ndarray,
    geometry_source: str,
    max_faces: int = MAX_FACES,
    max_frames: int = MAX_FRAMES,
) -> Scene3D:
    """The scene of a run: each drawable geometry object's pose at each shown sample.

    Args:
        model: the Pinocchio model of the scene (support and robot).
        geometry: its geometry model (visual, collision or capsules).
        qs: the configurations (samples x nq).
        t: their times [s].
        geometry_source: what ``geometry`` is, shown on the page.
        max_faces: faces of all meshes together at most (each mesh decimated to its share).
        max_frames: frames at most.
    """
    objects, shapes, colors = [], [], []
    counts = [int(getattr(o.geometry, "num_tris", 0) or 0) for o in geometry.geometryObjects]
    total = max(sum(counts), 1)
    for i, obj in enumerate(geometry.geometryObjects):
        y_up = collada_y_up(str(getattr(obj, "meshPath", "")))
        share = max(MIN_FACES_PER_MESH, int(max_faces * counts[i] / total))
        shape = shape_of(obj.geometry, np.asarray(obj.meshScale, dtype=float), share, y_up)
        if shape is None:
            continue
        objects.append(i)
        shapes.append(shape)
        color = tuple(float(c) for c in obj.meshColor) if getattr(obj, "overrideMaterial", False) else DEFAULT_COLOR
        colors.append(color if any(c > 0 for c in color[:3]) else DEFAULT_COLOR)
    rows = frame_rows(len(t), max_frames)
    data = model.createData()
    gdata = geometry.createData()
    poses = np.zeros((len(rows), len(objects), 7))
    for k, row in enumerate(rows):
        pin.updateGeometryPlacements(model, data, geometry, gdata, qs[row])
        for n, i in enumerate(objects):
            placement = gdata.oMg[i]
            poses[k, n] = pin.SE3ToXYZQUAT(placement)
    names = [geometry.geometryObjects[i].name for i in objects]
    return Scene3D(shapes, colors, names, np.asarray(t)[rows], poses, geometry_source)
