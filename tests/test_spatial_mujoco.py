"""MuJoCo as the independent engine of the spatial model: the exported MJCF has Pinocchio's dynamics.

Each check maps MuJoCo's quantities into Pinocchio's coordinates with
:class:`~uneven.model.spatial.coordinates.CoordinateMap` and compares, per state:

- mass matrix (``mj_fullM`` vs ``pin.crba``): ``max|M_mj - M_pin| / max|M_pin|`` <= 1e-10;
- bias forces (``qfrc_bias`` vs ``pin.nonLinearEffects``): ``max|b_mj - b_pin| / max|b_pin|`` <= 1e-10;
- frame Jacobians (``mj_jacSite`` vs ``pin.getFrameJacobian``, LOCAL_WORLD_ALIGNED) and their drift
  ``J'v`` (``mj_jacDot`` vs Pinocchio's classical frame acceleration at zero ``a``), relative the same way;

over 50 random states per case (seeded): configurations uniform within the URDF's joint limits (else
[-pi, pi]), base within 1 m and any orientation, board tilts within 0.5 rad, velocities N(0, 2) per entry.
"""

from __future__ import annotations

import os

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from uneven.core.errors import InputError
from uneven.model.spatial.coordinates import CoordinateMap, mujoco_terms, pinocchio_terms
from uneven.model.spatial.mjcf import Box, JointSpring, spatial_mjcf
from uneven.model.urdf import resolve_urdf
from uneven.simulation.spatial_contact import (
    ContactScene,
    Departure,
    SceneSim,
    Sole,
    departure,
    run_contact_scene,
)
from uneven.simulation.spatial_standing import JointPD, append_board, stand_on_board

TOL = 1e-10
STATES = 50
ROBOTS = ("talos", "g1", "icub")
#: per robot, its sole frames (G1's URDF has none: its ankle-roll links)
SOLES = {
    "talos": ("left_sole_link", "right_sole_link"),
    "g1": ("left_ankle_roll_link", "right_ankle_roll_link"),
    "icub": ("l_sole", "r_sole"),
}
BOARD_MASS, BOARD_COM = 6.0, np.array([0.01, -0.02, -0.03])
BOARD_INERTIA = np.array([[0.30, 0.01, -0.02], [0.01, 0.45, 0.03], [-0.02, 0.03, 0.70]])


def robot_model(name: str) -> pin.Model:
    return pin.buildModelFromUrdf(str(resolve_urdf(f"example-robot-data:{name}")), pin.JointModelFreeFlyer())


def with_board(model: pin.Model, joint: str = "hinge", axis_deg: float = 30.0, name: str = "board") -> pin.Model:
    """The model with a board appended: on a hinge (horizontal axis at ``axis_deg`` from x) or a ball, 0.2 m down."""
    model = pin.Model(model)
    if joint == "hinge":
        a = np.radians(axis_deg)
        jm = pin.JointModelRevoluteUnaligned(np.array([np.cos(a), np.sin(a), 0.0]))
    else:
        jm = pin.JointModelSpherical()
    placement = pin.SE3(pin.rpy.rpyToMatrix(0.1, -0.2, 0.3), np.array([0.05, -0.02, -0.2]))
    j = model.addJoint(0, jm, placement, name)
    model.appendBodyToJoint(j, pin.Inertia(BOARD_MASS, BOARD_COM, BOARD_INERTIA), pin.SE3.Identity())
    top = pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.05]))
    model.addFrame(pin.Frame(f"{name}_top", j, 0, top, pin.FrameType.OP_FRAME))
    return model


def robot_on_board(name: str) -> pin.Model:
    """The robot's free-flyer below the board's hinge (robot and board coupled in the tree)."""
    robot = robot_model(name)
    board = with_board(pin.Model(), "hinge", 90.0)
    return pin.appendModel(board, robot, board.getFrameId("board_top"), pin.SE3.Identity())


