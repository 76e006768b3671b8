"""Bad input: each rejected input gets a message naming file, key, value and what is valid, and DIR is untouched."""

from __future__ import annotations

from pathlib import Path

import pytest

from uneven.cli import main
from uneven.model.robot import load_robot
from uneven.reports.outdir import write_manifest
from uneven.scenarios.load import load_scenario

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "uneven"


@pytest.fixture
def earlier_output(tmp_path):
    """An output directory from an earlier run, which a failed run must leave as it was."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "run.json").write_text('{"earlier": true}\n')
    (out / "timeseries.csv").write_text("t\n0.0\n")
    write_manifest(out, "run")  # as uneven marks its outputs, so --overwrite may replace it
    return out


def snapshot(directory: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(directory.iterdir())}


def run_cli(args, out, capsys):
    before = snapshot(out)
    code = main(["run", *args, "--out", str(out), "--quiet", "--overwrite"])
    err = capsys.readouterr().err
    assert snapshot(out) == before
    assert not [p for p in out.parent.iterdir() if p.name.startswith(f".{out.name}.")]  # no temp dirs left
    return code, err.strip()


def write_robot(tmp_path, old, new, name="robot.toml"):
    text = (PACKAGE / "model" / "robots" / "tamegaya-table1.toml").read_text()
    assert old in text
    path = tmp_path / name
    path.write_text(text.replace(old, new, 1))
    return path


def scenario_with_robot(tmp_path, robot_path):
    text = (PACKAGE / "scenarios" / "rotating-surface.toml").read_text()
    path = tmp_path / "scenario.toml"
    path.write_text(text.replace('robot = "tamegaya-table1"', f'robot = "{robot_path.name}"'))
    return path


# --- robot files -----------------------------------------------------------------
ROBOT_CASES = [
    (
        "mass = 1.498",
        "mass = -1.498",
        "key 'links[1].mass': value -1.498 is invalid: a number in [1e-09, 10000] [kg] on a moving link",
    ),
    (
        "mass = 0.616",
        "mass = 0.0",
        "key 'links[0].mass': value 0.0 is invalid: a number in [1e-09, 10000] [kg] on a moving link "
        "(or massless = true on the foot to neglect it)",
    ),
    ("inertia = 0.002580", "inertia = nan", "key 'links[1].inertia': value nan is invalid: a finite number"),
    ("length = 0.2000", "length = -0.2", "key 'links[1].length': value -0.2 is invalid: a finite number >= 0"),
    (
        'name = "body"',
        'name = "leg"',
        "key 'links[2].name': value 'leg' is invalid: a name not used by another link or joint",
    ),
    (
        'name = "hip"',
        'name = "hip"\nlower_deg = 10.0\nupper_deg = -10.0',
        "key 'joints[1].upper_deg': value -10.0 is invalid: greater than lower_deg (10)",
    ),
    (
        "com = 0.1001",
        "com = 0.1001\ncolour = 'red'",
        "key 'links[1].colour': value 'red' is invalid: no such key here; "
        "known keys are: com, inertia, length, mass, massless, name",
    ),
    (
        'name = "leg"',
        'name = "leg"\nmassless = true',
        "key 'links[1].massless': value True is invalid: false: only the foot (link 0) may be massless",
    ),
]


@pytest.mark.parametrize(("old", "new", "message"), ROBOT_CASES, ids=[c[2].split("'")[1] for c in ROBOT_CASES])
def test_bad_robot_file(tmp_path, earlier_output, capsys, old, new, message):
    robot = write_robot(tmp_path, old, new)
    scenario = scenario_with_robot(tmp_path, robot)
    code, err = run_cli([str(scenario)], earlier_output, capsys)
    assert code == 2
    if "nan" in new:
        assert err.startswith(f"uneven: error: {robot}: {message}")
    else:
        assert err == f"uneven: error: {robot}: {message}"


def test_robot_file_that_is_not_toml(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("[[links]\nname = 'x'\n")
    with pytest.raises(Exception) as info:
        load_robot(path)
    assert (
        str(info.value) == f"{path}: line 1, column 8: not valid TOML: Expected ']]' at the end of an array declaration"
    )


# --- scenario files ----------------------------------------------------------------
SCENARIO_CASES = [
    ("kpx = 1500.0", "kpx = 'fast'", "key 'controller.kpx': value 'fast' is invalid: a finite number >= 0"),
    (
        "duration = 3.0",
        "duration = 3.0011",
        "key 'duration': value 3.0011 is invalid: a whole multiple of control_period (0.002 s)",
    ),
    (
        'damper = "unprojected"',
        'damper = "unprojected"\nkpz = 3',
        "key 'controller.kpz': value 3 is invalid: no such key here",
    ),
    ("phi_deg = 90.5\n", "", "key 'initial.phi_deg': value '<missing>' is invalid: a required key"),
    (
        'type = "rotating-surface"',
        'type = "ice"',
        "key 'support.type': value 'ice' is invalid: one of: 'rotating-surface', 'jointed-toe'",
    ),
    (
        'robot = "tamegaya-table1"',
        'robot = "no-such-robot"',
        "key 'robot': value 'no-such-robot' is invalid: "
        "a built-in robot (human-4link, tamegaya-table1, tamegaya-table2) or a robot file",
    ),
    (
        'robot = "tamegaya-table1"',
        'robot = "missing.toml"',
        "key 'robot': value 'missing.toml' is invalid: "
        "a built-in robot (human-4link, tamegaya-table1, tamegaya-table2) or a readable robot file "
        "(looked for {dir}/missing.toml: cannot open it (No such file or directory))",
    ),
]


@pytest.mark.parametrize(("old", "new", "message"), SCENARIO_CASES, ids=[c[2].split("'")[1] for c in SCENARIO_CASES])
def test_bad_scenario_file(tmp_path, earlier_output, capsys, old, new, message):
    text = (PACKAGE / "scenarios" / "rotating-surface.toml").read_text()
    assert old in text
    path = tmp_path / "scenario.toml"
    path.write_text(text.replace(old, new, 1))
    code, err = run_cli([str(path)], earlier_output, capsys)
    assert code == 2
    assert err.startswith(f"uneven: error: {path}: {message.format(dir=tmp_path)}")


# --- --set values ---------------------------------------------------------------------
SET_CASES = [
    ("controller.kpx=-3", "key 'controller.kpx': value -3 is invalid: a finite number >= 0"),
    (
        "controller.kpz=3",
        "key 'controller.kpz': value 3 is invalid: no such key here; "
        "known keys are: damper, damping_ratio, kdphi, kdtheta, kdx, kpphi, kpx, natural_frequency, "
        "phi_d_deg, rank_tol, x_gd",
    ),
    (
        "initial.theta_deg=[0,0]",
        "key 'initial.theta_deg': value [0, 0] is invalid: a list of 3 numbers (one per joint)",
    ),
    ("initial.theta_deg=[0,0,'x']", "key 'initial.theta_deg[2]': value 'x' is invalid: a finite number"),
    ("controller.damper=half", "key 'controller.damper': value 'half' is invalid: one of: 'unprojected', 'projected'"),
    ("substeps=0", "key 'substeps': value 0 is invalid: an integer >= 1"),
    (
        "robot_options.torque_limits=[1,0,1]",
        "key 'robot_options.torque_limits[1]': value 0 is invalid: a number (inf allowed) > 0",
    ),
    ("kpx", "key '<option>': value 'kpx' is invalid: KEY=VALUE with a dotted KEY, e.g. controller.kpx=1000"),
    ("duration.x=1", "key 'duration': value 3.0 is invalid: a table (it is a value, not a section)"),
]


@pytest.mark.parametrize(("setting", "message"), SET_CASES, ids=[c[0] for c in SET_CASES])
def test_bad_set_value(earlier_output, capsys, setting, message):
    code, err = run_cli(["rotating-surface", "--set", setting], earlier_output, capsys)
    assert code == 2
    assert err == f"uneven: error: --set {setting}: {message}"


def test_unknown_scenario_name(earlier_output, capsys):
    code, err = run_cli(["no-such-scenario"], earlier_output, capsys)
    assert code == 2
    assert err == (
        "uneven: error: unknown scenario 'no-such-scenario': not a built-in scenario and no such file; "
        "built-in scenarios are: g1-seesaw, human-rotating-surface, icub-seesaw, jointed-toe, moving-floor, "
        "push-recovery, romeo-rotating-surface, rotating-surface, talos-deck, talos-rotating-surface, "
        "talos-seesaw, talos-seesaw-roll, talos-toes, tilting-deck"
    )


def test_unsolvable_posture_names_the_constraint_and_the_option(earlier_output, capsys):
    code, err = run_cli(["jointed-toe", "--set", "initial.solve.com_x=1.0"], earlier_output, capsys)
    assert code == 2
    assert "--set initial.solve.com_x=1.0: initial.solve: cannot meet com_x = 1 m with free joints ankle, hip" in err


def test_simulation_failure_is_structured_and_leaves_dir(earlier_output, capsys):
    """A singular coupling (forced by an impossible rank tolerance) stops the run with time and place."""
    code, err = run_cli(["rotating-surface", "--set", "controller.rank_tol=0.99"], earlier_output, capsys)
    assert code == 1
    lines = err.splitlines()
    assert lines[0].startswith(
        "uneven: simulation stopped: simulation stopped at t = 0.000000 s: coupling inertia at H_fl:"
    )
    assert "  reason: singular_coupling" in lines
    assert "  time: 0.000000 s" in lines
    assert "  where: H_fl" in lines
    assert lines[-1] == "  no output was written"


def test_new_dir_is_not_created_on_failure(tmp_path, capsys):
    out = tmp_path / "fresh"
    assert main(["run", "rotating-surface", "--set", "controller.kpx=-1", "--out", str(out), "--quiet"]) == 2
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


def test_dir_with_foreign_files_is_refused(tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("precious")
    assert main(["run", "rotating-surface", "--set", "duration=0.01", "--out", str(out), "--quiet"]) == 2
    assert (out / "thesis.tex").read_text() == "precious"
    err = capsys.readouterr().err
    assert err == (
        f"uneven: error: --out {out}: the directory is not empty (1 files: thesis.tex); give a new or empty "
        "directory, or add --overwrite to replace an earlier uneven output\n"
    )


def test_set_override_is_applied_and_recorded():
    sc = load_scenario("rotating-surface", ["controller.kpx=1000", "initial.theta_deg=[0, 1, 180]"])
    assert sc.resolved["controller"]["kpx"] == 1000.0
    assert sc.resolved["initial"]["theta_deg"] == [0.0, 1.0, 180.0]
    assert sc.overrides == ("controller.kpx=1000", "initial.theta_deg=[0, 1, 180]")
