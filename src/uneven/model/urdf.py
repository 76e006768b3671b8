r"""A URDF humanoid reduced to an exact planar chain standing on one contact point.

The URDF is loaded with Pinocchio (``pinocchio.buildModelFromUrdf``). The
contact frame ``FRAME`` (a link or frame whose origin is the contact point,
e.g. a sole) defines the sagittal plane: its ``x`` axis forward, its ``z``
axis up, its ``y`` axis normal to the plane. The kept joints ``J1..JN`` are
listed from the foot upward; the chain may run against the URDF's
parent -> child direction (a leg of a pelvis-rooted URDF does). Every other
joint is locked at its zero (neutral) position or at ``--lock JOINT=RAD``.
Cutting the kinematic tree at the kept joints leaves ``N + 1`` rigid parts:
the foot (the part holding the contact frame), the part between ``J1`` and
``J2``, ..., the part beyond ``JN``; each part's bodies are lumped into one
rigid inertia with Pinocchio's inertia algebra (``SE3.act`` on
``pin.Inertia``, then ``+``).

Every kept joint must turn about the contact frame's ``y`` axis, to within an
angle ``axis_tol`` (default :data:`AXIS_TOL`, 1e-4 rad: URDFs print angles
rounded, e.g. iCub's ``rpy = 3.14159`` and ``1.5708``, which leave its left leg's axes 2.7e-6 to 1.1e-5 rad off;
the measured largest misalignment is kept in :attr:`Reduction.misalignment` and
written into the robot file's comments). Then planar motion of the chain (contact point and joints
moving in the sagittal plane) is exactly the 3D model's motion with the other
joints held, so the chain's mass matrix, gravity, CoM and energies equal the
3D model's: only each part's mass, its CoM's ``(x, z)`` and its inertia about
``y`` through the CoM enter; lateral CoM offsets and products of inertia do not.

Chain geometry, in the contact frame with the locked configuration and every
kept joint at zero: the foot vector runs from the contact point to ``J1``'s
axis, link ``k`` from ``Jk``'s axis to ``J(k+1)``'s, the last link from
``JN``'s axis towards its own CoM (a zero-length link takes the previous
link's direction, the foot ``+z``). Each link's CoM is written as
``[along, normal]``. The foot angle at which the contact frame is at its zero
orientation is ``foot_flat_phi``; the relative angle of link ``k`` at zero is
the joint's ``offset``; ``sign`` is ``-1`` when the joint's axis points along
``+y`` with the chain going parent -> child (a positive URDF angle then turns
the upper link clockwise in the x-z plane), and flips when the chain runs
child -> parent:

.. math::

    \theta_k = \mathrm{sign}_k\, q_{k} + \mathrm{offset}_k

URDF position limits map through the same formula; effort limits become
torque limits.
"""

from __future__ import annotations

import functools
import math
import os
import re
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from uneven.core import config as cfg
from uneven.core import textsafe
from uneven.core.errors import FileSystemError, InputError, OutputExistsError
from uneven.model.planar import plane_rotation
from uneven.model.robot import RESERVED_NAMES, Joint, Link, Robot

#: default largest angle [rad] between a kept joint's axis and the sagittal normal (contact frame ``y``): it
#: accepts the rounding of printed angles (iCub's rpy = 3.14159, 1.5708 leave its left hip pitch axis 1.1e-5 rad
#: off) and refuses a real tilt
AXIS_TOL = 1e-4
#: below this [m] a link has no direction of its own
LENGTH_TOL = 1e-12
#: URDF limits at or beyond this magnitude mean "none" [rad, N m]
NO_LIMIT = 1e10
#: most links (and most joints) of a URDF read [-]
MAX_URDF_LINKS = 1000
#: a package reference ``example-robot-data:NAME``
ERD_PREFIX = "example-robot-data:"
#: first line of every robot file this module writes, with the SHA-256 of the rest (such a file may be replaced)
HEADER = "# Planar chain written by `uneven import-urdf`"
#: the revolute joint kinds a kept joint may be
REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}


