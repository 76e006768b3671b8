"""The robust basin of ``uneven compare``: every grid value up to it recovered, on constructed tables with pockets."""

from __future__ import annotations

import pyarrow as pa
import pytest

from uneven.core.errors import InputError
from uneven.studies.compare import basin, check_replicas, robust_extent

PUSH = "disturbance[0].impulse_x"
TILT = "initial.phi_deg"


def table(columns: dict[str, list[float]], status: str) -> pa.Table:
    """A sweep table: the swept columns and one status per run (r: recovered, n: not recovered, f: failed)."""
    words = {"r": "recovered", "n": "not recovered", "f": "failed"}
    return pa.table({**columns, "status": [words[s] for s in status]})


def test_a_pocket_ends_the_robust_basin_but_not_the_extent():
    # -0.6 fails, -0.4..0 recover, 0.2 does not (the pocket), 0.4 and 0.6 recover again
    t = table({PUSH: [-0.6, -0.4, -0.2, 0.0, 0.2, 0.4, 0.6]}, "frrrnrr")
    (row,) = basin(t, "c", [PUSH])
    assert row == {
        "controller": "c",
        f"largest_recovered {PUSH}": 0.6,
        f"smallest_recovered {PUSH}": -0.4,
        f"robust_largest_recovered {PUSH}": 0.0,
        f"robust_smallest_recovered {PUSH}": -0.4,
        f"robust_magnitude_recovered {PUSH}": 0.0,  # 0.2 away from 0 fails
        "recovered_fraction": 5 / 7,
        "runs": 7,
    }


def test_without_a_pocket_the_robust_basin_is_the_extent():
    t = table({PUSH: [-0.6, -0.4, -0.2, 0.0, 0.2, 0.4, 0.6]}, "frrrrrf")
    (row,) = basin(t, "c", [PUSH])
    assert row[f"robust_largest_recovered {PUSH}"] == row[f"largest_recovered {PUSH}"] == pytest.approx(0.4)
    assert row[f"robust_smallest_recovered {PUSH}"] == row[f"smallest_recovered {PUSH}"] == pytest.approx(-0.4)
    assert row[f"robust_magnitude_recovered {PUSH}"] == pytest.approx(0.4)


def test_the_magnitude_is_limited_by_the_nearer_failure_on_either_side():
    t = table({PUSH: [-0.4, -0.2, 0.0, 0.2, 0.4, 0.6]}, "frrrrr")
    assert robust_extent(t.column(PUSH).to_numpy(), [s == "recovered" for s in t.column("status").to_pylist()]) == (
        -0.2,
        0.6,
        0.2,
    )


def test_an_unrecovered_origin_has_no_robust_basin():
    t = table({PUSH: [-0.2, 0.0, 0.2, 0.4]}, "rnrr")  # only pushes recovered, not the unpushed run
    (row,) = basin(t, "c", [PUSH])
    assert row[f"largest_recovered {PUSH}"] == 0.4
    assert [row[f"robust_{k}_recovered {PUSH}"] for k in ("largest", "smallest", "magnitude")] == [None] * 3


def test_the_origin_is_the_undisturbed_value_of_the_key():
    # a tilt beyond upright (90 deg): 90.25..91.0 recover, 91.25 not, 91.5 again (a pocket)
    t = table({TILT: [90.25, 90.5, 90.75, 91.0, 91.25, 91.5]}, "rrrrfr")
    (row,) = basin(t, "c", [TILT], origin=90.0)
    assert row[f"robust_largest_recovered {TILT}"] == 91.0 and row[f"robust_smallest_recovered {TILT}"] == 90.25
    assert row[f"robust_magnitude_recovered {TILT}"] == pytest.approx(1.0)
    assert row[f"largest_recovered {TILT}"] == 91.5
    # a heel raise on the jointed toe is 120 - phi: from 120 down
    t = table({TILT: [100.0, 104.0, 108.0, 112.0, 116.0]}, "rrnrr")
    (row,) = basin(t, "c", [TILT], origin=120.0)
    assert (row[f"robust_smallest_recovered {TILT}"], row[f"robust_largest_recovered {TILT}"]) == (112.0, 116.0)
    assert row[f"robust_magnitude_recovered {TILT}"] == 8.0 and row[f"smallest_recovered {TILT}"] == 100.0


def test_two_parameters_give_one_robust_basin_per_value_of_the_first():
    limit = "robot_options.torque_limits[0,1]"
    t = table({limit: [1.0] * 4 + [2.0] * 4, PUSH: [0.0, 0.2, 0.4, 0.6] * 2}, "rnrr" + "rrrn")
    rows = basin(t, "c", [limit, PUSH])
    assert [r[limit] for r in rows] == [1.0, 2.0]
    assert [r[f"robust_largest_recovered {PUSH}"] for r in rows] == [0.0, 0.4]
    assert [r[f"largest_recovered {PUSH}"] for r in rows] == [0.6, 0.4]
    assert [r["runs"] for r in rows] == [4, 4]


def test_k_of_n_seeded_replicas():
    seed = "disturbance[1].seed"
    # per push, 4 replicas: recovered in 4, 3, 1 and 3 of them (0.4 is a pocket for k >= 2)
    pushes = [0.0, 0.2, 0.4, 0.6]
    t = table(
        {seed: [s for s in (0.0, 1.0, 2.0, 3.0) for _ in pushes], PUSH: pushes * 4}, "rrrr" + "rrnr" + "rrnr" + "rnnn"
    )
    expected = {1: (0.6, 0.6), 2: (0.2, 0.6), 3: (0.2, 0.6), 4: (0.0, 0.0)}
    for k, (robust, extent) in expected.items():
        (row,) = basin(t, "c", [seed, PUSH], replicas=(seed, k))
        assert (row[f"robust_largest_recovered {PUSH}"], row[f"largest_recovered {PUSH}"]) == (robust, extent), k
        assert row["runs"] == 16
    assert basin(t, "c", [seed, PUSH], replicas=(seed, 3))[0]["recovered_fraction"] == 0.75  # 3 of 4 points


def test_replicas_are_checked():
    columns, counts = ["disturbance[1].seed", PUSH], [4, 7]
    assert check_replicas(None, columns, counts) is None
    assert check_replicas("disturbance[1].seed:3", columns, counts) == ("disturbance[1].seed", 3)
    for text, expected in {
        "seed:3": "COLUMN:K with COLUMN one of the --param columns (disturbance[1].seed, disturbance[0].impulse_x)",
        "disturbance[1].seed": "COLUMN:K with COLUMN one of the --param columns",
        "disturbance[1].seed:5": "K from 1 to the 4 replicas of disturbance[1].seed",
        "disturbance[1].seed:0": "K from 1 to the 4 replicas of disturbance[1].seed",
    }.items():
        with pytest.raises(InputError) as exc:
            check_replicas(text, columns, counts)
        assert str(exc.value).startswith(f"--replicas: key 'COLUMN:K': value {text!r} is invalid: {expected}")
