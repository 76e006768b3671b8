"""animation.html: self-contained, compact, true to the run, and working in a real browser (headless Chromium)."""

from __future__ import annotations

import json
import re
import time
from pathlib import Path

import numpy as np
import pytest

import uneven
from browser import browser, open_offline
from uneven.reports import viewer
from uneven.reports.outputs import write_run

MAX_BYTES = 2_000_000


# one pytest-xdist worker builds the module-scoped fixture once for all the module's tests (--dist loadgroup)
pytestmark = pytest.mark.xdist_group("viewer")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = {}
    for name in ("rotating-surface", "jointed-toe"):
        result = uneven.run(name)
        d = tmp_path_factory.mktemp(name) / "out"
        write_run(result, d)
        out[name] = (result, d / "animation.html")
    return out


def embedded(path: Path) -> dict:
    text = path.read_text(encoding="utf-8")
    m = re.search(r'<script type="application/json" id="uneven-data">(.*?)</script>', text, flags=re.S)
    assert m, "no inline data"
    return json.loads(m.group(1))


# --- the file ------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("name", ["rotating-surface", "jointed-toe"])
def test_animation_is_self_contained_and_small(runs, name):
    _, path = runs[name]
    text = path.read_text(encoding="utf-8")
    assert path.stat().st_size < MAX_BYTES
    assert not re.search(r"https?://|//cdn|@import|@font-face|url\(", text)
    assert not re.search(r"<(script|img|iframe|link)[^>]*\s(src|href)=", text, flags=re.I)
    assert "fetch(" not in text and "XMLHttpRequest" not in text


@pytest.mark.parametrize("name", ["rotating-surface", "jointed-toe"])
def test_embedded_geometry_is_pinocchio_kinematics(runs, name):
    result, path = runs[name]
    data = embedded(path)
    (run,) = data["runs"]
    traj, model = result.trajectory, result.setup.model
    assert len(run["t"]) == len(traj.t)  # 1501 samples: all embedded
    for k in (0, 400, len(traj.t) - 1):
        pts = np.array(run["points"][k], dtype=float).reshape(-1, 2)
        assert np.abs(pts - model.chain_points(traj.q[k])).max() <= 0.5e-4  # rounded to 0.1 mm
        assert run["t"][k] == pytest.approx(traj.t[k], abs=1e-9)
        assert run["com"][k][0] == pytest.approx(traj.com_x[k], abs=0.5e-4)
    tau = np.array(run["panels"][3]["lines"][0]["values"], dtype=float)
    assert np.allclose(tau, traj.tau[:, 0], rtol=1e-4, atol=1e-9)
    assert data["title"].startswith(f"{name}: controller {result.scenario.resolved['controller']['type']}")
    assert [e["name"] for e in run["events"]] == [e.name for e in traj.events]


def test_jointed_toe_embeds_the_heel_and_the_modes(runs):
    result, path = runs["jointed-toe"]
    (run,) = embedded(path)["runs"]
    assert run["modes"] == ["toe", "flat"]
    k = len(run["t"]) - 1
    heel = np.array(run["soles"][k])
    assert heel[1] == pytest.approx(0.0, abs=1e-4)  # heel on the ground after the strike
    assert heel[0] == pytest.approx(-result.scenario.resolved["support"]["heel_length"], abs=1e-4)


def test_title_names_every_override():
    result = uneven.run("rotating-surface", overrides=["duration=0.1", "controller.kpx=1000"])
    assert viewer.title_of(result) == (
        "rotating-surface: controller inertial-coupling, plant pinocchio, --set duration=0.1, --set controller.kpx=1000"
    )


def test_decimation_keeps_the_event_rows():
    rows = viewer.frame_indices(10_000, [5001], max_frames=1000)
    assert len(rows) <= 1003 and rows[0] == 0 and rows[-1] == 9999
    assert {5000, 5001} <= set(rows.tolist())


