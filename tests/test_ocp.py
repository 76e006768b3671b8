"""Optimal-control building blocks on Crocoddyl: dynamics, passive channel, policy, missing extra."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

pytest.importorskip("crocoddyl")

from uneven.model.planar import NB, PHI, PlanarModel  # noqa: E402
from uneven.ocp.chain import ModeChain, contact_force, contact_possible  # noqa: E402
from uneven.ocp.problem import Goal, Limits, Weights, action_models, shooting_problem  # noqa: E402
from uneven.ocp.solve import hold_guess, solve  # noqa: E402
from uneven.scenarios.build import build
from uneven.scenarios.load import load_scenario
from uneven.studies.bound import Planner, goal_of, verify  # noqa: E402
from uneven.supports import JointedToe, RotatingSurface  # noqa: E402


def _modes(model: PlanarModel):
    toe = JointedToe()
    return [RotatingSurface().initial_mode(model), toe.initial_mode(model), toe.flat_mode()]


@pytest.mark.slow
@pytest.mark.parametrize("contact", [False, True], ids=["fixed-placements", "contact"])
@pytest.mark.parametrize("scenario", ["rotating-surface", "jointed-toe"])
def test_crocoddyl_dynamics_equal_uneven_forward_dynamics(scenario, contact):
    """Both chains give uneven's accelerations; the contact chain's force is Newton's ``M (a_g + g e_z)``.

    The fixed-placement chain is the same ABA on the same model (1e-12 absolute); the contact chain is
    Pinocchio's KKT solve (a Cholesky factorisation of ``J M^-1 J^T``) of a model with two more coordinates:
    1e-12 relative to the largest acceleration (which reaches 7e3 rad/s^2 at these random states: the
    foot is light and short), its contact coordinates not accelerating.
    """
    setup = build(load_scenario(scenario))
    model = setup.model
    rng = np.random.default_rng(12)
    for mode in _modes(model):
        for _ in range(20):
            q = setup.q0 + rng.normal(scale=0.5, size=model.nv)
            q[list(mode.locked)] = setup.q0[list(mode.locked)] + rng.normal(scale=0.3, size=len(mode.locked))
            v = rng.normal(size=model.nv)
            v[list(mode.locked)] = 0.0
            tau = rng.normal(scale=5.0, size=model.n_joints)
            if contact and not contact_possible(model, mode):
                continue  # a massless passive foot: the contact chain is singular, the problem keeps fixed placements
            chain = ModeChain(model, mode, q, contact=contact)
            limits = Limits((None,) * model.n_joints, (None,) * model.n_joints, (None,) * model.n_joints)
            goal = Goal(0.0, math.radians(90.0), tuple(q[NB:]))
            running, _ = action_models(chain, goal, Weights(), limits, 0.002)
            diff = running.differential
            data = diff.createData()
            diff.calc(data, chain.to_x(q, v), chain.control(tau))
            full_tau = np.concatenate([np.zeros(NB), tau])
            expected = model.forward_dynamics(q, v, full_tau, mode.locked)
            xout = np.array(data.xout)
            tol = 1e-12 * (max(1.0, np.abs(expected).max()) if contact else 1.0)
            assert np.max(np.abs(xout[chain.offset :] - expected[chain.free])) < tol
            assert np.max(np.abs(xout[: chain.offset]), initial=0.0) < tol
            if contact:
                force = data.multibody.contacts.contacts["pivot"].f.linear[[0, 2]]
                if PHI in mode.locked:  # a locked foot is part of the ground: its weight is not in the model's force
                    force = force + np.array([0.0, model.robot.links[0].effective_mass * 9.81])
                newton = contact_force(model, q, v, expected)
                assert np.max(np.abs(force - newton)) < 1e-12 * model.total_mass * max(1.0, np.abs(expected).max())


def test_chain_state_round_trip():
    setup = build(load_scenario("rotating-surface"))
    chain = ModeChain(setup.model, setup.mode0, setup.q0)
    q, v = setup.q0 + 0.1, np.arange(setup.model.nv, dtype=float)
    q[0], v[0] = setup.q0[0], 0.0
    q2, v2 = chain.from_x(chain.to_x(q, v))
    assert np.array_equal(q2, q) and np.array_equal(v2, v)
    assert list(chain.free) == [PHI, *range(NB, setup.model.nv)]
    # the contact coordinates x_f, z_f and the foot angle are passive; the joints follow
    assert list(chain.passive) == [0, 1, 2]
    assert list(chain.joints) == list(range(3, 3 + setup.model.n_joints))


@pytest.mark.slow
@pytest.mark.parametrize("phi_deg", [90.5, 91.5])
def test_passive_channel_torque_exactly_zero_in_every_solution(phi_deg):
    sc = load_scenario(
        "rotating-surface", [f"initial.phi_deg={phi_deg}", "robot_options.torque_limits=[10.0,10.0,inf]"]
    )
    setup = build(sc)
    planner = Planner(sc, setup)
    chain = ModeChain(setup.model, setup.mode0, setup.q0)
    x0 = chain.to_x(setup.q0, setup.v0)
    goal = goal_of(sc, setup, setup.q0)
    knots = 100
    problem = shooting_problem(chain, x0, goal, Weights(), planner.limits, 0.002, knots)
    g = setup.model.terms(setup.q0, setup.v0).g[NB:]
    sol = solve(problem, chain, hold_guess(chain, x0, g, knots, planner.limits.torque), 30, 0.002)
    assert sol.iterations > 0
    assert np.all(sol.us[:, chain.passive] == 0.0)
    assert np.all(sol.K[:, chain.passive, :] == 0.0)
    # the joints do work: the solution is not trivially zero, and it respects the torque bounds
    assert np.abs(sol.us[:, chain.joints]).max() > 0.1
    assert np.all(np.abs(sol.us[:, chain.joints[:2]]) <= 10.0)


@pytest.mark.xfail(
    strict=True,
    reason="open (issue 20 item 3): under the contact criterion the converged policy makes the pivot slip at 0.8 s, when it hands over to the stationary LQR, which knows no contact",  # noqa: E501
)
@pytest.mark.slow
def test_policy_recovers_in_uneven_simulator_beyond_paper_controller():
    # at 10 N m the paper's controller does not recover 91.4 deg (checked here); the OCP's policy does
    over = ["initial.phi_deg=91.4", "robot_options.torque_limits=[10.0,10.0,inf]"]
    import uneven

    assert uneven.run("rotating-surface", overrides=over, raise_on_failure=False).summary["recovered"] is False
    sc = load_scenario("rotating-surface", over)
    setup = build(sc)
    solution, policy = Planner(sc, setup).attempt(setup.q0, setup.v0, setup.mode0, 0.8, "hold")
    summary, failure, (fz_min, ratio, violation) = verify(sc, setup, policy)
    assert failure is None and violation is None and fz_min > 0.0 and ratio <= 0.8
    assert summary["recovered"], summary["recovery_checks"]
    assert summary["joints"]["ankle"]["peak_abs_tau"] <= 10.0 + 1e-9


def test_missing_crocoddyl_names_the_extra(monkeypatch, capsys):
    from uneven.cli import main

    monkeypatch.setitem(sys.modules, "crocoddyl", None)  # import crocoddyl -> ImportError
    code = main(["bound", "rotating-surface", "--param", "initial.phi_deg=90.5:91:2", "--out", "/nonexistent/x"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and "pip install 'uneven[ocp]'" in err[0]


@pytest.mark.slow
def test_compare_with_a_bound_reports_each_controllers_share_of_the_recoverable_set(tmp_path, capsys):
    """`uneven compare --bound DIR` end to end: the shares printed and recorded equal those counted from the tables."""
    import json

    from uneven.cli import main
    from uneven.studies.sweep import read_results

    grid = ["--param", "initial.phi_deg=90.25:90.5:2", "--workers", "1", "--quiet"]  # both certified (3-s runs)
    assert main(["bound", "rotating-surface", *grid, "--out", str(tmp_path / "b")]) == 0
    controllers = ["inertial-coupling", "inertial-coupling-qp"]
    argv = ["compare", "rotating-surface", "--controllers", ",".join(controllers), *grid]
    capsys.readouterr()
    assert main([*argv, "--bound", str(tmp_path / "b"), "--out", str(tmp_path / "c")]) == 0
    printed = capsys.readouterr().out
    bound = read_results(tmp_path / "b").to_pylist()
    recoverable = {r["initial.phi_deg"] for r in bound if r["bound"] == "recoverable"}
    refuted = {r["initial.phi_deg"] for r in bound if r["bound"] == "not recoverable"}
    assert recoverable  # the check below is not vacuous
    assert all(r["recoverable"] == (r["bound"] == "recoverable") for r in bound)
    record = {
        r["controller"]: r for r in json.loads((tmp_path / "c" / "compare.json").read_text())["bound"]["controllers"]
    }
    for c in controllers:
        runs = read_results(tmp_path / "c" / "runs" / c).to_pylist()
        recovered = {r["initial.phi_deg"] for r in runs if r["status"] == "recovered"}
        assert not recovered & refuted  # a recovered point is never called not recoverable
        share = len(recovered & recoverable) / len(recoverable)
        assert record[c]["recovered"] == len(recovered)
        assert record[c]["fraction_of_recoverable"] == pytest.approx(share)
        assert record[c]["outside_recoverable"] == [[p] for p in sorted(recovered - recoverable)]
        assert record[c]["contradictions"] == []
        line = next(x for x in printed.splitlines() if x.split()[:1] == [c] and "%" in x)
        assert f"{share:.0%}" in line and line.endswith("| none")
    assert (tmp_path / "c" / "bound.png").stat().st_size > 0