@dataclass(frozen=True)
class Reduction:
    """A URDF reduced to a planar chain.

    Attributes:
        robot: the chain (joint names are the URDF's).
        urdf: the URDF file [path].
        contact: the contact frame's name.
        joints: the kept joints, foot upward.
        locked: every other 1-DoF joint and the value it is locked at [rad or m].
        lumped: per link, the URDF bodies lumped into it.
        reversed: per kept joint, whether the chain runs child -> parent through it.
        misalignment: per kept joint, the angle between its axis and the sagittal normal [rad] (0 for an exact
            URDF; at most the reduction's ``axis_tol``). The chain takes each axis as the normal, so the planar
            dynamics differ from the 3D model's by terms of this order.
        axis_tol: the tolerance the axes were checked to [rad].
    """

    robot: Robot
    urdf: str
    contact: str
    joints: tuple[str, ...]
    locked: dict[str, float]
    lumped: tuple[tuple[str, ...], ...]
    reversed: tuple[bool, ...]
    misalignment: tuple[float, ...] = ()
    axis_tol: float = AXIS_TOL


def resolve_urdf(ref: str, base: Path | None = None) -> Path:
    """The URDF file of ``ref``: a path (relative to ``base``) or ``example-robot-data:NAME``.

    Raises:
        InputError: unknown package robot, package not installed, or no such file.
    """
    if ref.startswith(ERD_PREFIX):
        from uneven.model import erd

        name = ref[len(ERD_PREFIX) :]
        try:
            found = erd.urdf_path(name)
        except erd.NotInstalled:
            raise InputError(
                ref, "urdf", ref, "an installed example-robot-data (pip install 'uneven[robots]')"
            ) from None
        if found is None:
            raise InputError(
                ref, "urdf", ref, f"example-robot-data:NAME with NAME one of: {', '.join(erd.known_robots())}"
            )
        return found
    path = Path(ref)
    if not path.is_absolute() and base is not None:
        path = base / path
    return path


def _load(path: Path):
    """Pinocchio's model of the URDF; the URDF parser's own stderr lines go into the one-line error.

    The file is read once by :func:`uneven.core.files.read_input` (a bounded regular file) and its
    links and joints counted (at most :data:`MAX_URDF_LINKS` each) before Pinocchio parses the text.
    """
    import pinocchio as pin

    from uneven.core.files import read_input_text

    text = read_input_text(path, "urdf")
    for tag in ("link", "joint"):
        count = len(re.findall(rf"<{tag}[\s/>]", text))
        if count > MAX_URDF_LINKS:
            raise InputError(str(path), "<file>", f"{count} {tag}s", f"a URDF of at most {MAX_URDF_LINKS} {tag}s")
    with tempfile.TemporaryFile() as err:
        saved = os.dup(2)
        os.dup2(err.fileno(), 2)
        try:
            return pin.buildModelFromXML(text)
        except Exception as exc:  # Pinocchio raises ValueError/RuntimeError
            reason = str(exc).strip() or type(exc).__name__
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        err.seek(0)
        parser = " ".join(err.read(4096).decode(errors="replace").split())
    detail = textsafe.short(f"{reason}; parser: {parser}" if parser else reason, 300)
    raise InputError(str(path), "<file>", "<unparsable>", f"a URDF that Pinocchio can parse ({detail})")


def _names(names: Sequence[str], limit: int = 12) -> str:
    shown = ", ".join(names[:limit])
    return shown + (f", ... ({len(names)} in all)" if len(names) > limit else "")


