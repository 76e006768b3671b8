"""The spatial path's dynamics: constraint kinematics, constrained dynamics, wrenches, impacts, conservation."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from spatial_cases import talos, talos_on_board
from uneven.controllers.spatial_joint_pd import SpatialJointPD, automatic_gains
from uneven.model.spatial.constraints import TOE_ROWS, ConstraintSet, SoleOnSupport
from uneven.simulation.spatial.setup import prepare
from uneven.simulation.spatial.simulate import simulate_spatial
from uneven.supports.spatial.board import Board
from uneven.supports.spatial.toes import Toes


def _random_state(setup, rng):
    m = setup.scene.model
    q = pin.randomConfiguration(m, -np.ones(m.nq), np.ones(m.nq))
    return q, rng.normal(size=m.nv), rng.normal(size=m.nv)


@pytest.mark.parametrize("rows", [(0, 1, 2, 3, 4, 5), TOE_ROWS], ids=["flat", "toe-line"])
def test_constraint_drift_term_is_the_derivative_of_the_relative_twist(rows, rng):
    """``J a + gamma`` equals the central difference of the relative twist along a motion (sole on a rolling board)."""
    setup = prepare(talos(), Board(kind="rolling", radius=0.3, height=-0.2))
    m, dyn = setup.scene.model, setup.model.dynamics
    q, v, a = _random_state(setup, rng)
    cset = ConstraintSet(
        (
            SoleOnSupport("left", setup.scene.sole_frames[0], setup.scene.top_frame, pin.SE3.Random(), rows),
            SoleOnSupport("right", m.getFrameId("right_toe"), 0, pin.SE3.Random(), rows),
        )
    )
    r = dyn.rows(q, v, cset, 0.0)

    def twist(eps: float) -> np.ndarray:
        return dyn.rows(pin.integrate(m, q, eps * v + 0.5 * eps**2 * a), v + eps * a, cset, 0.0).velocity

    eps = 1e-5
    fd = (twist(eps) - twist(-eps)) / (2 * eps)
    assert np.abs(fd - (r.J @ a + r.gamma)).max() < 1e-7 * max(1.0, np.abs(fd).max())
    assert np.abs(r.velocity - r.J @ v).max() < 1e-12


def test_constrained_dynamics_equals_pinocchio_constraint_dynamics(rng):
    """The KKT solve on the soles welded to a hinge board equals ``pin.constraintDynamics`` (6D relative contacts)."""
    setup = talos_on_board(tilt_deg=3.0)
    m, dyn = setup.scene.model, setup.model.dynamics
    q = setup.q0
    v = setup.model.dynamics.project(q, rng.normal(size=m.nv), setup.mode0.constraints).v
    tau = np.zeros(m.nv)
    tau[list(setup.scene.actuated)] = rng.normal(scale=20.0, size=len(setup.scene.actuated))
    data = m.createData()
    pin.framesForwardKinematics(m, data, q)
    models = pin.StdVec_RigidConstraintModel()
    top = m.frames[setup.scene.top_frame]
    for f in setup.scene.sole_frames:
        frame = m.frames[f]
        in_top_joint = data.oMi[top.parentJoint].inverse() * data.oMf[f]
        models.append(
            pin.RigidConstraintModel(
                pin.ContactType.CONTACT_6D,
                m,
                frame.parentJoint,
                frame.placement,
                top.parentJoint,
                in_top_joint,
                pin.LOCAL,
            )
        )
    datas = pin.StdVec_RigidConstraintData()
    for c in models:
        datas.append(c.createData())
    pdata = m.createData()
    pin.initConstraintDynamics(m, pdata, models, datas)
    a_pin = pin.constraintDynamics(m, pdata, q, v, tau, models, datas, pin.ProximalSettings(1e-14, 0.0, 1)).copy()
    sol = dyn.solve(q, v, tau, setup.mode0.constraints)
    assert np.abs(sol.a - a_pin).max() < 1e-9 * max(1.0, np.abs(a_pin).max())
    assert np.abs(sol.force - pdata.lambda_c).max() < 1e-8 * np.abs(sol.force).max()


@pytest.mark.parametrize("support", ["hinge", "rolling", "toes"])
def test_contact_wrench_equals_the_newton_euler_residual(support, rng):
    """``rnea(q, v, a) - tau = J^T lambda`` to 1e-9, and ``lambda`` recovered from that residual alone."""
    if support == "toes":
        setup = prepare(talos(), Toes(heel=(0.05, 0.03)))
    elif support == "rolling":
        setup = prepare(talos(), Board(kind="rolling", radius=0.362, height=-0.262, mass=4.2, tilt=(0.02,)))
    else:
        setup = talos_on_board(tilt_deg=2.0, tilt_rate_deg_s=5.0)
    m, dyn = setup.scene.model, setup.model.dynamics
    q = setup.q0
    v = dyn.project(q, setup.v0 + 0.1 * rng.normal(size=m.nv), setup.mode0.constraints).v
    tau = np.zeros(m.nv)
    tau[list(setup.scene.actuated)] = rng.normal(scale=30.0, size=len(setup.scene.actuated))
    sol = dyn.solve(q, v, tau, setup.mode0.constraints)
    residual = pin.rnea(m, m.createData(), q, v, sol.a) - tau
    J = sol.rows.J
    assert np.abs(residual - J.T @ sol.force).max() < 1e-9 * max(1.0, np.abs(residual).max())
    newton_euler = np.linalg.lstsq(J.T, residual, rcond=None)[0]
    assert np.abs(newton_euler - sol.force).max() < 1e-9 * np.abs(sol.force).max()


@pytest.mark.slow
def test_heel_strike_velocity_satisfies_the_new_constraints_and_the_impulse_is_the_momentum_jump():
    """At each heel strike: ``J v+ = 0`` and ``M (v+ - v-) = J^T Lambda``; with both feet flat after the second
    strike, ``v+`` equals Pinocchio's ``impulseDynamics`` on two 6D contacts."""
    setup = prepare(talos(), Toes(heel=(math.radians(2.0), math.radians(1.5))), com=(0.03, 0.0))
    gains = automatic_gains(setup.model, setup.q0, setup.mode0)
    traj = simulate_spatial(setup, SpatialJointPD(gains), 0.05, 0.002, 10)
    assert [e.name for e in traj.events] == ["heel_strike_right", "heel_strike_left"]
    assert traj.mode[-1] == "flat-flat"
    m, dyn = setup.scene.model, setup.model.dynamics
    toes = setup.support
    placements = {}
    for e in traj.events:
        q, v_minus, v_plus = e.q_after, e.v_before, e.v_after
        mode = toes._mode(
            setup.scene,
            dyn,
            _placements(setup),
            tuple("flat" if "flat" in s else "toe" for s in e.mode_after.split("-")),
        )
        rows = dyn.rows(q, v_plus, mode.constraints, e.time)
        assert np.abs(rows.J @ v_plus).max() < 1e-12
        M = dyn.mass_matrix(q)
        impulse = np.concatenate([list(e.info["impulse"][side].values()) for side in ("left", "right")])
        assert np.abs(M @ (v_plus - v_minus) - rows.J.T @ impulse).max() < 1e-9 * np.abs(M @ v_minus).max()
        placements = e
    # the second strike leaves both feet flat: Pinocchio's impulse dynamics on two 6D contacts
    e = placements
    models = pin.StdVec_RigidConstraintModel()
    data = m.createData()
    pin.framesForwardKinematics(m, data, e.q_after)
    for f in setup.scene.sole_frames:
        frame = m.frames[f]
        models.append(
            pin.RigidConstraintModel(
                pin.ContactType.CONTACT_6D, m, frame.parentJoint, frame.placement, 0, data.oMf[f], pin.LOCAL
            )
        )
    datas = pin.StdVec_RigidConstraintData()
    for c in models:
        datas.append(c.createData())
    pdata = m.createData()
    pin.initConstraintDynamics(m, pdata, models, datas)
    v_pin = pin.impulseDynamics(
        m, pdata, e.q_after, e.v_before, models, datas, 0.0, pin.ProximalSettings(1e-14, 0.0, 1)
    )
    assert np.abs(v_pin - e.v_after).max() < 1e-9


