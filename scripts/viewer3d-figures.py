"""The 3D viewer's screenshot for the README and its size for every built-in spatial scenario.

Runs each built-in spatial scenario (``model = "spatial"``) for ``--duration``
seconds (0.8 s: a run of that length or longer embeds the viewer's full 400
frames, so the size is that of the full run), writes its ``viewer3d.html`` as
``uneven run`` does and prints a Markdown table of the sizes; then opens
``talos-seesaw``'s page offline in headless Chromium (software WebGL, the driver
``uneven animate`` films spatial runs with), shows its last frame and saves the
page as ``docs/figures/viewer3d-talos-seesaw.png``.

Usage (from the repository root)::

    python scripts/viewer3d-figures.py [--duration 0.8] [--size 960x640] [--out DIR]
"""

from __future__ import annotations

import argparse
import tempfile
import tomllib
from importlib import resources
from pathlib import Path

from PIL import Image

import uneven
from uneven.reports.chromium import Browser
from uneven.reports.viewer3d import write_viewer3d
from uneven.reports.viewer3d.spatial import spatial_scene, spatial_title
from uneven.scenarios.files import builtin_scenarios

ROOT = Path(__file__).resolve().parents[1]
SHOT = ROOT / "docs" / "figures" / "viewer3d-talos-seesaw.png"


def spatial_scenarios() -> list[str]:
    """The built-in scenarios whose model is spatial."""
    folder = resources.files("uneven.scenarios")
    return [
        name
        for name in builtin_scenarios()
        if tomllib.loads(folder.joinpath(f"{name}.toml").read_text(encoding="utf-8")).get("model") == "spatial"
    ]


def main() -> None:
    """Write the pages, print the sizes, take the screenshot."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=0.8, help="simulated time of each run [s]")
    parser.add_argument("--size", default="960x640", help="screenshot size WIDTHxHEIGHT [px]")
    parser.add_argument("--out", type=Path, default=None, help="where the pages go (default: a temporary directory)")
    args = parser.parse_args()
    width, height = (int(s) for s in args.size.split("x"))
    out = args.out or Path(tempfile.mkdtemp(prefix="uneven-viewer3d-"))
    out.mkdir(parents=True, exist_ok=True)
    print("| scenario | shown | shapes | faces | viewer3d.html [MB] |")
    print("|---|---|---|---|---|")
    for name in spatial_scenarios():
        result = uneven.run(name, [f"duration={args.duration:g}"], raise_on_failure=False)
        scene = spatial_scene(result)
        size = write_viewer3d(scene, out / f"{name}.html", spatial_title(result))
        faces = sum(s.get("faces_count", 0) for s in scene.shapes)
        print(f"| `{name}` | {scene.geometry_source} | {len(scene.shapes)} | {faces} | {size / 1e6:.2f} |", flush=True)
    with Browser(width, height) as browser:
        browser.navigate(out / "talos-seesaw.html")
        browser.js("window.unevenViewer3d.setTime(1e300)")  # the last frame
        browser.js("new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
        pixels = browser.screenshot()
        if browser.errors():
            raise SystemExit(f"the page failed in Chromium: {browser.errors()[0]}")
    Image.fromarray(pixels).save(SHOT, optimize=True)
    print(f"wrote {SHOT.relative_to(ROOT)} ({width}x{height} px, {SHOT.stat().st_size / 1e3:.0f} kB)")


if __name__ == "__main__":
    main()
