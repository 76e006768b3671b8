"""The controller family: registry, the new controllers' closed forms, limits, failures, automatic gains."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

import uneven
from conftest import random_state
from uneven.cli import main
from uneven.controllers import ControlInput, InertialCouplingController, InertialCouplingGains
from uneven.controllers.base import MidPeriodPredictor, torque_map, underactuated_torque
from uneven.controllers.gains import pendulum_scales
from uneven.controllers.inertial_coupling_qp import InertialCouplingQPController, InertialCouplingQPGains
from uneven.controllers.registry import CONTROLLER_TYPES, DEFAULT_TYPE
from uneven.core.errors import QPError, SingularCouplingError
from uneven.model.planar import NB, PHI, XF, PlanarModel
from uneven.model.robot import Joint, Link, Robot, load_robot
from uneven.scenarios.build import build
from uneven.scenarios.load import load_scenario
from uneven.supports import JointedToe, RotatingSurface

PIVOT = RotatingSurface().initial_mode()
NEW = ["inertial-coupling-qp", "wbc-qp", "joint-pd"]


def sample(model: PlanarModel, rng, mode=PIVOT, scale: float = 1.0) -> ControlInput:
    q, v = random_state(model, rng, lock_xf=True)
    q[XF] = 0.0
    q[PHI] = math.radians(90.0) + rng.uniform(-0.2, 0.2)
    v *= scale
    if PHI in mode.locked:
        v[PHI] = 0.0
    com, vcom = model.com(q, v)
    return ControlInput(0.3, q, v, mode, model.terms(q, v), float(com[0]), float(vcom[0]))


# --- registry -------------------------------------------------------------------
def test_registry_lists_every_controller_with_units_and_the_keys_command_shows_them(capsys):
    assert {"inertial-coupling", "com-knee", *NEW} <= set(CONTROLLER_TYPES)
    assert DEFAULT_TYPE in CONTROLLER_TYPES
    for name, t in CONTROLLER_TYPES.items():
        assert t.name == name and t.summary
        for key, field in t.keys.items():
            if field.kind in ("number", "joints"):
                assert "[" in field.doc, f"{name}.{key} has no unit"
    assert main(["keys"]) == 0
    out = capsys.readouterr().out
    for name in CONTROLLER_TYPES:
        assert f"[controller (type = {name!r})]" in out
    assert "natural_frequency" in out and "kLx" in out and "w_posture" in out


def test_an_empty_or_absent_controller_table_gets_the_default_with_automatic_gains(tmp_path):
    (tmp_path / "s.toml").write_text(
        'name = "x"\nrobot = "tamegaya-table1"\nduration = 0.01\n[support]\ntype = "rotating-surface"\n'
        "[initial]\nphi_deg = 90.5\ntheta_deg = [0.0, 0.0, 180.0]\n"
    )
    sc = load_scenario(tmp_path / "s.toml")
    c = sc.resolved["controller"]
    assert c["type"] == DEFAULT_TYPE
    wn = c["natural_frequency"]
    st = build(sc)
    lam = pendulum_scales(st.model, st.q0).fall_rate
    assert wn == pytest.approx(2.0 * lam, rel=1e-12)
    assert c["kpx"] == pytest.approx(3.0 * wn**2, rel=1e-12) and c["kLx"] == pytest.approx(wn**3, rel=1e-12)
    assert c["kpphi"] == pytest.approx(wn**2, rel=1e-12)
    # given gains win over the rule, and another controller.type starts a fresh table
    sc = load_scenario("rotating-surface", ["controller.type=wbc-qp", "controller.kpx=50"])
    assert sc.resolved["controller"]["kpx"] == 50.0 and sc.resolved["controller"]["type"] == "wbc-qp"
    assert load_scenario("rotating-surface").resolved["controller"]["kpx"] == 1500.0


def test_fall_rate_of_a_point_mass_is_sqrt_g_over_h():
    robot = Robot(
        "point",
        (Link("foot", 1.0, 0.01, 0.005, 1e-9, massless=True), Link("rod", 10.0, 1.0, 1.0, 1e-9)),
        (Joint("ankle"),),
    )
    model = PlanarModel(robot)
    q = np.array([0.0, math.radians(90.0), 0.0])
    s = pendulum_scales(model, q)
    assert s.com_distance == pytest.approx(1.01, rel=1e-12)
    assert s.fall_rate == pytest.approx(math.sqrt(9.81 / 1.01), rel=1e-8)


# --- closed forms -------------------------------------------------------------------
def ic_qp(model: PlanarModel, limit: float, **kw) -> InertialCouplingQPController:
    n = model.n_joints
    g = dict(
        kpx=1500.0,
        kdx=200.0,
        kLx=0.0,
        kpphi=900.0,
        kdphi=450.0,
        kdtheta=(1.0, 2.0, 3.0)[:n],
        kp_posture=(0.0,) * n,
        x_gd=0.01,
        phi_d=math.radians(90.0),
        theta_d=(0.0,) * n,
        torque_limit=(limit,) * n,
    )
    g.update(kw)
    return InertialCouplingQPController(InertialCouplingQPGains(**g))


@pytest.mark.parametrize("always_qp", [False, True])
def test_inertial_coupling_qp_without_active_limits_is_controller_a_with_the_projected_damper(rng, always_qp):
    """kLx = 0, no posture pull, limits inactive: the torques of eq. 14-16 (projected damper) to 1e-9."""
    model = PlanarModel(load_robot("tamegaya-table1"))
    a = InertialCouplingController(
        InertialCouplingGains(1500.0, 200.0, 900.0, 450.0, (1.0, 2.0, 3.0), 0.01, math.radians(90.0), "projected")
    )
    qp = ic_qp(model, 1e7, always_qp=always_qp)
    for _ in range(10):
        inp = sample(model, rng)
        expected = a.compute(inp).tau
        assert np.abs(expected).max() < 1e7  # the limits are inactive
        got = qp.compute(inp).tau
        assert np.abs(got - expected).max() <= 1e-9 * max(1.0, np.abs(expected).max())


def test_inertial_coupling_qp_ranks_the_com_first_when_the_limits_bind(rng):
    """Saturated: the CoM row is met as closely as the torque box allows (checked against a 1-D LP bound)."""
    from scipy.optimize import linprog

    model = PlanarModel(load_robot("tamegaya-table1"))
    qp = ic_qp(model, 2.0, always_qp=True)
    checked = 0
    for _ in range(20):
        inp = sample(model, rng)
        A, r, p, _ = qp.tasks(inp)
        S, s = torque_map(inp.terms, inp.mode)
        out = qp.compute(inp)
        assert np.all(np.abs(out.tau) <= 2.0 + 1e-12)
        # CoM row value h_fl1 thdd = c^T tau + c0 over the box: its range is an LP
        c = np.linalg.solve(S.T, A[0])
        lo = linprog(c, bounds=[(-2.0, 2.0)] * 3).fun
        hi = -linprog(-c, bounds=[(-2.0, 2.0)] * 3).fun
        best = np.clip(r[0] + c @ s, lo, hi)
        got = c @ out.tau
        assert abs(got - best) <= 1e-6 * max(1.0, abs(best))
        checked += not (lo <= r[0] + c @ s <= hi)
    assert checked >= 5  # the CoM row itself was out of reach in several samples


def test_wbc_qp_without_active_bounds_is_its_equality_constrained_least_squares(rng):
    limits = "robot_options.torque_limits=[inf,inf,inf]"
    sc = load_scenario("rotating-surface", ["controller.type=wbc-qp", "controller.prediction=none", limits])
    st = build(sc)
    ctrl = st.controller
    compared = 0
    for _ in range(30):
        inp = sample(st.model, rng, scale=0.2)
        x = ctrl.closed_form(inp)
        pr = ctrl.problem(inp)
        if "G" in pr and np.any(pr["G"] @ x > pr["h"]):  # the contact's cone is active: not this test's case
            continue
        compared += 1
        out = ctrl.compute(inp)
        tau = x[NB + st.model.n_joints :]
        assert np.abs(out.tau - tau).max() <= 1e-9 * max(1.0, np.abs(tau).max())
        # and the plant's joint rows: the torque gives the QP's accelerations
        a = st.model.forward_dynamics(inp.q, inp.v, np.concatenate([np.zeros(NB), out.tau]), inp.mode.locked)
        assert np.abs(a[NB:] - out.thdd_ref).max() <= 1e-7 * max(1.0, np.abs(a).max())
    assert compared >= 5


def test_torque_map_is_the_underactuated_inverse_dynamics(rng):
    model = PlanarModel(load_robot("tamegaya-table2"))
    toe, flat = JointedToe().initial_mode(model), JointedToe().flat_mode()
    for mode in (toe, flat):
        inp = sample(model, rng, mode)
        S, s = torque_map(inp.terms, mode)
        thdd = rng.uniform(-5, 5, 3)
        assert np.abs(S @ thdd + s - underactuated_torque(inp.terms, mode, thdd)).max() <= 1e-10
        assert np.all(np.linalg.eigvalsh(S) > 0)


def test_mid_period_prediction_is_the_state_half_a_period_ahead():
    sc = load_scenario("rotating-surface", ["initial.phi_deg=91", "initial.dtheta_deg_s=[10, -20, 30]"])
    st = build(sc)
    from uneven.simulation.plants.base import PlantState
    from uneven.simulation.plants.pinocchio_plant import PinocchioPlant

    tau = np.array([0.5, -1.0, 2.0])
    q, v = st.q0, st.v0
    com, vcom = st.model.com(q, v)
    inp = ControlInput(0.0, q, v, st.mode0, st.model.terms(q, v), float(com[0]), float(vcom[0]))
    pred = MidPeriodPredictor(sc.robot, 0.002).predict(inp, tau)
    state, _ = PinocchioPlant(st.model, 16).advance(PlantState(q, v, st.mode0), tau, 0.0, 0.001)
    assert pred.t == 0.0  # failures are reported at the sample
    err = np.abs(pred.q - state.q).max()
    naive = np.abs(q + 0.001 * v - state.q).max()  # without the acceleration term
    assert err < 2e-7 and err < 0.01 * naive
    assert np.abs(pred.v - state.v).max() < 1e-3 * np.abs(state.v - v).max()


# --- failures ------------------------------------------------------------------------
def two_joint_model() -> PlanarModel:
    return PlanarModel(
        Robot(
            "two-joint",
            (
                Link("foot", 0.5, 0.05, 0.02, 1e-3),
                Link("leg", 1.0, 0.3, 0.15, 0.01),
                Link("body", 2.0, 0.3, 0.15, 0.02),
            ),
            (Joint("ankle"), Joint("hip")),
        )
    )


def test_singular_task_rows_are_a_structured_failure_not_nan():
    model = two_joint_model()
    ctrl = ic_qp(model, 5.0, kdtheta=(1.0, 1.0))

    def det(th2: float) -> float:
        return float(np.linalg.det(model.terms(np.array([0.0, math.radians(90.0), 1.0, th2]), np.zeros(4)).H_fl))

    grid = np.linspace(-np.pi, np.pi, 721)
    values = np.array([det(x) for x in grid])
    k = int(np.flatnonzero(np.sign(values[:-1]) != np.sign(values[1:]))[0])
    q = np.array([0.0, math.radians(90.0), 1.0, brentq(det, grid[k], grid[k + 1], xtol=1e-15)])
    v = np.zeros(4)
    com, vcom = model.com(q, v)
    with pytest.raises(SingularCouplingError) as info:
        ctrl.compute(ControlInput(0.75, q, v, PIVOT, model.terms(q, v), float(com[0]), float(vcom[0])))
    assert info.value.time == 0.75 and info.value.reason == "singular_coupling"


def test_infeasible_wbc_qp_is_a_structured_failure_with_time_and_reason():
    """A joint rushing at its range with tiny torque limits: the range bound cannot be met."""
    overrides = [
        "controller.type=wbc-qp",
        "robot_options.torque_limits=[0.01, 0.01, 0.01]",
        "robot_options.angle_upper_deg=[inf, 3.0, inf]",
        "initial.dtheta_deg_s=[0, 200, 0]",
        "duration=0.1",
    ]
    result = uneven.run("rotating-surface", overrides=overrides, raise_on_failure=False)
    assert isinstance(result.error, QPError)
    f = result.summary["failure"]
    assert f["reason"] == "qp_failed" and f["where"] == "wbc-qp" and "INFEASIBLE" in f["detail"]
    assert f["time"] == pytest.approx(0.0)
    assert np.all(np.isfinite(result.trajectory.tau_command))


# --- limits never exceeded --------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("controller", ["inertial-coupling-qp", "wbc-qp"])
def test_qp_controllers_never_command_a_torque_outside_the_limits(controller):
    lim = np.array([3.0, 3.0, 30.0])
    overrides = [
        f"controller.type={controller}",
        "robot_options.torque_limits=[3.0, 3.0, 30.0]",
        "initial.phi_deg=92",
        "duration=1.0",
    ]
    result = uneven.run("rotating-surface", overrides=overrides, raise_on_failure=False)
    cmd = result.trajectory.tau_command
    assert len(cmd) > 100
    assert np.all(np.abs(cmd) <= lim)  # every period
    at_limit = (np.abs(cmd) >= lim - 1e-6).any(axis=1)
    assert at_limit.sum() >= 10  # the run was saturated: the check is not vacuous


# --- every controller on both built-in scenarios --------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("scenario", ["rotating-surface", "jointed-toe"])
@pytest.mark.parametrize("controller", sorted(CONTROLLER_TYPES))
def test_every_controller_runs_on_both_builtin_scenarios(scenario, controller):
    overrides = [f"controller.type={controller}", "duration=0.2"]
    if controller == "com-knee" and scenario == "rotating-surface":
        overrides.append("controller.knee=hip")
    result = uneven.run(scenario, overrides=overrides, raise_on_failure=False)
    tr = result.trajectory
    assert result.scenario.resolved["controller"]["type"] == controller
    assert np.all(np.isfinite(tr.tau_command))
    if result.error is None:
        assert len(tr.t) == 101
    else:  # a structured failure with its time and reason
        assert result.summary["failure"]["reason"] in (
            "fell",
            "diverged",
            "singular_coupling",
            "joint_limit",
            "qp_failed",
        )


@pytest.mark.slow
@pytest.mark.parametrize("scenario", ["rotating-surface", "jointed-toe"])
def test_inertial_coupling_qp_recovers_on_both_builtin_scenarios(scenario):
    result = uneven.run(scenario, overrides=["controller.type=inertial-coupling-qp"])
    assert result.summary["recovered"] is True
    if scenario == "jointed-toe":
        assert [e.name for e in result.trajectory.events] == ["heel_strike"]


# --- automatic gains and the default controller recover (joints at rest) ------------------
@pytest.mark.slow
@pytest.mark.parametrize(
    ("scenario", "overrides"),
    [
        ("rotating-surface", []),
        ("rotating-surface", ["initial.theta_deg=[0,0,0]"]),
        ("human-rotating-surface", []),
        ("talos-rotating-surface", ["duration=3.0"]),
        ("romeo-rotating-surface", ["duration=3.0"]),
    ],
    ids=["table1", "table1-arm-up", "human-4link", "talos-left-leg", "romeo-left-leg"],
)
def test_default_controller_with_automatic_gains_recovers_from_half_a_degree(scenario, overrides):
    extra = [] if scenario == "human-rotating-surface" else [f"controller.type={DEFAULT_TYPE}"]
    result = uneven.run(scenario, overrides=[*extra, *overrides])
    c = result.scenario.resolved["controller"]
    assert c["type"] == DEFAULT_TYPE and c["natural_frequency"] is not None
    assert math.degrees(result.setup.q0[PHI]) == pytest.approx(90.5)
    s = result.summary
    assert s["recovered"] is True
    assert s["final"]["max_abs_joint_velocity"] <= 1e-2  # the strict sense: joints at rest
    assert max(abs(np.degrees(result.trajectory.phi) - 90.0)[:50]) > 0.4  # it started tilted


@pytest.mark.slow
def test_table2_on_the_rotating_surface_comes_to_rest_crouched():
    """Table 2's robot (jointed-toe's) on a pivot, 0.5 deg: on target and at rest, but 3.7 % lower: not standing."""
    result = uneven.run(
        "rotating-surface", [f"controller.type={DEFAULT_TYPE}", "robot=tamegaya-table2", "initial.theta_deg=[0,0,0]"]
    )
    checks = result.summary["recovery_checks"]
    assert all(checks[k]["ok"] for k in ("x_g_error", "phi_error", "joint_speed", "torque_change", "posture"))
    assert not result.summary["recovered"]
    assert checks["com_height"]["value"] == pytest.approx(0.0369, abs=5e-4)


@pytest.mark.slow
def test_the_paper_controller_slips_where_the_qp_controller_stays_up_folded():
    """Every joint at 10 N m, a 2-degree tilt: the paper's law makes the pivot slip; the QP keeps the contact but
    brings the CoM back over the pivot only by folding the hip, which is not standing (issue 20)."""
    overrides = ["robot_options.torque_limits=[10.0,10.0,10.0]", "initial.phi_deg=92"]
    paper = uneven.run("rotating-surface", overrides=overrides, raise_on_failure=False)
    qp = uneven.run("rotating-surface", overrides=[*overrides, "controller.type=inertial-coupling-qp"])
    assert paper.summary["recovered"] is False and paper.error is not None
    assert paper.summary["failure"]["criterion"] == "contact_friction" and paper.summary["failure"]["where"] == "pivot"
    checks = qp.summary["recovery_checks"]
    assert qp.summary["completed"] and not qp.summary["recovered"]
    assert all(checks[k]["ok"] for k in ("x_g_error", "phi_error", "joint_speed", "torque_change"))
    assert not checks["com_height"]["ok"] and not checks["posture"]["ok"]


# --- compare -----------------------------------------------------------------------
@pytest.mark.slow
def test_compare_runs_each_controller_into_one_table(tmp_path, capsys):
    import pyarrow.parquet as pq

    out = tmp_path / "cmp"
    argv = [
        "compare",
        "rotating-surface",
        "--controllers",
        "inertial-coupling,inertial-coupling-qp",
        "--param",
        "robot_options.torque_limits[0,1]=10:20:2",
        "--param",
        "initial.phi_deg=90.5:91:2",
        "--set",
        "duration=0.02",
        "--out",
        str(out),
        "--workers",
        "1",
        "--quiet",
    ]
    assert main(argv) == 0
    table = pq.read_table(out / "results.parquet")
    assert table.column_names[0] == "controller"
    assert table.num_rows == 8
    assert sorted(set(table.column("controller").to_pylist())) == ["inertial-coupling", "inertial-coupling-qp"]
    assert (out / "compare.png").stat().st_size > 0
    basin = (out / "basin.csv").read_text().splitlines()
    assert basin[0].startswith("controller,") and len(basin) == 5
    assert (out / "runs" / "inertial-coupling-qp" / "results.parquet").exists()
    capsys.readouterr()
    # the same directory again is refused; --resume completes it without rerunning
    assert main(argv) == 2
    assert "add --resume" in capsys.readouterr().err
    assert main([*argv, "--resume"]) == 0


def test_compare_rejects_unknown_controllers(capsys):
    assert (
        main(
            ["compare", "rotating-surface", "--controllers", "pid", "--param", "initial.phi_deg=90:91:2", "--out", "x"]
        )
        == 2
    )
    assert "distinct controller types out of" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.parametrize("controller", NEW)
def test_sweep_with_a_controller_type_set_keeps_working(tmp_path, capsys, controller):
    import pyarrow.parquet as pq

    out = tmp_path / "sw"
    argv = [
        "sweep",
        "rotating-surface",
        "--param",
        "initial.phi_deg=90.5:91:2",
        "--set",
        f"controller.type={controller}",
    ]
    assert main([*argv, "--set", "duration=0.02", "--out", str(out), "--workers", "1", "--quiet"]) == 0
    assert pq.read_table(out / "results.parquet").num_rows == 2
    capsys.readouterr()
