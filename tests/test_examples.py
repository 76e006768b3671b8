"""Every file in examples/ runs and does what its comment says (short runs).

Each run is seconds of CPU (imports, a scenario, figures): marked slow, so the fast subset
(``pytest -m "not slow"``) keeps only the check that every example has a test here.

The mpc scenarios (``examples/*-mpc.toml``) are run by tests/test_mpc.py; the tutorials
(tests/test_docs.py) run the own-robot and disturbance scenarios through the command line too.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pyarrow.parquet as pq
import pytest

import uneven

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
#: every example and the test that runs it (a new example needs a test here)
RUN_BY = {
    "own-robot/leg.urdf": "test_own_robot_from_its_urdf",
    "own-robot/own-robot.toml": "test_own_robot_from_its_urdf",
    "disturbances.toml": "test_three_disturbances",
    "python_api.py": "test_python_api_script",
    "sweep_on_ray.py": "test_sweep_script_without_a_cluster / test_sweep_script_on_ray",
    "compare.sh": "test_compare_script",
    "bound.sh": "test_bound_script",
    "rotating-surface-mpc.toml": "tests/test_mpc.py",
    "jointed-toe-mpc.toml": "tests/test_mpc.py",
    "own-controller/my_controller.py": "tests/test_own_controller.py",
    "own-controller/own-controller.toml": "tests/test_own_controller.py",
}


def environment(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env["OMP_NUM_THREADS"] = "1"
    env.update(extra)
    return env


def run(args: list[str], cwd: Path, **env: str) -> str:
    done = subprocess.run(args, cwd=cwd, env=environment(**env), capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, f"{args} exited with {done.returncode}:\n{done.stdout}\n{done.stderr}"
    return done.stdout


def test_every_example_is_run_by_a_test():
    files = {str(p.relative_to(EXAMPLES)) for p in EXAMPLES.rglob("*") if p.is_file() and "__pycache__" not in p.parts}
    assert files == set(RUN_BY)
    text = Path(__file__).read_text()
    for runner in RUN_BY.values():
        for name in runner.split(" / "):
            if name.startswith("tests/"):
                assert "examples" in (ROOT / name).read_text(), name
            else:
                assert f"def {name}(" in text, name


@pytest.mark.slow
def test_own_robot_from_its_urdf():
    result = uneven.run(str(EXAMPLES / "own-robot" / "own-robot.toml"))
    robot = result.scenario.robot
    assert robot.name == "leg3" and [j.name for j in robot.joints] == ["ankle", "knee", "hip"]
    assert robot.total_mass == pytest.approx(30.0, rel=1e-12)
    assert result.summary["recovered"] is True
    assert abs(result.trajectory.com_x[-1]) < 1e-5  # the CoM back over the sole point [m]


@pytest.mark.slow
def test_three_disturbances():
    result = uneven.run(str(EXAMPLES / "disturbances.toml"))
    types = [d["type"] for d in result.scenario.resolved["disturbance"]]
    assert types == ["sensor-noise", "delay", "push"]
    assert result.summary["status"] == "not recovered"  # it stays up; the noise keeps the torques changing
    assert result.error is None
    assert result.trajectory.t[-1] == pytest.approx(3.0)


@pytest.mark.slow
def test_python_api_script(tmp_path):
    printed = run([sys.executable, str(EXAMPLES / "python_api.py"), "--out", "figs", "--duration", "1.0"], tmp_path)
    assert "robot tamegaya-table1: 3 joints, 7.075 kg" in printed
    assert "501 samples from t = 0 s to 1 s" in printed
    assert "foot angle: 90.600 deg ->" in printed
    assert (tmp_path / "figs" / "figure.png").stat().st_size > 10_000
    assert (tmp_path / "figs" / "snapshots.png").stat().st_size > 10_000


@pytest.mark.slow
def test_sweep_script_without_a_cluster(tmp_path):
    printed = run([sys.executable, str(EXAMPLES / "sweep_on_ray.py"), "--out", "s", "--points", "3"], tmp_path)
    assert "ran on: this machine (local" in printed
    assert "3 runs: 1 recovered, 1 not recovered, 1 failed" in printed  # 90.2 deg recovered; 90.8 not; 91.4 fell
    assert "largest recovered initial tilt: 90.2 deg" in printed
    table = pq.read_table(tmp_path / "s" / "results.parquet").to_pylist()
    assert [row["initial.phi_deg"] for row in table] == pytest.approx([90.2, 90.8, 91.4])
    assert [row["status"] for row in table] == ["recovered", "not recovered", "failed"]


@pytest.mark.ray
@pytest.mark.skipif(
    "RAY_ADDRESS" not in os.environ and not os.environ.get("CI"),
    reason="needs a running Ray cluster: set RAY_ADDRESS (scripts/test.sh starts one)",
)
def test_sweep_script_on_ray(tmp_path):
    assert "RAY_ADDRESS" in os.environ, "CI must run scripts/test.sh, which starts a local Ray head"
    script = [sys.executable, str(EXAMPLES / "sweep_on_ray.py"), "--points", "3"]
    on_ray = run([*script, "--out", "ray"], tmp_path, RAY_ADDRESS=os.environ["RAY_ADDRESS"])
    assert "ran on: Ray (Ray cluster at" in on_ray
    local = run([*script, "--out", "local"], tmp_path)
    assert on_ray.splitlines()[1:] == local.splitlines()[1:]
    drop = {"wall_time_s", "simulate_wall_s"}
    rows = [
        [
            {k: v for k, v in r.items() if k not in drop}
            for r in pq.read_table(tmp_path / d / "results.parquet").to_pylist()
        ]
        for d in ("ray", "local")
    ]
    assert rows[0] == rows[1]


@pytest.mark.slow
def test_compare_script(tmp_path):
    printed = run(["bash", str(EXAMPLES / "compare.sh"), "c"], tmp_path)
    # largest, smallest, then the robust basin from upright (--origin 90): both recover 0.5 deg only
    assert "inertial-coupling  90.5  90.5  90.5  90.5  0.5  0.3333  3" in printed
    assert "inertial-coupling-qp  90.5  90.5  90.5  90.5  0.5  0.3333  3" in printed
    for name in ("results.parquet", "basin.csv", "compare.json", "compare.png"):
        assert (tmp_path / "c" / name).is_file(), name


@pytest.mark.slow
def test_bound_script(tmp_path):
    pytest.importorskip("crocoddyl")
    printed = run(["bash", str(EXAMPLES / "bound.sh"), "b"], tmp_path)
    # certified by its own converged solution, verified by a strict recovery in the simulator
    assert "1 recoverable (certified), 0 not recoverable (outer estimate), 0 unknown" in printed
    row = pq.read_table(tmp_path / "b" / "bound" / "results.parquet").to_pylist()[0]
    assert row["bound"] == "recoverable" and row["recoverable"] is True
    assert row["seed"] == "hold" and row["solver_status"] == "converged" and row["verification"] == "recovered"
    assert "inertial-coupling              1          100%" in printed
    assert (tmp_path / "b" / "against" / "bound.png").is_file()