def with_stage(model: pin.Model, joints: list[pin.JointModel], massless: bool = False) -> pin.Model:
    """The model with a support mechanism appended: ``joints`` chained at one origin, the board on the last."""
    model = pin.Model(model)
    parent, placement = 0, pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, 0.4), np.array([0.1, 0.0, -0.3]))
    for k, joint in enumerate(joints):
        parent = model.addJoint(parent, joint, placement, f"board_{k}")
        placement = pin.SE3.Identity()
    if not massless:
        model.appendBodyToJoint(parent, pin.Inertia(BOARD_MASS, BOARD_COM, BOARD_INERTIA), pin.SE3.Identity())
    return model


def every_joint_kind() -> pin.Model:
    """A small tree with every joint kind of JOINT_KINDS: free, ball, (unbounded) revolutes and prismatics."""
    model, rng = pin.Model(), np.random.default_rng(1)
    kinds = [
        pin.JointModelRUBY(),
        pin.JointModelPrismaticUnaligned(np.array([0.0, -0.6, 0.8])),
        pin.JointModelSpherical(),
        pin.JointModelRevoluteUnboundedUnaligned(),  # its axis (x) cannot be set from Python
        pin.JointModelPZ(),
        pin.JointModelRX(),
    ]
    parent = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Random(), "base")
    for k, joint in enumerate(kinds):
        parent = model.addJoint(parent if k != 4 else 1, joint, pin.SE3.Random(), f"j{k}")
    for j in range(1, model.njoints):  # a box of random size, turned and offset at random
        box = pin.Inertia.FromBox(rng.uniform(0.5, 2.0), *rng.uniform(0.05, 0.4, 3))
        model.appendBodyToJoint(j, box, pin.SE3.Random())
    return model


