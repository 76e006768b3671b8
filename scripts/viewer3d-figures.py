"""The 3D viewer's screenshot for the docs and its size for every built-in spatial scenario.

Runs each built-in spatial scenario for ``--duration`` seconds (0.8 s: a run of
that length or longer embeds the viewer's full 400 frames, so the size is that of
the full run), writes its ``viewer3d.html`` and prints a Markdown table of the
sizes; then takes a screenshot of ``talos-seesaw``'s page at its last frame with
headless Chromium (software WebGL) into ``docs/figures/viewer3d-talos-seesaw.png``.

Usage::

    python scripts/viewer3d-figures.py [--duration 0.8] [--out DIR]
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import uneven
from uneven.reports.viewer3d import write_viewer3d
from uneven.reports.viewer3d.spatial import spatial_scene, spatial_title

SCENARIOS = ("talos-seesaw", "talos-seesaw-roll", "g1-seesaw", "icub-seesaw", "talos-toes", "talos-deck")
ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    """Write the pages, print the sizes, take the screenshot."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=0.8, help="simulated time of each run [s]")
    parser.add_argument("--out", type=Path, default=None, help="where the pages go (default: a temporary directory)")
    args = parser.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="uneven-viewer3d-"))
    out.mkdir(parents=True, exist_ok=True)
    print("| scenario | shown | shapes | faces | viewer3d.html [MB] |")
    print("|---|---|---|---|---|")
    for name in SCENARIOS:
        result = uneven.run(name, [f"duration={args.duration:g}"], raise_on_failure=False)
        scene = spatial_scene(result)
        size = write_viewer3d(scene, out / f"{name}.html", spatial_title(result))
        faces = sum(s.get("faces_count", 0) for s in scene.shapes)
        print(f"| `{name}` | {scene.geometry_source} | {len(scene.shapes)} | {faces} | {size / 1e6:.2f} |", flush=True)
    chromium = next(
        (shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome") if shutil.which(n)), None
    )
    if chromium is None:
        sys.exit("no Chromium: apt-get install chromium (the sizes above are complete)")
    shot = ROOT / "docs" / "figures" / "viewer3d-talos-seesaw.png"
    page = (out / "talos-seesaw.html").resolve().as_uri() + f"?t={args.duration:g}"
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]
    with tempfile.TemporaryDirectory(prefix="uneven-chromium-") as profile:
        subprocess.run(
            [
                chromium,
                *flags,
                f"--user-data-dir={profile}",
                "--window-size=900,640",
                "--virtual-time-budget=5000",
                f"--screenshot={shot}",
                page,
            ],
            check=True,
            capture_output=True,
            timeout=300,
        )
    print(f"wrote {shot.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