def _placements(setup):
    """The toe and flat placements of each foot, as the toes support builds them at the start."""
    import pinocchio as pin

    toes, scene = setup.support, setup.scene
    data = scene.model.createData()
    pin.framesForwardKinematics(scene.model, data, setup.q0)
    out = {}
    for i, (side, sole) in enumerate(zip(("left", "right"), scene.sole_frames, strict=True)):
        toe = scene.model.getFrameId(f"{side}_toe")
        flat = data.oMf[toe] * pin.SE3(pin.rpy.rpyToMatrix(0.0, -toes.heel[i], 0.0), np.zeros(3))
        out[side] = (data.oMf[toe].copy(), flat * (data.oMf[toe].inverse() * data.oMf[sole]))
    return out


class _Zero:
    name = "zero"

    def compute(self, inp):
        from uneven.controllers.base import ControlOutput

        n = inp.model.n_joints
        return ControlOutput(np.zeros(n), np.full(n, np.nan), np.zeros(0))


def _energy(setup, traj):
    model = setup.model
    return np.array(
        [model.kinetic_energy(q, v) + model.potential_energy(q) for q, v in zip(traj.q, traj.v, strict=True)]
    )


@pytest.mark.slow
def test_without_gravity_and_torques_energy_and_the_axial_angular_momentum_are_conserved(rng):
    """Robot + board on a hinge, gravity and torques off: energy constant and the angular momentum about the
    hinge axis (the only component the hinge cannot change) conserved, to integrator error."""
    setup = talos_on_board(tilt_deg=2.0, mass=3.0)
    m = setup.scene.model
    gravity = m.gravity.copy()
    m.gravity = pin.Motion.Zero()
    try:
        dyn = setup.model.dynamics
        v0 = dyn.project(setup.q0, 0.5 * rng.normal(size=m.nv), setup.mode0.constraints).v
        setup = type(setup)(setup.scene, setup.model, setup.support, setup.q0, v0, setup.mode0, {})
        traj = simulate_spatial(setup, _Zero(), 0.2, 0.002, 10)
        energy = np.array([setup.model.kinetic_energy(q, v) for q, v in zip(traj.q, traj.v, strict=True)])
        data = m.createData()
        axial = []
        for q, v in zip(traj.q, traj.v, strict=True):
            h = pin.computeCentroidalMomentum(m, data, q, v)
            c = data.com[0]
            L_origin = h.angular + np.cross(c, h.linear)
            axial.append(L_origin[1])  # the hinge axis is the world y axis through the origin
        axial = np.array(axial)
    finally:
        m.gravity = gravity
    print(f"energy change {np.ptp(energy):.3e} J of {energy[0]:.3f} J; axial momentum change {np.ptp(axial):.3e} N m s")
    assert np.ptp(energy) < 1e-8 * energy[0]
    assert np.ptp(axial) < 1e-8 * max(1.0, np.abs(axial).max())


