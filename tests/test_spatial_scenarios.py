"""Spatial scenarios: keys in the registry, one-line errors on bad input, outputs of ``uneven run``."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

import uneven
from uneven.cli.main import main
from uneven.core.errors import InputError
from uneven.scenarios.files import builtin_scenarios
from uneven.scenarios.load import load_scenario

SPATIAL = ["g1-seesaw", "icub-seesaw", "talos-deck", "talos-seesaw", "talos-seesaw-roll", "talos-toes"]


def test_the_spatial_built_ins_are_listed_and_load():
    assert set(SPATIAL) <= set(builtin_scenarios())
    for name in SPATIAL:
        assert load_scenario(name).resolved["model"] == "spatial"


def test_a_planar_scenario_still_loads_unchanged_and_says_it_is_planar():
    sc = load_scenario("rotating-surface")
    assert sc.resolved["model"] == "planar"


def test_uneven_keys_lists_the_spatial_sections_with_units(capsys):
    assert main(["keys"]) == 0
    out = capsys.readouterr().out
    for line in (
        "[robot (model = 'spatial')]",
        "[support (model = 'spatial', type = 'board')]",
        "[support (model = 'spatial', type = 'toes')]",
        "[support (model = 'spatial', type = 'deck')]",
        "[failure (model = 'spatial')]",
    ):
        assert line in out
    assert "axis_deg" in out and "[deg]" in out and "stiffness" in out and "[N m/rad]" in out


def _message(name: str, *overrides: str) -> str:
    with pytest.raises(InputError) as info:
        uneven.run(name, list(overrides))
    text = str(info.value)
    assert "\n" not in text
    return text


def test_a_urdf_without_the_named_sole_frame_is_one_line():
    text = _message("talos-seesaw", "robot.feet.left=left_foot")
    assert "key 'robot.feet.left': value 'left_foot' is invalid: a frame of example-robot-data:talos" in text
    assert "left_sole_link" in text


def test_a_lock_on_a_joint_that_does_not_exist_is_one_line():
    text = _message("talos-seesaw", "robot.lock=['knee_joint']")
    assert "key 'robot.lock': value 'knee_joint' is invalid: a joint of the URDF: leg_left_1_joint" in text


def test_a_support_key_that_does_not_apply_is_one_line():
    text = _message("talos-seesaw", "support.radius=0.3")
    assert text.endswith(
        "key 'support.radius': value 0.3 is invalid: no such key for kind = 'hinge': radius applies to kind = "
        "'rolling' only"
    )
    text = _message("talos-seesaw", "support.phi_flat_deg=120")
    assert "key 'support.phi_flat_deg'" in text and "no such key here; known keys are: axis_deg" in text


def test_supports_of_the_other_model_are_refused_in_one_line():
    text = _message("talos-seesaw", "support.type=rotating-surface")
    assert "key 'support.type': value 'rotating-surface' is invalid: a spatial support (board, toes, deck)" in text
    text = _message("rotating-surface", "support.type=board")
    assert "key 'support.type': value 'board' is invalid: a planar support" in text and "model = 'spatial'" in text


def test_a_sole_that_cannot_be_flat_after_the_posture_solve_is_one_line():
    """Both legs locked in half-sitting, where Talos's soles are rolled by 1.7 mrad: no base pose makes them flat."""
    legs = [f"leg_{s}_{i}_joint" for s in ("left", "right") for i in range(1, 7)]
    text = _message("talos-seesaw", f"robot.lock={legs!r}".replace("'", '"'))
    assert "key 'initial'" in text and "sole not flat on the support after" not in text
    assert "sole off by" in text and "not flat on the support" in text