def reduce_urdf(
    urdf: str | Path,
    contact: str,
    joints: Sequence[str],
    name: str,
    lock: Mapping[str, float] | None = None,
    keys: Mapping[str, str] | None = None,
    axis_tol: float = AXIS_TOL,
) -> Reduction:
    """Reduce a URDF to a planar chain on ``contact`` with the kept ``joints`` (foot upward).

    Args:
        urdf: the URDF file.
        contact: frame (link or frame) whose origin is the contact point.
        joints: kept joints, from the foot upward.
        name: the robot's name.
        lock: joints locked at a value other than zero [rad, m].
        keys: how errors name the items (defaults ``contact``, ``joints``, ``lock``).
        axis_tol: largest accepted angle between a kept joint's axis and the sagittal normal [rad].

    Raises:
        InputError: unparsable URDF, missing frame or joint, joints that do not
            form a path from the contact, a kept joint whose axis is not the
            sagittal normal; the message names the file and the item.
    """
    import pinocchio as pin

    key = {"contact": "contact", "joints": "joints", "lock": "lock", **(keys or {})}
    path = Path(urdf)
    src = str(path)
    model = _load(path)
    lock = dict(lock or {})
    if not model.existFrame(contact):
        frames = [f.name for f in model.frames if f.type in (pin.FrameType.BODY, pin.FrameType.OP_FRAME)]
        raise InputError(src, key["contact"], contact, f"a link or frame of the URDF: {_names(frames)}")
    all_joints = [model.names[j] for j in range(1, model.njoints)]
    if not joints:
        raise InputError(src, key["joints"], list(joints), "at least one joint name")
    ids: list[int] = []
    for i, jname in enumerate(joints):
        if not model.existJointName(jname):
            raise InputError(src, f"{key['joints']}[{i}]", jname, f"a joint of the URDF: {_names(all_joints)}")
        jid = model.getJointId(jname)
        if model.joints[jid].shortname() not in REVOLUTE:
            raise InputError(src, f"{key['joints']}[{i}]", jname, "a revolute joint (one angle, not continuous)")
        if jid in ids:
            raise InputError(src, f"{key['joints']}[{i}]", jname, "a joint not listed twice")
        ids.append(jid)
    q = pin.neutral(model)
    for jname, value in lock.items():
        lk = f"{key['lock']}.{jname}"
        if not model.existJointName(jname):
            raise InputError(src, lk, value, f"a joint of the URDF: {_names(all_joints)}")
        jid = model.getJointId(jname)
        if jid in ids:
            raise InputError(src, lk, value, "a joint that is not kept (kept joints move)")
        if model.joints[jid].nq != 1 or not math.isfinite(value):
            raise InputError(src, lk, value, "a finite value [rad or m] of a one-coordinate joint")
        q[model.joints[jid].idx_q] = value
    locked = {
        model.names[j]: float(q[model.joints[j].idx_q])
        for j in range(1, model.njoints)
        if j not in ids and model.joints[j].nq == 1
    }

    data = model.createData()
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    fid = model.getFrameId(contact)
    cMo = data.oMf[fid].inverse()
    in_contact = [cMo * data.oMi[j] for j in range(model.njoints)]

    parts = _parts(model, ids)
    root = parts[model.frames[fid].parentJoint]
    order, reversed_ = [root], []
    for i, (jname, jid) in enumerate(zip(joints, ids, strict=True)):
        below, above = parts[model.parents[jid]], parts[jid]
        if below == order[-1]:
            reversed_.append(False)
            order.append(above)
        elif above == order[-1]:
            reversed_.append(True)
            order.append(below)
        else:
            previous = f"joint {joints[i - 1]}" if i else f"contact frame {contact}"
            raise InputError(
                src,
                f"{key['joints']}[{i}]",
                jname,
                f"a joint on the body that carries {previous}: the kept joints must form a path from the "
                "contact, listed foot upward",
            )

    # axes: each kept joint must turn about the contact frame's y
    pin.computeJointJacobians(model, data, q)
    signs, misalignment = [], []
    for i, (jname, jid) in enumerate(zip(joints, ids, strict=True)):
        J = pin.getJointJacobian(model, data, jid, pin.ReferenceFrame.LOCAL)
        axis = in_contact[jid].rotation @ J[3:, model.joints[jid].idx_v]
        axis = axis / np.linalg.norm(axis)
        off = float(math.asin(min(1.0, float(np.linalg.norm(np.cross(axis, [0.0, 1.0, 0.0]))))))
        if off > axis_tol:
            shown = "[" + ", ".join(f"{a:.6g}" for a in axis) + "]"
            raise InputError(
                src,
                f"{key['joints']}[{i}]",
                jname,
                f"a joint turning about +-y of {contact}, normal to the sagittal x-z plane (within {axis_tol:g} rad); "
                f"its axis is {shown} in that frame, {off:.3g} rad off, so the planar reduction would not be exact",
            )
        misalignment.append(off)
        # +y axis, chain parent -> child: a positive angle turns the upper link clockwise
        signs.append((-1 if axis[1] > 0 else 1) * (-1 if reversed_[i] else 1))

    points = [np.zeros(2)] + [in_contact[jid].translation[[0, 2]] for jid in ids]
    inertias = []
    for part in order:
        total = pin.Inertia.Zero()
        for j in range(model.njoints):
            if parts[j] == part:
                total += in_contact[j].act(model.inertias[j])
        inertias.append(total)
    heading = math.pi / 2
    headings = []
    for k in range(len(order)):
        start = points[k]
        end = points[k + 1] if k + 1 < len(points) else inertias[k].lever[[0, 2]]
        d = end - start
        if np.linalg.norm(d) > LENGTH_TOL:
            heading = math.atan2(d[1], d[0])
        headings.append(heading)

    links = []
    lumped = []
    bodies = [f for f in model.frames if f.type == pin.FrameType.BODY]
    for k, part in enumerate(order):
        frame = pin.SE3(plane_rotation(headings[k]), np.array([points[k][0], 0.0, points[k][1]]))
        local = frame.actInv(inertias[k])
        members = tuple(f.name for f in bodies if parts[f.parentJoint] == part)
        lumped.append(members)
        end = points[k + 1] if k + 1 < len(points) else inertias[k].lever[[0, 2]]
        length = float(np.hypot(*(end - points[k])))
        links.append(
            Link(
                name=_link_name(k, model, ids, reversed_, fid, members, part == parts[0]),
                mass=float(local.mass),
                length=length,
                com=float(local.lever[0]),
                com_normal=float(local.lever[2]),
                inertia=float(local.inertia[1, 1]),
            )
        )
    links = _unique_names(links, [chain_name(j) for j in joints])

    chain_joints = []
    for i, (jname, jid) in enumerate(zip(joints, ids, strict=True)):
        offset = _wrap(headings[i + 1] - headings[i])
        sign = signs[i]
        iq, iv = model.joints[jid].idx_q, model.joints[jid].idx_v
        lo, hi = float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])
        lower = upper = None
        if abs(lo) < NO_LIMIT and abs(hi) < NO_LIMIT and lo < hi:
            ends = sorted((sign * lo + offset, sign * hi + offset))
            lower, upper = ends
        effort = float(model.effortLimit[iv])
        chain_joints.append(
            Joint(
                name=chain_name(jname),
                lower=lower,
                upper=upper,
                torque_limit=effort if 0.0 < effort < NO_LIMIT else None,
                sign=sign,
                offset=offset,
                urdf_joint=jname,
            )
        )
    # not pin.computeTotalMass: a fixed-base model keeps its root link's inertia on the universe, which it skips
    total_mass = float(sum(i.mass for i in inertias))
    robot = Robot(
        name=name,
        links=tuple(links),
        joints=tuple(chain_joints),
        description=f"{path.name} on {contact}: {', '.join(joints)} kept, {total_mass:.4g} kg",
        source=src,
        foot_flat_phi=headings[0],
        origin=f"{path.name} (contact {contact}; kept {', '.join(joints)})",
    )
    return Reduction(
        robot=robot,
        urdf=src,
        contact=contact,
        joints=tuple(joints),
        locked=locked,
        lumped=tuple(lumped),
        reversed=tuple(reversed_),
        misalignment=tuple(misalignment),
        axis_tol=axis_tol,
    )