def test_a_failed_run_still_renders(tmp_path):
    result = uneven.run("jointed-toe", overrides=["controller.sign=paper"], raise_on_failure=False)
    path = tmp_path / "animation.html"
    viewer.write_animation(result, path)
    (run,) = embedded(path)["runs"]
    assert run["complete"] is False and run["failure"]["reason"] in ("fell", "diverged")
    assert run["t"][-1] == pytest.approx(result.trajectory.t[-1])
    assert len(run["points"]) == len(run["t"]) == len(result.trajectory.t)


# --- in a real browser (tests/browser.py; the page fixture is in conftest.py) ---


def moved_box(a: dict, b: dict, moved: float = 1e-9, pad: int = 9) -> list[tuple[float, float, float, float]]:
    """Pixel boxes of the elements whose drawing differs between frame geometries ``a`` and ``b``.

    Any change counts, even a sub-pixel one: it changes the anti-aliased edge.
    """
    boxes = []
    pairs = [(la, lb) for la, lb in zip(a["links"], b["links"], strict=True)] + [(a["com"] * 2, b["com"] * 2)]
    if a["sole"] is not None:
        pairs.append((a["links"][0] + a["sole"], b["links"][0] + b["sole"]))
    for pa, pb in pairs:
        if np.abs(np.subtract(pa, pb)).max() > moved:
            xs, ys = pa[0::2] + pb[0::2], pa[1::2] + pb[1::2]
            boxes.append((min(xs) - pad, min(ys) - pad, max(xs) + pad, max(ys) + pad))
    return boxes


@pytest.mark.slow
@browser
@pytest.mark.parametrize("name", ["rotating-surface", "jointed-toe"])
def test_browser_loads_offline_without_errors_plays_and_scrubs(runs, page, name):
    result, path = runs[name]
    open_offline(page, path)
    state = page.js("window.unevenViewer.state()")
    assert state["frames"] == len(result.trajectory.t) and state["frame"] == 0 and not state["playing"]
    # play at 1x for a moment: time advances
    page.js("document.getElementById('play').click()")
    time.sleep(0.6)
    state = page.js("window.unevenViewer.state()")
    assert state["playing"] and 0.1 < state["time"] < 3.0
    page.js("document.getElementById('play').click()")
    assert not page.js("window.unevenViewer.state()")["playing"]
    # scrub with the slider
    page.js(
        "(() => { const s = document.getElementById('slider'); s.value = '750'; "
        "s.dispatchEvent(new Event('input')); })()"
    )
    state = page.js("window.unevenViewer.state()")
    assert state["frame"] == 750 and state["time"] == pytest.approx(1.5)
    assert page.js("document.getElementById('time').textContent").startswith("1.500 / 3.000 s")
    # keyboard steps
    for key, code in (("ArrowRight", 39), ("ArrowRight", 39), ("ArrowLeft", 37)):
        for kind in ("keyDown", "keyUp"):
            page.call("Input.dispatchKeyEvent", type=kind, key=key, code=key, windowsVirtualKeyCode=code)
    assert page.js("window.unevenViewer.state()")["frame"] == 751
    page.call("Input.dispatchKeyEvent", type="keyDown", key="End", code="End", windowsVirtualKeyCode=35)
    assert page.js("window.unevenViewer.state()")["frame"] == len(result.trajectory.t) - 1
    assert page.errors() == []
    assert all(url.startswith(("file:", "data:", "about:")) for url in page.requests()), page.requests()


