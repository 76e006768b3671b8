r"""MJCF (MuJoCo's XML) generated from a robot's link table; never written by hand per robot.

Conventions, the same as :mod:`uneven.model.planar`: world ``x`` forward, ``z``
up, gravity 9.81 m/s^2 along ``-z``; every hinge turns about ``(0, -1, 0)``,
so a positive angle is counter-clockwise in the x-z plane; angles in radians
(``<compiler angle="radian"/>``). Every link body has its ``x`` axis along the
link (its ``z`` axis along the link's counter-clockwise normal) and an
explicit ``<inertial>``: mass, ``pos = (com, 0, com_normal)``,
``diaginertia = (I, I, I)`` — what :func:`uneven.model.planar.build_pinocchio_model`
builds. Geometry never sets inertia (``inertiafromgeom="false"``). Joint
damping, armature, friction loss and limits are all off, so the dynamics are
exactly the rigid-body equations.

Two scenes:

- :func:`ideal_mjcf` — the idealised support. Coordinates ``x_f`` (slide along
  ``x``), ``phi`` (hinge), then one hinge per joint: ``qpos`` is ``uneven``'s
  ``q``. Contacts are off (``contype = conaffinity = 0`` and the contact flag
  disabled); the plant locks coordinates itself. A massless foot has no body:
  MuJoCo refuses moving bodies without mass, so ``x_f``, ``phi`` and the
  first joint are declared, in that order, in the first link's body (MuJoCo
  applies several joints of one body in order, each about its anchor). That
  is the same kinematics with exactly zero foot inertia, as in Pinocchio.
- :func:`contact_mjcf` — real contact: the foot is a free planar body (slide
  ``x``, slide ``z``, hinge) with a rigid box sole that touches a rocking
  board (rotating surface) or a step edge and a lower ground (jointed toe).
  A free foot cannot be massless (the foot could then swing about the ankle at
  no cost: the mass matrix would be singular), and a nearly massless one
  (1 g) makes the contact problem so stiff that MuJoCo diverges within 5 ms.
  So a foot the model neglects (``massless = true``) keeps, in this scene, the
  mass and inertia its robot file lists (Table 2: 0.308 kg, 0.000259 kg m^2),
  the physical foot; the controller still neglects it, as the paper does.
  Only a file without them gets :data:`FOOT_MIN_MASS` and :data:`FOOT_MIN_INERTIA`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from uneven.core.textsafe import xml_attr as quoteattr
from uneven.core.textsafe import xml_comment
from uneven.model.planar import GRAVITY
from uneven.model.robot import Robot

#: hinge axis of every revolute joint: counter-clockwise in the x-z plane
HINGE_AXIS = "0 -1 0"
#: mass given to a massless foot in the real-contact scene [kg]
FOOT_MIN_MASS = 1e-3
#: inertia given to a massless foot in the real-contact scene [kg m^2]
FOOT_MIN_INERTIA = 1e-7
#: radius of the visual capsules of the links [m] (no inertia, no contact)
VISUAL_RADIUS = 0.008
#: out-of-plane width of sole, board and step [m] (planar motion: it sets no dynamics)
CONTACT_WIDTH = 0.1
#: depth of the step block and of the board's rendering (below their top faces) [m]
STEP_DEPTH = 0.1

#: geom names the real-contact plant looks for in MuJoCo's contact list
SOLE, HEEL, BOARD, STEP, GROUND = "sole", "heel", "board", "step", "ground"


def _f(x: float) -> str:
    return repr(float(x))


def _vec(*xs: float) -> str:
    return " ".join(_f(x) for x in xs)


def _header(name: str, timestep: float, integrator: str, contact: bool) -> list[str]:
    flag = "" if contact else '\n    <flag contact="disable"/>'
    return [
        f"<mujoco model={quoteattr(name)}>",
        '  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>',
        f'  <option timestep="{_f(timestep)}" integrator="{integrator}" gravity="0 0 {_f(-GRAVITY)}">{flag}',
        "  </option>",
        "  <default>",
        '    <joint damping="0" armature="0" frictionloss="0" stiffness="0" limited="false"/>',
        '    <geom contype="0" conaffinity="0" rgba="0.3 0.5 0.8 1"/>',
        "  </default>",
    ]


def _inertial(mass: float, com: float, inertia: float, com_normal: float = 0.0) -> str:
    """``com`` along the link, ``com_normal`` along its counter-clockwise normal, which is body ``+z`` [m]."""
    pos = _vec(com, 0.0, com_normal)
    return f'<inertial pos="{pos}" mass="{_f(mass)}" diaginertia="{_vec(inertia, inertia, inertia)}"/>'


def _capsule(length: float) -> str:
    return f'<geom type="capsule" fromto="0 0 0 {_f(length)} 0 0" size="{_f(VISUAL_RADIUS)}"/>'


def _axisangle(angle: float) -> str:
    """Body orientation attribute: ``angle`` [rad] counter-clockwise in the x-z plane (about ``-y``)."""
    return "" if angle == 0.0 else f' axisangle="0 -1 0 {_f(angle)}"'


def _ref(value: float) -> str:
    return "" if value == 0.0 else f' ref="{_f(value)}"'


def _local(angle: float, v: tuple[float, float]) -> tuple[float, float]:
    """World x-z vector ``v`` in the frame of a body turned by ``angle`` [rad] (about ``-y``)."""
    c, s = math.cos(angle), math.sin(angle)
    return c * v[0] + s * v[1], -s * v[0] + c * v[1]


def _links(
    robot: Robot,
    indent: int,
    first_joints: list[str] | None = None,
    theta0: np.ndarray | None = None,
    first_pose: str | None = None,
) -> list[str]:
    """Bodies of links 1..n, nested; ``first_joints`` are extra joint lines for link 1.

    With ``theta0`` [rad], each link body's default pose is turned by its
    initial joint angle and the hinge's ``ref`` is that angle, so ``qpos`` keeps
    its meaning and MuJoCo's default configuration ``qpos0`` is the initial
    posture. ``first_pose`` replaces link 1's ``pos`` attribute (and orientation).
    """
    lines: list[str] = []
    pad = " " * indent
    links = robot.links
    theta0 = np.zeros(robot.n_joints) if theta0 is None else np.asarray(theta0, dtype=float)
    for i, (link, joint) in enumerate(zip(links[1:], robot.joints, strict=True)):
        p = pad + "  " * i
        pos = links[i].length
        pose = first_pose if (i == 0 and first_pose is not None) else f'pos="{_f(pos)} 0 0"{_axisangle(theta0[i])}'
        lines.append(f"{p}<body name={quoteattr(link.name)} {pose}>")
        if i == 0 and first_joints:
            lines += [p + "  " + j for j in first_joints]
        lines.append(f'{p}  <joint name={quoteattr(joint.name)} type="hinge" axis="{HINGE_AXIS}"{_ref(theta0[i])}/>')
        lines.append(f"{p}  {_inertial(link.effective_mass, link.com, link.effective_inertia, link.com_normal)}")
        lines.append(f"{p}  {_capsule(link.length)}")
    for i in reversed(range(robot.n_joints)):
        lines.append(pad + "  " * i + "</body>")
    return lines


def ideal_mjcf(
    robot: Robot, timestep: float, heel_in_foot: np.ndarray | None = None, initial: np.ndarray | None = None
) -> str:
    """MJCF of the robot on an idealised support (``qpos = [x_f, phi, theta]``, no contacts).

    Args:
        robot: the link table.
        timestep: MuJoCo's ``timestep`` [s]; the ideal plant integrates with
            :func:`uneven.simulation.integrate.integrate_period` (RK4, the same step), so it
            documents the step rather than being used by ``mj_step``.
        heel_in_foot: heel point in the foot frame [m] (along, normal to the foot
            vector) for a jointed toe; written as a site ``heel`` when the foot has a body.
        initial: a configuration ``q`` [m, rad] to make MuJoCo's default
            configuration (for viewing): every body's default pose is the pose
            at ``q`` and every joint's ``ref`` is its value in ``q``, so ``qpos``
            still equals ``uneven``'s ``q`` and ``qpos0 = q``. Default: the
            chain straight along ``+x`` at ``q = 0``.
    """
    foot = robot.links[0]
    q0 = np.zeros(2 + robot.n_joints) if initial is None else np.asarray(initial, dtype=float)
    x0, phi0, theta0 = float(q0[0]), float(q0[1]), q0[2:]
    lines = _header(robot.name, timestep, "RK4", contact=False)
    lines.append("  <worldbody>")
    if foot.massless:
        # no foot body: x_f and phi (anchored at the contact) go into the first link's body,
        # whose default pose is the first link's pose at q0
        a1 = phi0 + float(theta0[0])
        ex = _local(a1, (1.0, 0.0))
        anchor = _local(a1, (-foot.length * math.cos(phi0), -foot.length * math.sin(phi0)))
        base_joints = [
            f'<joint name="x_f" type="slide" axis="{_vec(ex[0], 0.0, ex[1])}"{_ref(x0)}/>',
            f'<joint name="phi" type="hinge" axis="{HINGE_AXIS}" pos="{_vec(anchor[0], 0.0, anchor[1])}"{_ref(phi0)}/>',
        ]
        ankle = (x0 + foot.length * math.cos(phi0), foot.length * math.sin(phi0))
        first_pose = f'pos="{_vec(ankle[0], 0.0, ankle[1])}"{_axisangle(a1)}'
        lines += [f"    <!-- foot {xml_comment(foot.name)} is massless: no body; x_f and phi act on the first link -->"]
        lines += _links(robot, 4, first_joints=base_joints, theta0=theta0, first_pose=first_pose)
    else:
        ex = _local(phi0, (1.0, 0.0))
        base_joints = [
            f'<joint name="x_f" type="slide" axis="{_vec(ex[0], 0.0, ex[1])}"{_ref(x0)}/>',
            f'<joint name="phi" type="hinge" axis="{HINGE_AXIS}"{_ref(phi0)}/>',
        ]
        pose = f' pos="{_vec(x0, 0.0, 0.0)}"{_axisangle(phi0)}' if initial is not None else ""
        lines.append(f"    <body name={quoteattr(foot.name)}{pose}>")
        lines += ["      " + j for j in base_joints]
        lines.append(f"      {_inertial(foot.mass, foot.com, foot.inertia, foot.com_normal)}")
        lines.append(f"      {_capsule(foot.length)}")
        if heel_in_foot is not None:
            lines.append(f'      <site name="heel" pos="{_vec(heel_in_foot[0], 0.0, heel_in_foot[1])}" size="0.005"/>')
        lines += _links(robot, 6, theta0=theta0)
        lines.append("    </body>")
    lines += ["  </worldbody>", "</mujoco>", ""]
    return "\n".join(lines)


def viewing_extras(xml: str, robot: Robot, qpos: np.ndarray, qvel: np.ndarray | None = None) -> str:
    """Add a keyframe ``initial`` at ``qpos`` [m, rad] and one motor per joint (``ctrlrange`` = torque limit).

    The motors have gear 1, so ``ctrl`` is the joint torque [N m]; joints without
    a torque limit get an unlimited motor. They exist for MuJoCo's viewer and
    for users' own controllers; ``uneven``'s plants apply torques through
    ``qfrc_applied`` on MJCF without them.
    """
    lines = [
        "  <keyframe>",
        f'    <key name="initial" qpos="{_vec(*qpos)}"' + (f' qvel="{_vec(*qvel)}"/>' if qvel is not None else "/>"),
        "  </keyframe>",
        "  <actuator>",
    ]
    for joint in robot.joints:
        limit = joint.torque_limit
        limited = limit is not None and math.isfinite(limit)
        rng = f' ctrlrange="{_vec(-limit, limit)}"' if limited else ' ctrllimited="false"'
        lines.append(f'    <motor name={quoteattr(joint.name)} joint={quoteattr(joint.name)} gear="1"{rng}/>')
    lines.append("  </actuator>")
    head, sep, tail = xml.rpartition("</mujoco>")
    return head + "\n".join(lines) + "\n" + sep + tail


def _sole_frame(angle: float, length: float, thickness: float, offset: float) -> tuple[str, str]:
    """Box centre and ``xyaxes`` of a box in the foot frame.

    The box's bottom face lies on a line through the foot origin at ``angle``
    [rad] from the foot vector (foot ``x``), from ``offset`` to ``offset +
    length`` [m] along it; it is ``thickness`` [m] thick on the foot vector's side.
    """
    u = np.array([math.cos(angle), math.sin(angle)])  # along the sole, in (foot x, foot z)
    n = np.array([u[1], -u[0]])
    if n[0] < 0:  # the normal that points to the ankle side
        n = -n
    centre = (offset + 0.5 * length) * u + 0.5 * thickness * n
    return _vec(centre[0], 0.0, centre[1]), _vec(u[0], 0.0, u[1], 0.0, 1.0, 0.0)


def contact_mjcf(
    robot: Robot,
    support: Mapping[str, Any],
    contact: Mapping[str, Any],
    timestep: float,
    initial: Mapping[str, float] | None = None,
) -> str:
    """MJCF of the robot standing, by real contact, on a rocking board or a step edge.

    The foot is free in the plane: ``x_f`` (slide along ``x``), ``z_f`` (slide
    along ``z``), ``phi`` (hinge), with its origin at the sole's contact point
    (the sole's centre on the board, its toe on the step). Contact parameters
    (``friction`` [-], ``solref_timeconst`` [s], ``solref_dampratio`` [-]) apply
    to every contact pair; geometry keys are documented in
    :data:`uneven.scenarios.keys.CONTACT`.

    Args:
        robot: the link table.
        support: the resolved ``[support]`` table (``type`` picks the scene).
        contact: the resolved ``[contact]`` table.
        timestep: ``mj_step`` time step [s].
        initial: joint values [m, rad] by joint name (``x_f``, ``z_f``, ``phi``,
            the robot's joints, ``board``) to make MuJoCo's default configuration,
            for viewing: default poses turned there and joint ``ref`` set, so
            ``qpos`` keeps its meaning and ``qpos0`` is that state.
    """
    foot = robot.links[0]
    width = CONTACT_WIDTH
    init = dict(initial or {})
    x0, z0, phi0, board0 = (float(init.get(k, 0.0)) for k in ("x_f", "z_f", "phi", "board"))
    theta0 = np.array([float(init.get(j.name, 0.0)) for j in robot.joints])
    c = contact
    pair = (
        f'contype="1" conaffinity="1" condim="3" friction="{_vec(c["friction"], 0.005, 0.0001)}" '
        f'solref="{_vec(c["solref_timeconst"], c["solref_dampratio"])}"'
    )
    if foot.massless and foot.mass > 0.0 and foot.inertia > 0.0:
        mass, inertia, com, com_n = foot.mass, foot.inertia, foot.com, foot.com_normal
        note = (
            f"    <!-- foot {xml_comment(foot.name)}: massless in the controller's model; "
            "physically it has the file's mass -->"
        )
    elif foot.massless:
        mass, inertia, com, com_n = FOOT_MIN_MASS, FOOT_MIN_INERTIA, 0.0, 0.0
        name = xml_comment(foot.name)
        note = f"    <!-- foot {name}: no mass in the file; a free body needs mass: {FOOT_MIN_MASS} kg -->"
    else:
        mass, inertia, com, com_n, note = foot.mass, foot.inertia, foot.com, foot.com_normal, ""
    t = c["sole_thickness"]
    world: list[str] = []
    foot_geoms: list[str] = []
    if support["type"] == "rotating-surface":
        L, T, m = c["board_length"], c["board_thickness"], c["board_mass"]
        I_board = m * (L * L + T * T) / 12.0 + m * (0.5 * T) ** 2  # about the hinge on its top face
        world += [
            f'    <body name="board"{_axisangle(board0)}>',
            f'      <joint name="board" type="hinge" axis="{HINGE_AXIS}"{_ref(board0)}/>',
            f'      <inertial pos="0 0 {_f(-0.5 * T)}" mass="{_f(m)}" '
            f'diaginertia="{_vec(I_board, I_board, I_board)}"/>',
            f'      <geom name="{BOARD}" type="box" pos="0 0 {_f(-0.5 * T)}" size="{_vec(0.5 * L, width, 0.5 * T)}" '
            f'{pair} rgba="0.6 0.4 0.2 1"/>',
            f'      <geom type="cylinder" fromto="0 {_f(-width)} {_f(-T)} 0 {_f(width)} {_f(-T)}" size="0.005"/>',
            "    </body>",
        ]
        # the sole is normal to the foot vector, centred on the contact
        pos, axes = _sole_frame(math.pi / 2, c["sole_length"], t, -0.5 * c["sole_length"])
        foot_geoms.append(
            f'<geom name="{SOLE}" type="box" pos="{pos}" xyaxes="{axes}" '
            f'size="{_vec(0.5 * c["sole_length"], 0.5 * width, 0.5 * t)}" {pair}/>'
        )
    elif support["type"] == "jointed-toe":
        phi_flat = math.radians(support["phi_flat_deg"])
        heel_length, h, e = support["heel_length"], c["step_height"], c["toe_to_edge"]
        sole_angle = math.pi - phi_flat  # toe -> heel, from the foot vector
        world += [
            f'    <geom name="{GROUND}" type="plane" pos="0 0 {_f(-h)}" size="1 1 0.1" {pair} rgba="0.5 0.5 0.5 1"/>',
            f'    <geom name="{STEP}" type="box" pos="{_f(0.15 - e)} 0 {_f(-0.5 * STEP_DEPTH)}" '
            f'size="{_vec(0.15, width, 0.5 * STEP_DEPTH)}" {pair} rgba="0.6 0.4 0.2 1"/>',
        ]
        pos, axes = _sole_frame(sole_angle, heel_length, t, 0.0)
        foot_geoms.append(
            f'<geom name="{SOLE}" type="box" pos="{pos}" xyaxes="{axes}" '
            f'size="{_vec(0.5 * heel_length, 0.5 * width, 0.5 * t)}" {pair}/>'
        )
        if h > 0.0:
            # heel block below the sole line, as tall as the step: the heel lands at phi_flat
            block = c["heel_block_length"]
            pos, axes = _sole_frame(sole_angle, block, -h, heel_length - block)
            foot_geoms.append(
                f'<geom name="{HEEL}" type="box" pos="{pos}" xyaxes="{axes}" '
                f'size="{_vec(0.5 * block, 0.5 * width, 0.5 * h)}" {pair}/>'
            )
    else:
        raise ValueError(f"no real-contact scene for support type {support['type']!r}")
    lines = _header(robot.name + "-contact", timestep, c["integrator"], contact=True)
    lines.append("  <worldbody>")
    lines += world
    if note:
        lines.append(note)
    # slide axes given in the foot's (default, turned) frame so that they stay world x and z
    ex, ez = _local(phi0, (1.0, 0.0)), _local(phi0, (0.0, 1.0))
    foot_pose = f' pos="{_vec(x0, 0.0, z0)}"{_axisangle(phi0)}' if initial else ""
    lines += [
        f"    <body name={quoteattr(foot.name)}{foot_pose}>",
        f'      <joint name="x_f" type="slide" axis="{_vec(ex[0], 0.0, ex[1])}"{_ref(x0)}/>',
        f'      <joint name="z_f" type="slide" axis="{_vec(ez[0], 0.0, ez[1])}"{_ref(z0)}/>',
        f'      <joint name="phi" type="hinge" axis="{HINGE_AXIS}"{_ref(phi0)}/>',
        f"      {_inertial(mass, com, inertia, com_n)}",
        f"      {_capsule(foot.length)}",
        *("      " + g for g in foot_geoms),
    ]
    lines += _links(robot, 6, theta0=theta0)
    lines += ["    </body>", "  </worldbody>", "</mujoco>", ""]
    return "\n".join(lines)
