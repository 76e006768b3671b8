"""The model protocol: what a controller, plant and engine may ask of a model, and the planar-only refusals."""

from __future__ import annotations

import numpy as np
import pytest

from uneven.core.errors import InputError
from uneven.model.planar import NB, PlanarModel
from uneven.model.planar_posture import solve_posture
from uneven.model.protocol import BalanceModel, require_kind
from uneven.model.robot import load_robot


@pytest.fixture
def planar() -> PlanarModel:
    return PlanarModel(load_robot("tamegaya-table1"))


class FakeSpatial:
    kind = "spatial"


def test_the_planar_model_implements_the_protocol(planar):
    assert isinstance(planar, BalanceModel)
    assert planar.kind == "planar"
    assert set(planar.passive) | set(planar.actuated) == set(range(planar.nv))
    assert not set(planar.passive) & set(planar.actuated)
    terms = planar.terms(np.zeros(planar.nv), np.zeros(planar.nv))
    assert terms.H.shape == (planar.nv, planar.nv)


def test_com_jacobian_is_the_derivative_of_the_com(planar, rng):
    q = rng.uniform(-1.0, 1.0, planar.nv)
    J = planar.com_jacobian(q)
    eps = 1e-6
    fd = np.column_stack(
        [
            (planar.com(q + eps * e, np.zeros(planar.nv))[0] - planar.com(q - eps * e, np.zeros(planar.nv))[0])
            / (2 * eps)
            for e in np.eye(planar.nv)
        ]
    )
    assert np.max(np.abs(J - fd)) < 1e-8
    v = rng.uniform(-1.0, 1.0, planar.nv)
    assert np.allclose(planar.com(q, v)[1], J @ v, atol=1e-12)


def test_planar_code_refuses_another_kind_in_one_line(planar):
    require_kind(planar, "planar", "x")  # accepted
    with pytest.raises(InputError, match="a planar model \\(the planar posture solve is planar by nature\\)") as err:
        solve_posture(FakeSpatial(), np.zeros(NB + 1), {"free": []})
    assert "\n" not in str(err.value)


def test_a_controller_refuses_a_model_of_a_kind_it_does_not_serve(planar):
    from uneven.controllers.base import ControllerContext
    from uneven.scenarios.build import make_controller
    from uneven.scenarios.load import load_scenario

    sc = load_scenario("rotating-surface")
    ctx = ControllerContext(sc.robot, FakeSpatial(), np.zeros(planar.nv), sc.resolved["support"], 0.002)
    with pytest.raises(InputError, match="a controller for spatial models"):
        make_controller(sc.resolved["controller"], ctx)


def test_the_compiled_engine_says_it_runs_planar_models_only(planar):
    from dataclasses import replace

    from uneven.scenarios.build import build
    from uneven.scenarios.load import load_scenario
    from uneven.simulation.engine import setup_unsupported

    setup = build(load_scenario("rotating-surface"))
    assert setup_unsupported(setup) is None
    assert "planar models" in setup_unsupported(replace(setup, model=FakeSpatial()))
