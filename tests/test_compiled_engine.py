"""The compiled engine against the Python engine (the reference) at the same settings."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from uneven.controllers import InertialCouplingController
from uneven.core.errors import InputError, SimulationError
from uneven.scenarios.build import build
from uneven.scenarios.files import builtin_scenarios
from uneven.scenarios.load import load_scenario
from uneven.simulation import engine
from uneven.studies.run import run
from uneven.studies.sweep.row import flatten

pytestmark = pytest.mark.skipif(engine.UNAVAILABLE is not None, reason=str(engine.UNAVAILABLE))

STATE_TOL = 1e-9
EVENT_TOL = 1e-9


def both(name: str, overrides: list[str]):
    py = run(name, overrides + ["engine=python"], raise_on_failure=False)
    cc = run(name, overrides + ["engine=compiled"], raise_on_failure=False)
    assert py.scenario.resolved["engine"] == "python" and cc.scenario.resolved["engine"] == "compiled"
    return py, cc


def deviation(a, b) -> float:
    k = min(len(a.trajectory.t), len(b.trajectory.t))
    if k == 0:
        return 0.0
    ta, tb = a.trajectory, b.trajectory
    return max(np.abs(ta.q[:k] - tb.q[:k]).max(initial=0.0), np.abs(ta.v[:k] - tb.v[:k]).max(initial=0.0))


def assert_same_outcome(py, cc) -> None:
    tp, tc = py.trajectory, cc.trajectory
    rp, rc = flatten(py.summary, tp.failure), flatten(cc.summary, tc.failure)
    assert rp["status"] == rc["status"]
    assert rp["failure_reason"] == rc["failure_reason"]
    assert rp["failure_quantity"] == rc["failure_quantity"]
    assert rp["failure_where"] == rc["failure_where"]
    if tp.failure is not None:
        assert abs(tp.failure["time"] - tc.failure["time"]) <= tp.period * (1 + 1e-9)
    assert [(e.name, e.mode_before, e.mode_after) for e in tp.events] == [
        (e.name, e.mode_before, e.mode_after) for e in tc.events
    ]


def assert_equal_runs(py, cc) -> None:
    """Same rows, states within 1e-9, same events within 1e-9 s, same outcome and failure."""
    tp, tc = py.trajectory, cc.trajectory
    assert_same_outcome(py, cc)
    assert len(tp.t) == len(tc.t)
    assert tp.mode == tc.mode
    assert np.array_equal(tp.foot_locked, tc.foot_locked)
    assert deviation(py, cc) <= STATE_TOL
    assert np.abs(tp.com_x - tc.com_x).max(initial=0.0) <= STATE_TOL
    assert np.abs(tp.com_xdot - tc.com_xdot).max(initial=0.0) <= STATE_TOL
    # torques are states times gains of up to 3e3 (and inertias): relative to their size
    scale = max(1.0, np.abs(tp.tau_command).max(initial=0.0))
    assert np.abs(tp.tau - tc.tau).max(initial=0.0) <= 1e-6 * scale
    assert np.abs(tp.tau_command - tc.tau_command).max(initial=0.0) <= 1e-6 * scale
    for ep, ec in zip(tp.events, tc.events, strict=True):
        assert abs(ep.time - ec.time) <= EVENT_TOL
        assert np.abs(ep.q_after - ec.q_after).max() <= STATE_TOL
        assert np.abs(ep.v_after - ec.v_after).max() <= STATE_TOL
        assert ep.info.keys() == ec.info.keys()
        for key, value in ep.info.get("impulse", {}).items():
            assert ec.info["impulse"][key] == pytest.approx(value, abs=1e-9)
        if ep.name == "support_jump":  # a moving support's impulsive start
            assert ep.info["coordinate"] == ec.info["coordinate"] and ep.info["dv_unit"] == ec.info["dv_unit"]
            assert ec.info["dv"] == pytest.approx(ep.info["dv"], abs=1e-9)
    if tp.failure is not None:
        assert tp.failure.keys() == tc.failure.keys()
        for key, value in tp.failure.items():
            if isinstance(value, float):  # time, and a fall's value and bound
                assert tc.failure[key] == pytest.approx(value, rel=1e-9, abs=1e-12), key
            else:
                assert tc.failure[key] == value, key


@pytest.mark.slow
@pytest.mark.parametrize("name", ["rotating-surface", "jointed-toe"])
def test_builtin_scenarios_equal(name):
    py, cc = both(name, [])
    assert len(py.trajectory.t) == 1501
    assert_equal_runs(py, cc)
    assert py.summary["recovered"] and cc.summary["recovered"]
    if name == "jointed-toe":
        assert len(cc.trajectory.events) == 1


@pytest.mark.slow
def _planar_builtins() -> list[str]:
    """The built-in scenarios on the planar model (the compiled engine does not run spatial ones yet)."""
    import tomllib
    from importlib import resources

    def model(name: str) -> str:
        return tomllib.loads((resources.files("uneven.scenarios") / f"{name}.toml").read_text()).get("model", "planar")

    return [n for n in builtin_scenarios() if model(n) == "planar"]


@pytest.mark.slow
@pytest.mark.parametrize("name", [n for n in _planar_builtins() if n not in ("rotating-surface", "jointed-toe")])
def test_other_builtin_scenarios_equal(name):
    """The URDF-reduced robots (CoM off the link axis), the disturbed scenarios (push-recovery, moving-floor,
    tilting-deck: pushes and support motion natively) and any other built-in scenario, first second."""
    py, cc = both(name, ["duration=1.0"])
    assert_equal_runs(py, cc)


def _controller_types() -> list[str]:
    from uneven.controllers.registry import CONTROLLER_TYPES

    return sorted(CONTROLLER_TYPES)


#: known gaps (issue notes): an iterative QP (ProxQP) amplifies the engines' 1e-15 differences in the dynamics
#: terms to its own tolerance (wbc-qp: 1e-7 N m at the second sample; it is not even bit-reproducible within one
#: engine, 1e-11); joint-pd on the toe falls within 0.04 s, its gains multiplying any difference ~10x a period.
#: For these only the outcome (status, failure reason, quantity, where, time within a period) is held equal.
KNOWN_GAPS = {("jointed-toe", "wbc-qp"), ("jointed-toe", "joint-pd")}
#: joint-pd on the rotating surface saturates the ankle at its 10 N m limit from 0.076 s and switches it between
#: +-10 N m every period (torque change 20 N m): a 1.5e-9 difference at 0.076 s grows to 29 rad/s by 0.2 s. Without
#: the limits the same run (it then falls) agrees to 1.1e-11, which is what is compared here.
UNLIMITED = {("rotating-surface", "joint-pd"): ["robot_options.torque_limits=[inf,inf,inf]"]}


@pytest.mark.slow
@pytest.mark.parametrize("controller", _controller_types())
@pytest.mark.parametrize("name", ["rotating-surface", "jointed-toe"])
def test_every_registered_controller_gives_the_same_run_on_both_engines(name, controller):
    """Native (paper) or through the Python callback, every controller type on both built-in supports."""
    if controller == "mpc":
        pytest.importorskip("crocoddyl")
    if controller == "com-knee" and name == "rotating-surface":
        pytest.skip("com-knee needs a knee joint; the rotating surface's robot has none")
    # the contact criteria off: automatic gains of mpc, joint-pd and inertial-coupling on these robots ask the
    # ideal contact to pull or slip within 0-32 ms (tests/test_contact_force.py); here the engines are compared
    off = ["failure.mu=inf", "failure.min_normal_force=-inf"]
    py, cc = both(name, [f"controller.type={controller}", "duration=0.2", *off, *UNLIMITED.get((name, controller), [])])
    assert py.scenario.resolved["controller"]["type"] == controller
    assert len(py.trajectory.t) > 1
    if (name, controller) in KNOWN_GAPS:
        assert_same_outcome(py, cc)
    else:
        assert_equal_runs(py, cc)


@pytest.mark.slow
@pytest.mark.parametrize(
    "name, overrides",
    [
        ("rotating-surface", ["controller.damper=projected"]),
        ("rotating-surface", ["controller.phi_d_deg=90.2", "controller.damper=projected"]),
        ("rotating-surface", ["robot_options.torque_limits=[0.3, 5.0, 4.0]"]),
        ("rotating-surface", ["initial.dphi_deg_s=5"]),
        ("jointed-toe", ["controller.x_gd_landed=-0.02"]),
        ("jointed-toe", ["controller.sign=paper"]),
        ("jointed-toe", ["robot_options.foot_massless=false", "support.heel_length=0.15"]),
        ("jointed-toe", ["support.phi_flat_deg=115", "initial.phi_deg=108", "controller.kdtheta13=[8.0, 2.0]"]),
        ("jointed-toe", ["controller.knee=hip", "initial.solve.free=['ankle', 'knee']"]),
    ],
)
def test_options_equal(name, overrides):
    py, cc = both(name, overrides + ["duration=1.2"])
    assert_equal_runs(py, cc)


@pytest.mark.slow
@pytest.mark.parametrize(
    "name, overrides, reason",
    [
        ("rotating-surface", ["controller.rank_tol=0.9"], "singular_coupling"),
        ("jointed-toe", ["controller.rank_tol=0.999"], "singular_coupling"),
        ("rotating-surface", ["robot_options.angle_upper_deg=[5, 20, 270]"], "joint_limit"),
        ("jointed-toe", ["robot_options.angle_lower_deg=[-36, -90, -90]"], "joint_limit"),
    ],
)
def test_failures_equal(name, overrides, reason):
    py, cc = both(name, overrides + ["duration=1.0"])
    assert py.trajectory.failure is not None and py.trajectory.failure["reason"] == reason
    assert_equal_runs(py, cc)
    assert str(py.error) == str(cc.error)
    assert type(py.error) is type(cc.error)


#: the contact criteria off and the Table-1 robot without torque limits, as in the paper: the tests of the other
#: criteria and of divergence were written for it (the pivot otherwise slips first: tests/test_contact_force.py)
PAPER_ROBOT = ["failure.mu=inf", "failure.min_normal_force=-inf", "robot_options.torque_limits=[inf,inf,inf]"]


@pytest.mark.parametrize(
    "name, overrides",
    [
        ("rotating-surface", ["controller.kpx=1e12"]),
        ("rotating-surface", ["controller.kdtheta=[2.0, 0.5, 3.0]"]),
        ("rotating-surface", ["robot_options.foot_massless=true"]),
        ("rotating-surface", ["initial.dtheta_deg_s=[1e300, 0, 0]"]),
    ],
)
def test_divergence_is_reported_as_the_python_engine_does(name, overrides):
    py, cc = both(name, overrides + ["duration=0.2", "failure.enabled=false", *PAPER_ROBOT])
    assert py.trajectory.failure is not None and py.trajectory.failure["reason"] == "diverged"
    assert_same_outcome(py, cc)
    assert len(py.trajectory.t) == len(cc.trajectory.t)
    assert str(py.error) == str(cc.error)


@pytest.mark.slow
@pytest.mark.parametrize(
    "name, overrides, criterion",
    [
        ("rotating-surface", ["initial.phi_deg=95"], "torque"),
        ("rotating-surface", ["initial.phi_deg=93"], "torque"),
        ("rotating-surface", ["initial.phi_deg=91", "failure.phi_min_deg=90.17"], "foot_angle"),
        ("rotating-surface", ["initial.phi_deg=93", "failure.max_joint_speed=2"], "joint_speed"),
        ("jointed-toe", ["failure.com_height_fraction=0.999"], "com_height"),
        ("jointed-toe", ["failure.phi_max_deg=115"], "foot_angle"),
    ],
)
def test_falls_equal(name, overrides, criterion):
    # the criteria other than the contact's, on the robot they were written for (see PAPER_ROBOT)
    py, cc = both(name, overrides + ["duration=1.0", *(PAPER_ROBOT if name == "rotating-surface" else [])])
    assert py.trajectory.failure["reason"] == "fell" and py.trajectory.failure["criterion"] == criterion
    assert_equal_runs(py, cc)
    assert str(py.error) == str(cc.error)
    if overrides == ["initial.phi_deg=95"]:  # the reference numbers of the failure spec
        assert cc.trajectory.failure["time"] == pytest.approx(0.036) and len(cc.trajectory.t) == 19


class WrappedA:
    """Controller A as a controller the engine does not know: it runs through the Python callback."""

    name = "wrapped"

    def __init__(self, inner: InertialCouplingController) -> None:
        self.inner = inner
        self.calls = 0

    def compute(self, inp):
        self.calls += 1
        return self.inner.compute(inp)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["rotating-surface", "jointed-toe"])
def test_python_controller_on_the_compiled_plant(name):
    from uneven.simulation.plants.pinocchio_plant import PinocchioPlant
    from uneven.simulation.simulate import simulate

    sc = load_scenario(name, ["duration=1.0"])
    setup = build(sc)
    ref = simulate(
        setup.model,
        setup.controller,
        PinocchioPlant(setup.model, sc.resolved["substeps"]),
        setup.q0,
        setup.v0,
        setup.mode0,
        sc.duration,
        sc.control_period,
        setup.limits,
    )
    wrapped = WrappedA(setup.controller)
    traj = engine.simulate_compiled(setup, sc.duration, sc.control_period, sc.resolved["substeps"], controller=wrapped)
    assert wrapped.calls == len(ref.t) == len(traj.t)
    assert np.abs(ref.q - traj.q).max() <= STATE_TOL and np.abs(ref.v - traj.v).max() <= STATE_TOL
    assert [e.name for e in ref.events] == [e.name for e in traj.events]
    for a, b in zip(ref.events, traj.events, strict=True):
        assert abs(a.time - b.time) <= EVENT_TOL


def test_python_controller_failure_propagates():
    sc = load_scenario("rotating-surface", ["duration=0.5", "controller.rank_tol=0.9"])
    setup = build(sc)
    with pytest.raises(SimulationError) as info:
        engine.simulate_compiled(setup, 0.5, 0.002, 16, controller=WrappedA(setup.controller))
    assert info.value.as_dict()["reason"] == "singular_coupling"
    assert len(info.value.trajectory.t) == 0


class SingularAfter(WrappedA):
    """Controller A plus its own linear solve, whose matrix becomes exactly singular at ``t_singular``."""

    def __init__(self, inner: InertialCouplingController, t_singular: float) -> None:
        super().__init__(inner)
        self.t_singular = t_singular

    def compute(self, inp):
        out = super().compute(inp)
        gram = inp.terms.H_fl @ inp.terms.H_fl.T * (inp.t < self.t_singular - 1e-12)
        np.linalg.solve(gram, inp.terms.H_fl @ out.tau)  # numpy raises LinAlgError("Singular matrix")
        return out


@pytest.mark.parametrize("name", ["rotating-surface", "jointed-toe"])
def test_linalg_error_in_a_controller_is_the_same_divergence_on_both_engines(name):
    """numpy's LinAlgError in a controller is ``diverged`` at that sample on both engines, with the same message."""
    from uneven.simulation.plants.pinocchio_plant import PinocchioPlant
    from uneven.studies.run import simulate_setup

    sc = load_scenario(name, ["duration=0.5"])
    setup = build(sc)
    t_singular = 0.1
    with pytest.raises(SimulationError) as python:
        simulate_setup(
            sc,
            setup,
            PinocchioPlant(setup.model, sc.resolved["substeps"]),
            controller=SingularAfter(setup.controller, t_singular),
        )
    with pytest.raises(SimulationError) as compiled:
        engine.simulate_compiled(
            setup,
            sc.duration,
            sc.control_period,
            sc.resolved["substeps"],
            controller=SingularAfter(setup.controller, t_singular),
        )
    expected = {
        "reason": "diverged",
        "time": pytest.approx(t_singular, abs=1e-12),
        "quantity": "controller",
        "where": "linear algebra",
        "detail": "Singular matrix",
    }
    for exc in (python.value, compiled.value):
        assert type(exc).__name__ == "DivergenceError"
        assert {k: exc.as_dict()[k] for k in expected} == expected
    assert compiled.value.as_dict() == python.value.as_dict()
    ref, traj = python.value.trajectory, compiled.value.trajectory
    assert len(ref.t) == len(traj.t) == round(t_singular / sc.control_period)
    assert np.abs(ref.q - traj.q).max() <= STATE_TOL and np.abs(ref.v - traj.v).max() <= STATE_TOL


