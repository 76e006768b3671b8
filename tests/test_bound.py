"""``uneven bound``: every recoverable point has a certificate of its own; a controller's run is only a seed."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("crocoddyl")
pytest.importorskip("mim_solvers")

import uneven  # noqa: E402
from uneven.scenarios.build import build  # noqa: E402
from uneven.scenarios.load import load_scenario  # noqa: E402
from uneven.studies import bound  # noqa: E402

LIMITS = "robot_options.torque_limits=[10.0,10.0,inf]"


def _point(phi: float, *extra: str):
    return load_scenario("rotating-surface", [f"initial.phi_deg={phi}", LIMITS, *extra])


@pytest.mark.slow
def test_a_recoverable_point_carries_its_own_converged_certificate_and_it_replays(monkeypatch):
    """The row's certificate: a converged solve whose policy, simulated again, recovers with the contact pushing."""
    monkeypatch.setattr(bound, "_LADDER", {})  # no continuation seed from an earlier test's points
    sc = _point(90.25)
    row = bound.bound_point(sc)
    assert row["bound"] == "recoverable" and row["recoverable"]
    assert row["solver_status"] == "converged" and row["solver_iterations"] >= 1
    assert row["seed"] == "hold" and row["verification"] == "recovered"
    # the pivot's force pushes and stays in the cone of the scenario's own friction coefficient (failure.mu)
    assert row["min_contact_fz"] > 0.0 and row["max_friction_ratio"] <= bound.friction_of(sc)
    setup = build(sc)
    planner = bound.Planner(sc, setup)
    solution, policy = planner.attempt(setup.q0, setup.v0, setup.mode0, row["solver_horizon"], "hold")
    summary, failure, (fz_min, ratio, violation) = bound.verify(sc, setup, policy)
    assert failure is None and summary["recovered"] and violation is None
    # the passive channels (contact coordinates, foot angle) carry no torque in the certificate
    assert np.max(np.abs(solution.us[:, solution.chain.passive])) < 1e-6
    assert np.all(solution.K[:, solution.chain.passive, :] == 0.0)


@pytest.mark.slow
def test_a_point_is_never_recoverable_without_its_own_certificate(monkeypatch):
    """With every solve failing to converge, a point the paper's controller recovers is unknown, not recoverable."""
    sc = _point(90.5)
    assert uneven.run(sc, raise_on_failure=False).summary["recovered"]  # the controller's run would have "proved" it
    real = bound.solve

    def unconverged(*args, **kwargs):
        from dataclasses import replace

        return replace(real(*args, **{**kwargs, "max_iter": 1} if "max_iter" in kwargs else kwargs), converged=False)

    monkeypatch.setattr(bound, "solve", unconverged)
    monkeypatch.setattr(bound, "_LADDER", {})
    monkeypatch.setattr(bound, "HORIZONS", (0.8,))  # one horizon: each of its seeds still fails to converge
    row = bound.bound_point(sc)
    assert row["bound"] == "unknown" and not row["recoverable"]
    assert row["verification"] == "not run: not converged"


@pytest.mark.slow
def test_a_controller_seeded_point_records_its_seed(monkeypatch):
    """When the continuation seed is refused, the controller's run seeds the solve, and the row names it."""
    sc = _point(91.0)
    attempt = bound.Planner.attempt

    def without_hold(self, q, v, mode, horizon, seed, guess=None, **kwargs):
        if seed == "hold" or seed.startswith("tilt:"):
            raise ValueError(f"seed {seed} disabled by the test")
        return attempt(self, q, v, mode, horizon, seed, guess, **kwargs)

    monkeypatch.setattr(bound.Planner, "attempt", without_hold)
    monkeypatch.setattr(bound, "HORIZONS", (0.8,))  # no longer horizon: the controller's run is the last seed
    row = bound.bound_point(sc)
    assert row["seed"] == "controller:inertial-coupling"
    assert row["attempts"] == 2  # the continuation refused, then the controller's run
    assert row["solver_iterations"] >= 1  # optimised from the run, never the run itself
    if row["bound"] == "recoverable":
        assert row["solver_status"] == "converged" and row["verification"] == "recovered"
    else:
        assert row["bound"] == "unknown"


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["inertial-coupling", "inertial-coupling-qp"])
def test_a_point_the_scenarios_own_controller_recovers_is_never_not_recoverable(controller, monkeypatch):
    """Where the scenario's own controller recovers, the bound says recoverable or unknown, whatever the solver does."""
    sc = _point(90.5, f"controller.type={controller}")
    assert uneven.run(sc, raise_on_failure=False).summary["recovered"]
    monkeypatch.setattr(bound, "HORIZONS", (0.8,))
    monkeypatch.setattr(bound, "ladder", lambda *a: None)
    monkeypatch.setattr(bound, "MAX_ITER", 1)  # no certificate this time: the answer must then be unknown
    monkeypatch.setattr(
        bound.Planner, "attempt", lambda self, *a, **k: (_ for _ in ()).throw(ValueError("no solver in this test"))
    )
    row = bound.bound_point(sc)
    assert row["bound"] == "unknown"


def test_the_contact_check_names_a_pulling_and_a_slipping_contact():
    """Samples whose torques make the pivot pull (F_z < 0) or slip (|F_x| > mu F_z) are caught, with their time."""
    from types import SimpleNamespace

    setup = build(_point(90.5))
    q = setup.q0.copy()
    q[4] = np.radians(90.0)  # the arm held out horizontally
    g = setup.model.terms(q, np.zeros_like(q)).g[2:]
    arm_down = g + np.array([0.0, 0.0, 100.0])  # swung down hard: the CoM falls faster than g (F_z = -688 N)
    arm_up = g + np.array([0.0, 0.0, -100.0])  # swung up: pushes (F_z = 827 N, |F_x| / F_z = 0.16)
    rows = np.tile(q, (3, 1))

    def check(*torques):
        traj = SimpleNamespace(
            t=0.002 * np.arange(len(torques)),
            q=rows[: len(torques)],
            v=np.zeros((len(torques), len(q))),
            tau=np.array(torques),
            mode=["pivot"] * len(torques),
        )
        return bound.contact_check(setup, traj, 0.8)

    fz_min, ratio, violation = check(arm_up, arm_down, arm_up)
    assert violation is not None and violation.startswith("t=0.002 s") and fz_min < -600.0
    assert check(arm_up, arm_up)[2] is None
    # a slipping contact: the same push with mu = 0.1 < 0.16
    traj = SimpleNamespace(t=np.zeros(1), q=rows[:1], v=np.zeros((1, len(q))), tau=np.array([arm_up]), mode=["pivot"])
    assert bound.contact_check(setup, traj, 0.1)[2].startswith("t=0.000 s")
    # at rest in balance (no torque needed beyond gravity's, nothing accelerating) the pivot carries the weight
    upright = setup.q0.copy()
    upright[1], upright[2:] = np.pi / 2, 0.0
    g0 = setup.model.terms(upright, np.zeros_like(upright)).g[2:]
    rest = SimpleNamespace(t=np.zeros(1), q=upright[None], v=np.zeros((1, len(q))), tau=np.array([g0]), mode=["pivot"])
    fz, _, none = bound.contact_check(setup, rest, 0.8)
    assert none is None and abs(fz - setup.model.total_mass * 9.81) < 1e-6 * fz
