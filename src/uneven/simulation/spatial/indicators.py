r"""The balance indicators of a spatial run, one value per logged sample (``docs/method.md``, "Balance indicators").

Points on the support are in its **top frame** (``support_top``: the board's
or the deck's top surface, the world's ground plane for the toes), on the
plane ``z = 0`` of that frame, where the soles stand:

- **CoP** of the whole contact: the feet's wrenches moved to the top frame
  and summed, ``p_x = -n_y / f_z``, ``p_y = n_x / f_z`` [m] (each foot's own CoP
  is :mod:`.wrench`'s, in its sole frame).
- **ZMP**: the point of the plane where the gravito-inertial wrench
  ``(dp/dt - m g, dL_G/dt)`` (Pinocchio's centroidal momentum rate of the
  robot, :func:`pinocchio.computeCentroidalMomentumTimeVariation`) has no
  moment along the plane; equal to the CoP when only the feet act (no push).
- **Capture point** (divergent component of motion of the linear inverted
  pendulum): ``xi = c + c_dot / omega`` with ``omega = sqrt(g / z_c)``, ``c``
  the CoM in the top frame, ``z_c`` its height above the plane, ``c_dot`` its
  velocity in the world in the top frame's axes [m]; its **margin** is its
  signed distance to the support polygon (positive inside) [m]. The support
  polygon is the convex hull of the contact: a flat sole's four corners, a
  toe line's two ends, in the top frame.
- **Contact margins** of each foot in contact: to the friction cone,
  ``mu f_z - |f_t|`` [N]; of its CoP to the sole rectangle (a toe line: to the
  line's ends), signed, positive inside [m]; to the contact wrench cone of
  the rectangle (:func:`wrench_cone_margin`) [N].
- **Centroidal angular momentum** ``L_G`` of the robot (Pinocchio's
  ``hg``, world axes, about the CoM) [kg m^2/s], normalised as Eurobench's
  humanoid indicators do, ``L_G / (m l^2)`` [1/s] with ``m`` the robot's mass
  and ``l`` its leg length (:func:`leg_length`).
- **Base orientation error**: ``log3(R_ref^T R)`` [rad], the rotation vector
  from the upright orientation ``R_ref`` (:func:`upright_reference`: the
  base's orientation in the robot's level reference posture, turned about the
  vertical to the base's heading at the first sample) to its orientation now,
  in the reference base axes.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from uneven.core.lazy import lazy_module
from uneven.model.spatial.feet import Sole
from uneven.model.spatial.robot import GRAVITY, SpatialRobot
from uneven.model.spatial.scene import Scene

pin = lazy_module("pinocchio")  # imported on first use

SIDES = ("left", "right")
NAN2 = (math.nan, math.nan)


def plane_cop(force: np.ndarray, moment: np.ndarray) -> np.ndarray:
    """CoP ``(x, y)`` on the plane ``z = 0`` of a wrench at the origin of its frame [m] (NaN when ``f_z = 0``)."""
    if force[2] == 0.0:
        return np.array(NAN2)
    return np.array([-moment[1] / force[2], moment[0] / force[2]])


def zmp(com: np.ndarray, momentum_rate: Any, mass: float, plane: Any) -> np.ndarray:
    """ZMP ``(x, y)`` on the plane ``z = 0`` of ``plane`` (an ``SE3`` in the world) [m].

    Args:
        com: the CoM in the world [m].
        momentum_rate: ``pin.Force`` of the centroidal momentum's rate at the CoM, world axes [N, N m].
        mass: the robot's mass [kg].
        plane: the plane's frame in the world.
    """
    force = momentum_rate.linear + np.array([0.0, 0.0, mass * GRAVITY])  # dp/dt - m g, g along -z
    moment = momentum_rate.angular + np.cross(com, force)  # at the world's origin
    local = plane.actInv(pin.Force(force, moment))
    return plane_cop(local.linear, local.angular)


def capture_point(com: np.ndarray, com_velocity: np.ndarray) -> np.ndarray:
    """``xi = c + c_dot / omega``, ``omega = sqrt(g / z_c)``, ``(x, y)`` [m] in the plane's frame (NaN if ``z_c <= 0``).

    Args:
        com: the CoM in the plane's frame [m] (``z``: its height above the plane).
        com_velocity: its velocity in the plane's axes [m/s].
    """
    if com[2] <= 0.0:
        return np.array(NAN2)
    omega = math.sqrt(GRAVITY / com[2])
    return com[:2] + com_velocity[:2] / omega


def convex_hull(points: np.ndarray) -> np.ndarray:
    """The convex hull of 2D points, counter-clockwise, without repeated or collinear vertices (monotone chain)."""
    pts = sorted({(float(x), float(y)) for x, y in points})
    if len(pts) <= 2:
        return np.array(pts).reshape(-1, 2)

    def half(seq: list) -> list:
        out: list = []
        for p in seq:
            while len(out) >= 2 and _cross(np.subtract(out[-1], out[-2]), np.subtract(p, out[-2])) <= 0.0:
                out.pop()
            out.append(p)
        return out[:-1]

    return np.array(half(pts) + half(pts[::-1]))


def _cross(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    d = b - a
    s = 0.0 if not d.any() else float(np.clip(np.dot(p - a, d) / np.dot(d, d), 0.0, 1.0))
    return float(np.linalg.norm(p - (a + s * d)))


def polygon_margin(point: np.ndarray, polygon: np.ndarray) -> float:
    """Signed distance [m] of ``point`` to a convex polygon (counter-clockwise): positive inside.

    A polygon of one or two vertices (a point, a segment) has no inside: minus the distance to it. NaN for
    no vertex or a NaN point.
    """
    if len(polygon) == 0 or not np.all(np.isfinite(point)):
        return math.nan
    p = np.asarray(point, dtype=float)
    edges = [(polygon[i], polygon[(i + 1) % len(polygon)]) for i in range(len(polygon))]
    distance = min(_segment_distance(p, a, b) for a, b in edges)
    inside = len(polygon) >= 3 and all(_cross(b - a, p - a) >= 0.0 for a, b in edges)
    return distance if inside else -distance


def area_margin(cop: np.ndarray, rectangle: tuple[float, float, float, float]) -> float:
    """Signed distance [m] of a foot's CoP to its contact area (:func:`contact_rectangle`), positive inside.

    A toe line (``x_min = x_max``) is an interval in ``y``: the CoP is on the line by construction, and its margin is
    its distance to the nearer end, negative beyond it.
    """
    x0, x1, y0, y1 = rectangle
    if x0 == x1:
        return float(min(cop[1] - y0, y1 - cop[1]))
    return polygon_margin(cop, convex_hull(np.array([(x, y) for x in (x0, x1) for y in (y0, y1)])))


def friction_margin(force: np.ndarray, mu: float) -> float:
    """``mu f_z - sqrt(f_x^2 + f_y^2)`` [N]: 0 on the friction cone, negative outside."""
    return float(mu * force[2] - math.hypot(force[0], force[1]))


def wrench_cone_margin(force: np.ndarray, moment: np.ndarray, rectangle: tuple, mu: float) -> float:
    r"""The normal force beyond the least that keeps a wrench in its rectangle's contact wrench cone [N].

    The cone of a rectangle of half-lengths ``X``, ``Y`` with friction pyramids
    ``|f_x|, |f_y| <= mu f_z`` at its corners (Caron, Pham and Nakamura,
    ICRA 2015, the closed form of the contact wrench cone), the moment ``tau``
    at the rectangle's centre:

    .. math::

        |f_x| \le \mu f_z,\ |f_y| \le \mu f_z,\ |\tau_x| \le Y f_z,\ |\tau_y| \le X f_z,\
        \tau_{min} \le \tau_z \le \tau_{max},

        \tau_{min} = -\mu (X + Y) f_z + |Y f_x - \mu \tau_x| + |X f_y - \mu \tau_y|,

        \tau_{max} = \mu (X + Y) f_z - |Y f_x + \mu \tau_x| - |X f_y + \mu \tau_y|

    Each row reads ``a_i f_z >= h_i`` (``h_i`` free of ``f_z``); the margin is
    ``f_z - max_i h_i / a_i``: 0 on the cone's boundary, negative outside. A row
    with ``a_i = 0`` (``X = 0``: a line contact, no moment about the line) is not
    counted.

    Args:
        force: ``(f_x, f_y, f_z)`` [N].
        moment: the moment at the origin of the rectangle's frame [N m].
        rectangle: ``(x_min, x_max, y_min, y_max)`` in that frame [m].
        mu: friction coefficient [-].
    """
    x0, x1, y0, y1 = rectangle
    X, Y = 0.5 * (x1 - x0), 0.5 * (y1 - y0)
    centre = np.array([0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.0])
    fx, fy, fz = (float(v) for v in force)
    tx, ty, tz = (float(v) for v in np.asarray(moment) - np.cross(centre, force))
    rows = [
        (mu, abs(fx)),
        (mu, abs(fy)),
        (Y, abs(tx)),
        (X, abs(ty)),
        (mu * (X + Y), abs(Y * fx + mu * tx) + abs(X * fy + mu * ty) + tz),
        (mu * (X + Y), abs(Y * fx - mu * tx) + abs(X * fy - mu * ty) - tz),
    ]
    return fz - max(h / a for a, h in rows if a > 0.0)


def contact_rectangle(sole: Sole, contact: str) -> tuple[float, float, float, float]:
    """The contact area in the sole frame: the sole (``flat``), its toe line (``toe``)."""
    x0, x1, y0, y1 = sole.rectangle
    return (sole.toe_x, sole.toe_x, y0, y1) if contact == "toe" else (x0, x1, y0, y1)


def leg_length(robot: SpatialRobot) -> float:
    """The leg length ``l`` [m]: from the first joint below the base on the way to each sole (the hip) to the sole.

    The mean over both legs, in the reference posture. A sole on the base's own body (every leg joint locked)
    has no hip: then ``l`` is the CoM's height above the soles' mean height in that posture.
    """
    model = robot.model
    data = model.createData()
    q = robot.reference
    pin.framesForwardKinematics(model, data, q)
    root = model.getJointId("root_joint")
    lengths, heights = [], []
    for sole in robot.feet:
        fid = model.getFrameId(sole.frame)
        point = data.oMf[fid].act(np.array(sole.offset))
        heights.append(point[2])
        j = model.frames[fid].parentJoint
        while j > root and model.parents[j] != root:
            j = model.parents[j]
        if j > root:
            lengths.append(float(np.linalg.norm(data.oMi[j].translation - point)))
    if len(lengths) == len(robot.feet):
        return float(np.mean(lengths))
    return float(pin.centerOfMass(model, data, q)[2] - np.mean(heights))


class Indicators(NamedTuple):
    """The indicators of every sample (module docstring); points in the top frame [m].

    Attributes:
        cop: the whole contact's CoP (N, 2) [m].
        zmp: the ZMP (N, 2) [m].
        capture_point: (N, 2) [m].
        capture_margin: its signed distance to the support polygon (N) [m].
        friction_margin: per foot (N, 2) [N] (NaN: not in contact).
        cop_margin: per foot, of its CoP to its contact area (N, 2) [m].
        wrench_cone_margin: per foot (N, 2) [N].
        angular_momentum: ``L_G`` (N, 3) [kg m^2/s].
        normalised_angular_momentum: ``L_G / (m l^2)`` (N, 3) [1/s].
        base_orientation_error: (N, 3) [rad].
        leg_length: ``l`` [m].
        mass: ``m`` [kg].
        mu: the friction coefficient [-].
    """

    cop: np.ndarray
    zmp: np.ndarray
    capture_point: np.ndarray
    capture_margin: np.ndarray
    friction_margin: np.ndarray
    cop_margin: np.ndarray
    wrench_cone_margin: np.ndarray
    angular_momentum: np.ndarray
    normalised_angular_momentum: np.ndarray
    base_orientation_error: np.ndarray
    leg_length: float
    mass: float
    mu: float


def base_rotation(q_base: np.ndarray) -> np.ndarray:
    """The rotation of a free-flyer's ``(x, y, z, qx, qy, qz, qw)``."""
    return pin.Quaternion(np.asarray(q_base[3:7], dtype=float)).normalized().toRotationMatrix()


