"""``[[disturbance]]``: parsing, sweeping, and the measurement-side types on both engines."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from uneven.controllers.base import ControlInput
from uneven.core.errors import InputError
from uneven.disturbances.delay import Delay
from uneven.disturbances.measured import MeasuredController
from uneven.model.planar import NB, PHI, PlanarModel
from uneven.scenarios.build import build
from uneven.scenarios.load import load_scenario
from uneven.simulation import engine
from uneven.studies.run import make_plant, run, simulate_setup
from uneven.studies.sweep import SweepSpec, plan

SHORT = ["duration=0.3"]
CONTROLLERS = ["inertial-coupling", "inertial-coupling-qp"]  # native on the compiled engine, and called back
ENGINES = ["python"] if engine.UNAVAILABLE is not None else ["python", "compiled"]
NOISE = [
    "disturbance[0].type=sensor-noise",
    "disturbance[0].std_phi_deg=0.05",
    "disturbance[0].std_theta_deg=0.02",
    "disturbance[0].std_dphi_deg_s=0.5",
    "disturbance[0].std_dtheta_deg_s=0.5",
    "disturbance[0].std_com_x=1e-4",
    "disturbance[0].std_com_xdot=1e-3",
]
DELAY = ["disturbance[0].type=delay", "disturbance[0].periods=1"]
#: a model error both controllers survive over the test's 0.5 s (controller A diverges with 10 % errors,
#: and two engines cannot agree on a diverging run)
MODEL_ERROR = [
    "disturbance[0].type=model-error",
    "disturbance[0].mass_scale=[1.0, 1.02, 0.98, 1.01]",
    "disturbance[0].inertia_scale=[1.0, 0.95, 1.05, 1.0]",
    "disturbance[0].com_offset=[0.0, 0.002, -0.003, 0.0]",
]
IDENTITY = [
    "disturbance[0].type=sensor-noise",
    "disturbance[1].type=delay",
    "disturbance[1].periods=0",
    "disturbance[2].type=model-error",
    "disturbance[2].mass_scale=[1, 1, 1, 1]",
]


def rows(result) -> np.ndarray:
    tr = result.trajectory
    return np.column_stack([tr.q, tr.v, tr.tau, tr.tau_command, tr.com_x, tr.com_xdot])


# --- parsing ---------------------------------------------------------------
def test_tables_resolve_with_defaults_in_order() -> None:
    sc = load_scenario(
        "rotating-surface", [*SHORT, *NOISE[:2], "disturbance[1].type=delay", "disturbance[1].periods=2"]
    )
    noise, delay = sc.resolved["disturbance"]
    assert noise == {
        "type": "sensor-noise",
        "std_phi_deg": 0.05,
        "std_theta_deg": 0.0,
        "std_dphi_deg_s": 0.0,
        "std_dtheta_deg_s": 0.0,
        "std_com_x": 0.0,
        "std_com_xdot": 0.0,
        "seed": 0,
    }
    assert delay == {"type": "delay", "periods": 2}
    me = load_scenario("rotating-surface", [*SHORT, "disturbance[0].type=model-error"]).resolved["disturbance"][0]
    assert me["mass_scale"] == [1.0] * 4 and me["com_offset"] == [0.0] * 4
    assert load_scenario("rotating-surface", SHORT).resolved["disturbance"] == []


def test_bad_tables_name_file_key_value_and_what_is_valid(tmp_path) -> None:
    path = tmp_path / "s.toml"
    base = (
        'name = "x"\nrobot = "tamegaya-table1"\nduration = 0.1\n[support]\ntype = "rotating-surface"\n'
        "[initial]\nphi_deg = 91.0\ntheta_deg = [-1.0, 0.0, 0.0]\n"
    )
    cases = [
        (
            '[[disturbance]]\ntype = "delay"\nperiods = 1\n[[disturbance]]\ntype = "sensor-noise"\nstd_phi_deg = -1\n',
            "disturbance[1].std_phi_deg",
            "-1",
            ">= 0",
        ),
        ('[[disturbance]]\ntype = "push-me"\n', "disturbance[0].type", "push-me", "'sensor-noise'"),
        ('[[disturbance]]\ntype = "delay"\nperiods = 1.5\n', "disturbance[0].periods", "1.5", "integer"),
        ('[[disturbance]]\ntype = "delay"\nperiods = 1\nlag = 2\n', "disturbance[0].lag", "", "periods"),
        (
            '[[disturbance]]\ntype = "model-error"\nmass_scale = [1, 1, 1]\n',
            "disturbance[0].mass_scale",
            "[1, 1, 1]",
            "4 numbers (one per link, foot first)",
        ),
        (
            '[[disturbance]]\ntype = "model-error"\ninertia_scale = [1, 0, 1, 1]\n',
            "disturbance[0].inertia_scale[1]",
            "0",
            "> 0",
        ),
        (
            '[[disturbance]]\ntype = "model-error"\nmass_scale = [1, 1, 1e9, 1]\n',
            "disturbance[0].mass_scale[2]",
            "1e+09",
            "within [1e-09, 10000] kg",
        ),
        ("disturbance = 3\n", "disturbance", "3", "an array of tables"),
    ]
    for extra, key, value, expected in cases:
        path.write_text(
            base.replace("[support]", extra.split("[[")[0] + "[support]") if extra.startswith("dist") else base + extra
        )
        with pytest.raises(InputError) as info:
            load_scenario(path)
        text = str(info.value)
        assert str(path) in text and f"'{key}" in text and expected in text, text
        assert value in text or str(float(value)) in text if value else True, text


def test_set_addresses_table_entries_and_appends_at_most_one() -> None:
    sc = load_scenario("rotating-surface", [*SHORT, *DELAY, "disturbance[0].periods=3"])
    assert sc.resolved["disturbance"] == [{"type": "delay", "periods": 3}]
    with pytest.raises(InputError, match=r"disturbance\[2\].*within 0\.\.1"):
        load_scenario("rotating-surface", [*SHORT, *DELAY, "disturbance[2].type=delay"])


def test_sweep_rows_are_the_values_of_their_runs() -> None:
    spec = SweepSpec.from_options(
        "rotating-surface",
        ["disturbance[0].std_phi_deg=0:1:5", "disturbance[1].periods=0:2:3"],
        ["duration=0.1", *NOISE[:1], "disturbance[1].type=delay", "disturbance[1].periods=0"],
        None,
        None,
    )
    tasks = plan(spec).tasks
    assert len(tasks) == 15
    for task in tasks:
        resolved = load_scenario("rotating-surface", list(task.overrides)).resolved["disturbance"]
        assert resolved[0]["std_phi_deg"] == task.values["disturbance[0].std_phi_deg"]
        assert resolved[1]["periods"] == task.values["disturbance[1].periods"]
        assert isinstance(resolved[1]["periods"], int)


# --- measurement-side types on both engines ------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("eng", ENGINES)
@pytest.mark.parametrize("controller", CONTROLLERS)
def test_zero_noise_zero_delay_unit_scales_reproduce_the_undisturbed_run_bit_for_bit(eng, controller) -> None:
    base = [*SHORT, f"controller.type={controller}", f"engine={eng}"]
    plain = run("rotating-surface", base, raise_on_failure=False)
    same = run("rotating-surface", [*base, *IDENTITY], raise_on_failure=False)
    assert same.scenario.resolved["engine"] == eng and len(same.scenario.resolved["disturbance"]) == 3
    assert np.array_equal(rows(plain), rows(same))


@pytest.mark.slow
@pytest.mark.parametrize("eng", ENGINES)
def test_the_wrapper_with_identity_stages_is_exact(eng) -> None:
    """The wrapper path itself (terms recomputed by the controller's own model) changes nothing on the Python engine.

    On the compiled engine the wrapped controller gets Pinocchio's terms instead of
    the engine's own recursion: equal to rounding.
    """
    sc = load_scenario("rotating-surface", [*SHORT, "controller.type=inertial-coupling-qp", f"engine={eng}"])
    plain = run(sc)
    setup = build(sc)
    wrapped = MeasuredController(setup.controller, PlanarModel(sc.robot), [Delay(0)], sc.control_period)
    tr = trajectory(sc, replace(setup, controller=wrapped), eng)
    if eng == "python":
        assert np.array_equal(tr.q, plain.trajectory.q) and np.array_equal(tr.tau, plain.trajectory.tau)
    else:
        assert np.abs(tr.q - plain.trajectory.q).max() <= 1e-12
    errors = np.array(wrapped.errors)
    assert errors.shape == (len(tr.t), 4 + 2 * sc.robot.n_joints)
    # the true CoM the compiled engine passes is its own recursion's: the same to rounding
    assert np.abs(errors).max() <= (0.0 if eng == "python" else 1e-15)


def trajectory(sc, setup, eng):
    if eng == "compiled":
        return engine.simulate_compiled(setup, sc.duration, sc.control_period, sc.resolved["substeps"])
    return simulate_setup(sc, setup, make_plant(sc, setup))


@pytest.mark.slow
@pytest.mark.skipif(engine.UNAVAILABLE is not None, reason=str(engine.UNAVAILABLE))
@pytest.mark.parametrize("controller", CONTROLLERS)
@pytest.mark.parametrize("disturbance", [NOISE, DELAY, MODEL_ERROR], ids=["noise", "delay", "model-error"])
def test_compiled_and_python_engines_agree(disturbance, controller) -> None:
    base = ["duration=0.5", f"controller.type={controller}", *disturbance]
    py = run("rotating-surface", [*base, "engine=python"], raise_on_failure=False)
    cc = run("rotating-surface", [*base, "engine=compiled"], raise_on_failure=False)
    assert cc.scenario.resolved["engine"] == "compiled"
    assert isinstance(cc.setup.controller, MeasuredController)
    assert len(py.trajectory.t) == len(cc.trajectory.t) > 1
    # controller A falls within 40 ms under a one-period delay: then both engines stop on the same row, same way
    assert (py.error is None) == (cc.error is None)
    if py.error is not None:
        assert py.trajectory.failure["reason"] == cc.trajectory.failure["reason"]
        assert py.trajectory.failure["time"] == pytest.approx(cc.trajectory.failure["time"], abs=1e-12)
    tp, tc = py.trajectory, cc.trajectory
    assert max(np.abs(tp.q - tc.q).max(), np.abs(tp.v - tc.v).max()) <= 1e-9
    scale = max(1.0, np.abs(tp.tau_command).max())
    assert np.abs(tp.tau - tc.tau).max() <= 1e-6 * scale


@pytest.mark.slow
@pytest.mark.parametrize("eng", [*ENGINES, "mujoco"])
def test_the_same_seed_reproduces_the_noisy_run_and_another_seed_differs(eng) -> None:
    base = [*SHORT, "plant=mujoco" if eng == "mujoco" else f"engine={eng}", *NOISE]
    a = run("rotating-surface", base, raise_on_failure=False)
    b = run("rotating-surface", base, raise_on_failure=False)
    c = run("rotating-surface", [*base, "disturbance[0].seed=1"], raise_on_failure=False)
    plain = run("rotating-surface", base[: len(SHORT) + 1], raise_on_failure=False)
    assert np.array_equal(rows(a), rows(b))
    assert np.array_equal(np.array(a.setup.controller.errors), np.array(b.setup.controller.errors))
    assert not np.array_equal(rows(a), rows(c))
    assert not np.array_equal(rows(a), rows(plain))


def test_the_noise_is_the_seeded_draws_and_the_plant_is_unaffected() -> None:
    """What the controller saw minus the truth is exactly the generator's draws times the deviations."""
    # this noise makes the pivot slip at 0.206 s (|F_t| 44 N > mu F_n 12 N): the samples up to there are checked
    result = run("rotating-surface", [*SHORT, *NOISE, "disturbance[0].seed=7"], raise_on_failure=False)
    assert len(result.trajectory.t) > 50
    n = result.scenario.robot.n_joints
    err = np.array(result.setup.controller.errors)
    k = len(result.trajectory.t)
    assert err.shape == (k, 4 + 2 * n)
    deg = math.pi / 180
    std = np.array([0.05 * deg, *[0.02 * deg] * n, 0.5 * deg, *[0.5 * deg] * n, 1e-4, 1e-3])
    z = np.random.default_rng(7).standard_normal((k, 2 * n + 4)) * std
    # the wrapper's columns: x_g, dx_g, phi, dphi, theta, dtheta; the draws: phi, theta, dphi, dtheta, x_g, dx_g
    assert np.abs(err[:, 2] - z[:, 0]).max() <= 1e-15
    assert np.abs(err[:, 4 : 4 + n] - z[:, 1 : 1 + n]).max() <= 1e-15
    assert np.abs(err[:, 3] - z[:, 1 + n]).max() <= 1e-15
    assert np.abs(err[:, 4 + n :] - z[:, 2 + n : 2 + 2 * n]).max() <= 1e-14
    # the CoM estimate: the model's CoM at the noisy state plus the CoM noise
    model = PlanarModel(result.scenario.robot)
    tr = result.trajectory
    for j in (0, k // 2, k - 1):
        q, v = tr.q[j].copy(), tr.v[j].copy()
        q[PHI] += z[j, 0]
        q[NB:] += z[j, 1 : 1 + n]
        v[PHI] += z[j, 1 + n]
        v[NB:] += z[j, 2 + n : 2 + 2 * n]
        com, vcom = model.com(q, v)
        assert err[j, 0] == pytest.approx(com[0] + z[j, -2] - tr.com_x[j], abs=1e-15)
        assert err[j, 1] == pytest.approx(vcom[0] + z[j, -1] - tr.com_xdot[j], abs=1e-14)


class Recorder:
    """Records every ControlInput an inner controller gets."""

    def __init__(self, inner) -> None:
        self.inner, self.name, self.seen = inner, inner.name, []

    def compute(self, inp: ControlInput):
        self.seen.append(inp)
        return self.inner.compute(inp)


@pytest.mark.slow
@pytest.mark.parametrize("eng", [*ENGINES, "mujoco"])
@pytest.mark.parametrize("periods", [1, 3])
def test_a_delay_of_k_shifts_what_the_controller_sees_by_exactly_k_rows(eng, periods) -> None:
    """On both engines of the Pinocchio plant, and on the MuJoCo plant (its own loop)."""
    sc = load_scenario(
        "rotating-surface",
        [
            *SHORT,
            *(["plant=mujoco"] if eng == "mujoco" else []),
            "controller.type=inertial-coupling-qp",
            "disturbance[0].type=delay",
            f"disturbance[0].periods={periods}",
        ],
    )
    setup = build(sc)
    recorder = Recorder(setup.controller.inner)
    setup.controller.inner = recorder
    tr = trajectory(sc, setup, eng)
    seen_q = np.array([inp.q for inp in recorder.seen])
    seen_v = np.array([inp.v for inp in recorder.seen])
    assert len(seen_q) == len(tr.t) > periods
    shifted = np.maximum(np.arange(len(tr.t)) - periods, 0)
    assert np.array_equal(seen_q, tr.q[shifted]) and np.array_equal(seen_v, tr.v[shifted])
    assert not np.array_equal(seen_q[periods + 1 :], tr.q[periods + 1 :])
    # the terms are the model's at the delayed state
    model = PlanarModel(sc.robot)
    j = len(tr.t) - 1
    assert np.array_equal(recorder.seen[j].terms.H, model.terms(tr.q[j - periods], tr.v[j - periods]).H)


def test_model_error_gives_the_controller_the_scaled_robot_and_the_plant_the_true_one() -> None:
    sc = load_scenario("rotating-surface", [*SHORT, "controller.type=inertial-coupling-qp", *MODEL_ERROR])
    plain = load_scenario("rotating-surface", [*SHORT, "controller.type=inertial-coupling-qp"])
    setup = build(sc)
    true = sc.robot.links
    believed = setup.controller.model.robot.links
    assert [b.mass for b in believed] == [t.mass * s for t, s in zip(true, [1.0, 1.02, 0.98, 1.01], strict=True)]
    assert [b.inertia for b in believed] == [t.inertia * s for t, s in zip(true, [1.0, 0.95, 1.05, 1.0], strict=True)]
    assert [b.com for b in believed] == [t.com + d for t, d in zip(true, [0.0, 0.002, -0.003, 0.0], strict=True)]
    assert setup.model.robot is sc.robot  # the plant's model
    # the controller's own models (its mid-period predictor) and its automatic gains come from the scaled robot
    predictor = setup.controller.inner.predictor
    assert [link.mass for link in predictor.model.robot.links] == [b.mass for b in believed]
    assert sc.resolved["controller"] != plain.resolved["controller"]


# --- outputs ---------------------------------------------------------------------
@pytest.mark.slow
def test_timeseries_and_run_json_carry_the_disturbance_and_measured_minus_true(tmp_path) -> None:
    import csv
    import json

    from uneven.reports.outputs import write_run

    k = 2
    result = run(
        "rotating-surface",
        [*SHORT, "controller.type=inertial-coupling-qp", "disturbance[0].type=delay", f"disturbance[0].periods={k}"],
    )
    write_run(result, tmp_path / "out")
    record = json.loads((tmp_path / "out" / "run.json").read_text())
    assert record["scenario"]["disturbance"] == [{"type": "delay", "periods": k}]
    n = result.scenario.robot.n_joints
    names = ["meas_err_x_g", "meas_err_dx_g", "meas_err_phi", "meas_err_dphi"]
    names += [f"meas_err_theta{i + 1}" for i in range(n)] + [f"meas_err_dtheta{i + 1}" for i in range(n)]
    assert all(record["columns"][c]["unit"] in ("m", "m/s", "rad", "rad/s") for c in names)
    with open(tmp_path / "out" / "timeseries.csv", newline="") as f:
        table = list(csv.DictReader(f))
    assert list(table[0])[-len(names) :] == names and list(record["columns"]) == list(table[0])
    phi = np.array([float(r["phi"]) for r in table])
    theta = np.array([[float(r[f"theta{i + 1}"]) for i in range(n)] for r in table])
    x_g = np.array([float(r["x_g"]) for r in table])
    seen_phi = phi + np.array([float(r["meas_err_phi"]) for r in table])
    seen_theta = theta + np.array([[float(r[f"meas_err_theta{i + 1}"]) for i in range(n)] for r in table])
    seen_x_g = x_g + np.array([float(r["meas_err_x_g"]) for r in table])
    shifted = np.maximum(np.arange(len(table)) - k, 0)
    assert np.abs(seen_phi - phi[shifted]).max() <= 1e-15
    assert np.abs(seen_theta - theta[shifted]).max() <= 1e-15
    assert np.abs(seen_x_g - x_g[shifted]).max() <= 1e-15
    assert np.abs(phi[k:] - phi[:-k]).max() > 1e-6  # the shift is visible


@pytest.mark.slow
def test_an_undisturbed_run_writes_no_measurement_columns(tmp_path) -> None:
    import json

    from uneven.reports.outputs import write_run

    write_run(run("rotating-surface", [*SHORT, *IDENTITY]), tmp_path / "out")
    record = json.loads((tmp_path / "out" / "run.json").read_text())
    assert not [c for c in record["columns"] if c.startswith("meas_err")]
    assert len(record["scenario"]["disturbance"]) == 3
