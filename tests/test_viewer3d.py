"""The 3D replay page: true to Pinocchio's kinematics, small, self-contained, and working offline in Chromium."""

from __future__ import annotations

import re
import time

import numpy as np
import pytest

from browser import browser, open_offline
from uneven.reports.viewer3d import document, geometry_with_fallback, scene_from_pinocchio, write_viewer3d
from uneven.reports.viewer3d.scene import collada_y_up, frame_rows

pin = pytest.importorskip("pinocchio")
erd = pytest.importorskip("example_robot_data", reason="the robots extra")

#: the page of a whole humanoid stays below this [bytes]
MAX_BYTES = 3_000_000


def swaying(robot, duration: float = 1.0, samples: int = 101) -> tuple[np.ndarray, np.ndarray]:
    """Configurations of the robot swaying its joints about its reference posture."""
    t = np.linspace(0.0, duration, samples)
    qs = np.tile(robot.q0, (samples, 1))
    qs[:, 7:] += 0.4 * np.sin(2 * np.pi * t)[:, None]
    qs[:, 0] += 0.1 * t  # and drifting forward
    return t, qs


@pytest.fixture(scope="module")
def talos():
    robot = erd.load("talos")
    t, qs = swaying(robot)
    geometry, source = geometry_with_fallback(robot.model, robot.visual_model, robot.collision_model)
    return robot, t, qs, scene_from_pinocchio(robot.model, geometry, qs, t, source)


@pytest.mark.slow
def test_poses_are_pinocchios_geometry_placements(talos):
    robot, t, qs, scene = talos
    assert scene.geometry_source == "visual meshes"
    data, gdata = robot.model.createData(), robot.visual_model.createData()
    for k in (0, 50, 100):
        pin.updateGeometryPlacements(robot.model, data, robot.visual_model, gdata, qs[k])
        for n, name in enumerate(scene.names):
            expected = pin.SE3ToXYZQUAT(gdata.oMg[robot.visual_model.getGeometryId(name)])
            assert np.allclose(scene.poses[k, n], expected, atol=1e-12)
    assert np.array_equal(scene.t, t)


def test_meshes_are_decimated_to_the_budget_and_the_page_is_small(tmp_path, talos):
    *_, scene = talos
    faces = sum(s.get("faces_count", 0) for s in scene.shapes)
    assert 0 < faces <= 24_000 + 60 * len(scene.shapes)
    size = write_viewer3d(scene, tmp_path / "v.html", "talos")
    assert size < MAX_BYTES


def test_the_page_is_self_contained_and_escapes_the_title(tmp_path, talos):
    *_, scene = talos
    nasty = "x</script><!--<script>alert(1)</script>\"'$\\n\u2028"
    text = document(scene, nasty)
    # the only addresses are XML namespace names (three.js creates its canvas in the XHTML namespace);
    # that nothing is fetched at run time is checked in the browser
    assert {u for u in re.findall(r"https?://[^\"' )]+", text) if not u.startswith("http://www.w3.org/")} == set()
    assert not re.search(r"//cdn|@import|url\(", text)
    assert not re.search(r"<(script|img|iframe|link)[^>]*\s(src|href)=", text, flags=re.I)
    assert text.count("</script>") == 2  # the data's and the bundle's elements: nothing from the title closes one
    assert "<!--<script>" not in text
    data = re.search(r'<script type="application/json" id="uneven-data">(.*?)</script>', text, flags=re.S).group(1)
    import json

    assert json.loads(data)["title"] == nasty


def test_frames_are_subsampled_keeping_the_last():
    rows = frame_rows(10_001, max_frames=400)
    assert rows[0] == 0 and rows[-1] == 10_000 and len(rows) <= 401
    assert np.array_equal(frame_rows(50), np.arange(50))


