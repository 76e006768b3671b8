"""uneven validate on a spatial scenario: the ideal run against MuJoCo's real contact from the same start."""

from __future__ import annotations

import json

import numpy as np
import pytest

import uneven
from uneven.cli import main
from uneven.core.errors import InputError
from uneven.studies.spatial_validate import board_tilt, contact_scene, ideal_samples, validate_spatial

pytest.importorskip("example_robot_data", reason="the robots extra")


@pytest.mark.slow
def test_validate_writes_the_departure_of_real_contact(tmp_path, capsys):
    out = tmp_path / "v"
    code = main(["validate", "talos-seesaw", "--out", str(out), "--quiet", "--set", "duration=0.006"])
    data = json.loads((out / "validation.json").read_text())
    assert code == (1 if data["real_contact"]["diverged_at_s"] is not None else 0)
    assert set(data["departure"]) == {"board_tilt_rad", "com_m", "base_position_m", "base_orientation_rad"}
    assert all(np.isfinite(x) and x >= 0.0 for x in data["departure"].values())
    assert (out / "validation.png").stat().st_size > 0 and (out / "ideal" / "run.json").is_file()
    assert "real contact - ideal: max |board tilt|" in capsys.readouterr().out


def test_the_first_samples_agree_and_the_ideal_tilt_is_the_hinge_angle():
    result = uneven.run("talos-seesaw", ["duration=0.004"])
    ideal = ideal_samples(result)
    hinge = np.asarray(result.trajectory.q)[:, 0]
    assert np.allclose(ideal.board_tilt, hinge, atol=1e-12)  # a pitch hinge: the tilt is its angle
    v = validate_spatial(result)
    # the same start: the real-contact scene's first sample is the ideal one
    assert v.real.com[0] == pytest.approx(ideal.com[0], abs=1e-9)
    assert v.real.board_tilt[0] == pytest.approx(board_tilt(result.setup.scene, result.setup.q0), abs=1e-9)


def test_a_support_without_a_real_contact_scene_is_one_line():
    result = uneven.run("talos-toes", ["duration=0.002"])
    with pytest.raises(InputError, match="a board on a hinge or a ball") as err:
        contact_scene(result)
    assert "\n" not in str(err.value)