def _parts(model, kept: Sequence[int]) -> list[int]:
    """For every Pinocchio joint (0 = universe), the id of its rigid part once the kept joints are cut."""
    part = list(range(model.njoints))

    def find(j: int) -> int:
        while part[j] != j:
            part[j] = part[part[j]]
            j = part[j]
        return j

    for j in range(1, model.njoints):
        if j not in kept:
            part[find(j)] = find(model.parents[j])
    return [find(j) for j in range(model.njoints)]


def _link_name(
    k: int, model, ids: Sequence[int], reversed_: Sequence[bool], contact_id: int, members, holds_root: bool
) -> str:
    """The URDF body that the chain enters link ``k`` through (the foot: the contact's body)."""
    if k == 0:
        wanted = model.frames[contact_id].parentJoint
    elif holds_root:
        wanted = 0  # the part that holds the URDF's root is named after the root link
    else:
        wanted = model.parents[ids[k - 1]] if reversed_[k - 1] else ids[k - 1]
    for f in model.frames:
        if f.parentJoint == wanted and f.name in members:
            return f.name
    return members[0] if members else f"link{k}"


def chain_name(name: str) -> str:
    """A URDF name made a valid chain name (:data:`uneven.model.robot.NAME_PATTERN`, not reserved)."""
    clean = re.sub(r"[^A-Za-z0-9_]+", "_", name).strip("_") or "link"
    if clean[0].isdigit():
        clean = "_" + clean
    return clean + "_link" if clean in RESERVED_NAMES else clean