@pytest.mark.slow
def test_icub_collada_meshes_are_placed_along_their_links():
    """iCub's Collada meshes declare Y up; drawn as the URDF means them, the thigh spans hip to knee."""
    robot = erd.load("icub")
    gm = robot.visual_model
    i = gm.getGeometryId("l_upper_leg_0")
    assert collada_y_up(gm.geometryObjects[i].meshPath)
    q = pin.neutral(robot.model)
    scene = scene_from_pinocchio(robot.model, gm, q[None, :], np.zeros(1), "visual meshes")
    n = scene.names.index("l_upper_leg_0")
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    hip = data.oMi[robot.model.getJointId("l_hip_pitch")].translation
    knee = data.oMi[robot.model.getJointId("l_knee")].translation
    import base64

    vertices = np.frombuffer(base64.b64decode(scene.shapes[n]["vertices"]), dtype="<f4").reshape(-1, 3)
    pose = pin.XYZQUATToSE3(scene.poses[0, n])
    world = vertices @ pose.rotation.T + pose.translation
    assert world[:, 2].max() == pytest.approx(hip[2], abs=0.02)  # the top of the thigh at the hip
    assert world[:, 2].min() < knee[2]  # reaching the knee
    assert np.ptp(world[:, 0]) < 0.15  # not lying along x


def test_a_robot_without_geometry_is_drawn_as_capsules_from_its_inertias():
    robot = erd.load("talos")
    empty = pin.GeometryModel()
    geometry, source = geometry_with_fallback(robot.model, empty, empty)
    assert source.startswith("capsules from the link inertias")
    assert geometry.ngeoms >= 20
    geometry, source = geometry_with_fallback(robot.model, empty, robot.collision_model)
    assert source == "collision geometry"


# --- in a real browser ---------------------------------------------------------
def canvas(page) -> np.ndarray:
    return page.screenshot("scene")


@pytest.mark.slow
@browser
def test_browser_renders_offline_plays_scrubs_and_orbits(tmp_path, talos, page):
    *_, scene = talos
    path = tmp_path / "viewer3d.html"
    write_viewer3d(scene, path, "talos swaying")
    open_offline(page, path)
    state = page.js("window.unevenViewer3d.state()")
    assert state["frames"] == len(scene.t) and state["frame"] == 0 and not state["playing"]
    first = canvas(page)
    assert first.std() > 5  # something is drawn
    page.js("window.unevenViewer3d.setTime(0.25)")
    moved = canvas(page)
    assert (np.abs(moved - first).sum(axis=2) > 0).sum() > 500  # the robot moved between 0 and 0.25 s
    page.js("window.unevenViewer3d.setTime(0.0)")
    assert np.array_equal(canvas(page), first)  # the same time renders the same
    # the speed menu sets the rate; play at 0.1x for a moment, then pause
    page.js(
        "(() => { const s = document.getElementById('speed'); s.value = '0.1'; "
        "s.dispatchEvent(new Event('change')); })()"
    )
    assert page.js("window.unevenViewer3d.state()")["speed"] == 0.1
    page.js("document.getElementById('play').click()")
    started = time.monotonic()
    while (state := page.js("window.unevenViewer3d.state()"))["time"] == 0.0 and time.monotonic() - started < 20:
        time.sleep(0.1)  # software WebGL on a busy machine: frames may take a while
    elapsed = time.monotonic() - started
    assert state["playing"] and 0.0 < state["time"] <= 0.1 * elapsed + 0.02  # 0.1x real time, not faster
    page.js("document.getElementById('play').click()")
    paused = page.js("window.unevenViewer3d.state()")
    assert not paused["playing"]
    time.sleep(0.3)
    assert page.js("window.unevenViewer3d.state()")["frame"] == paused["frame"]  # paused means still
    # the slider sets the frame
    page.js(
        "(() => { const s = document.getElementById('slider'); s.value = '60'; "
        "s.dispatchEvent(new Event('input')); })()"
    )
    assert page.js("window.unevenViewer3d.state()")["frame"] == 60
    assert page.js("document.getElementById('time').textContent").startswith("0.600 / 1.000 s")
    # orbiting the camera redraws the scene from another side
    before = canvas(page)
    page.js("window.unevenViewer3d.orbit(1.0)")
    assert (np.abs(canvas(page) - before).sum(axis=2) > 0).sum() > 500
    # SwiftShader notes that the test's screenshots read the GPU buffer back ("GPU stall due to
    # ReadPixels"): a performance message of the software driver, caused by the test, not the page
    readback = "GL Driver Message (OpenGL, Performance, GL_CLOSE_PATH_NV, High): GPU stall due to ReadPixels"
    assert [e for e in page.errors() if readback not in e] == []
    assert all(url.startswith(("file:", "data:", "about:")) for url in page.requests()), page.requests()