@pytest.mark.slow
def test_with_torques_off_on_level_ground_energy_change_equals_the_work_of_gravity():
    """Feet flat on the fixed ground, no torque: the robot sags; kinetic energy gained = potential energy lost."""
    setup = prepare(talos(), Toes(heel=(0.0, 0.0)))
    traj = simulate_spatial(setup, _Zero(), 0.1, 0.002, 10)
    energy = _energy(setup, traj)
    kinetic = setup.model.kinetic_energy(traj.q[-1], traj.v[-1])
    print(f"kinetic energy gained {kinetic:.6f} J; total energy change {np.ptp(energy):.3e} J")
    assert kinetic > 1e-2  # it did fall
    assert np.ptp(energy) < 1e-8 * kinetic


def test_the_integrator_s_accelerations_equal_the_kkt_solve_on_welded_soles(rng):
    """``accelerations`` (``pin.constraintDynamics`` for welded soles) equals ``solve`` (the KKT) to 1e-9."""
    setup = talos_on_board(tilt_deg=2.0)
    m, dyn = setup.scene.model, setup.model.dynamics
    v = dyn.project(setup.q0, rng.normal(size=m.nv), setup.mode0.constraints).v
    tau = np.zeros(m.nv)
    tau[list(setup.scene.actuated)] = rng.normal(scale=20.0, size=len(setup.scene.actuated))
    assert dyn._native(setup.mode0.constraints) is not None
    a = dyn.accelerations(setup.q0, v, tau, setup.mode0.constraints)
    b = dyn.solve(setup.q0, v, tau, setup.mode0.constraints).a
    assert np.abs(a - b).max() < 1e-9 * max(1.0, np.abs(b).max())


def _momentum(m, q, v) -> np.ndarray:
    """Linear and angular (about the world origin) momentum of the whole scene [N s, N m s]."""
    data = m.createData()
    h = pin.computeCentroidalMomentum(m, data, q, v)
    return np.concatenate([h.linear, h.angular + np.cross(data.com[0], h.linear)])


@pytest.mark.slow
def test_a_free_floating_robot_without_gravity_conserves_momentum_and_energy(rng):
    """No contact, no gravity, no torque: all six components of the momentum and the energy are constant."""
    from dataclasses import replace

    from uneven.supports.spatial.base import SpatialMode

    setup = prepare(talos(), Toes(heel=(0.0, 0.0)))
    m = setup.scene.model
    free = SpatialMode("free", ConstraintSet(()))
    setup = replace(setup, mode0=free, v0=0.5 * rng.normal(size=m.nv))
    gravity = m.gravity.copy()
    m.gravity = pin.Motion.Zero()
    try:
        traj = simulate_spatial(setup, _Zero(), 0.2, 0.002, 10)
        p = np.array([_momentum(m, q, v) for q, v in zip(traj.q, traj.v, strict=True)])
        energy = np.array([setup.model.kinetic_energy(q, v) for q, v in zip(traj.q, traj.v, strict=True)])
    finally:
        m.gravity = gravity
    print(f"momentum change {np.ptp(p, axis=0).max():.2e}; energy change {np.ptp(energy):.2e} J of {energy[0]:.3f} J")
    assert np.ptp(p, axis=0).max() < 1e-9 * max(1.0, np.abs(p).max())
    assert np.ptp(energy) < 1e-8 * energy[0]


