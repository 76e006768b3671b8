"""The bound as every controller's reference (uneven.studies.reference) on constructed tables."""

from __future__ import annotations

import pyarrow as pa

from uneven.studies import reference

COLUMN = "initial.phi_deg"
TILTS = [90.25, 90.5, 90.75, 91.0, 91.25, 91.5]


def bound_table(answers: list[str | None]) -> pa.Table:
    return pa.table({COLUMN: TILTS, "bound": answers, "recoverable": [a == "recoverable" for a in answers]})


def runs(statuses: list[str]) -> pa.Table:
    return pa.table({COLUMN: TILTS, "status": statuses})


def test_robust_basin_stops_at_the_first_pocket():
    """A controller that recovers 90.25-90.5, fails at 90.75 (a pocket), then recovers 91-91.25: robust 90.5."""
    recovered = {
        (p,): s == "recovered"
        for p, s in zip(TILTS, ["recovered"] * 2 + ["failed"] + ["recovered"] * 2 + ["failed"], strict=True)
    }
    assert reference.robust_extent(recovered) == 90.5
    assert reference.robust_extent({(90.25,): False, (90.5,): True}) is None  # the first point is not recovered
    assert reference.robust_extent({(p,): True for p in TILTS}) == 91.5


def test_shares_outside_points_and_contradictions_are_counted_from_the_tables():
    bound = bound_table(["recoverable", "recoverable", "recoverable", "unknown", None, "not recoverable"])
    assert reference.verdicts(bound, [COLUMN])[(91.25,)] == "unknown"  # an empty verdict is unknown
    statuses = ["recovered", "failed", "recovered", "recovered", "not recovered", "recovered"]
    [row] = reference.compare(bound, {"c": runs(statuses)}, [COLUMN])
    assert row["points"] == 6 and row["recovered"] == 4
    assert row["fraction_of_recoverable"] == 2 / 3  # 90.25 and 90.75 of the three certified
    assert row["robust"] == 90.25  # the pocket at 90.5
    assert row["outside_recoverable"] == [(91.0,), (91.5,)]  # unknown band and the refuted point
    assert row["contradictions"] == [(91.5,)]  # recovered where the bound says not recoverable
    assert row["largest"] == 91.5
    assert reference.ranges([90.25, 90.5, 90.75]) == "90.25-90.75 (3 points)"
    assert reference.ranges([90.25]) == "90.25 (1 point)" and reference.ranges([]) == "none"