def test_uneven_run_on_a_spatial_scenario_writes_named_columns_with_units(tmp_path: Path):
    out = tmp_path / "run"
    assert main(["run", "talos-seesaw", "--out", str(out), "--set", "duration=0.01", "--quiet"]) == 0
    with open(out / "timeseries.csv", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    header = rows[0]
    for name in (
        "t",
        "board_tilt",
        "dboard_tilt",
        "base_x",
        "base_qw",
        "leg_left_4_joint",
        "tau_leg_left_4_joint",
        "com_x",
        "com_top_z",
        "left_fz",
        "right_my",
        "left_cop_x",
        "drift_pos_left",
        "step_drift_vel_right",
        "mode",
    ):
        assert name in header
    assert len(rows) == 1 + 6
    record = json.loads((out / "run.json").read_text())
    assert record["columns"]["left_fz"]["unit"] == "N" and record["columns"]["board_tilt"]["unit"] == "rad"
    assert record["summary"]["status"] in ("recovered", "not recovered")
    assert (out / "figure.png").stat().st_size > 10_000
    fz = np.array([float(r[header.index("left_fz")]) + float(r[header.index("right_fz")]) for r in rows[1:]])
    weight = 90.272192 * 9.81
    assert np.all(fz > 0.8 * weight) and abs(fz[-1] - weight) < 0.02 * weight  # the board carries the robot
    # the balance indicators, each a column with its unit, and their extremes in the summary
    units = {
        "cop_top_x": "m",
        "zmp_top_y": "m",
        "capture_point_top_x": "m",
        "capture_margin": "m",
        "left_friction_margin": "N",
        "right_cop_margin": "m",
        "left_wrench_cone_margin": "N",
        "ang_mom_y": "kg m^2/s",
        "ang_mom_norm_y": "1/s",
        "base_orient_err_x": "rad",
    }
    for name, unit in units.items():
        assert name in header and record["columns"][name]["unit"] == unit, name
    col = {name: np.array([float(r[header.index(name)]) for r in rows[1:]]) for name in header[:-1]}
    # no push: the ZMP (Pinocchio's centroidal momentum rate) is the CoP (the contact forces), Newton-Euler
    for a in "xy":
        assert np.abs(col[f"zmp_top_{a}"] - col[f"cop_top_{a}"]).max() < 1e-9
    assert np.all(np.isfinite(col["left_wrench_cone_margin"])) and np.all(col["capture_margin"] > 0)
    summary = record["summary"]["indicators"]
    assert summary["max_zmp_cop_distance"]["value"] < 1e-9
    assert summary["min_capture_margin"]["value"] == pytest.approx(col["capture_margin"].min(), abs=1e-12)
    assert summary["units"]["min_friction_margin"] == "N" and summary["leg_length"] == pytest.approx(0.748, abs=1e-3)


@pytest.mark.slow
def test_the_constraint_drift_of_a_3_s_talos_seesaw_run_stays_below_1e_9():
    """At the default settings, over 3 s: every contact's position and velocity drift, logged and before each
    projection, at most 1e-9 m (or rad, per s)."""
    result = uneven.run("talos-seesaw")
    drift = result.summary["max_drift"]
    print(json.dumps(drift, indent=1))
    assert set(drift) == {"left", "right"}
    for d in drift.values():
        assert max(d.values()) <= 1e-9


def test_romeo_loads_with_given_soles_and_says_what_is_missing_without():
    from uneven.model.spatial.robot import load_spatial_robot

    with pytest.raises(InputError) as info:
        load_spatial_robot("example-robot-data:romeo", ("l_sole", "r_sole"), where="scenario.toml")
    assert str(info.value) == (
        "scenario.toml: key 'robot.soles.l_sole': value '<missing>' is invalid: a rectangle [x_min, x_max, y_min, "
        "y_max] [m] in frame l_sole: the URDF has no collision boxes or spheres on this foot"
    )
    rect = (-0.08, 0.12, -0.04, 0.04)
    robot = load_spatial_robot("example-robot-data:romeo", ("l_sole", "r_sole"), soles={"l_sole": rect, "r_sole": rect})
    assert robot.feet[0].rectangle == rect and robot.reference.shape == (robot.model.nq,)


def test_g1_soles_come_from_its_collision_spheres():
    from uneven.model.spatial.robot import load_spatial_robot

    robot = load_spatial_robot("example-robot-data:g1", ("left_ankle_roll_link", "right_ankle_roll_link"))
    sole = robot.feet[0]
    assert sole.origin == "collision spheres"
    assert sole.offset == pytest.approx((0.0, 0.0, -0.035))
    assert sole.rectangle == pytest.approx((-0.05, 0.12, -0.03, 0.03))


def test_a_push_from_the_scenario_lifts_a_foot_and_the_run_says_so():
    """``[[disturbance]] type = "push"`` on the left sole of Talos standing flat: fell, normal_force, at its start."""
    result = uneven.run(
        "talos-toes",
        [
            "support.heel_deg=[0.0, 0.0]",
            "initial.com=[0.0, 0.0]",
            "disturbance[0].type=push",
            "disturbance[0].frame=left_sole",
            "disturbance[0].force=[0.0, 0.0, 700.0]",
            "disturbance[0].start=0.004",
            "disturbance[0].duration=0.1",
            "duration=0.02",
        ],
        raise_on_failure=False,
    )
    f = result.summary["failure"]
    assert (f["reason"], f["criterion"], f["where"]) == ("fell", "normal_force", "left foot")
    assert f["time"] == pytest.approx(0.004) and f["value"] < 0.0
    assert result.summary["status"] == "failed"
    text = _message(
        "talos-toes",
        "disturbance[0].type=push",
        "disturbance[0].frame=nose",
        "disturbance[0].force=[0,0,1]",
        "disturbance[0].duration=0.1",
    )
    assert "key 'disturbance[0].frame': value 'nose' is invalid: a frame of example-robot-data:talos" in text