def random_state(model: pin.Model, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    q = pin.neutral(model)
    for j in range(1, model.njoints):
        joint, i = model.joints[j], model.joints[j].idx_q
        if joint.shortname() == "JointModelFreeFlyer":
            x = rng.normal(size=4)
            q[i : i + 7] = np.concatenate([rng.uniform(-1.0, 1.0, 3), x / np.linalg.norm(x)])
        elif joint.nq == 2:  # unbounded revolute: (cos, sin)
            a = rng.uniform(-np.pi, np.pi)
            q[i : i + 2] = [np.cos(a), np.sin(a)]
        elif joint.shortname() == "JointModelSpherical":
            x = np.concatenate([0.5 * rng.uniform(-1.0, 1.0, 3) / np.sqrt(3), [1.0]])
            q[i : i + 4] = x / np.linalg.norm(x)
        elif model.names[j].startswith("board"):
            q[i] = rng.uniform(-0.5, 0.5)
        else:
            lo, hi = model.lowerPositionLimit[i], model.upperPositionLimit[i]
            if not (-10.0 < lo < hi < 10.0):
                lo, hi = -np.pi, np.pi
            q[i] = rng.uniform(lo, hi)
    return q, rng.normal(scale=2.0, size=model.nv)


def rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


def exported(model: pin.Model, cmap_type: type[CoordinateMap] = CoordinateMap, **kwargs):
    scene = spatial_mjcf(model, **kwargs)
    mj_model = mujoco.MjModel.from_xml_string(scene.xml)
    return scene, mj_model, mujoco.MjData(mj_model), cmap_type.between(model, mj_model)


def worst_disagreement(model: pin.Model, cmap_type: type[CoordinateMap] = CoordinateMap, seed: int = 21):
    """Largest relative disagreement of M and of b over STATES random states."""
    _, mj_model, mj_data, cmap = exported(model, cmap_type)
    data, rng = model.createData(), np.random.default_rng(seed)
    worst_m = worst_b = 0.0
    for _ in range(STATES):
        q, v = random_state(model, rng)
        ours, theirs = pinocchio_terms(model, data, q, v), mujoco_terms(mj_model, mj_data, cmap, q, v)
        worst_m = max(worst_m, rel(theirs.mass_matrix, ours.mass_matrix))
        worst_b = max(worst_b, rel(theirs.bias, ours.bias))
    return worst_m, worst_b


CASES = {
    **{f"{name}-hinge": (lambda name=name: with_board(robot_model(name), "hinge", 30.0)) for name in ROBOTS},
    "talos-ball": lambda: with_board(robot_model("talos"), "ball"),
    # supports as chained joints at one origin, the board on the last (one MuJoCo body, joints in order)
    "g1-ball-as-roll-pitch-hinges": lambda: with_stage(robot_model("g1"), [pin.JointModelRX(), pin.JointModelRY()]),
    "icub-rolling-slide-hinge": lambda: with_stage(robot_model("icub"), [pin.JointModelPX(), pin.JointModelRY()]),
    "talos-deck-xy-roll-pitch": lambda: with_stage(
        robot_model("talos"), [pin.JointModelPX(), pin.JointModelPY(), pin.JointModelRX(), pin.JointModelRY()]
    ),
    "talos-massless-hinge": lambda: with_stage(robot_model("talos"), [pin.JointModelRY()], massless=True),
    "every-joint-kind": every_joint_kind,
    "talos-on-board-hinge": lambda: robot_on_board("talos"),
    "g1-reduced-arms-locked-pitch-hinge": lambda: with_board(
        pin.buildReducedModel(
            robot_model("g1"),
            [robot_model("g1").getJointId(n) for n in robot_model("g1").names if "shoulder" in n or "wrist" in n],
            pin.neutral(robot_model("g1")),
        ),
        "hinge",
        0.0,
    ),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(CASES))
def test_mass_matrix_and_bias_agree(case: str) -> None:
    worst_m, worst_b = worst_disagreement(CASES[case]())
    print(f"{case}: max rel. disagreement M {worst_m:.2e}, b {worst_b:.2e}")
    assert worst_m <= TOL
    assert worst_b <= TOL


class WorldLinearVelocity(CoordinateMap):
    """A wrong map: it takes Pinocchio's free-flyer linear velocity to be in the world frame (T = I)."""

    def _rotation(self, s, q):  # noqa: D102
        return np.eye(3)

    def velocity_matrix_rate(self, q, v):  # noqa: D102
        return np.zeros(self.mj_nv)


class XyzwQuaternion(CoordinateMap):
    """A wrong map: it copies Pinocchio's (x, y, z, w) quaternion into MuJoCo's (w, x, y, z) slots unchanged."""

    def to_qpos(self, q):  # noqa: D102
        qpos = super().to_qpos(q)
        for s in self.slots:
            if s.kind in ("free", "ball"):
                k = s.qposadr + (3 if s.kind == "free" else 0)
                qpos[k : k + 4] = q[s.idx_q + (3 if s.kind == "free" else 0) :][:4]
        return qpos


@pytest.mark.parametrize("wrong", [WorldLinearVelocity, XyzwQuaternion])
def test_a_wrong_map_fails_the_check(wrong: type[CoordinateMap]) -> None:
    worst_m, worst_b = worst_disagreement(with_board(robot_model("talos"), "ball"), wrong)
    assert max(worst_m, worst_b) > 1e-3


def test_mjcf_has_the_exact_inertias_and_no_passive_forces() -> None:
    model = with_board(robot_model("icub"), "hinge", 30.0)
    scene, mj_model, _, _ = exported(model)
    body = {mj_model.body(i).name: i for i in range(mj_model.nbody)}
    assert mj_model.nbody == model.njoints and mj_model.nv == model.nv and mj_model.nq == model.nq
    for j in range(1, model.njoints):
        i = body[scene.bodies[j]]
        inertia = model.inertias[j]
        assert mj_model.body_mass[i] == inertia.mass
        np.testing.assert_allclose(mj_model.body_ipos[i], inertia.lever, rtol=0, atol=1e-15)
        # MuJoCo stores the principal moments and axes; rebuild the tensor
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, mj_model.body_iquat[i])
        R = R.reshape(3, 3)
        tensor = R @ np.diag(mj_model.body_inertia[i]) @ R.T
        pad = scene.padded.get(scene.bodies[j], 0.0)
        scale = max(np.abs(inertia.inertia).max(), pad)  # MuJoCo's eigen-decomposition: ~10 eps relative
        np.testing.assert_allclose(tensor, inertia.inertia + pad * np.eye(3), rtol=0, atol=1e-13 * scale)
    # iCub's point-mass links are the only padded ones, by MIN_INERTIA
    assert scene.padded and set(scene.padded.values()) == {1e-12}
    joint_of = {body: j for j, body in scene.bodies.items()}
    assert all(np.linalg.eigvalsh(model.inertias[joint_of[b]].inertia)[0] < 1e-15 for b in scene.padded)
    assert np.all(mj_model.dof_damping == 0) and np.all(mj_model.dof_armature == 0)
    assert np.all(mj_model.jnt_stiffness == 0) and np.all(mj_model.dof_frictionloss == 0)
    np.testing.assert_array_equal(mj_model.opt.gravity, model.gravity.linear)