def _unique_names(links: list[Link], joints: Sequence[str]) -> list[Link]:
    used = set(joints)
    out = []
    for k, link in enumerate(links):
        name = chain_name(link.name)
        if name in used:
            name = f"{name}_{k}"
        used.add(name)
        out.append(replace(link, name=name))
    return out


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


# --- a URDF where a robot is accepted ----------------------------------------------
#: keys of a scenario's ``robot = { urdf = ..., ... }`` table
TABLE_KEYS = {"urdf", "contact", "joints", "lock", "name"}


def robot_from_table(table: Mapping[str, Any], source: str, base: Path | None) -> Robot:
    """The chain of a scenario's ``robot = { urdf, contact, joints, lock, name }`` table.

    Args:
        table: ``urdf`` (path relative to ``base``, or ``example-robot-data:NAME``),
            ``contact`` (frame), ``joints`` (kept joints, foot upward), optional
            ``lock`` (joint -> value [rad]) and ``name`` (default: the URDF's stem).
        source: the scenario file, for messages.
        base: folder that relative URDF paths start from.
    """
    cfg.check_keys(source, table, "robot", TABLE_KEYS, {"urdf", "contact", "joints"})
    ref = cfg.text(source, "robot.urdf", table["urdf"])
    contact = cfg.text(source, "robot.contact", table["contact"])
    joints = table["joints"]
    if not isinstance(joints, list) or not joints or not all(isinstance(j, str) and j for j in joints):
        raise cfg.fail(source, "robot.joints", joints, "a list of joint names of the URDF, from the foot upward")
    lock = cfg.check_keys(source, table.get("lock", {}), "robot.lock", set(table.get("lock", {}) or {}))
    locks = {k: cfg.number(source, f"robot.lock.{k}", v) for k, v in lock.items()}
    path = resolve_urdf(ref, base)
    name = cfg.text(source, "robot.name", table.get("name", path.stem))
    stamp = path.stat().st_mtime_ns if path.is_file() else 0
    keys = {"contact": "robot.contact", "joints": "robot.joints", "lock": "robot.lock"}
    locks_items = tuple(sorted(locks.items()))
    return _cached_reduction(str(path), stamp, contact, tuple(joints), locks_items, name, tuple(keys.items()))


@functools.lru_cache(maxsize=32)
def _cached_reduction(
    path: str, stamp: int, contact: str, joints: tuple[str, ...], locks: tuple, name: str, keys_items: Any
) -> Robot:
    return reduce_urdf(path, contact, joints, name, dict(locks), dict(keys_items)).robot


# --- the robot file ------------------------------------------------------------
def _num(x: float) -> str:
    return repr(float(x))