# --- spatial runs --------------------------------------------------------------
SPATIAL = ("talos-seesaw", "icub-seesaw")


@pytest.fixture(scope="module")
def spatial_runs(tmp_path_factory):
    from uneven.cli import main

    out = {}
    for name in SPATIAL:
        d = tmp_path_factory.mktemp(name) / "run"
        assert main(["run", name, "--out", str(d), "--quiet", "--set", "duration=0.3"]) == 0
        out[name] = d
    return out


@pytest.mark.slow
@pytest.mark.parametrize("name", SPATIAL)
def test_a_spatial_run_writes_its_3d_replay(spatial_runs, name):
    import json

    import uneven
    from uneven.reports.viewer3d.spatial import robot_geometry

    path = spatial_runs[name] / "viewer3d.html"
    assert path.stat().st_size < MAX_BYTES
    manifest = json.loads((spatial_runs[name] / "uneven-manifest.json").read_text())
    assert "viewer3d.html" in json.dumps(manifest)
    text = path.read_text()
    data = json.loads(
        re.search(r'<script type="application/json" id="uneven-data">(.*?)</script>', text, re.S).group(1)
    )
    assert data["geometry_source"] == "visual meshes"
    assert [p["name"] for p in data["points"]] == ["CoM", "CoM projection"]
    assert [a["name"] for a in data["arrows"]] == ["left foot force", "right foot force"]
    # the rebuilt model is the scene's: the run's configurations place the visuals
    result = uneven.run(name, ["duration=0.002"])
    model, geometry, source = robot_geometry(result.setup.scene, result.setup.support)
    assert list(model.names) == list(result.setup.scene.model.names) and source == "visual meshes"
    assert any(g.name == "support" for g in geometry.geometryObjects)


@pytest.mark.slow
@browser
@pytest.mark.parametrize("name", SPATIAL)
def test_browser_replays_a_spatial_run(spatial_runs, page, name):
    open_offline(page, spatial_runs[name] / "viewer3d.html")
    state = page.js("window.unevenViewer3d.state()")
    assert state["frame"] == 0 and state["frames"] == 151
    first = canvas(page)
    assert first.std() > 5
    page.js("window.unevenViewer3d.setTime(0.3)")
    last = canvas(page)
    assert (np.abs(last - first).sum(axis=2) > 0).sum() > 50  # the robot and its board moved
    page.js("window.unevenViewer3d.setTime(0.0)")
    assert np.array_equal(canvas(page), first)
    readback = "GL Driver Message (OpenGL, Performance, GL_CLOSE_PATH_NV, High): GPU stall due to ReadPixels"
    assert [e for e in page.errors() if readback not in e] == []
    assert all(url.startswith(("file:", "data:", "about:")) for url in page.requests()), page.requests()


# --- uneven animate on a spatial run: the viewer filmed by Chromium ----------------
#: the scene between the page's title and its time bar in a 320x240 frame [rows]
SCENE_ROWS = slice(30, 195)


def video_frames(path, size=(320, 240)) -> list[np.ndarray]:
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    assert tuple(meta["size"]) == size and meta["fps"] == pytest.approx(10)
    return [np.frombuffer(f, np.uint8).reshape(size[1], size[0], 3).astype(int) for f in reader]


def changed(a: np.ndarray, b: np.ndarray, beyond: int = 30) -> np.ndarray:
    """Pixels of the scene that differ beyond the H.264 noise (channel sum above ``beyond`` of 765)."""
    return (np.abs(a - b).sum(axis=2) > beyond)[SCENE_ROWS]


@pytest.fixture(scope="module")
def fixed_video(spatial_runs):
    from uneven.cli import main

    d = spatial_runs["talos-seesaw"]
    assert main(["animate", str(d), "--format", "mp4", "--fps", "10", "--size", "320x240"]) == 0
    return d / "animation.mp4"


