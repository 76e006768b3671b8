"""The balance indicators of a spatial run, each on a case whose value is known in closed form."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import linprog

from spatial_cases import talos
from uneven.controllers.spatial_joint_pd import SpatialJointPD, SpatialPDGains
from uneven.model.spatial.robot import GRAVITY
from uneven.simulation.spatial import indicators as ind
from uneven.simulation.spatial.setup import prepare
from uneven.simulation.spatial.simulate import simulate_spatial
from uneven.supports.spatial.deck import Deck
from uneven.supports.spatial.toes import Toes

RECT = (-0.1, 0.2, -0.05, 0.07)  # a sole rectangle x_min, x_max, y_min, y_max [m]


@pytest.fixture(scope="module")
def static():
    """Talos standing on a deck at rest, the joint torques its gravity torque (zero gains): one sample."""
    setup = prepare(talos(), Deck())
    n = setup.model.n_joints
    joints = setup.q0[setup.model.nq - n :]
    controller = SpatialJointPD(SpatialPDGains((0.0,) * n, (0.0,) * n, tuple(joints)))
    traj = simulate_spatial(setup, controller, 0.0, 0.002)
    return setup, traj, ind.indicators(setup.scene, traj, 0.7)


def test_a_static_posture_has_its_cop_zmp_and_capture_point_at_the_com_ground_projection(static):
    """At rest (zero velocity, the gravity torque: zero acceleration, to 1e-9), the whole contact's CoP, the ZMP and
    the capture point are the CoM's ground projection (the deck's top is the world's ground plane), to 1e-12 m."""
    setup, traj, x = static
    assert np.abs(traj.acceleration[0]).max() < 1e-9 and not traj.v[0].any()
    com = traj.com[0][:2]
    assert np.abs(x.cop[0] - com).max() < 1e-12
    assert np.abs(x.zmp[0] - x.cop[0]).max() < 1e-12
    assert np.abs(x.capture_point[0] - com).max() < 1e-12
    # the feet side by side, not yawed: the polygon is the hull of the two soles; the CoM over their midpoint is
    # nearer the toe or the heel line than the outer edges
    data = setup.scene.model.createData()
    pin.framesForwardKinematics(setup.scene.model, data, traj.q[0])
    soles = [data.oMf[f] for f in setup.scene.sole_frames]
    x0, x1, y0, y1 = talos().feet[0].rectangle
    front = min(s.translation[0] + x1 for s in soles)
    back = max(s.translation[0] + x0 for s in soles)
    outer = min(soles[0].translation[1] + y1, -(soles[1].translation[1] + y0))
    assert all(abs(s.rotation[0, 1]) < 1e-9 for s in soles)
    expected = min(front - com[0], com[0] - back, outer - abs(com[1]))
    assert x.capture_margin[0] == pytest.approx(expected, abs=1e-12)


def test_the_zero_of_the_cop_margin_and_the_contact_margins_of_a_static_posture(static):
    """Each foot's friction margin is mu f_z - |f_t| and its CoP margin its CoP's distance to its sole's nearest edge,
    from the logged wrench; the wrench-cone margin is at most the friction margin / mu (its own friction rows)."""
    _, traj, x = static
    for i, sole in enumerate(talos().feet):
        f = traj.force[0, i]
        assert x.friction_margin[0, i] == pytest.approx(0.7 * f[2] - math.hypot(f[0], f[1]), abs=1e-9)
        px, py = traj.cop[0, i]
        x0, x1, y0, y1 = sole.rectangle
        assert x.cop_margin[0, i] == pytest.approx(min(px - x0, x1 - px, py - y0, y1 - py), abs=1e-12)
        assert x.wrench_cone_margin[0, i] <= f[2] - max(abs(f[0]), abs(f[1])) / 0.7 + 1e-9


def _rows(setup, q, v, static_traj):
    """A trajectory of the given rows of ``(q, v)`` with zero acceleration and the static run's wrenches."""
    t, k = static_traj, len(q)
    return SimpleNamespace(
        t=np.arange(k) * 0.002,
        q=np.array(q),
        v=np.array(v),
        acceleration=np.zeros((k, setup.model.nv)),
        force=t.force[[0] * k],
        moment=t.moment[[0] * k],
        cop=t.cop[[0] * k],
        contact=t.contact[:1] * k,
    )