def upright_reference(robot: SpatialRobot, q_base0: np.ndarray) -> np.ndarray:
    """``R_ref = R_z(psi_0) R_posture`` with ``psi_0`` the heading of ``R_0 R_posture^T`` (its yaw about the vertical).

    Args:
        robot: its reference posture gives ``R_posture``, the base's orientation standing level.
        q_base0: the base's ``(x, y, z, qx, qy, qz, qw)`` at the first sample (gives ``R_0``).
    """
    posture = base_rotation(robot.reference[:7])
    turned = base_rotation(q_base0) @ posture.T
    psi = math.atan2(turned[1, 0], turned[0, 0])
    return pin.rpy.rpyToMatrix(0.0, 0.0, psi) @ posture


def indicators(scene: Scene, traj: Any, mu: float) -> Indicators:
    """The indicators of every row of a :class:`~uneven.simulation.spatial.simulate.SpatialTrajectory`."""
    robot = scene.robot
    rmodel, rdata, data = robot.model, robot.model.createData(), scene.model.createData()
    mass, length = robot.mass, leg_length(robot)
    b, bv = scene.base_q, scene.base_v
    r_ref = upright_reference(robot, traj.q[0][b : b + 7]) if len(traj.t) else np.eye(3)
    k = len(traj.t)
    out = {n: [] for n in ("cop", "zmp", "cp", "cpm", "fm", "pm", "wm", "L", "err")}
    for row in range(k):
        q, v, a = traj.q[row], traj.v[row], traj.acceleration[row]
        pin.framesForwardKinematics(scene.model, data, q)
        top = data.oMf[scene.top_frame]
        total = pin.Force.Zero()
        corners, margins = [], ([], [], [])
        for i, sole in enumerate(robot.feet):
            contact = traj.contact[row][i]
            if contact == "none":
                for m in margins:
                    m.append(math.nan)
                continue
            force, moment = traj.force[row, i], traj.moment[row, i]
            in_top = top.actInv(data.oMf[scene.sole_frames[i]])
            total += in_top.act(pin.Force(force, moment))
            rect = contact_rectangle(sole, contact)
            area = np.array([(x, y) for x in rect[:2] for y in rect[2:]])
            corners += [in_top.act(np.array([x, y, 0.0]))[:2] for x, y in area]
            margins[0].append(friction_margin(force, mu))
            margins[1].append(area_margin(traj.cop[row, i], rect))
            margins[2].append(wrench_cone_margin(force, moment, rect, mu))
        dh = pin.computeCentroidalMomentumTimeVariation(rmodel, rdata, q[b:], v[bv:], a[bv:])
        com, vcom = rdata.com[0].copy(), rdata.vcom[0].copy()
        cp = capture_point(top.actInv(com), top.rotation.T @ vcom)
        out["cop"].append(plane_cop(total.linear, total.angular))
        out["zmp"].append(zmp(com, dh, mass, top))
        out["cp"].append(cp)
        out["cpm"].append(polygon_margin(cp, convex_hull(np.array(corners).reshape(-1, 2))))
        for key, m in zip(("fm", "pm", "wm"), margins, strict=True):
            out[key].append(m)
        out["L"].append(rdata.hg.angular.copy())
        out["err"].append(pin.log3(r_ref.T @ base_rotation(q[b : b + 7])))
    shape = {"cop": 2, "zmp": 2, "cp": 2, "cpm": None, "fm": 2, "pm": 2, "wm": 2, "L": 3, "err": 3}
    arr = {n: np.array(x, dtype=float).reshape((k, shape[n]) if shape[n] else (k,)) for n, x in out.items()}
    return Indicators(
        cop=arr["cop"],
        zmp=arr["zmp"],
        capture_point=arr["cp"],
        capture_margin=arr["cpm"],
        friction_margin=arr["fm"],
        cop_margin=arr["pm"],
        wrench_cone_margin=arr["wm"],
        angular_momentum=arr["L"],
        normalised_angular_momentum=arr["L"] / (mass * length**2),
        base_orientation_error=arr["err"],
        leg_length=length,
        mass=mass,
        mu=mu,
    )