@pytest.mark.slow
@browser
def test_animate_films_a_spatial_run_into_an_mp4(spatial_runs, fixed_video):
    import json

    from uneven.reports.video_files import written_by_uneven

    assert fixed_video.read_bytes()[4:8] == b"ftyp" and written_by_uneven(fixed_video)
    manifest = json.loads((spatial_runs["talos-seesaw"] / "uneven-manifest.json").read_text())
    assert "animation.mp4" in manifest["files"]
    frames = video_frames(fixed_video)
    assert len(frames) == 4  # t = 0, 0.1, 0.2, 0.3 s of the 0.3 s run
    assert frames[0].std() > 5  # something is drawn
    moved = changed(frames[0], frames[-1])
    assert moved.sum() > 50  # the robot and its board moved between 0 and 0.3 s
    # ... and only there: the camera is fixed, the robot (the camera's target) is in the middle third
    width = moved.shape[1]
    assert moved[:, : width // 3].sum() == 0 and moved[:, 2 * width // 3 :].sum() == 0


@pytest.mark.slow  # a second Chromium capture (about 6 s of CPU); the fast subset films the fixed camera
@browser
def test_animate_orbits_the_camera_about_the_robot(spatial_runs, fixed_video, tmp_path):
    from uneven.cli import main

    out = tmp_path / "orbit.mp4"
    d = spatial_runs["talos-seesaw"]
    args = ["animate", str(d), "--format", "mp4", "--fps", "10", "--size", "320x240", "--camera", "orbit"]
    assert main([*args, "--orbit-deg", "90", "--out", str(out)]) == 0
    fixed, orbit = video_frames(fixed_video), video_frames(out)
    assert len(orbit) == 4
    # both start from the viewer's camera: the same picture up to the encoder (x264 codes a first frame after
    # looking ahead, so the two first frames differ by a few grey levels: 5 pixels beyond 90 measured)
    assert changed(fixed[0], orbit[0], beyond=90).sum() < 50
    # 67.5 deg later the ground's grid, left and right of the robot, is seen from another side (about 1500
    # pixels of each outer third changed measured; 115 and 77 between the two first frames)
    turned = changed(fixed[-1], orbit[-1])
    third = turned.shape[1] // 3
    assert turned[:, :third].sum() > 1000 and turned[:, 2 * third :].sum() > 1000


def test_no_chromium_on_path_is_one_line_saying_how_to_install_it(tmp_path, monkeypatch):
    from uneven.reports import chromium

    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(chromium.BrowserError) as exc:
        chromium.find_chromium()
    assert "\n" not in str(exc.value) and "apt-get install chromium" in str(exc.value)


@pytest.mark.slow  # it needs the module's two spatial runs (8 s)
def test_animate_without_a_browser_says_how_to_install_one(spatial_runs, tmp_path, monkeypatch, capsys):
    from uneven.cli import main

    monkeypatch.setenv("PATH", str(tmp_path))  # no chromium on it
    out = tmp_path / "x.mp4"
    assert main(["animate", str(spatial_runs["icub-seesaw"]), "--format", "mp4", "--out", str(out)]) == 2
    assert capsys.readouterr().err == (
        "uneven: error: headless Chromium is needed to capture the 3D viewer and none is on PATH "
        "(chromium, chromium-browser, google-chrome, google-chrome-stable): "
        "install it (Debian/Ubuntu: apt-get install chromium)\n"
    )
    assert not out.exists()


def test_animate_refuses_a_spatial_run_without_its_viewer(tmp_path, capsys):
    from uneven.cli import main

    (tmp_path / "run.json").write_text('{"model": "spatial"}')
    assert main(["animate", str(tmp_path), "--format", "mp4"]) == 2
    assert capsys.readouterr().err == (
        f"uneven: error: {tmp_path}: key 'DIR': value '{tmp_path}' is invalid: "
        "a spatial run directory written by `uneven run` (no viewer3d.html in it)\n"
    )


@pytest.mark.slow  # a Chromium start for one refusal
@browser
def test_animate_refuses_a_page_that_is_not_the_viewer(tmp_path, capsys):
    from uneven.cli import main

    (tmp_path / "run.json").write_text('{"model": "spatial"}')
    (tmp_path / "viewer3d.html").write_text("<!DOCTYPE html><title>not a viewer</title><p>edited")
    assert main(["animate", str(tmp_path), "--format", "mp4", "--size", "160x160"]) == 2
    page = tmp_path / "viewer3d.html"
    assert capsys.readouterr().err == (
        f"uneven: error: {page}: key 'viewer3d.html': value '<damaged>' is invalid: a 3D viewer page as "
        "`uneven run` writes it (in Chromium: no window.unevenViewer3d; rerun the scenario)\n"
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.json", "viewer3d.html"]