def test_a_pure_rotation_about_the_com_has_the_angular_momentum_i_omega(static):
    """The base turning at omega about an axis through the robot's CoM (the base's linear velocity -omega x c, every
    joint still): L_G = I_G omega, with I_G the bodies' inertias moved to the CoM by the parallel-axis theorem, to
    1e-12 relative; normalised by m l^2 with l the hip-to-sole distance of the reference posture."""
    setup, traj, _ = static
    scene, robot = setup.scene, talos()
    q = traj.q[0].copy()
    b, bv = scene.base_q, scene.base_v
    model, data = robot.model, robot.model.createData()
    c = pin.centerOfMass(model, data, q[b:])
    R, p = ind.base_rotation(q[b : b + 7]), q[b : b + 3]
    omega_world = np.array([0.3, -1.1, 0.7])
    omega = R.T @ omega_world
    v = np.zeros(setup.model.nv)
    v[bv + 3 : bv + 6] = omega
    v[bv : bv + 3] = -np.cross(omega, R.T @ (c - p))  # the CoM (in base axes from the base origin) at rest
    x = ind.indicators(scene, _rows(setup, [q], [v], traj), 0.7)
    pin.forwardKinematics(model, data, q[b:])
    I_G = np.zeros((3, 3))
    for j in range(1, model.njoints):
        inertia, M = model.inertias[j], data.oMi[j]
        r = M.act(inertia.lever) - c
        I_G += M.rotation @ inertia.inertia @ M.rotation.T + inertia.mass * (r @ r * np.eye(3) - np.outer(r, r))
    expected = I_G @ omega_world
    assert np.abs(x.angular_momentum[0] - expected).max() < 1e-12 * np.abs(expected).max()
    pin.framesForwardKinematics(model, data, robot.reference)
    hip = data.oMi[model.getJointId("leg_left_1_joint")].translation
    sole = data.oMf[model.getFrameId("left_sole_link")].translation
    assert x.leg_length == pytest.approx(np.linalg.norm(hip - sole), rel=1e-3)  # both legs alike, to 1e-3
    assert np.allclose(x.normalised_angular_momentum[0], expected / (robot.mass * x.leg_length**2), rtol=1e-12)


def test_a_single_box_turning_about_its_com_has_the_angular_momentum_of_its_principal_inertias():
    """A 2 kg box 0.3 x 0.2 x 0.1 m on a free flyer, its CoM off the joint, turning at omega: L_G = R diag(I) R^T
    omega with I = m (b^2 + c^2) / 12 ..., through Pinocchio's centroidal momentum (:func:`ind.zmp`'s input)."""
    model = pin.Model()
    j = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root_joint")
    m, (a, b_, c) = 2.0, (0.3, 0.2, 0.1)
    diag = m / 12 * np.array([b_**2 + c**2, a**2 + c**2, a**2 + b_**2])
    lever = np.array([0.05, -0.02, 0.1])
    model.appendBodyToJoint(j, pin.Inertia(m, lever, np.diag(diag)), pin.SE3.Identity())
    data = model.createData()
    R = pin.exp3(np.array([0.2, -0.4, 0.9]))
    q = np.concatenate([[0.1, 0.2, 0.3], pin.Quaternion(R).coeffs()])
    omega_world = np.array([1.0, 2.0, -0.5])
    omega = R.T @ omega_world
    v = np.concatenate([-np.cross(omega, lever), omega])
    h = pin.computeCentroidalMomentum(model, data, q, v)
    assert np.abs(h.linear).max() < 1e-15
    assert np.allclose(h.angular, R @ np.diag(diag) @ R.T @ omega_world, rtol=0, atol=1e-15)


def test_a_robot_translating_has_its_capture_point_ahead_by_its_velocity_over_omega(static):
    """Every body moving at one world velocity w (the base's linear velocity R^T w, every joint still): the capture
    point is c + w / omega, omega = sqrt(g / z_c), z_c the CoM's height above the (ground) top frame (1e-12 m)."""
    setup, traj, _ = static
    b, bv = setup.scene.base_q, setup.scene.base_v
    q = traj.q[0]
    w = np.array([0.12, -0.05, 0.03])
    v = np.zeros(setup.model.nv)
    v[bv : bv + 3] = ind.base_rotation(q[b : b + 7]).T @ w
    x = ind.indicators(setup.scene, _rows(setup, [q], [v], traj), 0.7)
    c = traj.com[0]
    assert np.abs(x.capture_point[0] - (c[:2] + w[:2] / math.sqrt(GRAVITY / c[2]))).max() < 1e-12
    assert np.abs(x.angular_momentum[0]).max() < 1e-12  # a translation has no angular momentum about the CoM


