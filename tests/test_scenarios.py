"""The two paper scenarios reproduced end to end through the CLI, and their numerical convergence."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

import uneven
from uneven.cli import main

# slow; and one pytest-xdist worker builds the module's runs once for all its tests (--dist loadgroup)
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("scenarios")]

LEADING = [
    "t",
    "x_g",
    "dx_g",
    "phi",
    "dphi",
    "theta1",
    "theta2",
    "theta3",
    "dtheta1",
    "dtheta2",
    "dtheta3",
    "tau1",
    "tau2",
    "tau3",
]


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    numeric = {name: np.array([float(r[i]) for r in body]) for i, name in enumerate(header) if name != "mode"}
    numeric["mode"] = [r[header.index("mode")] for r in body]
    return header, numeric


@pytest.fixture(scope="module")
def rotating(tmp_path_factory):
    out = tmp_path_factory.mktemp("rs") / "out"
    assert main(["run", "rotating-surface", "--out", str(out), "--quiet"]) == 0
    return out


@pytest.fixture(scope="module")
def toe(tmp_path_factory):
    out = tmp_path_factory.mktemp("jt") / "out"
    assert main(["run", "jointed-toe", "--out", str(out), "--quiet"]) == 0
    return out


def last_window(data, seconds=0.5):
    return data["t"] >= data["t"][-1] - seconds - 1e-12


@pytest.mark.slow
def test_rotating_surface_reproduces_the_paper(rotating):
    header, d = read_csv(rotating / "timeseries.csv")
    assert header[: len(LEADING)] == LEADING
    assert d["t"][0] == 0.0 and d["t"][-1] == pytest.approx(3.0, abs=1e-12)
    assert len(d["t"]) == 1501
    assert abs(d["x_g"][-1]) < 1e-5
    assert abs(math.degrees(d["phi"][-1]) - 90.0) < 0.01
    for i in (1, 2, 3):
        assert abs(d[f"dtheta{i}"][-1]) < 1e-2
        window = d[f"tau{i}"][last_window(d)]
        assert window.max() - window.min() < 1e-2
    # it started tilted and moved: the check is not vacuous
    assert math.degrees(d["phi"][0]) == pytest.approx(90.5, abs=1e-12)
    assert max(abs(d[f"dtheta{i}"]).max() for i in (1, 2, 3)) > 0.5
    for name in ("run.json", "figure.png", "snapshots.png"):
        assert (rotating / name).stat().st_size > 0


def test_run_json_records_scenario_units_versions_summary(rotating):
    info = json.loads((rotating / "run.json").read_text())
    assert info["scenario"]["controller"]["kpx"] == 1500.0
    assert info["columns"]["tau1"]["unit"] == "N m"
    assert info["columns"]["phi"]["unit"] == "rad"
    assert info["versions"]["pin"] != "not installed"
    assert info["wall_time_s"] > 0
    s = info["summary"]
    assert s["recovered"] is True
    assert set(s["joints"]) == {"ankle", "hip", "shoulder"}
    assert s["settling_time"]["x_g"] is not None and s["settling_time"]["phi"] is not None
    assert info["events"] == []


@pytest.mark.slow
def test_jointed_toe_reproduces_the_paper(toe):
    header, d = read_csv(toe / "timeseries.csv")
    info = json.loads((toe / "run.json").read_text())
    assert header[: len(LEADING)] == LEADING
    events = info["events"]
    assert len(events) == 1 and events[0]["type"] == "heel_strike"
    t_land = events[0]["time"]
    # phi changes by 10 deg and then stays
    after = d["t"] > t_land
    assert np.abs(d["phi"][after] - (d["phi"][0] + math.radians(10.0))).max() <= 1e-9
    before = d["t"] < t_land
    assert np.all(np.diff(d["phi"][before]) > 0)  # the heel drops monotonically
    # the mode column follows the event
    assert set(np.array(d["mode"])[before]) == {"toe"} and set(np.array(d["mode"])[after]) == {"flat"}
    # x_g is disturbed by the landing and comes back
    assert abs(d["x_g"][0]) < 1e-9
    assert np.abs(d["x_g"][after]).max() > 1e-3
    assert abs(d["x_g"][-1]) < 1e-4
    # knee straight, joints at rest, torques constant
    assert abs(math.degrees(d["theta2"][-1])) < 0.2
    assert math.degrees(d["theta2"][0]) == pytest.approx(10.0, abs=1e-9)
    for i in (1, 2, 3):
        assert abs(d[f"dtheta{i}"][-1]) < 1e-2
        window = d[f"tau{i}"][last_window(d)]
        assert window.max() - window.min() < 1e-2
    # joint velocities jump at the landing
    k = int(np.searchsorted(d["t"], t_land))
    jump = max(abs(d[f"dtheta{i}"][k] - d[f"dtheta{i}"][k - 1]) for i in (1, 2, 3))
    smooth = max(abs(d[f"dtheta{i}"][k - 1] - d[f"dtheta{i}"][k - 2]) for i in (1, 2, 3))
    assert jump > 10 * smooth
    # the event record holds both states and the impulse
    assert events[0]["state_before"]["v"][1] > 0 and events[0]["state_after"]["v"][1] == 0.0
    assert events[0]["impulse"]["heel_z"] > 0 and events[0]["impulse_unit"] == "N s"
    steady = info["summary"]["joints"]
    assert 1.0 < max(abs(j["steady_torque"]) for j in steady.values()) < 3.0  # the paper: "about 2 N m"


def logged_state(result):
    tr = result.trajectory
    return np.column_stack([tr.q, tr.v, tr.com_x, tr.com_xdot])


def test_halving_the_substep_changes_no_logged_state_by_more_than_1e_8():
    default = uneven.run("rotating-surface")
    finer = uneven.run("rotating-surface", overrides=[f"substeps={2 * default.scenario.resolved['substeps']}"])
    assert np.abs(logged_state(default) - logged_state(finer)).max() <= 1e-8


def test_landing_time_converges_with_the_substep():
    default = uneven.run("jointed-toe")
    finer = uneven.run("jointed-toe", overrides=[f"substeps={2 * default.scenario.resolved['substeps']}"])
    assert len(default.trajectory.events) == len(finer.trajectory.events) == 1
    assert abs(default.trajectory.events[0].time - finer.trajectory.events[0].time) < 1e-7


@pytest.mark.slow
def test_same_inputs_give_identical_outputs(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    args = ["run", "jointed-toe", "--set", "duration=0.9", "--quiet"]
    assert main([*args, "--out", str(a)]) == 0
    assert main([*args, "--out", str(b)]) == 0
    assert (a / "timeseries.csv").read_bytes() == (b / "timeseries.csv").read_bytes()
    info_a, info_b = (json.loads((d / "run.json").read_text()) for d in (a, b))
    assert [k for k in info_a if info_a[k] != info_b[k]] == ["wall_time_s", "simulate_wall_s"]
