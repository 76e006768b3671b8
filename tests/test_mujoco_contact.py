"""Real contact on MuJoCo: scenes, contact parameters, the validate and export-mjcf commands.

Short runs (0.2-0.3 s) keep this fast; the full 3-s comparisons are `uneven validate`.
"""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

from uneven.cli import main
from uneven.core.errors import InputError
from uneven.scenarios.build import build
from uneven.scenarios.load import load_scenario
from uneven.simulation.plants.base import PlantState
from uneven.studies.run import make_plant
from uneven.studies.validate import SLIP_LIMIT, report, validate

REAL = ["plant=mujoco", "contact.model=real"]


@pytest.mark.parametrize("name", ["rotating-surface", "jointed-toe"])
def test_real_contact_starts_at_rest_on_its_support(name: str) -> None:
    sc = load_scenario(name, REAL)
    setup = build(sc)
    plant = make_plant(sc, setup)
    assert plant.name == "mujoco-contact"
    plant.reset(PlantState(setup.q0, setup.v0, setup.mode0), np.zeros(setup.model.nv - 2))
    d = plant.data
    assert d.ncon > 0 and plant.log.support_contact[-1]
    assert abs(d.qacc[plant.mj.joint("z_f").dofadr[0]]) < 1e-6  # no drop onto the support [m/s^2]
    q, v = plant.state()
    np.testing.assert_allclose(q, setup.q0, atol=0, rtol=0)
    assert -1e-3 < d.qpos[plant.z_adr] < 0.0  # pressed in by the static penetration [m]


def test_rocking_board_holds_the_sole_for_a_short_run() -> None:
    versions = validate("rotating-surface", ["duration=0.2"])
    real, ideal = versions["real_contact"].metrics, versions["ideal"].metrics
    assert real["completed"] and not real["fell"] and not real["lifted"]
    assert real["slip"] < SLIP_LIMIT
    a, b = versions["ideal"].trajectory, versions["real_contact"].trajectory
    assert np.abs(a.com_x - b.com_x).max() < 1e-4  # [m]: the board acts as the ideal pivot
    assert ideal["slip"] == 0.0 and ideal["lift_time"] == 0.0


def test_slip_is_measured_and_reported() -> None:
    """A nearly frictionless step: the toe must slide, and the report must say so."""
    versions = validate("jointed-toe", ["duration=0.3", "contact.friction=0.02"])
    real = versions["real_contact"].metrics
    assert real["slipped"] and real["slip"] > SLIP_LIMIT
    assert any("THE SOLE SLIPPED" in line for line in report(versions)["verdict"])


@pytest.mark.parametrize(
    ("overrides", "key", "message"),
    [
        (
            ["contact.model=real"],
            "contact.model",
            "value 'real' is invalid: 'ideal' with plant 'pinocchio' (real contact needs plant = 'mujoco')",
        ),
        (
            ["plant=mujoco", "contact.model=real", "contact.timestep=0.0003"],
            "contact.timestep",
            "value 0.0003 is invalid: a whole fraction of control_period (0.002 s)",
        ),
        (
            ["plant=mujoco", "contact.model=real", "contact.solref_timeconst=0.0001"],
            "contact.solref_timeconst",
            "value 0.0001 is invalid: >= 2 x contact.timestep (0.0004 s), or MuJoCo's contact is unstable",
        ),
        (["contact.friction=-1"], "contact.friction", "value -1 is invalid: a finite number > 0"),
    ],
)
def test_contact_keys_are_validated(overrides: list[str], key: str, message: str) -> None:
    with pytest.raises(InputError) as info:
        load_scenario("rotating-surface", overrides)
    assert info.value.key == key
    assert str(info.value) == f"--set {overrides[-1]}: key '{key}': {message}"


@pytest.mark.slow
def test_validate_command_writes_json_and_figure(tmp_path, capsys) -> None:
    out = tmp_path / "val"
    assert main(["validate", "jointed-toe", "--out", str(out), "--set", "duration=0.3"]) == 0
    data = json.loads((out / "validation.json").read_text())
    assert (out / "validation.png").stat().st_size > 10_000
    for version in ("ideal", "real_contact"):
        m = data["versions"][version]
        for key in (
            "final_x_g_error",
            "final_foot_angle_error",
            "settling_time",
            "peak_abs_torque",
            "slipped",
            "slip",
            "lifted",
            "lift_time",
            "landing_time",
            "fell",
        ):
            assert key in m, (version, key)
    assert data["versions"]["real_contact"]["plant"] == "mujoco-contact"
    printed = capsys.readouterr().out
    assert "real contact (step edge)" in printed and "wrote" in printed


def test_validate_leaves_dir_untouched_on_bad_input(tmp_path) -> None:
    out = tmp_path / "val"
    out.mkdir()
    (out / "validation.json").write_text("{}")
    assert main(["validate", "rotating-surface", "--out", str(out), "--set", "contact.friction=0"]) == 2
    assert (out / "validation.json").read_text() == "{}"


@pytest.mark.parametrize("real", [False, True])
@pytest.mark.parametrize("name", ["rotating-surface", "jointed-toe"])
def test_export_mjcf_loads_in_mujoco(tmp_path, name: str, real: bool) -> None:
    path = tmp_path / f"{name}.xml"
    assert main(["export-mjcf", name, str(path)] + (["--real-contact"] if real else [])) == 0
    m = mujoco.MjModel.from_xml_string(path.read_text())
    robot = load_scenario(name).robot
    assert m.nu == robot.n_joints and m.nv == robot.n_joints + (2 if not real else 3 + (name == "rotating-surface"))


@pytest.mark.slow
def test_step_edge_heel_stays_down_only_with_the_landed_com_target() -> None:
    """The negative result, and its measured fix.

    With the paper's target (CoM over the toe) the real heel carries no load and
    is off the ground for most of the time after landing; moving the CoM target
    1 cm behind the toe once the foot is locked keeps it down most of the time.
    """
    from uneven.studies.validate import validate

    paper = validate("jointed-toe")["real_contact"].metrics
    landed = validate("jointed-toe", ["controller.x_gd_landed=-0.01"])["real_contact"].metrics
    assert not paper["fell"] and not landed["fell"]
    assert paper["heel_stayed_down"] is False and paper["heel_lift_after_landing"] > 2.0
    assert landed["heel_lift_after_landing"] < 0.3
    assert abs(landed["final_foot_angle_error"]) < abs(paper["final_foot_angle_error"]) / 5
