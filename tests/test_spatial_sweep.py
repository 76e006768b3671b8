"""A sweep over board tilt x axis direction on talos-seesaw: spatial columns, same table on every backend."""

from __future__ import annotations

import os

import pytest

from test_sweep_run import assert_same_table
from uneven.studies.sweep import SweepSpec, run_sweep
from uneven.studies.sweep.backends import SerialBackend

GRID = ["support.tilt_deg=0.5:1.5:2", "support.axis_deg=0:90:2"]
SHORT = ["duration=0.01"]

pytestmark = pytest.mark.xdist_group("spatial_sweep")


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "sweep"
    return run_sweep(SweepSpec.from_options("talos-seesaw", GRID, SHORT), out, backend=SerialBackend(), progress=False)


@pytest.mark.slow
def test_a_spatial_sweep_has_the_spatial_columns(reference):
    table = reference.table
    assert table.num_rows == 4
    names = table.column_names
    for column in (
        "support.tilt_deg",
        "support.axis_deg",
        "status",
        "max_abs_tilt",
        "max_drift_position",
        "final_com_top_x",
        "failure_criterion",
    ):
        assert column in names
    assert "max_abs_x_g_error" not in names
    tilt = table.column("max_abs_tilt").to_pylist()
    assert tilt[0] == pytest.approx(0.5 * 3.141592653589793 / 180, rel=1e-9)  # the initial tilt, the largest
    assert max(table.column("max_drift_position").to_pylist()) < 1e-9
    # the balance indicators' extremes, as each run's summary has them
    margin = table.column("min_capture_margin").to_pylist()
    assert all(0.0 < m < 0.2 for m in margin)
    assert all(m > 0.0 for m in table.column("min_wrench_cone_margin").to_pylist())
    assert all(e > 0.0 for e in table.column("max_base_orientation_error").to_pylist())


@pytest.mark.slow
def test_a_spatial_sweep_gives_the_same_table_on_two_workers(reference, tmp_path):
    spec = SweepSpec.from_options("talos-seesaw", GRID, SHORT)
    two = run_sweep(spec, tmp_path / "two", workers=2, backend_kind="processes", progress=False)
    assert_same_table(two.table, reference.table)


@pytest.mark.ray
@pytest.mark.skipif(
    "RAY_ADDRESS" not in os.environ and not os.environ.get("CI"),
    reason="needs a running Ray cluster: set RAY_ADDRESS (scripts/test.sh starts one)",
)
def test_a_spatial_sweep_gives_the_same_table_on_ray(reference, tmp_path):
    assert "RAY_ADDRESS" in os.environ, "CI must run scripts/test.sh, which starts a local Ray head"
    spec = SweepSpec.from_options("talos-seesaw", GRID, SHORT)
    result = run_sweep(spec, tmp_path / "ray", ray=os.environ["RAY_ADDRESS"], progress=False)
    assert_same_table(result.table, reference.table)
