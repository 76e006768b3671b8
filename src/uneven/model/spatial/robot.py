r"""A whole URDF humanoid with a floating base, loaded with Pinocchio.

A :class:`SpatialRobot` is the URDF's kinematic tree under a free-flyer root
joint (``root_joint``: base position [m] and unit quaternion ``(x, y, z, w)``
in ``q``, base twist in the base frame in ``v``), with some joints locked
(removed from the model by ``pinocchio.buildReducedModel`` at given values),
two named sole frames with their rectangles (:mod:`uneven.model.spatial.feet`)
and a reference posture (the robot's SRDF ``half_sitting`` or another named
configuration, or joint values).

``example-robot-data:NAME`` names a robot of the ``example-robot-data``
package (talos, g1, icub, romeo and every other robot it ships); its URDF
and SRDF are found from the package's own loader table, whichever version of
the package is installed.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from uneven.core import config as cfg
from uneven.core.errors import InputError
from uneven.core.lazy import lazy_module
from uneven.model.spatial.feet import Sole, sole_from_urdf

pin = lazy_module("pinocchio")  # imported on first use

#: a package reference ``example-robot-data:NAME``
ERD_PREFIX = "example-robot-data:"
#: gravitational acceleration [m/s^2], along ``-z``
GRAVITY = 9.81


@dataclass(frozen=True)
class RobotFiles:
    """Where a robot's description lives.

    Attributes:
        urdf: the URDF file.
        srdf: its SRDF (reference configurations), or None.
        reference: the name of its reference posture in the SRDF (e.g. ``half_sitting``), or None.
        label: how the robot was named (``example-robot-data:talos`` or the path).
    """

    urdf: Path
    srdf: Path | None
    reference: str | None
    label: str


def resolve_files(ref: str, base: Path | None = None, where: cfg.Source = "robot") -> RobotFiles:
    """The URDF (and SRDF) of ``ref``: a path (relative to ``base``) or ``example-robot-data:NAME``.

    Raises:
        InputError: unknown package robot, package not installed, or no such file.
    """
    if not ref.startswith(ERD_PREFIX):
        path = Path(ref).expanduser()
        if not path.is_absolute() and base is not None:
            path = base / path
        if not path.is_file():
            raise InputError(
                cfg.where(where, "robot.urdf"),
                "robot.urdf",
                ref,
                f"an existing URDF file (looked for {path.resolve()})",
            )
        return RobotFiles(path.resolve(), None, None, ref)
    from uneven.model import erd  # the data package's own files: no loaders needed

    name = ref[len(ERD_PREFIX) :]
    try:
        urdf = erd.urdf_path(name)
        srdf, posture = erd.srdf_and_posture(name)
    except erd.NotInstalled:
        raise InputError(
            cfg.where(where, "robot.urdf"),
            "robot.urdf",
            ref,
            "an installed example-robot-data (pip install 'uneven[robots]')",
        ) from None
    if urdf is None:
        known = ", ".join(erd.known_robots())
        raise InputError(
            cfg.where(where, "robot.urdf"), "robot.urdf", ref, f"example-robot-data:NAME with NAME one of: {known}"
        )
    return RobotFiles(urdf, srdf, posture if srdf is not None else None, ref)


def _build(files: RobotFiles) -> pin.Model:
    """Pinocchio's free-flyer model of the URDF; the parser's own stderr goes into the one-line error."""
    from uneven.core.files import read_input_text

    text = read_input_text(files.urdf, "urdf", source=files.label, key="robot.urdf")  # a bounded regular file
    with tempfile.TemporaryFile() as err:
        saved = os.dup(2)
        os.dup2(err.fileno(), 2)
        try:
            model = pin.buildModelFromXML(text, pin.JointModelFreeFlyer())
            reason = None
        except Exception as exc:  # Pinocchio raises ValueError/RuntimeError
            reason = str(exc).strip() or type(exc).__name__
        finally:
            os.dup2(saved, 2)
            os.close(saved)
    if reason is not None:
        raise InputError(files.label, "robot.urdf", str(files.urdf), f"a URDF that Pinocchio can parse ({reason})")
    model.gravity = pin.Motion(np.array([0.0, 0.0, -GRAVITY]), np.zeros(3))
    return model


@dataclass(frozen=True, eq=False)
class SpatialRobot:
    """A floating-base robot: the reduced Pinocchio model, its feet and its reference posture.

    Attributes:
        name: a label for outputs.
        model: the free-flyer model with the locked joints removed (root joint first).
        feet: the left and right soles.
        reference: the reference configuration of ``model`` (base at the origin, level) [m, -, rad].
        locked: every locked joint and its value [rad or m].
        files: where the robot came from.
    """

    name: str
    model: pin.Model
    feet: tuple[Sole, Sole]
    reference: np.ndarray
    locked: Mapping[str, float]
    files: RobotFiles
    joint_names: tuple[str, ...] = field(default=())

    @property
    def mass(self) -> float:
        """Total mass [kg]."""
        return float(sum(inertia.mass for inertia in self.model.inertias))


def _posture(
    model: pin.Model, files: RobotFiles, posture: str | Mapping[str, float] | None, where: cfg.Source
) -> np.ndarray:
    """The full model's reference configuration: a named SRDF posture, or joint values over the neutral one."""
    q = pin.neutral(model)
    if posture is None:
        posture = files.reference if files.srdf is not None else {}
    if isinstance(posture, str):
        names: list[str] = []
        if files.srdf is not None:
            pin.loadReferenceConfigurations(model, str(files.srdf), False)
            names = [entry.key() for entry in model.referenceConfigurations]
        if posture not in names:
            raise InputError(
                cfg.where(where, "robot.posture"),
                "robot.posture",
                posture,
                f"a posture of {files.srdf or 'the robot (it has no SRDF)'}: "
                f"{', '.join(names) or 'none; give joint values { JOINT = rad }'}",
            )
        return np.array(model.referenceConfigurations[posture]).copy()
    for joint, value in posture.items():
        jid = _joint_id(model, joint, where, "posture")
        q[model.joints[jid].idx_q] = float(value)
    return q