def test_coordinate_maps_round_trip_and_keep_power() -> None:
    model = with_board(robot_on_board("talos"), "ball", name="board_2")
    _, _, _, cmap = exported(model)
    rng = np.random.default_rng(3)
    for _ in range(10):
        q, v = random_state(model, rng)
        np.testing.assert_allclose(cmap.to_q(cmap.to_qpos(q)), q, atol=1e-14)
        np.testing.assert_allclose(cmap.to_v(q, cmap.to_qvel(q, v)), v, atol=1e-13)
        tau = rng.normal(size=model.nv)
        assert cmap.force_to_mujoco(q, tau) @ cmap.to_qvel(q, v) == pytest.approx(tau @ v, rel=1e-13)


@pytest.mark.slow
@pytest.mark.parametrize("name", ROBOTS)
def test_frame_jacobians_and_their_drift_agree(name: str) -> None:
    model = with_board(robot_model(name), "hinge", 30.0)
    frames = [*SOLES[name], "board_top"]
    _, mj_model, mj_data, cmap = exported(model, sites=frames)
    data, rng = model.createData(), np.random.default_rng(5)
    worst = 0.0
    for _ in range(STATES):
        q, v = random_state(model, rng)
        mujoco_terms(mj_model, mj_data, cmap, q, v)  # runs mj_forward at (q, v)
        T, Tdot_v, qvel = cmap.velocity_matrix(q), cmap.velocity_matrix_rate(q, v), cmap.to_qvel(q, v)
        pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        for frame in frames:
            fid, sid = model.getFrameId(frame), mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_SITE, frame)
            jp, jr = np.zeros((3, mj_model.nv)), np.zeros((3, mj_model.nv))
            mujoco.mj_jacSite(mj_model, mj_data, jp, jr, sid)
            theirs = np.vstack([jp, jr]) @ T
            ours = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            worst = max(worst, rel(theirs, ours))
            dp, dr = np.zeros((3, mj_model.nv)), np.zeros((3, mj_model.nv))
            mujoco.mj_jacDot(mj_model, mj_data, dp, dr, mj_data.site_xpos[sid], mj_model.site_bodyid[sid])
            theirs_drift = np.vstack([dp, dr]) @ qvel + np.vstack([jp, jr]) @ Tdot_v
            acc = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            worst = max(worst, rel(theirs_drift, np.concatenate([acc.linear, acc.angular])))
            np.testing.assert_allclose(mj_data.site_xpos[sid], data.oMf[fid].translation, rtol=0, atol=1e-12)
    print(f"{name}: max rel. disagreement of J and J'v {worst:.2e}")
    assert worst <= TOL