def random_points(n: int, seed: int) -> list[tuple[str, list[str]]]:
    """Tilts, gains, torque limits and joint ranges drawn around both paper scenarios."""
    rng = np.random.default_rng(seed)
    q0 = {name: np.degrees(build(load_scenario(name)).q0[2:]) for name in ("rotating-surface", "jointed-toe")}
    out = []
    for i in range(n):
        name = "rotating-surface" if i % 2 == 0 else "jointed-toe"
        w = rng.uniform(15.0, 90.0, 3)
        fmt = ", ".join
        ov = [
            "duration=1.0",
            f"robot_options.angle_lower_deg=[{fmt(str(x) for x in q0[name] - w)}]",
            f"robot_options.angle_upper_deg=[{fmt(str(x) for x in q0[name] + w)}]",
        ]
        if name == "rotating-surface":
            limits = [rng.uniform(0.2, 2.0), rng.uniform(3.0, 15.0), rng.uniform(3.0, 15.0)]
            ov += [
                f"robot_options.torque_limits=[{fmt(str(x) for x in limits)}]",
                f"initial.phi_deg={rng.uniform(85.0, 95.0)}",
                f"controller.kpx={rng.uniform(500.0, 3000.0)}",
                f"controller.kdx={rng.uniform(50.0, 400.0)}",
                f"controller.kpphi={rng.uniform(300.0, 1500.0)}",
                f"controller.damper={'projected' if rng.random() < 0.3 else 'unprojected'}",
            ]
        else:
            ov += [
                f"robot_options.torque_limits=[{fmt(str(x) for x in rng.uniform(0.1, 5.0, 3))}]",
                f"initial.phi_deg={rng.uniform(105.0, 119.0)}",
                f"controller.kpx={rng.uniform(20.0, 200.0)}",
                f"controller.kdx={rng.uniform(10.0, 50.0)}",
                f"controller.kpth2={rng.uniform(50.0, 200.0)}",
            ]
        out.append((name, ov))
    return out


