"""The Python API in one script: run a scenario with overrides, read its trajectory, draw its figures.

Run from the repository (or anywhere, with uneven installed)::

    python examples/python_api.py --out out/python-api

Everything is SI (s, m, kg, rad, N m); degrees only in scenario keys ending in ``_deg``.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import uneven


def main(argv: list[str] | None = None) -> int:
    """Run the rotating surface tilted 0.6 deg, print its outcome, write figure.png and snapshots.png."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/python-api", help="directory for the figures (created)")
    parser.add_argument("--duration", type=float, default=3.0, help="simulated time [s]")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    robot = uneven.load_robot("tamegaya-table1")
    print(f"robot {robot.name}: {len(robot.joints)} joints, {robot.total_mass:.3f} kg")

    result = uneven.run("rotating-surface", overrides=["initial.phi_deg=90.6", f"duration={args.duration}"])
    tr = result.trajectory
    print(f"{len(tr.t)} samples from t = {tr.t[0]:g} s to {tr.t[-1]:g} s")
    print(f"foot angle: {math.degrees(tr.phi[0]):.3f} deg -> {math.degrees(tr.phi[-1]):.3f} deg")
    print(f"CoM x_g: {tr.com_x[0]:+.3e} m -> {tr.com_x[-1]:+.3e} m")
    print(f"largest |tau|: {abs(tr.tau).max():.3f} N m")
    print(f"status: {result.summary['status']}, recovered: {result.summary['recovered']}")

    uneven.plots.figure(result, out / "figure.png")
    uneven.plots.snapshots(result, out / "snapshots.png", count=5)
    print(f"wrote {out}/figure.png, {out}/snapshots.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