def test_welded_soles_are_the_same_constraint() -> None:
    """Soles welded to board frames placed where the soles stand: zero residual; MuJoCo's rows span Pinocchio's."""
    model = with_board(robot_model("talos"), "hinge", 0.0)
    data = model.createData()
    q0 = pin.neutral(model)
    pin.framesForwardKinematics(model, data, q0)
    board = model.getJointId("board")
    welds = []
    for sole in SOLES["talos"]:
        on_board = data.oMi[board].inverse() * data.oMf[model.getFrameId(sole)]
        model.addFrame(pin.Frame(f"board_{sole}", board, 0, on_board, pin.FrameType.OP_FRAME))
        welds.append((sole, f"board_{sole}"))
    data = model.createData()
    _, mj_model, mj_data, cmap = exported(model, welds=welds)
    assert mj_model.neq == 2
    rng = np.random.default_rng(8)
    for tilt in (0.0, 0.2):
        q = q0.copy()
        q[model.joints[board].idx_q] = tilt
        mujoco_terms(mj_model, mj_data, cmap, q, rng.normal(size=model.nv))
        residual = np.abs(mj_data.efc_pos[: mj_data.nefc]).max()
        if tilt == 0.0:
            assert residual < 1e-12
        else:  # the board tilted without the robot: both welds are violated
            assert residual > 0.1
    J_mj = mj_data.efc_J.reshape(mj_data.nefc, mj_model.nv) @ cmap.velocity_matrix(q)
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    for k, (sole, target) in enumerate(welds):
        J = pin.getFrameJacobian(model, data, model.getFrameId(sole), pin.LOCAL_WORLD_ALIGNED) - pin.getFrameJacobian(
            model, data, model.getFrameId(target), pin.LOCAL_WORLD_ALIGNED
        )
        rows = J_mj[6 * k : 6 * k + 6]
        # every MuJoCo weld row is a combination of Pinocchio's relative-Jacobian rows, and back
        for a, b in ((rows, J), (J, rows)):
            coef, *_ = np.linalg.lstsq(b.T, a.T, rcond=None)
            assert np.abs(b.T @ coef - a.T).max() <= TOL * np.abs(a).max()


def test_bad_models_get_one_clear_line() -> None:
    model = pin.Model()
    model.addJoint(0, pin.JointModelPlanar(), pin.SE3.Identity(), "slider")
    with pytest.raises(InputError, match=r"^pinocchio model: key 'joints\[slider\]': value 'JointModelPlanar'"):
        spatial_mjcf(model)
    talos = robot_model("talos")
    with pytest.raises(InputError, match=r"^pinocchio model: key 'sites': value 'no_such_frame' is invalid"):
        spatial_mjcf(talos, sites=["no_such_frame"])
    with pytest.raises(InputError, match=r"^pinocchio model: key 'springs': value 'root_joint' is invalid"):
        spatial_mjcf(talos, springs={"root_joint": JointSpring(1.0)})
    skew = pin.Model()
    skew.addJoint(0, pin.JointModelPrismaticUnaligned(np.array([0.3, -0.4, 0.866])), pin.SE3.Identity(), "slide")
    with pytest.raises(InputError, match=r"^pinocchio model: key 'joints\[slide\].axis': value '0.3 -0.4 0.866'"):
        spatial_mjcf(skew)
    thin = pin.Model()
    thin.appendBodyToJoint(
        thin.addJoint(0, pin.JointModelRX(), pin.SE3.Identity(), "rod"),
        pin.Inertia(1.0, np.zeros(3), np.diag([0.1, 0.1, 0.3])),
        pin.SE3.Identity(),
    )
    with pytest.raises(InputError, match=r"^pinocchio model: key 'inertias\[rod\]': value .* A \+ B >= C"):
        spatial_mjcf(thin)
    with pytest.raises(InputError, match=r"^spatial_mjcf: key 'min_inertia': value 0.0 is invalid: a number > 1e-15"):
        spatial_mjcf(talos, min_inertia=0.0)
    with pytest.raises(InputError, match=r"^box s: key 'half_size': value \(0.1, 0.0, 0.1\) is invalid"):
        Box("s", "left_sole_link", (0.1, 0.0, 0.1))


# -- the real-contact scene ----------------------------------------------------------------------------------
TALOS_SOLES = tuple(Sole(f, 0.21, 0.138, (-0.005, 0.0)) for f in SOLES["talos"])  # TSID's Talos sole rectangle


def talos_half_sitting(model: pin.Model) -> np.ndarray:
    from example_robot_data.robots_loader import ROBOTS, getModelPath

    loader = ROBOTS["talos"]
    sub = os.path.join(loader.path, loader.srdf_subpath, loader.srdf_filename)
    pin.loadReferenceConfigurations(model, os.path.join(getModelPath(sub), sub), False)
    return model.referenceConfigurations[loader.ref_posture]