def shifted_run(name: str, overrides: list[str], shift: float, eng: str):
    """The run from an initial foot angle ``shift`` deg away on engine ``eng``: the run's own sensitivity."""
    shifted = [
        f"initial.phi_deg={float(o.split('=')[1]) + shift}" if o.startswith("initial.phi_deg=") else o
        for o in overrides
    ]
    return run(name, shifted + [f"engine={eng}"], raise_on_failure=False)


def perturbed(name: str, overrides: list[str], shift: float = 1e-12):
    """The Python engine from an initial foot angle ``shift`` deg away: the reference's own sensitivity."""
    return shifted_run(name, overrides, shift, "python")


#: the perturbations of the initial tilt (deg) that measure a run's own sensitivity
SHIFTS = (1e-12, -1e-12, 2e-12, -2e-12)


@dataclasses.dataclass(frozen=True)
class SweepPoint:
    name: str
    overrides: list[str]
    compiled: object  # the compiled engine's run (RunResult)
    spread: float  # how far the compiled engine's own run moves under the SHIFTS

    @property
    def chaotic(self) -> bool:
        """Not reproducible to the tolerance: a 1e-12 deg change of the input moves the run by more than STATE_TOL."""
        return self.spread > STATE_TOL


@pytest.fixture(scope="module")
def random_sweep_points() -> list[SweepPoint]:
    """The 200 random points, each with its compiled run and its measured finite-time perturbation growth.

    Chaos is decided by measurement, on the compiled engine (75x cheaper than the reference): the largest
    deviation of the run from itself under initial-tilt perturbations of +-1e-12 and +-2e-12 deg (1.7e-14 and
    3.5e-14 rad). Where that exceeds STATE_TOL the perturbation grew by 1e5 or more: some points saturate the
    torques, which then flip sign every sample, and no two floating-point evaluations of such a run agree to 1e-9.
    Measured on the seed below (before the contact criteria ended many runs earlier): 135 points not chaotic
    (largest spread 4.6e-10), 65 chaotic (smallest 1.0e-9); the engines' own difference at most 1.4x the spread.
    """
    points = []
    for name, overrides in random_points(200, 20261214):
        compiled = run(name, overrides + ["engine=compiled"], raise_on_failure=False)
        spread = max(deviation(compiled, shifted_run(name, overrides, s, "compiled")) for s in SHIFTS)
        points.append(SweepPoint(name, overrides, compiled, spread))
    return points