def _joint_id(model: pin.Model, joint: str, where: cfg.Source, key: str) -> int:
    if not model.existJointName(joint) or joint in ("universe", "root_joint"):
        names = [n for n in model.names[2:]]
        shown = ", ".join(names[:12]) + (f", ... ({len(names)} in all)" if len(names) > 12 else "")
        raise InputError(cfg.where(where, f"robot.{key}"), f"robot.{key}", joint, f"a joint of the URDF: {shown}")
    jid = model.getJointId(joint)
    if model.joints[jid].nq != 1:
        raise InputError(
            cfg.where(where, f"robot.{key}"),
            f"robot.{key}",
            joint,
            "a one-degree-of-freedom joint (revolute or prismatic)",
        )
    return jid


def load_spatial_robot(
    urdf: str,
    feet: tuple[str, str],
    *,
    lock: Sequence[str] | Mapping[str, float] = (),
    posture: str | Mapping[str, float] | None = None,
    soles: Mapping[str, Sequence[float]] | None = None,
    name: str | None = None,
    base: Path | None = None,
    where: cfg.Source = "robot",
) -> SpatialRobot:
    """Load a URDF with a floating base, lock joints and find the soles.

    Args:
        urdf: a URDF path (relative to ``base``) or ``example-robot-data:NAME``.
        feet: the left and right sole frames (a frame of the URDF whose ``z`` axis is the sole's
            normal, pointing out of the foot, and whose origin is on the sole plane or above it).
        lock: joints to lock: a list (locked at their reference posture value) or ``{joint: value}``
            [rad or m].
        posture: the reference posture: an SRDF name (default: the robot's reference, e.g.
            ``half_sitting``) or ``{joint: value}`` [rad] over the neutral configuration.
        soles: per foot frame, its rectangle ``[x_min, x_max, y_min, y_max]`` [m] in the sole frame,
            where the URDF has no collision boxes or spheres under that frame.
        name: a label (default: the URDF's robot name).
        base: the directory relative paths are taken from.
        where: the scenario file (or a function of the key, as :data:`uneven.core.config.Source`), for messages.

    Raises:
        InputError: the URDF does not load, a foot frame or a locked joint does not exist, a sole has
            no rectangle.
    """
    files = resolve_files(urdf, base, where=where)
    full = _build(files)
    for side, frame in zip(("left", "right"), feet, strict=True):
        if not full.existFrame(frame):
            candidates = [f.name for f in full.frames if any(s in f.name.lower() for s in ("sole", "foot", "ankle"))]
            raise InputError(
                cfg.where(where, f"robot.feet.{side}"),
                f"robot.feet.{side}",
                frame,
                f"a frame of {files.label}; frames near the feet: {', '.join(candidates)}",
            )
    q_full = _posture(full, files, posture, where)
    if isinstance(lock, Mapping):
        values = {str(k): float(v) for k, v in lock.items()}
    else:
        values = {}
        for joint in lock:
            jid = _joint_id(full, joint, where, "lock")
            values[joint] = float(q_full[full.joints[jid].idx_q])
    ids = []
    for joint, value in values.items():
        jid = _joint_id(full, joint, where, "lock")
        q_full[full.joints[jid].idx_q] = value
        ids.append(jid)
    model = pin.buildReducedModel(full, sorted(ids), q_full) if ids else full
    model.gravity = full.gravity
    reference = _reduce_configuration(full, model, q_full)
    reference[:7] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]
    given = dict(soles or {})
    pair = tuple(
        sole_from_urdf(model, files.urdf, frame, given.get(frame), where, side)
        for side, frame in zip(("left", "right"), feet, strict=True)
    )
    return SpatialRobot(
        name=name or full.name,
        model=model,
        feet=pair,  # type: ignore[arg-type]
        reference=reference,
        locked=values,
        files=files,
        joint_names=tuple(model.names[2:]),
    )


def _reduce_configuration(full: pin.Model, reduced: pin.Model, q_full: np.ndarray) -> np.ndarray:
    """The entries of a full configuration that the reduced model keeps."""
    q = pin.neutral(reduced)
    for jid in range(1, reduced.njoints):
        joint = reduced.joints[jid]
        src = full.joints[full.getJointId(reduced.names[jid])]
        q[joint.idx_q : joint.idx_q + joint.nq] = q_full[src.idx_q : src.idx_q + src.nq]
    return q


def degrees(values: Mapping[str, float]) -> dict[str, float]:
    """``{joint: deg}`` to ``{joint: rad}``."""
    return {k: math.radians(v) for k, v in values.items()}