def _extreme(t: np.ndarray, x: np.ndarray, kind: str) -> dict[str, float] | None:
    """``{"value", "time"}`` of the smallest (``min``) or largest (``max``) finite entry, None if there is none."""
    ok = np.flatnonzero(np.isfinite(x))
    if ok.size == 0:
        return None
    i = ok[np.argmin(x[ok]) if kind == "min" else np.argmax(x[ok])]
    return {"value": float(x[i]), "time": float(t[i])}


#: units of the summary's entries
SUMMARY_UNITS = {
    "leg_length": "m",
    "mass": "kg",
    "mu": "-",
    "min_capture_margin": "m",
    "min_friction_margin": "N",
    "min_cop_margin": "m",
    "min_wrench_cone_margin": "N",
    "max_normalised_angular_momentum": "1/s (norm of L_G / (m l^2))",
    "mean_normalised_angular_momentum": "1/s",
    "max_base_orientation_error": "rad (angle of the rotation vector)",
    "max_zmp_cop_distance": "m",
    "final": "m (points in the support's top frame; capture_margin signed, positive inside)",
}


def summarize(t: np.ndarray, ind: Indicators) -> dict[str, Any]:
    """``run.json``'s ``summary.indicators``: extremes (value and time) and final values, with units."""
    am = np.linalg.norm(ind.normalised_angular_momentum, axis=1)
    gap = np.linalg.norm(ind.zmp - ind.cop, axis=1)
    out: dict[str, Any] = {
        "frame": "support_top (points on its plane z = 0)",
        "leg_length": ind.leg_length,
        "mass": ind.mass,
        "mu": ind.mu,
        "angular_momentum_normalisation": "L_G / (m l^2) (Eurobench)",
        "min_capture_margin": _extreme(t, ind.capture_margin, "min"),
        "min_friction_margin": {s: _extreme(t, ind.friction_margin[:, i], "min") for i, s in enumerate(SIDES)},
        "min_cop_margin": {s: _extreme(t, ind.cop_margin[:, i], "min") for i, s in enumerate(SIDES)},
        "min_wrench_cone_margin": {s: _extreme(t, ind.wrench_cone_margin[:, i], "min") for i, s in enumerate(SIDES)},
        "max_normalised_angular_momentum": _extreme(t, am, "max"),
        "mean_normalised_angular_momentum": float(np.mean(am)) if am.size else None,
        "max_base_orientation_error": _extreme(t, np.linalg.norm(ind.base_orientation_error, axis=1), "max"),
        "max_zmp_cop_distance": _extreme(t, gap, "max"),
        "units": SUMMARY_UNITS,
    }
    if len(t):
        out["final"] = {
            "cop": ind.cop[-1].tolist(),
            "zmp": ind.zmp[-1].tolist(),
            "capture_point": ind.capture_point[-1].tolist(),
            "capture_margin": float(ind.capture_margin[-1]),
        }
    return out