@pytest.mark.slow
@pytest.mark.xdist_group("random-sweep-points")  # one worker computes the points' fixture for both tests
def test_200_random_sweep_points(random_sweep_points):
    """States within 1e-9, events within 1e-9 s, same status and the same failure (time within one period)
    at every point that is not chaotic (``SweepPoint.chaotic``: measured, not picked); the chaotic ones are
    held to their own sensitivity in test_chaotic_sweep_points_within_their_own_sensitivity.
    """
    counts: dict[str, int] = {}  # the outcomes of all 200 points (equal on both engines where not chaotic)
    strict = strict_failed = 0
    for point in random_sweep_points:
        row = flatten(point.compiled.summary, point.compiled.trajectory.failure)
        key = row["failure_reason"] or row["status"]
        counts[key] = counts.get(key, 0) + 1
        if point.chaotic:
            continue
        py = run(point.name, point.overrides + ["engine=python"], raise_on_failure=False)
        assert_equal_runs(py, point.compiled)
        strict += 1
        strict_failed += py.trajectory.failure is not None
    # the points include failing runs and runs to the end; those held to 1e-9 are most of the 200
    assert counts.get("joint_limit", 0) >= 20, counts
    assert counts.get("recovered", 0) + counts.get("not recovered", 0) >= 20, counts
    assert strict >= 100 and strict_failed >= 20, (strict, strict_failed, counts)
    print(f"200 points: {counts}; {strict} not chaotic, within 1e-9 of the reference ({strict_failed} failing)")


