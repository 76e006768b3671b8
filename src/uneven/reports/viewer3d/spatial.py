"""The 3D replay of a spatial run: the robot's URDF visuals on the scene's model, the support, the overlays.

The robot's visual geometry is read from its URDF by Pinocchio, reduced with the
same locked joints and appended to the support's stage exactly as
:func:`uneven.model.spatial.scene.build_scene` composes the dynamics model, so
the run's configurations place it; a test checks that the rebuilt model has the
scene's joints. The support is drawn as a box (the board or deck: its top on
the ``support_top`` frame; the ground: a slab under the soles). Overlays: the
robot's CoM and its vertical projection on the support's top plane, and each
foot's contact force as an arrow at its CoP.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from uneven.core.lazy import lazy_module
from uneven.reports.viewer3d.scene import (
    Arrow,
    Overlay,
    Scene3D,
    frame_rows,
    geometry_with_fallback,
    scene_from_pinocchio,
)

pin = lazy_module("pinocchio")

#: drawn length of a contact force arrow per newton [m/N]
FORCE_SCALE = 0.0015
#: colours (RGB in 0..1)
COM_COLOR, PROJECTION_COLOR = (0.85, 0.1, 0.1), (0.95, 0.55, 0.1)
FOOT_COLORS = ((0.1, 0.45, 0.85), (0.1, 0.65, 0.3))
SUPPORT_COLOR = (0.62, 0.48, 0.32, 1.0)


def _package_dirs(urdf: Path) -> list[str]:
    """Every ancestor of the URDF's folder: ``package://NAME/...`` resolves under one of them."""
    return [str(p) for p in Path(urdf).resolve().parents]


def robot_geometry(scene: Any, support: Any = None) -> tuple[Any, Any, str]:
    """The scene's model rebuilt with the robot's visual geometry: ``(model, geometry, what is shown)``.

    Falls back to the collision geometry, then to capsules from the inertias, and to the scene's own
    model (capsules) if the rebuilt model's joints differ from the scene's.
    """
    from uneven.core.files import read_input_text
    from uneven.model.spatial.scene import stage_model

    robot = scene.robot
    urdf = read_input_text(robot.files.urdf, "urdf", source=robot.files.label, key="robot.urdf")  # bounded, regular
    full = pin.buildModelFromXML(urdf, pin.JointModelFreeFlyer())
    geometries = {}
    for kind, label in ((pin.GeometryType.VISUAL, "visual meshes"), (pin.GeometryType.COLLISION, "collision geometry")):
        try:
            geometries[label] = pin.buildGeomFromUrdfString(
                full, urdf, kind, package_dirs=_package_dirs(robot.files.urdf)
            )
        except (RuntimeError, ValueError, OSError):
            geometries[label] = None
    ids = sorted(full.getJointId(name) for name in robot.locked)
    q_full = pin.neutral(full)
    for name, value in robot.locked.items():
        q_full[full.joints[full.getJointId(name)].idx_q] = value
    usable = [g for g in geometries.values() if g is not None]
    if ids:
        reduced, reduced_geometries = pin.buildReducedModel(full, usable, ids, q_full)
    else:
        reduced, reduced_geometries = full, usable
    geometry, source = geometry_with_fallback(
        reduced,
        reduced_geometries[0] if geometries["visual meshes"] is not None else None,
        reduced_geometries[-1] if geometries["collision geometry"] is not None else None,
    )
    if source == "collision geometry" and geometries["visual meshes"] is not None:
        source = "visual meshes"  # only one geometry model kept: the visual one
    stage = stage_model(scene.stage)
    support_geometry = _support_geometry(scene, stage, support)
    model, composed = pin.appendModel(stage, reduced, support_geometry, geometry, 0, pin.SE3.Identity())
    if model.nq != scene.model.nq or list(model.names) != list(scene.model.names):
        capsules, _ = geometry_with_fallback(scene.model, None, None)
        return scene.model, capsules, "capsules from the link inertias (the rebuilt model differs from the scene's)"
    return model, composed, source