@pytest.mark.slow
@browser
def test_browser_screenshots_differ_where_the_robot_moved_and_match_where_it_did_not(runs, page):
    """Jointed toe after the landing: the foot is locked, the body still moves."""
    result, path = runs["jointed-toe"]
    open_offline(page, path)
    shots, geometry = {}, {}
    for t in (1.0, 2.8, 1.0):
        page.js(f"window.unevenViewer.setTime({t})")
        frame = page.js("window.unevenViewer.state()")["frame"]
        geometry[t] = page.js(f"window.unevenViewer.framePixels({frame})")
        shot = page.screenshot("robot")
        if t in shots:
            assert np.array_equal(shot, shots[t]), "the same time renders differently"
        shots[t] = shot
    diff = np.abs(shots[1.0] - shots[2.8]).sum(axis=2) > 0
    boxes = moved_box(geometry[1.0], geometry[2.8])
    assert boxes, "nothing moved between t = 1.0 s and 2.8 s"
    inside = np.zeros_like(diff)
    for x0, y0, x1, y1 in boxes:
        inside[max(int(y0), 0) : int(np.ceil(y1)) + 1, max(int(x0), 0) : int(np.ceil(x1)) + 1] = True
    assert diff[inside].sum() > 200  # the moved links really are redrawn elsewhere
    assert diff[~inside].sum() == 0  # ground, support, locked foot, target: identical
    # the locked foot (toe, heel, ankle) is among what did not move
    sole_a = geometry[1.0]["links"][0] + geometry[1.0]["sole"]
    sole_b = geometry[2.8]["links"][0] + geometry[2.8]["sole"]
    assert np.abs(np.subtract(sole_a, sole_b)).max() < 0.5
    toe_x, toe_y = (int(round(v)) for v in geometry[1.0]["links"][0][:2])
    heel_x = int(round(geometry[1.0]["sole"][0]))
    assert not diff[toe_y - 3 : toe_y + 12, heel_x - 3 : toe_x + 8].any()


@pytest.mark.slow
@browser
def test_browser_panel_cursor_follows_the_slider(runs, page):
    _, path = runs["rotating-surface"]
    open_offline(page, path, "?t=0.5")
    assert page.js("window.unevenViewer.state()")["time"] == pytest.approx(0.5)
    panels = page.js("Array.from(document.querySelectorAll('#panels canvas')).map((c, i) => (c.id = 'panel' + i))")
    assert len(panels) == 4
    before = [page.screenshot(p) for p in panels]
    page.js("window.unevenViewer.setTime(2.5)")
    after = [page.screenshot(p) for p in panels]
    for a, b in zip(before, after, strict=True):
        changed = np.flatnonzero((np.abs(a - b).sum(axis=2) > 0).any(axis=0))
        assert changed.size > 0
        # only the cursor columns change: near x(0.5 s) and x(2.5 s), nowhere else
        # the page's panel padding: 58 px left, 10 px right, time axis 0..3 s
        x_05, x_25 = (58 + t / 3.0 * (a.shape[1] - 58 - 10) for t in (0.5, 2.5))
        assert np.all(np.minimum(np.abs(changed - x_05), np.abs(changed - x_25)) <= 5)
    assert page.errors() == []


@pytest.mark.slow
@pytest.mark.parametrize(("name", "support"), [("rotating-surface", "board"), ("jointed-toe", "step")])
def test_validate_overlays_ideal_and_real_contact_with_the_support(tmp_path, name, support):
    from uneven.cli import main

    out = tmp_path / "v"
    assert main(["validate", name, "--out", str(out), "--quiet", "--set", "duration=0.3"]) == 0
    path = out / "animation.html"
    assert path.stat().st_size < MAX_BYTES
    data = embedded(path)
    ideal, real = data["runs"]
    assert (ideal["label"], real["label"]) == ("ideal support", "MuJoCo real contact")
    assert ideal["plant"] == "pinocchio" and real["plant"] == "mujoco" and real["contact_model"] == "real"
    assert "ideal support (solid) vs MuJoCo real contact (faded), --set duration=0.3" in data["title"]
    assert ideal["board"] is None and ideal["ground"] == [[-5.0, 0.0, 5.0, 0.0]]
    if support == "board":
        assert real["ground"] == [] and len(real["board"]) == len(real["t"])
        assert len(real["board"][0]) == 8
    else:
        assert real["board"] is None
        assert min(real["ground"][0][1::2]) < 0.0  # the lower ground behind the step