@pytest.mark.slow
def test_on_a_ball_board_without_gravity_the_energy_is_constant(rng):
    """Robot + board on the Cardan ball (two tilts), gravity and torques off: energy constant; both tilts move."""
    from dataclasses import replace

    setup = prepare(talos(), Board(kind="ball", tilt=(0.02, -0.03), mass=3.0))
    m = setup.scene.model
    setup = replace(
        setup, v0=setup.model.dynamics.project(setup.q0, 0.5 * rng.normal(size=m.nv), setup.mode0.constraints).v
    )
    gravity = m.gravity.copy()
    m.gravity = pin.Motion.Zero()
    try:
        traj = simulate_spatial(setup, _Zero(), 0.2, 0.002, 10)
        energy = np.array([setup.model.kinetic_energy(q, v) for q, v in zip(traj.q, traj.v, strict=True)])
    finally:
        m.gravity = gravity
    assert np.ptp(traj.q[:, 0]) > 1e-3 and np.ptp(traj.q[:, 1]) > 1e-3
    assert np.ptp(energy) < 1e-8 * energy[0]


@pytest.mark.slow
def test_the_deck_follows_its_prescribed_csv_and_sine_motions(tmp_path):
    """A csv x motion (through the registry's factory) and a sine pitch: the deck coordinates and rates equal the
    spline and the sine at every sample to 1e-12."""
    from uneven.supports.registry import SUPPORT_TYPES

    t = np.linspace(0.0, 0.2, 41)
    path = tmp_path / "x.csv"
    path.write_text("t,value\n" + "".join(f"{float(a)!r},{float(0.01 * np.sin(10 * a))!r}\n" for a in t))
    resolved = {
        "type": "deck",
        "x": {"shape": "csv", "file": str(path), "amplitude": None, "frequency": None, "phase_deg": 0.0, "rate": None},
        "y": None,
        "roll_deg": None,
        "pitch_deg": {
            "shape": "sine",
            "amplitude": 2.0,
            "frequency": 1.5,
            "phase_deg": 30.0,
            "rate": None,
            "file": None,
        },
        "mass": 10.0,
        "feet": [0.0, 0.0],
        "mu": 1.0,
    }
    deck = SUPPORT_TYPES["deck"].make(resolved)
    setup = prepare(talos(), deck)
    gains = automatic_gains(setup.model, setup.q0, setup.mode0)
    traj = simulate_spatial(setup, SpatialJointPD(gains), 0.1, 0.002, 10)
    x = np.array([deck.motion("x")(s) for s in traj.t])
    pitch = np.array([deck.motion("pitch")(s) for s in traj.t])
    assert np.abs(traj.q[:, 0] - x[:, 0]).max() < 1e-12 and np.abs(traj.v[:, 0] - x[:, 1]).max() < 1e-12
    assert np.abs(traj.q[:, 3] - pitch[:, 0]).max() < 1e-12 and np.abs(traj.v[:, 3] - pitch[:, 1]).max() < 1e-12
    assert np.ptp(traj.q[:, 3]) > 0.01


def test_the_spatial_model_implements_the_model_protocol(rng):
    """kind, passive/actuated partition, terms, contact frames; the CoM Jacobian is the CoM's derivative."""
    from uneven.model.protocol import BalanceModel

    setup = talos_on_board()
    model, m = setup.model, setup.scene.model
    assert isinstance(model, BalanceModel) and model.kind == "spatial"
    assert set(model.passive) | set(model.actuated) == set(range(model.nv))
    assert not set(model.passive) & set(model.actuated) and len(model.passive) == 1 + 6
    assert model.contact_frames == ("left_sole", "right_sole")
    q, v, _ = _random_state(setup, rng)
    terms = model.terms(q, v)
    assert (
        np.abs(terms.H @ np.zeros(m.nv) + terms.c + terms.g - pin.nonLinearEffects(m, m.createData(), q, v)).max()
        < 1e-9
    )
    J = model.com_jacobian(q)
    eps = 1e-6
    fd = np.column_stack(
        [
            (model.com(pin.integrate(m, q, eps * e), v)[0] - model.com(pin.integrate(m, q, -eps * e), v)[0]) / (2 * eps)
            for e in np.eye(m.nv)
        ]
    )
    assert np.abs(J - fd).max() < 1e-8
    assert np.abs(model.com(q, v)[1] - J @ v).max() < 1e-12
    assert J[:, 0].tolist() == [0.0, 0.0, 0.0]  # the board's tilt does not move the robot's CoM
