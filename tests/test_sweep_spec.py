"""Sweep expansion (grid order, seeded random), parameter syntax and validation before any run."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from uneven.core.errors import InputError, OutputExistsError
from uneven.scenarios.load import load_scenario
from uneven.studies.run import run
from uneven.studies.sweep import SweepSpec, columns, flatten, plan, run_sweep
from uneven.studies.sweep.params import parse_param

BASE = ["duration=0.1"]


def spec(params: list[str], random: int | None = None, seed: int | None = None, scenario: str = "rotating-surface"):
    return SweepSpec.from_options(scenario, params, BASE, random, seed)


def test_grid_is_the_product_in_param_order_last_fastest() -> None:
    s = spec(["initial.phi_deg=90:91:3", "controller.kpx=1000:2000:2", "controller.kdx=100:300:3"])
    values = s.values()
    expected = list(itertools.product([90.0, 90.5, 91.0], [1000.0, 2000.0], [100.0, 200.0, 300.0]))
    assert values.shape == (18, 3)
    assert [tuple(v) for v in values] == expected
    tasks = plan(s).tasks
    assert [t.index for t in tasks] == list(range(18))
    assert tasks[5].values == {"initial.phi_deg": 90.0, "controller.kpx": 2000.0, "controller.kdx": 300.0}
    assert tasks[5].overrides == (*BASE, "initial.phi_deg=90.0", "controller.kpx=2000.0", "controller.kdx=300.0")


def test_grid_values_are_linspace_and_reach_the_scenario_exactly() -> None:
    s = spec(["initial.phi_deg=90.1:90.7:7"])
    values = s.values()[:, 0]
    np.testing.assert_array_equal(values, np.linspace(90.1, 90.7, 7))
    for task, v in zip(plan(s).tasks, values, strict=True):
        assert load_scenario("rotating-surface", list(task.overrides)).resolved["initial"]["phi_deg"] == v


def test_random_sampling_is_seeded_and_uniform_in_the_ranges() -> None:
    params = ["initial.phi_deg=90:92", "controller.kpx=500:1500"]
    a = spec(params, random=50, seed=7).values()
    b = spec(params, random=50, seed=7).values()
    c = spec(params, random=50, seed=8).values()
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    expected = np.random.default_rng(7).uniform([90.0, 500.0], [92.0, 1500.0], size=(50, 2))
    np.testing.assert_array_equal(a, expected)
    assert a[:, 0].min() >= 90.0 and a[:, 0].max() < 92.0
    assert a[:, 1].min() >= 500.0 and a[:, 1].max() < 1500.0
    tasks = plan(spec(params, random=50, seed=7)).tasks
    assert tasks[17].values == {"initial.phi_deg": a[17, 0], "controller.kpx": a[17, 1]}


def test_indexed_list_key_sets_the_selected_entries_only() -> None:
    s = spec(["robot_options.torque_limits[0,1]=5:10:2", "controller.kdtheta[2]=0.5:0.5:1"])
    tasks = plan(s).tasks
    assert [t.values["robot_options.torque_limits[0,1]"] for t in tasks] == [5.0, 10.0]
    sc = load_scenario("rotating-surface", list(tasks[0].overrides))
    assert sc.resolved["robot_options"]["torque_limits"] == [5.0, 5.0, 10.0]  # the third one stays at its 10 N m
    assert sc.resolved["controller"]["kdtheta"] == [1.0, 1.0, 0.5]
    assert [j.torque_limit for j in sc.robot.joints] == [5.0, 5.0, 10.0]


@pytest.mark.parametrize(
    ("text", "random", "message"),
    [
        (
            "initial.phi_deg=91:90:x",
            False,
            "--param initial.phi_deg=91:90:x: key 'initial.phi_deg': value '91:90:x' is invalid: "
            "START:STOP:COUNT with a whole number COUNT >= 1",
        ),
        (
            "initial.phi_deg=91:90:3",
            False,
            "--param initial.phi_deg=91:90:3: key 'initial.phi_deg': value '91:90:3' is invalid: "
            "START:STOP:COUNT with START < STOP",
        ),
        (
            "initial.phi_deg=90:91",
            False,
            "--param initial.phi_deg=90:91: key 'initial.phi_deg': value '90:91' is invalid: "
            "START:STOP:COUNT; or sample with --random N --seed S",
        ),
        (
            "initial.phi_deg=90:91:3",
            True,
            "--param initial.phi_deg=90:91:3: key 'initial.phi_deg': value '90:91:3' is invalid: "
            "START:STOP (with --random); COUNT is not given when sampling with --random",
        ),
        (
            "initial.phi_deg=90:inf:3",
            False,
            "--param initial.phi_deg=90:inf:3: key 'initial.phi_deg': value '90:inf:3' is invalid: "
            "START:STOP:COUNT with finite numbers START and STOP",
        ),
        (
            "initial.phi_deg=90:91:1",
            False,
            "--param initial.phi_deg=90:91:1: key 'initial.phi_deg': value '90:91:1' is invalid: "
            "START:STOP:COUNT with START = STOP when COUNT is 1",
        ),
        (
            "initial phi=90:91:2",
            False,
            "--param initial phi=90:91:2: key 'initial phi': value 'initial phi=90:91:2' is invalid: "
            "KEY=START:STOP:COUNT with a dotted scenario KEY, e.g. initial.phi_deg=90:92:5",
        ),
    ],
)
def test_bad_param_syntax_is_rejected_with_the_exact_message(text: str, random: bool, message: str) -> None:
    with pytest.raises(InputError) as exc:
        parse_param(text, random)
    assert str(exc.value) == message


@pytest.mark.parametrize(
    ("param", "same_as_set"),
    [
        ("initial.phi_dg=90:91:2", "initial.phi_dg=90.0"),
        ("robot_options.torque_limits[0,1]=0:40:3", "robot_options.torque_limits=[0.0, 0.0, inf]"),
        ("robot_options.torque_limits=1:2:2", "robot_options.torque_limits=1.0"),
        ("duration=0.1:0.1001:2", "duration=0.1001"),
    ],
)
def test_bad_values_fail_through_scenario_validation_before_any_run(param: str, same_as_set: str, tmp_path) -> None:
    with pytest.raises(InputError) as by_set:
        load_scenario("rotating-surface", [*BASE, same_as_set])
    out = tmp_path / "sweep"
    with pytest.raises(InputError) as exc:
        run_sweep(spec([param]), out, workers=1, progress=False)
    assert str(exc.value) == str(by_set.value).replace(f"--set {same_as_set}", f"--param {param}", 1)
    assert exc.value.source == f"--param {param}"
    assert not out.exists()


def test_bad_values_messages() -> None:
    with pytest.raises(InputError) as exc:
        plan(spec(["robot_options.torque_limits[0,1]=0:40:3"]))
    assert str(exc.value) == (
        "--param robot_options.torque_limits[0,1]=0:40:3: key 'robot_options.torque_limits[0]': value 0.0 is invalid: "
        "a number (inf allowed) > 0"
    )
    with pytest.raises(InputError) as exc:
        plan(spec(["robot_options.torque_limits[3]=1:2:2"]))
    assert str(exc.value) == (
        "--param robot_options.torque_limits[3]=1:2:2: key 'robot_options.torque_limits[3]': value [3] is invalid: "
        "indices within 0..2 (the list has 3 entries)"
    )
    with pytest.raises(InputError) as exc:
        plan(spec(["initial.phi_deg[0]=1:2:2"]))
    assert str(exc.value) == (
        "--param initial.phi_deg[0]=1:2:2: key 'initial.phi_deg[0]': value 90.5 is invalid: "
        "a list-valued key for KEY[i] (e.g. robot_options.torque_limits[0])"
    )


def test_spec_level_errors() -> None:
    with pytest.raises(InputError) as exc:
        spec(["initial.phi_deg=90:92"], random=5)
    assert str(exc.value) == (
        "--random 5: key '--seed': value None is invalid: "
        "a whole number from 0 to 2^128 - 1 (random sweeps need --seed S to be reproducible)"
    )
    with pytest.raises(InputError) as exc:
        spec(["initial.phi_deg=90:92:2", "initial.phi_deg=90:91:2"])
    assert exc.value.expected.startswith("each KEY or list entry swept by one --param only")
    with pytest.raises(InputError) as exc:
        SweepSpec.from_options("rotating-surface", [])
    assert (
        str(exc.value)
        == "uneven sweep: key '--param': value None is invalid: at least one --param KEY=START:STOP:COUNT"
    )


def test_bad_metric_and_busy_directory_are_rejected_before_any_run(tmp_path) -> None:
    with pytest.raises(InputError) as exc:
        run_sweep(spec(["initial.phi_deg=90:91:2"]), tmp_path / "a", metric="nope", workers=1, progress=False)
    assert exc.value.source == "--metric"
    assert exc.value.expected.startswith(
        "status or a numeric result column: recovered, failure_time, failure_value, failure_bound, duration_simulated, "
    )
    # status is offered once, as the outcome map; the numeric columns exclude it and the swept keys
    columns = exc.value.expected.removeprefix("status or a numeric result column: ")
    assert "status" not in columns and "initial.phi_deg" not in columns
    assert "max_abs_x_g_error" in exc.value.expected and "saturation_time_hip" in exc.value.expected
    busy = tmp_path / "busy"
    busy.mkdir()
    (busy / "notes.txt").write_text("mine")
    with pytest.raises(OutputExistsError) as busy_exc:
        run_sweep(spec(["initial.phi_deg=90:91:2"]), busy, workers=1, progress=False)
    assert str(busy_exc.value) == (
        f"--out {busy}: the directory is not empty (1 files: notes.txt); give a new or empty directory, "
        "or add --overwrite to replace an earlier uneven output"
    )
    assert sorted(p.name for p in busy.iterdir()) == ["notes.txt"]


@pytest.mark.parametrize(
    ("scenario", "overrides"), [("rotating-surface", ["duration=0.05"]), ("jointed-toe", ["duration=0.05"])]
)
def test_flat_row_has_exactly_the_declared_columns(scenario: str, overrides: list[str]) -> None:
    sc = load_scenario(scenario, overrides)
    result = run(sc, raise_on_failure=False)
    row = flatten(result.summary, None)
    declared = {c.name for c in columns(sc, [])} - {"run_index"}
    assert set(row) == declared
    for c in columns(sc, []):
        assert c.unit, c.name