def talos_scene(joint: str = "hinge", **kwargs) -> tuple[ContactScene, np.ndarray]:
    robot = robot_model("talos")
    posture = talos_half_sitting(robot)
    model, board = append_board(robot, joint, 0.0, mass=5.0, size=(0.6, 0.5, 0.04), top_height=0.05)
    q = np.concatenate([posture, pin.neutral(model)[robot.nq :]])
    kwargs.setdefault("spring", JointSpring(2000.0, 50.0))
    scene = ContactScene(model, TALOS_SOLES, board, **kwargs)
    return scene, stand_on_board(model, q, TALOS_SOLES, board)


def robot_weight(model: pin.Model, board: str) -> float:
    return sum(model.inertias[j].mass for j in range(1, model.njoints) if model.names[j] != board) * 9.81


@pytest.mark.slow
@pytest.mark.parametrize("joint", ["hinge", "ball"])
def test_talos_stands_on_the_board_under_a_joint_pd(joint: str) -> None:
    scene, q0 = talos_scene(joint)
    pd = JointPD.standing(scene.model, q0, scene.actuated(), [s.frame for s in scene.soles], kp=1000.0, omega_max=40.0)
    traj = run_contact_scene(scene, q0, np.zeros(scene.model.nv), pd, duration=1.0)
    assert len(traj.t) == 501 and traj.steps == 500 * 4 and traj.t[-1] == pytest.approx(1.0)
    assert traj.q.shape == (501, scene.model.nq) and traj.tau.shape == (501, len(scene.actuated()))
    # the soles carry the robot's weight, both of them (after the first 0.1 s of settling)
    weight = robot_weight(scene.model, "board")
    np.testing.assert_allclose(traj.normal_force[50:].sum(axis=1), weight, rtol=0.01)
    assert traj.normal_force[50:].min() > 0.4 * weight / 2
    if joint == "hinge":  # sprung (2000 N m/rad > m g h = 820 N m/rad): the CoM stays within 1 mm, the board level
        np.testing.assert_allclose(traj.com, np.broadcast_to(traj.com[0], traj.com.shape), atol=1e-3)
        assert np.abs(traj.board_tilt).max() < 0.01
    else:  # the free ball is a seesaw in two directions: it tips, with both soles on it
        assert np.abs(traj.board_tilt[-1]) > 0.02 and np.all(np.diff(np.abs(traj.board_tilt[250:])) > 0)
    # base pose and CoM are MuJoCo's; the base pose equals the free-flyer's Pinocchio coordinates
    np.testing.assert_allclose(traj.base_position, traj.q[:, :3], atol=1e-12)
    np.testing.assert_allclose(np.abs(np.sum(traj.base_orientation * traj.q[:, 3:7], axis=1)), 1.0, atol=1e-12)


def test_without_torques_talos_falls_off_the_board() -> None:
    scene, q0 = talos_scene()
    n = len(scene.actuated())
    traj = run_contact_scene(scene, q0, np.zeros(scene.model.nv), lambda t, q, v: np.zeros(n), duration=1.0)
    assert traj.com[-1, 2] < traj.com[0, 2] - 0.2


def test_the_board_tilts_on_a_free_hinge_and_soles_slip_without_friction() -> None:
    scene, q0 = talos_scene(spring=JointSpring(0.0, 0.0))
    pd = JointPD.standing(scene.model, q0, scene.actuated(), [s.frame for s in scene.soles], kp=1000.0, omega_max=40.0)
    v0 = np.zeros(scene.model.nv)
    v0[scene.model.joints[scene.model.getJointId("board")].idx_v] = 0.2  # the board starts turning
    free = run_contact_scene(scene, q0, v0, pd, duration=0.5)
    held = run_contact_scene(talos_scene()[0], q0, v0, pd, duration=0.5)
    assert np.abs(free.board_tilt).max() > 2.0 * np.abs(held.board_tilt).max()
    assert np.sign(free.board_tilt[-1]) == np.sign(free.q[-1, -1])