@pytest.mark.slow
@pytest.mark.xdist_group("random-sweep-points")
def test_chaotic_sweep_points_within_their_own_sensitivity(random_sweep_points):
    """The first six chaotic points: the compiled engine is held to the reference's own sensitivity.

    Its deviation from the Python engine is at most 10x that of the Python engine from itself under the
    SHIFTS (which is itself above the tolerance: the reference confirms the measured chaos), and its status
    and failure reason are one of those the perturbed Python runs reach. (Failure times are not compared
    there: those of the perturbed Python runs spread over tens of periods.)
    """
    chaotic = [p for p in random_sweep_points if p.chaotic][:6]
    assert len(chaotic) == 6
    for point in chaotic:
        name, overrides, cc = point.name, point.overrides, point.compiled
        py = run(name, overrides + ["engine=python"], raise_on_failure=False)
        own = [perturbed(name, overrides, shift) for shift in SHIFTS]
        spread = max(deviation(py, o) for o in own)
        dev = deviation(py, cc)
        assert spread > STATE_TOL, (name, overrides, dev, spread, point.spread)
        assert dev <= 10.0 * spread, (name, overrides, dev, spread)
        outcomes = {
            (r["status"], r["failure_reason"]) for r in (flatten(o.summary, o.trajectory.failure) for o in [py, *own])
        }
        rc = flatten(cc.summary, cc.trajectory.failure)
        assert (rc["status"], rc["failure_reason"]) in outcomes, (overrides, outcomes, rc)


