"""Input hardening and honest outcomes (issue 8): falls, strict recovery, API misuse, size guards, names."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

import uneven
from uneven.cli import main
from uneven.core.errors import DivergenceError, InputError
from uneven.scenarios.load import load_scenario
from uneven.simulation.falls import FallCriteria, FellError, check
from uneven.studies.run import run
from uneven.studies.sweep.row import flatten

#: the contact criteria off (the pivot may pull and slip): these tests are about the other criteria,
#: which the paper's controller at these tilts reaches only once the pivot is allowed to slip (it asks the
#: pivot for more than mu F_n at t = 0: tests/test_contact_force.py)
#: and the Table-1 robot without its torque limits (as in the paper): the torque criterion watches unlimited joints
NO_CONTACT = ["failure.mu=inf", "failure.min_normal_force=-inf", "robot_options.torque_limits=[inf,inf,inf]"]


# --- defect 11: falls are detected when they happen -------------------------------------------
def test_a_fall_stops_the_run_when_it_happens_not_at_nan():
    with pytest.raises(FellError) as info:
        run("rotating-surface", overrides=["initial.phi_deg=95", *NO_CONTACT])
    exc = info.value
    assert exc.reason == "fell" and exc.criterion == "torque" and exc.where == "hip"
    assert exc.value > exc.bound == pytest.approx(10 * 7.075 * 9.81 * 0.5712)
    # before the fix the run went on to t = 0.061 s with phi = -603 deg and |tau| = 2e6 N m
    assert exc.time == pytest.approx(0.036)
    tr = exc.trajectory
    assert tr.t[-1] == pytest.approx(exc.time)  # the row that broke the bound is the last one kept
    assert np.abs(tr.tau[-1]).max() == pytest.approx(exc.value)
    assert 90 < math.degrees(tr.phi.min()) and math.degrees(tr.phi.max()) < 100
    assert np.isfinite(tr.q).all()


def test_without_failure_criteria_the_same_run_diverges_late():
    with pytest.raises(DivergenceError) as info:
        run("rotating-surface", overrides=["initial.phi_deg=95", "failure.enabled=false", *NO_CONTACT])
    assert info.value.reason == "diverged" and info.value.time > 0.06


@pytest.mark.parametrize(
    ("overrides", "criterion", "where"),
    [
        (["initial.phi_deg=95", "failure.phi_max_deg=94.99"], "foot_angle", "phi"),
        (["initial.phi_deg=92.6", "failure.com_height_fraction=0.9"], "com_height", "com"),
        (["initial.phi_deg=95", "failure.max_joint_speed=5"], "joint_speed", None),
    ],
)
def test_each_criterion_is_a_scenario_key(overrides, criterion, where):
    result = run("rotating-surface", overrides=[*overrides, *NO_CONTACT], raise_on_failure=False)
    failure = result.summary["failure"]
    assert failure["reason"] == "fell" and failure["criterion"] == criterion
    assert where is None or failure["where"] == where
    assert result.summary["status"] == "failed" and not result.summary["recovered"]


def test_a_torque_limited_joint_is_not_a_fall_by_torque():
    criteria = FallCriteria(0.0, math.pi, 0.5, 50.0, (math.inf, 100.0), ("a", "b"))
    tau = np.array([1e6, 50.0])  # joint a is limited (saturated elsewhere): never a fall by torque
    assert check(criteria, 0.0, 1.5, 0.2, 0.2, np.zeros(2), tau) is None
    fell = check(criteria, 0.0, 1.5, 0.2, 0.2, np.zeros(2), np.array([0.0, -101.0]))
    assert (fell.criterion, fell.where, fell.value, fell.bound) == ("torque", "b", 101.0, 100.0)


def test_check_order_and_nan():
    c = FallCriteria(0.0, math.pi, 0.5, 50.0, (100.0, 100.0), ("a", "b"))
    everything = check(c, 1.0, -0.1, 0.0, 0.2, np.array([60.0, 0.0]), np.array([200.0, 0.0]))
    assert everything.criterion == "foot_angle" and everything.bound == 0.0
    assert check(c, 1.0, 1.5, 0.09, 0.2, np.array([60.0, 0.0]), np.zeros(2)).criterion == "com_height"
    speed = check(c, 1.0, 1.5, 0.2, 0.2, np.array([60.0, -70.0]), np.zeros(2))
    assert (speed.criterion, speed.where, speed.value) == ("joint_speed", "b", 70.0)
    # NaN meets no criterion: a non-finite number is divergence, not a fall
    assert check(c, 1.0, math.nan, math.nan, 0.2, np.full(2, math.nan), np.full(2, math.nan)) is None


def test_failure_keys_are_validated():
    with pytest.raises(InputError, match=r"failure.phi_max_deg.*greater than failure.phi_min_deg"):
        load_scenario("rotating-surface", ["failure.phi_max_deg=-1"])
    with pytest.raises(InputError, match=r"failure.com_height_fraction.*<= 1"):
        load_scenario("rotating-surface", ["failure.com_height_fraction=2"])
    sc = load_scenario("rotating-surface")
    assert sc.resolved["failure"]["max_torque"] == pytest.approx(10 * sc.robot.total_mass * 9.81 * 0.5712)


@pytest.mark.slow
def test_cli_writes_a_fallen_run_with_its_reason(tmp_path, capsys):
    out = tmp_path / "o"
    no_contact = [a for o in NO_CONTACT for a in ("--set", o)]
    assert (
        main(["run", "rotating-surface", "--set", "initial.phi_deg=95", *no_contact, "--out", str(out), "--quiet"]) == 1
    )
    err = capsys.readouterr().err
    assert "simulation stopped (fell)" in err and "Traceback" not in err
    summary = json.loads((out / "run.json").read_text())["summary"]
    assert summary["status"] == "failed" and summary["completed"] is False
    assert summary["failure"]["reason"] == "fell" and summary["failure"]["criterion"] == "torque"
    assert summary["failure"]["time"] == pytest.approx(0.036)
    assert "fell" in summary["definitions"]["failure"]
    rows = (out / "timeseries.csv").read_text().splitlines()
    assert float(rows[-1].split(",")[0]) == pytest.approx(0.036)


def test_sweep_row_has_the_fall():
    exc = FellError(0.5, "joint_speed", "hip", 60.0, 50.0, "too fast")
    row = flatten({}, exc.as_dict())
    assert row["status"] == "failed" and row["failure_reason"] == "fell"
    assert (row["failure_criterion"], row["failure_value"], row["failure_bound"]) == ("joint_speed", 60.0, 50.0)
    diverged = flatten({}, DivergenceError(0.5, "state", "phi", "nan").as_dict())
    assert diverged["failure_reason"] == "diverged" and diverged["failure_criterion"] is None


# --- defect 12: "recovered" needs the joints at rest -------------------------------------------
def test_recovered_needs_the_joints_at_rest():
    # 92.6 deg: CoM and foot angle back on target (the old definition said recovered) but the
    # joints still move 0.088 rad/s and the torques change 0.059 N m over the last 0.5 s
    result = run("rotating-surface", overrides=["initial.phi_deg=92.6", *NO_CONTACT])
    s = result.summary
    checks = s["recovery_checks"]
    assert checks["x_g_error"]["ok"] and checks["phi_error"]["ok"]
    assert not checks["joint_speed"]["ok"] and checks["joint_speed"]["value"] > 0.05
    assert not checks["torque_change"]["ok"]
    assert s["recovered"] is False and s["status"] == "not recovered"
    # the thresholds are scenario keys
    lenient = run(
        "rotating-surface",
        # (and the standing checks: at 92.6 deg the robot ends crouched, its CoM low and its posture off)
        overrides=[
            "initial.phi_deg=92.6",
            "recovery.joint_speed=0.1",
            "recovery.torque_change=0.1",
            "recovery.com_height_fraction=1",
            "recovery.posture_tolerance_deg=360",
            *NO_CONTACT,
        ],
    )
    assert lenient.summary["recovered"] is True


@pytest.mark.parametrize("name", ["rotating-surface", "jointed-toe"])
def test_the_paper_scenarios_recover(name):
    s = run(name).summary
    assert s["recovered"] is True and s["status"] == "recovered"
    assert all(c["ok"] for c in s["recovery_checks"].values())


def test_recovered_definition_is_stated():
    from uneven.simulation.metrics import definitions

    text = definitions(load_scenario("rotating-surface", ["recovery.joint_speed=0.02"]).resolved["recovery"])
    assert "max |dtheta| <= 0.02 rad/s" in text["recovered"] and "0.01 N m" in text["recovered"]


def test_api_still_importable():
    assert callable(uneven.run)


# --- defect 2: a sweep table holds the values its runs used --------------------------------------
def test_overlapping_sweep_keys_are_refused():
    from uneven.studies.sweep import SweepSpec

    with pytest.raises(InputError) as info:
        SweepSpec.from_options(
            "rotating-surface",
            ["robot_options.torque_limits[0]=5:10:2", "robot_options.torque_limits[0,1]=20:30:2"],
            ["duration=0.1"],
        )
    msg = str(info.value)
    assert msg.startswith("--param robot_options.torque_limits[0,1]=20:30:2: key 'robot_options.torque_limits[0,1]'")
    assert "robot_options.torque_limits[0] is already swept by --param robot_options.torque_limits[0]=5:10:2" in msg
    with pytest.raises(InputError, match="already swept"):
        SweepSpec.from_options(
            "rotating-surface", ["robot_options.torque_limits=5:10:2", "robot_options.torque_limits[2]=1:2:2"]
        )


def test_every_row_holds_the_values_its_run_used(tmp_path):
    from uneven.studies.sweep import SweepSpec, plan
    from uneven.studies.sweep.backends.serial import SerialBackend
    from uneven.studies.sweep.params import lookup
    from uneven.studies.sweep.runner import run_sweep

    spec = SweepSpec.from_options(
        "rotating-surface",
        ["robot_options.torque_limits[0]=5:10:2", "robot_options.torque_limits[1,2]=20:30:2", "substeps=4:8:2"],
        ["duration=0.01", "initial.phi_deg=91"],
    )
    result = run_sweep(spec, tmp_path / "s", backend=SerialBackend(), progress=False)
    tasks = {t.index: t for t in plan(spec).tasks}
    rows = result.table.to_pylist()
    assert len(rows) == 8
    for row in rows:
        resolved = load_scenario(spec.scenario, list(tasks[row["run_index"]].overrides)).resolved
        limits = resolved["robot_options"]["torque_limits"]
        assert row["robot_options.torque_limits[0]"] == limits[0]
        assert row["robot_options.torque_limits[1,2]"] == limits[1] == limits[2]
        assert row["substeps"] == resolved["substeps"] == lookup(resolved, "substeps")
        assert resolved["initial"]["phi_deg"] == 91.0
    assert {(r["robot_options.torque_limits[0]"], r["robot_options.torque_limits[1,2]"]) for r in rows} == {
        (5.0, 20.0),
        (5.0, 30.0),
        (10.0, 20.0),
        (10.0, 30.0),
    }


# --- defect 3: the Python API applies or refuses what it is given --------------------------------
def test_api_applies_overrides_to_a_loaded_scenario():
    sc = uneven.load_scenario("rotating-surface")
    result = uneven.run(sc, overrides=["controller.kpx=1", "duration=0.01"])
    assert result.scenario.resolved["controller"]["kpx"] == 1.0 and result.trajectory.t[-1] == pytest.approx(0.01)
    assert sc.resolved["controller"]["kpx"] == 1500.0  # the given scenario is not changed
    with pytest.raises(InputError, match=r"^--set controller.kpx=-1: key 'controller.kpx'"):
        uneven.run(sc, overrides=["controller.kpx=-1"])


def test_api_takes_one_override_as_a_string():
    result = uneven.run("rotating-surface", overrides="duration=0.01")
    assert result.scenario.duration == 0.01


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (
            lambda: uneven.run(123),
            "uneven.run: argument 'scenario' is 123 (int); accepted: a built-in scenario name (str, see uneven list), "
            "a path to a scenario TOML file (str or os.PathLike), or a Scenario",
        ),
        (lambda: uneven.run(None), "uneven.run: argument 'scenario' is None (NoneType); accepted: a built-in"),
        (lambda: uneven.run("rotating-surface", overrides=5), "argument 'overrides' is 5 (int); accepted: None, one"),
        (
            lambda: uneven.run("rotating-surface", overrides=["duration=0.01", 2.0]),
            "uneven.run: argument 'overrides[1]' is 2.0 (float); accepted: a 'KEY=VALUE' string",
        ),
        (lambda: uneven.run("rotating-surface", progress=3), "argument 'progress' is 3 (int); accepted: None or a"),
        (lambda: uneven.load_scenario(None), "uneven.load_scenario: argument 'name_or_path' is None (NoneType)"),
        (
            lambda: uneven.run(replace(uneven.load_scenario("rotating-surface"), data=None), overrides="duration=1"),
            "accepted: None for a Scenario not loaded by uneven.load_scenario",
        ),
    ],
)
def test_api_misuse_is_an_error_that_names_the_argument(call, message):
    with pytest.raises(uneven.ArgumentError) as info:
        call()
    assert isinstance(info.value, uneven.UnevenError) and isinstance(info.value, TypeError)
    assert message in str(info.value)


# --- defect 6: a robot file's syntax error says where ----------------------------------------------
def test_robot_file_syntax_error_names_file_line_and_column(tmp_path, capsys):
    robot = tmp_path / "r.toml"
    robot.write_text('name = "r"\n[[links]\nmass = 1\n')
    scenario = tmp_path / "s.toml"
    text = (resources_text("rotating-surface")).replace('robot = "tamegaya-table1"', 'robot = "r.toml"')
    scenario.write_text(text)
    assert main(["run", str(scenario), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err == (
        f"uneven: error: {robot}: line 2, column 8: not valid TOML: Expected ']]' at the end of an array declaration "
        f"(the robot file of key 'robot' in {scenario})\n"
    )


def test_robot_that_is_not_toml_at_all(tmp_path, capsys):
    assert main(["run", "rotating-surface", "--set", "robot=/etc/passwd", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("uneven: error: /etc/passwd: line 1, column ")
    assert err.endswith("(the robot file of key 'robot' in --set robot=/etc/passwd)\n") and err.count("\n") == 1
    binary = tmp_path / "b.toml"
    binary.write_bytes(b'name = "\xff"\n')
    with pytest.raises(InputError, match=r"b.toml: line 1, column 9: not valid TOML: not UTF-8 text \(byte 0xff\)"):
        uneven.load_robot(binary)


def resources_text(name: str) -> str:
    from importlib import resources

    return (resources.files("uneven.scenarios") / f"{name}.toml").read_text()


# --- defect 7: a constraint is checked where it applies, and blames the key the user set ------------
def test_control_period_is_free_on_the_pinocchio_plant():
    sc = load_scenario("rotating-surface", ["control_period=0.0015"])
    assert sc.control_period == 0.0015
    load_scenario("rotating-surface", ["control_period=0.0015", "plant=mujoco"])  # ideal MuJoCo: substeps


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (
            ["plant=mujoco", "contact.model=real", "control_period=0.0015"],
            "--set control_period=0.0015: key 'control_period': value 0.0015 is invalid: "
            "a whole multiple of contact.timestep (0.0002 s, MuJoCo's real contact)",
        ),
        (
            ["plant=mujoco", "contact.model=real", "contact.timestep=0.0015"],
            "--set contact.timestep=0.0015: key 'contact.timestep': value 0.0015 is invalid: "
            "a whole fraction of control_period (0.002 s)",
        ),
        (
            ["control_period=0.0007"],
            "--set control_period=0.0007: key 'control_period': value 0.0007 is invalid: "
            "a whole fraction of duration (3 s)",
        ),
        (
            ["duration=0.0031"],
            "--set duration=0.0031: key 'duration': value 0.0031 is invalid: "
            "a whole multiple of control_period (0.002 s)",
        ),
    ],
)
def test_conflicting_keys_blame_the_one_set(overrides, message):
    with pytest.raises(InputError) as info:
        load_scenario("rotating-surface", overrides)
    assert str(info.value) == message


# --- defect 8: a type chosen with --set says which keys it needs --------------------------------
def test_controller_type_set_on_the_command_line_names_the_keys_it_needs():
    # a type other than the file's starts from a fresh [controller] table with automatic gains
    # (the file's gains belong to its own type), so the only key left to give is a joint name
    with pytest.raises(InputError) as info:
        load_scenario("rotating-surface", ["controller.type=com-knee"])
    assert str(info.value) == (
        "--set controller.type=com-knee: key 'controller.knee': value 'knee' is invalid: "
        "a joint of robot 'tamegaya-table1': ankle, hip, shoulder"
    )


def test_a_type_set_on_the_command_line_with_its_keys_runs():
    overrides = [
        "controller.type=com-knee",
        "controller.kpth2=100",
        "controller.kdth2=60",
        "controller.kdtheta13=[5, 5]",
        "controller.knee=hip",
    ]
    sc = load_scenario("rotating-surface", overrides)
    ctrl = sc.resolved["controller"]
    assert ctrl["type"] == "com-knee" and "kpphi" not in ctrl
    assert ctrl["kpx"] == pytest.approx(ctrl["natural_frequency"] ** 2)  # automatic, not the file's 1500
    with pytest.raises(InputError, match=r"^--set controller.kpphi=3: key 'controller.kpphi'.*no such key here"):
        load_scenario("rotating-surface", [*overrides, "controller.kpphi=3"])


# --- defect 9: size guards -------------------------------------------------------------------
@pytest.mark.parametrize(
    ("override", "message"),
    [
        (
            "duration=1e9",
            "--set duration=1e9: key 'duration': value 1000000000.0 is invalid: at most max_samples = 250000 control "
            "samples per run (this is duration / control_period + 1 = 500000000001); raise the bound with "
            "--set max_samples=N",
        ),
        (
            "substeps=1000000",
            "--set substeps=1000000: key 'substeps': value 1000000 is invalid: at most max_steps = 10000000 "
            "integration steps per run (this is 1500 periods x 1000000 steps = 1500000000); raise the bound with "
            "--set max_steps=N",
        ),
        (
            "control_period=1e-6",
            "--set control_period=1e-6: key 'control_period': value 1e-06 is invalid: at most max_samples = 250000",
        ),
    ],
)
def test_runs_beyond_the_size_guards_are_refused(override, message):
    with pytest.raises(InputError) as info:
        load_scenario("rotating-surface", [override])
    assert str(info.value).startswith(message)


def test_size_guards_can_be_raised():
    sc = load_scenario("rotating-surface", ["duration=600", "max_samples=300001", "max_steps=4800000"])
    assert sc.duration == 600
    with pytest.raises(InputError, match=r"key 'contact.timestep'.*at most max_steps = 10000000"):
        load_scenario(
            "rotating-surface",
            ["plant=mujoco", "contact.model=real", "contact.timestep=2e-8", "contact.solref_timeconst=0.001"],
        )


def test_a_huge_sweep_is_refused_before_it_is_expanded(tmp_path, capsys):
    argv = ["sweep", "rotating-surface", "--param", "initial.phi_deg=90:91:1000000", "--out", str(tmp_path / "s")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err == (
        "uneven: error: uneven sweep: key '--max-runs': value 1000000 is invalid: at most 100000 runs per sweep "
        "(this sweep has 1000000 = 1000000 runs); raise the bound with --max-runs N\n"
    )
    assert not (tmp_path / "s").exists()
    with pytest.raises(InputError, match=r"--random 200000\)"):
        from uneven.studies.sweep import SweepSpec

        SweepSpec.from_options("rotating-surface", ["initial.phi_deg=90:91"], random=200000, seed=1)


@pytest.mark.slow
def test_a_large_sweep_is_validated_representatively(monkeypatch):
    from uneven.studies.sweep import SweepSpec
    from uneven.studies.sweep import spec as spec_module

    calls = []
    real = spec_module.load_scenario
    monkeypatch.setattr(spec_module, "load_scenario", lambda *a: calls.append(a) or real(*a))
    big = SweepSpec.from_options(
        "rotating-surface", ["initial.phi_deg=90:91:300", "controller.kpx=1000:2000:300"], ["duration=0.01"]
    )
    plan = spec_module.plan(big)
    assert len(plan.tasks) == 90_000
    assert len(calls) <= 1 + 2 * spec_module.VALUES_PER_PARAM + 4 + 2  # not 90 000 scenario builds
    # a bad value at one end of a range is still found before any run
    bad = SweepSpec.from_options(
        "rotating-surface", ["initial.phi_deg=90:91:300", "failure.com_height_fraction=0.5:1.5:300"], ["duration=0.01"]
    )
    with pytest.raises(InputError, match=r"^--param failure.com_height_fraction=0.5:1.5:300: key 'failure.com_h"):
        spec_module.plan(bad)


# --- defect 10: names are valid MJCF names ----------------------------------------------------
def _robot_file(tmp_path, foot_name: str):
    from importlib import resources

    text = (resources.files("uneven.model.robots") / "tamegaya-table2.toml").read_text()
    path = tmp_path / "r.toml"
    path.write_text(text.replace('name = "foot"', f"name = {json.dumps(foot_name)}"))
    return path


@pytest.mark.parametrize("name", ["foot-->x<y&z", 'a"b', "foot--x", "9foot", "foot-", "x_f", "phi", "board", "fuß"])
def test_names_outside_the_documented_set_are_refused_at_load(tmp_path, capsys, name):
    robot = _robot_file(tmp_path, name)
    out = tmp_path / "x.xml"
    assert main(["export-mjcf", "jointed-toe", str(out), "--set", f"robot={robot}"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"uneven: error: {robot}: key 'links[0].name': value {name!r} is invalid: a name ")
    assert err.count("\n") == 1 and not out.exists()


@pytest.mark.parametrize("real_contact", [False, True])
def test_allowed_names_give_loadable_mjcf(tmp_path, real_contact):
    import mujoco

    robot = _robot_file(tmp_path, "foot-1.left_a")
    out = tmp_path / "x.xml"
    argv = ["export-mjcf", "jointed-toe", str(out), "--set", f"robot={robot}"]
    assert main(argv + (["--real-contact"] if real_contact else [])) == 0
    model = mujoco.MjModel.from_xml_path(str(out))
    assert model.nbody >= 4


# --- found by the property test: huge values -----------------------------------------------------
def test_robot_sizes_are_bounded(tmp_path):
    from importlib import resources

    text = (resources.files("uneven.model.robots") / "tamegaya-table1.toml").read_text()
    path = tmp_path / "r.toml"
    path.write_text(text.replace("mass = 1.498", "mass = 1e308", 1))
    # before: numpy's SVD did not converge, a traceback
    with pytest.raises(
        InputError, match=r"key 'links\[1\].mass': value 1e\+308 is invalid: a number in \[1e-09, 10000\]"
    ):
        uneven.load_robot(path)


def test_overflowing_dynamics_is_a_divergence_at_once():
    with pytest.raises(DivergenceError) as info:
        run("rotating-surface", overrides=["initial.dtheta_deg_s=[1e300, 0, 0]", "duration=0.01"])
    assert (info.value.time, info.value.quantity, info.value.where) == (0.0, "dynamics terms", "c")


def test_a_duration_that_overflows_the_sample_count_is_refused():
    # found by the property test: 1e308 / 1e-300 is inf, and round(inf) raised OverflowError
    with pytest.raises(InputError, match=r"key 'duration'.*duration / control_period \+ 1 = inf\)"):
        load_scenario("rotating-surface", ["duration=1e308", "control_period=1e-300"])
    with pytest.raises(InputError, match=r"key 'contact.timestep'.*contact.timestep = inf per control period\)"):
        load_scenario("rotating-surface", ["plant=mujoco", "contact.model=real", "contact.timestep=1e-320"])


def test_tiny_masses_mujoco_refuses_are_refused_at_load(tmp_path):
    # found by the property test: MuJoCo's compiler raised ValueError (mass below mjMINVAL) in validate
    from importlib import resources

    text = (resources.files("uneven.model.robots") / "tamegaya-table1.toml").read_text()
    path = tmp_path / "r.toml"
    path.write_text(text.replace("mass = 0.616", "mass = 1e-300", 1))
    with pytest.raises(
        InputError, match=r"key 'links\[0\].mass': value 1e-300 is invalid: a number in \[1e-09, 10000\]"
    ):
        uneven.load_robot(path)


def test_validate_of_runs_that_stop_at_the_first_sample_does_not_crash(tmp_path, capsys):
    # found by the property test: the real-contact log was empty and its max() raised ValueError
    argv = ["validate", "rotating-surface", "--set", "failure.phi_max_deg=90.4", "--set", "duration=0.01"]
    code = main([*argv, "--out", str(tmp_path / "v")])
    assert code in (0, 1) and "Traceback" not in capsys.readouterr().err


def test_an_error_is_one_line_even_with_control_characters(tmp_path, capsys):
    # found by the property test: a --set value with a newline (or \x1e) made the error two lines
    assert main(["run", "rotating-surface", "--set", "duration=a\nb", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("uneven: error: --set duration=a\\nb: key 'duration'")