def test_bad_scene_inputs_get_one_clear_line() -> None:
    scene, _ = talos_scene()
    with pytest.raises(InputError, match=r"^ContactScene: key 'friction': value 0.0 is invalid: a Coulomb"):
        ContactScene(scene.model, scene.soles, scene.board, friction=0.0)
    with pytest.raises(InputError, match=r"^sole left_sole_link: key 'width': value -0.1 is invalid"):
        Sole("left_sole_link", 0.2, -0.1)
    with pytest.raises(InputError, match=r"^ContactScene: key 'timestep': value 0.0003 is invalid: a whole fraction"):
        run_contact_scene(
            ContactScene(scene.model, scene.soles, scene.board, timestep=3e-4),
            pin.neutral(scene.model),
            np.zeros(scene.model.nv),
            lambda t, q, v: 0.0,
            0.1,
        )


@pytest.mark.slow
def test_departure_of_soft_contact_from_welded_soles() -> None:
    scene, q0 = talos_scene()
    pd = JointPD.standing(scene.model, q0, scene.actuated(), [s.frame for s in scene.soles], kp=1000.0, omega_max=40.0)
    v0 = np.zeros(scene.model.nv)
    contact = run_contact_scene(scene, q0, v0, pd, duration=0.5)
    welded = run_contact_scene(scene, q0, v0, pd, duration=0.5, welded=True)
    assert departure(contact, contact) == Departure(0.0, 0.0, 0.0, 0.0)
    d = departure(contact, welded)
    print(f"soft contact vs welded soles over 0.5 s: {d}")
    # the two soft models differ (the contact settles by millimetres) but stay within 5 mm and 0.01 rad
    assert 1e-5 < d.com < 5e-3 and d.base_position < 5e-3 and d.board_tilt < 0.01 and d.base_orientation < 0.01
    np.testing.assert_array_equal(welded.normal_force, 0.0)
    with pytest.raises(InputError, match=r"^departure: key 't': value '251 vs 126 samples' is invalid"):
        departure(contact, run_contact_scene(scene, q0, v0, pd, duration=0.25))


def test_talos_stands_on_a_rolling_seesaw() -> None:
    """The roller (a cylinder about the hinge axis, radius R) carries robot and board on the floor, never the soles."""
    robot = robot_model("talos")
    radius = 0.362  # the iCub seesaw's (Nava et al. 2017), top 0.1 m above the floor
    model, board = append_board(robot, "rolling", 0.0, mass=4.2, size=(0.6, 0.4, 0.04), top_height=0.1 - radius)
    q = stand_on_board(model, np.concatenate([talos_half_sitting(robot), np.zeros(3)]), TALOS_SOLES, board)
    scene = ContactScene(model, TALOS_SOLES, board, spring=JointSpring(3000.0, 50.0))
    assert scene.actuated() == list(robot.names[2:]) and scene.floor_height() == pytest.approx(-radius)
    assert scene.board.joints == ("board_slide", "board_lift", "board")
    pd = JointPD.standing(model, q, scene.actuated(), [s.frame for s in scene.soles], kp=1000.0, omega_max=40.0)
    sim = SceneSim(scene, 0.002)
    sim.set_state(q, np.zeros(model.nv))
    roller = mujoco.mj_name2id(sim.mj_model, mujoco.mjtObj.mjOBJ_GEOM, "roller")
    weight, total = robot_weight(model, "board"), robot_weight(model, "")
    wrench = np.zeros(6)
    for i in range(250):
        q_i, v_i = sim.state()
        sim.step_period(q_i, pd(i * 0.002, q_i, v_i))
    mujoco.mj_forward(sim.mj_model, sim.mj_data)
    on_roller, soles_on_roller = 0.0, 0
    for k in range(sim.mj_data.ncon):
        c = sim.mj_data.contact[k]
        if roller in (c.geom1, c.geom2):
            mujoco.mj_contactForce(sim.mj_model, sim.mj_data, k, wrench)
            on_roller += wrench[0]
            soles_on_roller += int(bool({c.geom1, c.geom2} & set(sim.sole_geoms)))
    assert soles_on_roller == 0
    np.testing.assert_allclose(sim.normal_forces().sum(), weight, rtol=0.01)
    np.testing.assert_allclose(on_roller, total, rtol=0.01)
    q_end, _ = sim.state()
    assert abs(q_end[-1]) < 0.01 and abs(q_end[-3] - radius * q_end[-1]) < 1e-4  # level; rolled, if at all