@pytest.mark.slow
def test_engine_selection_and_run_json(tmp_path, capsys):
    from uneven.reports import outputs

    sc = load_scenario("rotating-surface", ["duration=0.02"])
    assert sc.resolved["engine"] == "compiled"
    assert load_scenario("rotating-surface", ["engine=python"]).resolved["engine"] == "python"
    assert load_scenario("rotating-surface", ["plant=mujoco"]).resolved["engine"] == "python"
    with pytest.raises(InputError, match="engine"):
        load_scenario("rotating-surface", ["plant=mujoco", "engine=compiled"])
    with pytest.raises(InputError, match="engine"):
        load_scenario("rotating-surface", ["engine=fast"])
    result = run(sc)
    outputs.write_run(result, tmp_path / "out")
    info = json.loads((tmp_path / "out" / "run.json").read_text())
    assert info["engine"] == "compiled"
    assert 0 < info["simulate_wall_s"] < 10


def test_without_the_extension_the_python_engine_runs_and_says_why(monkeypatch, capsys):
    monkeypatch.setattr(engine, "UNAVAILABLE", "the compiled engine is not built (test)")
    engine._noticed.clear()
    sc = load_scenario("rotating-surface", ["duration=0.02"])
    assert sc.resolved["engine"] == "python"
    load_scenario("jointed-toe", ["duration=0.02"])
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["uneven: running on the Python engine: the compiled engine is not built (test)"]
    with pytest.raises(InputError, match="not built"):
        load_scenario("rotating-surface", ["engine=compiled"])
    assert run(sc).summary["completed"]
    assert math.isfinite(run(sc).trajectory.q[-1, 1])