@pytest.mark.parametrize("heading", [0.0, 1.2])
def test_a_known_base_rotation_gives_its_rotation_vector_as_the_orientation_error(static, heading):
    """The first sample's base level in its reference posture, turned about the vertical by a heading (0 or 1.2 rad:
    a stance's heading is no error), the second turned from it by 0.2 rad about a unit axis u: the errors are 0 and
    0.2 u (1e-12)."""
    setup, traj, _ = static
    b = setup.scene.base_q
    u = np.array([2.0, -1.0, 0.5]) / np.linalg.norm([2.0, -1.0, 0.5])
    level = pin.rpy.rpyToMatrix(0.0, 0.0, heading) @ ind.base_rotation(talos().reference[:7])
    rows = []
    for R in (level, level @ pin.exp3(0.2 * u)):
        q = traj.q[0].copy()
        q[b + 3 : b + 7] = pin.Quaternion(R).coeffs()
        rows.append(q)
    zero = np.zeros(setup.model.nv)
    x = ind.indicators(setup.scene, _rows(setup, rows, [zero, zero], traj), 0.7)
    assert np.abs(x.base_orientation_error[0]).max() < 1e-12
    assert np.abs(x.base_orientation_error[1] - 0.2 * u).max() < 1e-12


def test_the_distance_of_a_point_to_a_rectangle():
    """Inside: the nearest edge's distance; on an edge: 0; outside a corner: minus the Euclidean distance; a segment
    (one toe line) has no inside; the hull of two rectangles bridges them."""
    square = ind.convex_hull(np.array([(x, y) for x in RECT[:2] for y in RECT[2:]]))
    assert len(square) == 4
    assert ind.polygon_margin(np.array([0.0, 0.0]), square) == pytest.approx(0.05, abs=1e-15)
    assert ind.polygon_margin(np.array([0.15, 0.05]), square) == pytest.approx(0.02, abs=1e-15)
    assert ind.polygon_margin(np.array([0.2, 0.0]), square) == 0.0
    assert ind.polygon_margin(np.array([0.2 + 0.03, 0.07 + 0.04]), square) == pytest.approx(-0.05, abs=1e-15)
    assert ind.polygon_margin(np.array([0.0, -0.08]), square) == pytest.approx(-0.03, abs=1e-15)
    line = ind.convex_hull(np.array([(0.2, -0.05), (0.2, 0.07)]))
    assert ind.polygon_margin(np.array([0.2, 0.0]), line) == 0.0
    assert ind.polygon_margin(np.array([0.1, 0.0]), line) == pytest.approx(-0.1, abs=1e-15)
    two = ind.convex_hull(np.array([(x, y + dy) for x in (0.0, 1.0) for y in (0.0, 1.0) for dy in (0.0, 3.0)]))
    assert len(two) == 4  # the collinear midpoints are dropped
    assert ind.polygon_margin(np.array([0.5, 2.0]), two) == pytest.approx(0.5, abs=1e-15)
    assert math.isnan(ind.polygon_margin(np.array([math.nan, 0.0]), square))


def test_the_cop_margin_of_a_sole_and_of_a_toe_line():
    """A sole: the CoP's distance to the nearest edge (negative outside); a toe line: to the nearer end of the line."""
    assert ind.area_margin(np.array([0.15, 0.0]), RECT) == pytest.approx(0.05, abs=1e-15)
    assert ind.area_margin(np.array([0.25, 0.0]), RECT) == pytest.approx(-0.05, abs=1e-15)
    toe = ind.contact_rectangle(talos().feet[0], "toe")
    assert toe[0] == toe[1] == talos().feet[0].toe_x
    assert ind.area_margin(np.array([toe[0], toe[2] + 0.01]), toe) == pytest.approx(0.01, abs=1e-15)
    assert ind.area_margin(np.array([toe[0], toe[3] + 0.02]), toe) == pytest.approx(-0.02, abs=1e-15)