def robot_toml(reduction: Reduction, label: str | None = None) -> str:
    """The chain as a commented robot TOML (every number at full precision).

    Args:
        reduction: the reduced URDF.
        label: how the URDF was named (e.g. ``example-robot-data:talos``), if not by its path.
    """
    r = reduction.robot
    named = f"{label} = {reduction.urdf}" if label and label != reduction.urdf else reduction.urdf
    lines = [
        f"# source URDF: {_c(named)}",
        f"# contact frame: {_c(reduction.contact)} (its origin is the contact point; x forward, z up)",
        f"# kept joints, foot upward: {_c(', '.join(reduction.joints))}",
        "# locked joints [rad or m]: "
        + (_c(", ".join(f"{k}={v:g}" for k, v in reduction.locked.items())) if reduction.locked else "none"),
        f"# total mass: {r.total_mass:.6f} kg (the whole URDF; every body is lumped into a link)",
        "# Units: mass [kg], length [m], com [m] = [along the link, along its counter-clockwise normal] from the",
        "# proximal joint (the contact point for the foot), inertia [kg m^2] about the CoM, out of plane.",
        "# theta = sign * q_urdf + offset: the chain's relative angle from the URDF joint coordinate.",
        f"# kept joints' axes off the sagittal normal (y of {reduction.contact}) [rad], accepted up to "
        f"{reduction.axis_tol:g} rad: "
        + ", ".join(f"{j}={m:.3g}" for j, m in zip(reduction.joints, reduction.misalignment, strict=True)),
        f"name = {_q(r.name)}",
        f"description = {_q(r.description)}",
        f"source = {_q(r.origin)}",
        f"foot_flat_phi_deg = {_num(math.degrees(r.foot_flat_phi or 0.0))}  # foot angle with the sole flat",
        "",
    ]
    for k, (link, members) in enumerate(zip(r.links, reduction.lumped, strict=True)):
        role = "foot: contact -> first joint" if k == 0 else f"after joint {r.joints[k - 1].name}"
        lines += [
            f"[[links]]  # {k}: {role}",
            f"# lumped URDF bodies: {_c(', '.join(members)) if members else 'none'}",
            f"name = {_q(link.name)}",
            f"mass = {_num(link.mass)}",
            f"length = {_num(link.length)}",
            f"com = [{_num(link.com)}, {_num(link.com_normal)}]",
            f"inertia = {_num(link.inertia)}",
            "",
        ]
    for joint, rev in zip(r.joints, reduction.reversed, strict=True):
        direction = "child -> parent" if rev else "parent -> child"
        lines += [f"[[joints]]  # chain runs {direction} through it", f"name = {_q(joint.name)}"]
        lines += [f"urdf_joint = {_q(joint.urdf_joint or joint.name)}", f"sign = {joint.sign}"]
        lines.append(f"offset_deg = {_num(math.degrees(joint.offset))}")
        if joint.lower is not None and joint.upper is not None:
            lines.append(f"lower_deg = {_num(math.degrees(joint.lower))}  # URDF position limits, in theta")
            lines.append(f"upper_deg = {_num(math.degrees(joint.upper))}")
        if joint.torque_limit is not None:
            lines.append(f"torque_limit = {_num(joint.torque_limit)}  # URDF effort limit [N m]")
        lines.append("")
    from uneven.core.files import signed_text

    return signed_text(HEADER + " ({sha256} of the lines below)", "\n".join(lines))


_q = textsafe.toml_string
_c = textsafe.toml_comment


def check_robot_target(out: Path, overwrite: bool = False) -> None:
    """Refuse a robot-file target ``uneven import-urdf`` may not write, before any work.

    Only a regular file this module wrote and nobody edited since (its first
    line is :data:`HEADER` with the SHA-256 of the rest) is replaced, and only
    with ``overwrite``; a directory, a link (also a dangling one), a FIFO or a
    device is refused.

    Raises:
        OutputExistsError: ``out`` may not be replaced.
        FileSystemError: the folder is missing.
    """
    from uneven.core.files import check_output_kind, is_signed

    check_output_kind(out, "")
    if out.is_symlink():
        raise OutputExistsError(
            str(out), "this is a symbolic link", "give the path of a regular file (nothing was written)"
        )
    if out.exists():
        if out.is_dir():
            raise OutputExistsError(str(out), "this is a directory", "give a file path (nothing was written)")
        if not is_signed(out, HEADER):
            raise OutputExistsError(
                str(out),
                "a file that uneven import-urdf did not write, or that was edited since",
                "choose another --out (it is never replaced)",
            )
        if not overwrite:
            raise OutputExistsError(str(out), "a robot file exists there", "give --overwrite to replace it")
    if not out.parent.is_dir():
        raise FileSystemError(str(out), "write the robot file", f"no such folder {out.parent}")


def write_robot_file(text: str, out: Path, overwrite: bool = False) -> None:
    """Write ``text`` to ``out`` atomically (temporary file in the same folder, then rename).

    The target is checked by :func:`check_robot_target` (again: it may have
    appeared meanwhile). The file gets the user's umask, as every output.

    Raises:
        OutputExistsError: ``out`` may not be replaced.
        FileSystemError: the folder is missing or the file system refused the write (names ``out``).
    """
    check_robot_target(out, overwrite)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{out.name}.tmp-{os.getpid()}-", dir=out.parent)
    except OSError as exc:
        raise FileSystemError(str(out), "write the robot file", exc.strerror or str(exc)) from None
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        mask = os.umask(0o022)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)
        os.replace(tmp, out)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise FileSystemError(str(out), "write the robot file", exc.strerror or str(exc)) from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
