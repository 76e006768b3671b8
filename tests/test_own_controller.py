"""A controller from outside the package: named by the scenario, run like a built-in everywhere.

The plug-in is ``examples/own-controller/my_controller.py`` (the tutorial's, docs/tutorials/own-controller.md):
with its posture gains at 0 it is the paper's controller A, so every test can check its numbers
against the built-in ``inertial-coupling`` -- on both engines, in sweeps on every backend, in compare.
"""

from __future__ import annotations

import json
import math
import os
import textwrap
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

import uneven
from uneven.cli import main
from uneven.controllers.registry import controller_type
from uneven.core.errors import InputError
from uneven.studies.sweep import SweepSpec, run_sweep
from uneven.studies.sweep.backends import SerialBackend

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "own-controller"
PLUGIN = EXAMPLE / "my_controller.py"
SPEC = f"{PLUGIN}:NullSpacePosture"
#: the plug-in with its posture task off: the paper's law and gains (rotating-surface.toml's)
AS_PAPER = ["duration=0.4", f"controller.type={SPEC}", "controller.kp_posture=0", "controller.kd_posture=0"]
BUILTIN = ["duration=0.4"]


def run(overrides: list[str], scenario: str = "rotating-surface") -> uneven.RunResult:
    return uneven.run(uneven.load_scenario(scenario, overrides), raise_on_failure=False)


# --- uneven run: both engines ----------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("engine", ["python", "compiled"])
def test_the_plugin_is_the_paper_controller_on_both_engines(engine):
    """Same law, same gains: the plug-in (a Python callback on the compiled engine) equals the built-in."""
    mine = run([*AS_PAPER, f"engine={engine}"])
    builtin = run([*BUILTIN, f"engine={engine}"])
    assert mine.scenario.resolved["engine"] == engine
    assert mine.error is None and builtin.error is None
    tol = 1e-12 if engine == "python" else 1e-9  # the built-in runs natively in C++ there, the plug-in in numpy
    np.testing.assert_allclose(mine.trajectory.q, builtin.trajectory.q, rtol=0, atol=tol)
    np.testing.assert_allclose(mine.trajectory.tau, builtin.trajectory.tau, rtol=0, atol=1e3 * tol)
    assert mine.scenario.resolved["controller"]["type"] == SPEC  # canonical: the absolute path