def test_a_wrench_on_the_cone_boundary_has_margin_0():
    """Friction cone: |f_t| = mu f_z gives 0; the wrench cone: a wrench on each of its faces gives 0 (the friction
    pyramid, the CoP on the sole's edge, the largest yaw moment), one inside a positive margin."""
    mu, fz = 0.6, 300.0
    assert ind.friction_margin(np.array([mu * fz * 0.6, mu * fz * 0.8, fz]), mu) == pytest.approx(0.0, abs=1e-12)
    assert ind.friction_margin(np.array([0.0, 0.0, fz]), mu) == pytest.approx(mu * fz)
    X, Y = 0.5 * (RECT[1] - RECT[0]), 0.5 * (RECT[3] - RECT[2])
    centre = np.array([0.5 * (RECT[0] + RECT[1]), 0.5 * (RECT[2] + RECT[3]), 0.0])

    def at_origin(f, tau_centre):  # the moment at the sole origin of a moment at the rectangle's centre
        return np.asarray(tau_centre) + np.cross(centre, f)

    cases = [
        ([mu * fz, 0.0, fz], [0.0, 0.0, 0.0]),
        ([0.0, -mu * fz, fz], [0.0, 0.0, 0.0]),
        ([0.0, 0.0, fz], [Y * fz, 0.0, 0.0]),
        ([0.0, 0.0, fz], [0.0, -X * fz, 0.0]),
        ([0.0, 0.0, fz], [0.0, 0.0, mu * (X + Y) * fz]),
        ([0.0, 0.0, fz], [0.0, 0.0, -mu * (X + Y) * fz]),
    ]
    for f, tau in cases:
        f = np.array(f)
        assert ind.wrench_cone_margin(f, at_origin(f, tau), RECT, mu) == pytest.approx(0.0, abs=1e-9), (f, tau)
    f = np.array([0.0, 0.0, fz])
    assert ind.wrench_cone_margin(f, at_origin(f, [0.0, 0.0, 0.0]), RECT, mu) == pytest.approx(fz)


@pytest.mark.slow
def test_the_wrench_cone_margin_agrees_with_the_wrenches_corner_forces_can_make():
    """The closed-form cone is the set of wrenches four corner forces in their friction pyramids make: for 200
    seeded random wrenches, a linear program finds such forces exactly when the margin is >= 0 (margins within
    1e-6 N of 0 not counted), and the margin of a wrench made from such forces is never negative."""
    mu = 0.5
    corners = np.array([(x, y, 0.0) for x in RECT[:2] for y in RECT[2:]])
    # wrench (f, m at the sole origin) = A @ (corner forces stacked); pyramid: |fx|, |fy| <= mu fz
    A = np.zeros((6, 12))
    for k, p in enumerate(corners):
        A[:3, 3 * k : 3 * k + 3] = np.eye(3)
        A[3:, 3 * k : 3 * k + 3] = pin.skew(p)
    G = np.zeros((16, 12))
    for k in range(4):
        for r, (axis, sign) in enumerate(((0, 1), (0, -1), (1, 1), (1, -1))):
            G[4 * k + r, 3 * k + axis] = sign
            G[4 * k + r, 3 * k + 2] = -mu
    rng = np.random.default_rng(23)
    agree = 0
    for _ in range(200):
        f = np.array([*rng.normal(0, 60, 2), rng.uniform(50, 400)])
        m = np.array([*rng.normal(0, 15, 2), rng.normal(0, 20)]) + np.cross([0.05, 0.01, 0.0], f)
        margin = ind.wrench_cone_margin(f, m, RECT, mu)
        if abs(margin) < 1e-6:
            continue
        lp = linprog(np.zeros(12), A_ub=G, b_ub=np.zeros(16), A_eq=A, b_eq=np.concatenate([f, m]), bounds=(None, None))
        assert lp.status in (0, 2)
        assert (lp.status == 0) == (margin > 0), (f, m, margin)
        agree += 1
        made = A @ np.concatenate(
            [
                [mu * z * u, mu * z * w, z]
                for (u, w), z in zip(rng.uniform(-1, 1, (4, 2)), rng.uniform(1, 100, 4), strict=True)
            ]
        )
        assert ind.wrench_cone_margin(made[:3], made[3:], RECT, mu) >= -1e-9
    assert agree > 150


