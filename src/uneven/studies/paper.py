"""Reproduce the seed paper: run both scenarios and compare with what the paper reports.

The paper's claims are qualitative (docs/method.md, "Outcome of a run"); each
is turned here into a measured number and a stated threshold, the same ones
the test suite asserts.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from uneven.studies.run import RunResult

PAPER_SCENARIOS = ("rotating-surface", "jointed-toe")


class Claim(NamedTuple):
    """One statement of the paper, measured.

    Attributes:
        scenario: which run it is about.
        text: the claim, with the threshold that makes it checkable.
        measure: computes the measured value from the run.
        holds: whether the measured value meets the threshold.
        unit: unit of the measured value.
    """

    scenario: str
    text: str
    measure: Callable[[RunResult], float]
    holds: Callable[[float], bool]
    unit: str


def _last(result: RunResult, seconds: float = 0.5) -> np.ndarray:
    t = result.trajectory.t
    return t >= t[-1] - seconds - 1e-12


def _final_abs_x_g(result: RunResult) -> float:
    return abs(float(result.trajectory.com_x[-1]))


def _final_joint_speed(result: RunResult) -> float:
    return float(np.abs(result.trajectory.theta_dot[-1]).max())


def _torque_change(result: RunResult) -> float:
    return float(np.ptp(result.trajectory.tau[_last(result)], axis=0).max())


def _phi_after_landing(result: RunResult) -> float:
    tr = result.trajectory
    if len(tr.events) != 1:
        return math.inf
    after = tr.t > tr.events[0].time
    return float(np.abs(tr.phi[after] - (tr.phi[0] + math.radians(10.0))).max())


CLAIMS = [
    Claim(
        "rotating-surface",
        "x_g converges to 0: |x_g(3 s)| < 1e-5 m",
        _final_abs_x_g,
        lambda x: x < 1e-5,
        "m",
    ),
    Claim(
        "rotating-surface",
        "phi converges to 90 deg: |phi(3 s) - 90| < 0.01 deg",
        lambda r: abs(math.degrees(r.trajectory.phi[-1]) - 90.0),
        lambda x: x < 0.01,
        "deg",
    ),
    Claim(
        "rotating-surface",
        "self-motion suppressed: max |dtheta(3 s)| < 1e-2 rad/s",
        _final_joint_speed,
        lambda x: x < 1e-2,
        "rad/s",
    ),
    Claim(
        "rotating-surface",
        "torques settle: change over last 0.5 s < 1e-2 N m",
        _torque_change,
        lambda x: x < 1e-2,
        "N m",
    ),
    Claim(
        "jointed-toe",
        "phi drops by 10 deg, then stays: max |phi - (phi0 + 10 deg)| after landing <= 1e-9 rad",
        _phi_after_landing,
        lambda x: x <= 1e-9,
        "rad",
    ),
    Claim(
        "jointed-toe",
        "the landing disturbs x_g: max |x_g| after landing > 1e-3 m",
        lambda r: (
            float(np.abs(r.trajectory.com_x[r.trajectory.t > r.trajectory.events[0].time]).max())
            if r.trajectory.events
            else 0.0
        ),
        lambda x: x > 1e-3,
        "m",
    ),
    Claim(
        "jointed-toe",
        "x_g returns to 0: |x_g(3 s)| < 1e-4 m",
        _final_abs_x_g,
        lambda x: x < 1e-4,
        "m",
    ),
    Claim(
        "jointed-toe",
        "the knee ends straight: |theta_2(3 s)| < 0.2 deg",
        lambda r: abs(math.degrees(r.trajectory.theta[-1, 1])),
        lambda x: x < 0.2,
        "deg",
    ),
    Claim(
        "jointed-toe",
        "joint velocities go to 0: max |dtheta(3 s)| < 1e-2 rad/s",
        _final_joint_speed,
        lambda x: x < 1e-2,
        "rad/s",
    ),
    Claim(
        "jointed-toe", "torques settle: change over last 0.5 s < 1e-2 N m", _torque_change, lambda x: x < 1e-2, "N m"
    ),
    Claim(
        "jointed-toe",
        "torques settle near 2 N m: largest steady |tau| in [1, 3] N m",
        lambda r: float(np.abs(r.trajectory.tau[_last(r)].mean(axis=0)).max()),
        lambda x: 1.0 <= x <= 3.0,
        "N m",
    ),
]


def check_claims(results: dict[str, RunResult]) -> list[dict[str, Any]]:
    """Measure every claim of the paper on the given runs."""
    rows = []
    for claim in CLAIMS:
        if claim.scenario not in results:
            continue
        value = claim.measure(results[claim.scenario])
        rows.append(
            {
                "scenario": claim.scenario,
                "claim": claim.text,
                "measured": value,
                "unit": claim.unit,
                "holds": bool(claim.holds(value)),
            }
        )
    return rows


def format_claims(rows: list[dict[str, Any]]) -> str:
    """The claims as a table for the terminal."""
    lines = [f"{'scenario':17s} {'holds':5s} {'measured':>12s}  claim"]
    for r in rows:
        lines.append(
            f"{r['scenario']:17s} {'yes' if r['holds'] else 'NO':5s} {r['measured']:12.3e}  {r['claim']} [{r['unit']}]"
        )
    return "\n".join(lines)