@pytest.mark.slow
def test_uneven_run_of_the_example_scenario_recovers_and_records_the_absolute_path(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the type is relative to the scenario file, not to the current directory
    assert main(["run", str(EXAMPLE / "own-controller.toml"), "--out", "o", "--quiet"]) == 0
    assert "recovered: yes" in capsys.readouterr().out
    resolved = json.loads((tmp_path / "o" / "run.json").read_text())["scenario"]
    assert resolved["controller"]["type"] == SPEC
    assert resolved["controller"]["theta_d_deg"] == [0.0, 0.0, 180.0]  # its resolve() filled the posture


def test_a_relative_path_with_set_is_relative_to_the_current_directory(monkeypatch):
    monkeypatch.chdir(EXAMPLE)
    scenario = uneven.load_scenario("rotating-surface", ["controller.type=my_controller.py:NullSpacePosture"])
    assert scenario.resolved["controller"]["type"] == SPEC


def test_keys_are_validated_like_the_builtins():
    with pytest.raises(InputError) as exc:
        uneven.load_scenario("rotating-surface", [*AS_PAPER, "controller.kp_posture=-1"])
    assert str(exc.value) == (
        "--set controller.kp_posture=-1: key 'controller.kp_posture': value -1 is invalid: a finite number >= 0"
    )
    with pytest.raises(InputError) as exc:
        uneven.load_scenario("rotating-surface", [*AS_PAPER, "controller.kpz=1"])
    assert "key 'controller.kpz'" in str(exc.value) and "kp_posture" in str(exc.value)


def test_the_same_file_written_two_ways_keeps_the_scenarios_controller_table():
    """The example's own type given again with --set (absolute path) keeps its gains; another type starts fresh."""
    same = uneven.load_scenario(EXAMPLE / "own-controller.toml", [f"controller.type={SPEC}"])
    assert same.resolved["controller"]["kp_posture"] == 16.0
    other = uneven.load_scenario(EXAMPLE / "own-controller.toml", ["controller.type=inertial-coupling"])
    assert "kp_posture" not in other.resolved["controller"]


# --- bad specs: one line each --------------------------------------------------------------------
def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def _refusal(spec: str) -> str:
    with pytest.raises(InputError) as exc:
        uneven.load_scenario("rotating-surface", [f"controller.type={spec}"])
    assert "\n" not in str(exc.value)
    return str(exc.value)


def test_bad_specs_are_one_line_each(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _write(tmp_path, "raises.py", "import math\n\nraise RuntimeError('boom\\nsecond line')\n")
    _write(tmp_path, "syntax.py", "def f(:\n    pass\n")
    _write(tmp_path, "imports.py", "import not_a_module_of_uneven_xyz\n")
    _write(tmp_path, "number.py", "Mine = 3\n\nclass Other:\n    def compute(self, inp):\n        pass\n")
    _write(tmp_path, "badkeys.py", "class Mine:\n    KEYS = {'kp': 1.0}\n\n    def compute(self, inp):\n        pass\n")
    head = "--set controller.type={0}: key 'controller.type': value '{0}' is invalid: "
    cases = {
        "./missing.py:Mine": f"a controller in an existing Python file (there is no file {tmp_path}/missing.py)",
        "./raises.py:Mine": f"an importable controller (importing {tmp_path}/raises.py raised RuntimeError: boom, "
        "at raises.py line 3)",
        "./syntax.py:Mine": f"an importable controller (importing {tmp_path}/syntax.py raised SyntaxError: "
        "invalid syntax, at syntax.py line 1)",
        "./imports.py:Mine": f"an importable controller (importing {tmp_path}/imports.py raised ModuleNotFoundError: "
        "No module named 'not_a_module_of_uneven_xyz', at imports.py line 1)",
        "./number.py:Nope": f"an attribute of {tmp_path}/number.py; it has no 'Nope' (controllers there: Other)",
        "./number.py:Mine": "a ControllerType or a controller class (with compute(inp) -> ControlOutput); "
        f"Mine in {tmp_path}/number.py is an object of type int",
        "./badkeys.py:Mine": "each key declared as an uneven.core.fields.Field; "
        f"Mine in {tmp_path}/badkeys.py declares 'kp' as a float",
        "no_such_package_xyz.sub:Mine": "a controller in an importable module (no module named "
        "'no_such_package_xyz' on sys.path; install its package or add its directory to PYTHONPATH)",
        "json:dumps": "a ControllerType or a controller class (with compute(inp) -> ControlOutput); "
        "dumps in module json is an object of type function",
    }
    for spec, expected in cases.items():
        assert _refusal(spec) == head.format(spec) + expected, spec
    unknown = _refusal("pid")
    assert unknown.startswith(head.format("pid") + "one of: 'inertial-coupling', 'com-knee'")
    assert unknown.endswith(
        "or a controller of your own: 'PATH.py:NAME' (relative to the scenario file), "
        "'MODULE:NAME', or an entry point of group uneven.controllers"
    )


def test_a_bad_spec_in_the_scenario_file_names_the_file(tmp_path):
    scenario = (EXAMPLE / "own-controller.toml").read_text().replace("my_controller.py:", "missing.py:")
    path = _write(tmp_path, "s.toml", scenario)
    with pytest.raises(InputError) as exc:
        uneven.load_scenario(path)
    assert str(exc.value) == (
        f"{path}: key 'controller.type': value 'missing.py:NullSpacePosture' is invalid: a controller in an "
        f"existing Python file (there is no file {tmp_path}/missing.py)"
    )


# --- the other forms: ControllerType, module, entry point -----------------------------------------
TYPE_FILE = """\
    import numpy as np
    from uneven.controllers import ControllerType, ControlOutput, Field


    class Hold:
        name = "hold"

        def __init__(self, gain):
            self.gain = gain

        def compute(self, inp):
            tau = inp.terms.g_l - self.gain * inp.v[2:]
            return ControlOutput(tau, np.full(len(tau), np.nan), np.full(2, np.nan))


    KEYS = {
        "gain": Field("joint damping [N m s/rad]", default=2.0, low=0.0),
        "x_gd": Field("CoM target [m]", default=0.0),
    }
    TYPE = ControllerType("hold", "gravity compensation and joint damping", KEYS, lambda c, ctx: Hold(c["gain"]))
"""


def test_a_controller_type_in_a_module_and_an_entry_point(tmp_path, monkeypatch, capsys):
    """The built-ins' own interface (ControllerType) from an importable module, and as an installed entry point."""
    _write(tmp_path, "hold_controller.py", TYPE_FILE)
    dist = tmp_path / "hold_controller-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: hold-controller\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text("[uneven.controllers]\nhold = hold_controller:TYPE\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    by_module = run(["duration=0.1", "controller.type=hold_controller:TYPE", "controller.gain=3"])
    by_entry_point = run(["duration=0.1", "controller.type=hold", "controller.gain=3"])
    assert by_module.scenario.resolved["controller"] == {"type": "hold_controller:TYPE", "gain": 3.0, "x_gd": 0.0}
    assert by_entry_point.scenario.resolved["controller"]["type"] == "hold"
    np.testing.assert_array_equal(by_module.trajectory.q, by_entry_point.trajectory.q)
    assert main(["keys"]) == 0
    printed = capsys.readouterr().out
    assert "[controller (type = 'hold')] entry point: gravity compensation and joint damping" in printed
    assert "  gain               joint damping [N m s/rad] (default 2.0)" in printed


def test_keys_lists_a_file_controller_when_named(capsys, tmp_path):
    assert main(["keys", "--controller", f"{PLUGIN}:NullSpacePosture"]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert printed[0] == (
        f"[controller (type = '{SPEC}')] Inertial coupling (eq. 12-16) with a joint posture held in the null space "
        "of H_fl."
    )
    assert "  kp_posture         posture stiffness in the null space of H_fl [s^-2] (default 16.0)" in printed
    assert main(["keys", "--controller", str(tmp_path / "none.py:X")]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (
        f"uneven: error: uneven keys: key '--controller': value '{tmp_path}/none.py:X' is invalid: a controller in "
        f"an existing Python file (there is no file {tmp_path}/none.py)"
    )


def test_a_plugin_sees_only_the_public_interface():
    t = controller_type(SPEC)
    assert t.name == SPEC and t.models == ("planar",) and "kp_posture" in t.keys


# --- sweeps: processes, threads, Ray ---------------------------------------------------------------
GRID = ["initial.phi_deg=90.25:90.75:3"]


def _spec(relative: bool) -> SweepSpec:
    plugin = "my_controller.py:NullSpacePosture" if relative else SPEC
    paper = ["controller.kp_posture=0", "controller.kd_posture=0"]
    return SweepSpec.from_options("rotating-surface", GRID, ["duration=0.4", f"controller.type={plugin}", *paper])


@pytest.fixture(scope="module")
def builtin_rows(tmp_path_factory):
    """The same grid with the built-in controller A, in this process."""
    spec = SweepSpec.from_options("rotating-surface", GRID, ["duration=0.4"])
    table = run_sweep(spec, tmp_path_factory.mktemp("b") / "s", backend=SerialBackend(), progress=False).table
    return table.to_pylist()


def _same_outcomes(table, builtin_rows) -> None:
    rows = table.to_pylist()
    assert [r["status"] for r in rows] == [r["status"] for r in builtin_rows]
    for r, b in zip(rows, builtin_rows, strict=True):
        assert math.isclose(r["max_abs_x_g_error"], b["max_abs_x_g_error"], rel_tol=1e-7)


@pytest.mark.parametrize(
    "backend",
    [pytest.param("processes", marks=pytest.mark.slow), "threads"],  # processes: interpreter starts
)
def test_a_sweep_runs_the_plugin_on_local_backends(backend, tmp_path, monkeypatch, builtin_rows):
    monkeypatch.chdir(EXAMPLE)  # the plug-in named relative to here; the workers get its absolute path
    spec = _spec(relative=True)
    assert f"controller.type={SPEC}" in spec.overrides
    result = run_sweep(spec, tmp_path / "s", workers=2, backend_kind=backend, progress=False)
    assert result.backend == ("local pool (2 processes)" if backend == "processes" else "local threads (2)")
    _same_outcomes(result.table, builtin_rows)
    info = json.loads((tmp_path / "s" / "sweep.json").read_text())
    assert info["scenario"]["resolved"]["controller"]["type"] == SPEC


@pytest.mark.ray
@pytest.mark.skipif(
    "RAY_ADDRESS" not in os.environ and not os.environ.get("CI"),
    reason="needs a running Ray cluster: set RAY_ADDRESS (scripts/test.sh starts one)",
)
def test_a_sweep_runs_the_plugin_on_a_ray_cluster(tmp_path, monkeypatch, builtin_rows):
    assert "RAY_ADDRESS" in os.environ, "CI must run scripts/test.sh, which starts a local Ray head"
    monkeypatch.chdir(EXAMPLE)
    result = run_sweep(_spec(relative=True), tmp_path / "ray", ray=os.environ["RAY_ADDRESS"], progress=False)
    assert result.backend.startswith("Ray cluster at ")
    _same_outcomes(result.table, builtin_rows)


# --- compare ---------------------------------------------------------------------------------------
@pytest.mark.slow
def test_compare_runs_the_plugin_beside_the_builtin(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(EXAMPLE)
    out = tmp_path / "c"
    argv = ["compare", "rotating-surface", "--controllers", "inertial-coupling,my_controller.py:NullSpacePosture"]
    argv += ["--param", GRID[0], "--set", "duration=0.4", "--origin", "90", "--workers", "1", "--quiet"]
    assert main([*argv, "--out", str(out)]) == 0
    assert (out / "runs" / "my_controller.NullSpacePosture" / "results.parquet").is_file()
    info = json.loads((out / "compare.json").read_text())
    assert info["controllers"] == ["inertial-coupling", "my_controller.py:NullSpacePosture"]
    assert info["controller_types"]["my_controller.NullSpacePosture"] == SPEC
    table = pq.read_table(out / "results.parquet").to_pylist()
    mine = [r for r in table if r["controller"] == "my_controller.NullSpacePosture"]
    assert len(mine) == 3
    for row in mine:  # each row is the plug-in's own run of that point (its defaults: a fresh [controller] table)
        alone = run(["duration=0.4", f"controller.type={SPEC}", f"initial.phi_deg={row['initial.phi_deg']}"])
        assert row["status"] == ("recovered" if alone.summary["recovered"] else "not recovered")
        assert row["max_abs_x_g_error"] == alone.summary["max_abs_x_g_error"]
    assert [r["controller"] for r in info["basin"]] == ["inertial-coupling", "my_controller.NullSpacePosture"]
    # the robust basin beside the extent, in compare.json and basin.csv, counted from upright (--origin 90)
    assert info["origin"] == 90.0 and info["robust"].startswith("robust_largest_ / robust_smallest_")
    header = (out / "basin.csv").read_text().splitlines()[0].split(",")
    assert header[1:6] == [
        f"{w}_recovered initial.phi_deg"
        for w in ("largest", "smallest", "robust_largest", "robust_smallest", "robust_magnitude")
    ]
    from uneven.studies.compare import robust_extent

    for row in info["basin"]:
        runs = [r for r in table if r["controller"] == row["controller"]]
        low, high, magnitude = robust_extent(
            np.array([r["initial.phi_deg"] for r in runs]), np.array([r["status"] == "recovered" for r in runs]), 90.0
        )
        assert row["robust_largest_recovered initial.phi_deg"] == high
        assert row["robust_magnitude_recovered initial.phi_deg"] == magnitude


def test_compare_refuses_a_missing_plugin_before_any_run(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv = ["compare", "rotating-surface", "--controllers", "inertial-coupling,./none.py:X"]
    assert main([*argv, "--param", GRID[0], "--out", "c"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (
        f"uneven: error: --controllers: key 'A,B,...': value './none.py:X' is invalid: a controller in an existing "
        f"Python file (there is no file {tmp_path}/none.py)"
    )
    assert not (tmp_path / "c").exists()


def test_the_tutorial_shows_the_example_file_as_it_is():
    page = (ROOT / "docs" / "tutorials" / "own-controller.md").read_text()
    assert "```python\n" + PLUGIN.read_text() + "```" in page
    assert "```toml\n" + (EXAMPLE / "own-controller.toml").read_text() + "```" in page