@pytest.mark.parametrize("name", ["rotating-surface", "jointed-toe"])
def test_default_integration_is_within_1e9_of_64_substeps(name):
    default = run(name, ["engine=compiled"])
    assert default.scenario.resolved["substeps"] < 16
    fine = run(name, ["engine=compiled", "substeps=64"])
    assert deviation(default, fine) <= 1e-9
    for a, b in zip(default.trajectory.events, fine.trajectory.events, strict=True):
        assert abs(a.time - b.time) <= 1e-9


def test_a_setup_part_the_engine_does_not_know_runs_on_the_python_engine(monkeypatch, capsys):
    import dataclasses
    import sys

    from uneven.scenarios.build import Setup

    run_module = sys.modules["uneven.studies.run"]  # the module (uneven.run is the function)

    @dataclasses.dataclass(frozen=True)
    class Extended(Setup):
        disturbance: object = None

    real = run_module.build

    def build_extended(sc):
        base = real(sc)
        return Extended(**{f.name: getattr(base, f.name) for f in dataclasses.fields(Setup)}, disturbance="a push")

    monkeypatch.setattr(run_module, "build", build_extended)
    engine._noticed.clear()
    result = run_module.run("rotating-surface", ["duration=0.02"])
    assert result.scenario.resolved["engine"] == "python"
    assert "uneven: running on the Python engine: the compiled engine does not run Setup.disturbance" in (
        capsys.readouterr().err
    )