def _support_geometry(scene: Any, stage_pin_model: Any, support: Any = None) -> Any:
    """The stage's geometry: the board or deck as a box under its top frame, or a slab of ground."""
    import coal

    geometry = pin.GeometryModel()
    stage = scene.stage
    length, width, thickness = _support_size(scene, support)
    top = stage.top
    centre = top * pin.SE3(np.eye(3), np.array([0.0, 0.0, -0.5 * thickness]))
    if stage.joints:
        parent = len(stage.joints)  # the stage's last joint (joint 0 is the universe)
        frame = stage_pin_model.getFrameId(stage.joints[-1].name)
        placement = centre
    else:
        parent, frame = 0, 0
        placement = stage.placement * centre
    box = pin.GeometryObject("support", parent, frame, placement, coal.Box(length, width, thickness))
    box.meshColor = np.array(SUPPORT_COLOR)
    box.overrideMaterial = True
    geometry.addGeometryObject(box)
    return geometry


def _support_size(scene: Any, support: Any = None) -> tuple[float, float, float]:
    """Length, width and thickness of the drawn support [m] (the support's own keys where it has them)."""
    for owner in (support, scene.stage):
        length = getattr(owner, "length", None)
        width = getattr(owner, "width", None)
        thickness = getattr(owner, "thickness", None)
        if length and width:
            return float(length), float(width), float(thickness or 0.02)
    return 1.2, 1.0, 0.02


def spatial_scene(result: Any) -> Scene3D:
    """The 3D scene of a :class:`~uneven.studies.spatial_run.SpatialRunResult`."""
    scene = result.setup.scene
    traj = result.trajectory
    model, geometry, source = robot_geometry(scene, result.setup.support)
    drawn = scene_from_pinocchio(model, geometry, traj.q, traj.t, source)
    rows = frame_rows(len(traj.t))
    data = scene.model.createData()
    com = np.asarray(traj.com)[rows]
    projection, origins, vectors = [], [[], []], [[], []]
    for row in rows:
        pin.framesForwardKinematics(scene.model, data, traj.q[row])
        top = data.oMf[scene.top_frame]
        # the CoM projected along the world's vertical onto the support's top plane
        n = top.rotation[:, 2]
        c = traj.com[row]
        s = float(n @ (top.translation - c)) / float(n[2]) if abs(n[2]) > 1e-9 else 0.0
        projection.append(c + s * np.array([0.0, 0.0, 1.0]))
        for side in (0, 1):
            sole = data.oMf[scene.sole_frames[side]]
            cop = np.array([traj.cop[row, side, 0], traj.cop[row, side, 1], 0.0])
            origins[side].append(sole.act(np.nan_to_num(cop)))
            vectors[side].append(sole.rotation @ np.asarray(traj.force[row, side]))
    points = [
        Overlay("CoM", com, COM_COLOR, 0.025),
        Overlay("CoM projection", np.array(projection), PROJECTION_COLOR, 0.015),
    ]
    arrows = [
        Arrow(
            f"{('left', 'right')[side]} foot force",
            np.array(origins[side]),
            np.array(vectors[side]),
            FOOT_COLORS[side],
            FORCE_SCALE,
        )
        for side in (0, 1)
    ]
    events = [(float(e.time), str(e.name)) for e in traj.events]
    failure = result.summary.get("failure")
    if failure:
        events.append((float(failure["time"]), f"stopped: {failure['reason']} ({failure.get('where', '')})"))
    return Scene3D(drawn.shapes, drawn.colors, drawn.names, drawn.t, drawn.poses, source, points, arrows, events)


def spatial_title(result: Any) -> str:
    """What ran: scenario, robot, support, controller and every override."""
    sc = result.scenario
    r = sc.resolved
    text = f"{sc.name}: {sc.robot.name} on {r['support']['type']}, controller {r['controller']['type']}"
    return text + "".join(f", --set {o}" for o in getattr(sc, "overrides", ()))
