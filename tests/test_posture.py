"""Posture solver: complete the initial posture from a partial description."""

from __future__ import annotations

import numpy as np
import pytest

from uneven.core.errors import PostureError
from uneven.model.planar import NB, PHI, PlanarModel
from uneven.model.planar_posture import POSTURE_TOL, solve_posture
from uneven.model.robot import load_robot


@pytest.fixture
def model():
    return PlanarModel(load_robot("tamegaya-table2").with_foot_massless(True))


def guess():
    q = np.zeros(5)
    q[PHI] = np.radians(110.0)
    q[NB:] = np.radians([-20.0, 10.0, -20.0])
    return q


def test_solvable_request_meets_every_constraint(model):
    request = {"free": ["ankle", "hip"], "com_x": 0.0, "link_angles_deg": {"body": 90.0}}
    q = solve_posture(model, guess(), request)
    assert abs(model.com(q, np.zeros(5))[0][0]) <= POSTURE_TOL
    assert abs(model.link_angles(q)[-1] - np.radians(90.0)) <= POSTURE_TOL
    # the fixed entries are kept
    assert q[PHI] == guess()[PHI] and q[NB + 1] == guess()[NB + 1]


def test_unsolvable_request_names_the_constraint(model):
    request = {"free": ["ankle", "hip"], "com_x": 1.0, "link_angles_deg": {"body": 90.0}}
    with pytest.raises(PostureError) as info:
        solve_posture(model, guess(), request, where="scenario.toml: initial.solve")
    message = str(info.value)
    assert message.startswith("scenario.toml: initial.solve: cannot meet com_x = 1 m with free joints ankle, hip")
    assert "closest posture misses it by" in message


def test_underdetermined_request_is_refused(model):
    with pytest.raises(PostureError, match="2 free joints but only 1 constraints"):
        solve_posture(model, guess(), {"free": ["ankle", "hip"], "com_x": 0.0})