def test_a_toe_line_contact_has_the_cone_of_a_line():
    """On a toe line (the rectangle's x extent 0 at x_max): a wrench at the line's middle with |tau_x| = Y f_z is on
    the boundary; the moment about the line is not a row (zero by construction)."""
    mu, fz = 0.8, 200.0
    rect = (0.2, 0.2, -0.05, 0.07)
    Y = 0.06
    mid = np.array([0.2, 0.01, 0.0])
    f = np.array([0.0, 0.0, fz])
    assert ind.wrench_cone_margin(f, np.array([Y * fz, 0.0, 0.0]) + np.cross(mid, f), rect, mu) == pytest.approx(
        0.0, abs=1e-9
    )
    assert ind.wrench_cone_margin(f, np.cross(mid, f), rect, mu) == pytest.approx(fz)


def test_the_zmp_of_the_cart_table_model():
    """The gravito-inertial wrench of a CoM at height h accelerating at a_x with no angular momentum rate: the ZMP is
    c_x - h a_x / g (the cart-table model), on a level plane."""
    h, ax, m = 0.8, 1.5, 50.0
    com = np.array([0.1, -0.2, h])
    rate = pin.Force(np.array([m * ax, 0.0, 0.0]), np.zeros(3))
    z = ind.zmp(com, rate, m, pin.SE3.Identity())
    assert z == pytest.approx([0.1 - h * ax / GRAVITY, -0.2], abs=1e-15)


def test_on_the_toes_the_indicators_read_the_toe_lines():
    """Talos with its left heel raised 3 deg (on its toe line) and the right foot flat, 3 samples under the joint PD:
    the left foot's CoP margin is its distance to the nearer end of the toe line, its wrench-cone margin finite and
    at most its friction rows allow; the support polygon is the hull of the toe line and the right sole, so the ZMP
    (= the CoP, no push, 1e-9 m) is inside it."""
    setup = prepare(talos(), Toes(heel=(math.radians(3.0), 0.0)), com=None)
    n = setup.model.n_joints
    joints = setup.q0[setup.model.nq - n :]
    controller = SpatialJointPD(SpatialPDGains((0.0,) * n, (0.0,) * n, tuple(joints)))
    traj = simulate_spatial(setup, controller, 0.004, 0.002)
    assert [c for c in traj.contact] == [("toe", "flat")] * 3
    x = ind.indicators(setup.scene, traj, 1.0)
    _, _, y0, y1 = talos().feet[0].rectangle
    py = traj.cop[:, 0, 1]
    assert np.allclose(x.cop_margin[:, 0], np.minimum(py - y0, y1 - py), rtol=0, atol=1e-15)
    f = traj.force[:, 0]
    assert np.all(np.isfinite(x.wrench_cone_margin[:, 0]))
    assert np.all(x.wrench_cone_margin[:, 0] <= f[:, 2] - np.maximum(abs(f[:, 0]), abs(f[:, 1])) + 1e-9)
    assert np.abs(x.zmp - x.cop).max() < 1e-9
    data = setup.scene.model.createData()
    for row in range(3):
        pin.framesForwardKinematics(setup.scene.model, data, traj.q[row])
        toe, heel = [data.oMf[setup.scene.model.getFrameId(f"left_{e}")].translation for e in ("toe", "heel")]
        assert toe[2] == pytest.approx(0.0, abs=1e-9) and heel[2] > 0.005  # the left heel is up
        hull = []
        for k, f in enumerate(setup.scene.sole_frames):
            x0_, x1_, y0_, y1_ = ind.contact_rectangle(talos().feet[k], traj.contact[row][k])
            hull += [data.oMf[f].act(np.array([a, b, 0.0]))[:2] for a in (x0_, x1_) for b in (y0_, y1_)]
        polygon = ind.convex_hull(np.array(hull))
        assert len(polygon) >= 5  # the toe line's two ends and the flat sole's corners (some inside the hull)
        assert x.capture_margin[row] == pytest.approx(ind.polygon_margin(x.capture_point[row], polygon), abs=1e-15)
        assert ind.polygon_margin(x.cop[row], polygon) > 0.0  # positive normal forces: the CoP is inside
