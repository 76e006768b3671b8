"""A spatial run's video: the run's own ``viewer3d.html`` captured frame by frame by headless Chromium.

The scene is rendered once, by the viewer (three.js on SwiftShader's software
WebGL): ``uneven animate DIR`` on a spatial run opens ``DIR/viewer3d.html``
offline in Chromium (:mod:`uneven.reports.chromium`) at the video's size, with
the page's own playback loop stopped, and for each frame sets the time through
the page's ``window.unevenViewer3d`` (``setTime``, ``orbit``) and takes a
screenshot of the page: the title, the 3D scene, the time slider as the
progress bar and the time. The play button, the speed menu and the list of
events are hidden (a video has no use for them). The frames are encoded as the
planar animation's are (:func:`uneven.reports.animate.encode_video`).
"""

from __future__ import annotations

import json
import math
import tempfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from uneven.core.errors import InputError
from uneven.core.files import read_input
from uneven.reports.animate import encode_video, frame_times
from uneven.reports.chromium import Browser, BrowserError, find_chromium
from uneven.reports.video_files import DEFAULT_FPS, DEFAULT_ORBIT_DEG, DEFAULT_SIZE

PAGE = "viewer3d.html"
#: run before the page's own scripts: no playback loop (each frame is drawn by setTime), so the capture alone
#: drives what is shown
STOP_PLAYBACK = "window.requestAnimationFrame = () => 0;"
#: the page as a video shows it: no play button, speed menu nor events list (a video has no use for them), the
#: title on one line, the scene as tall as the frame leaves it (also in a small frame)
VIDEO_STYLE = (
    "#play, label:has(#speed), #events { display: none !important; } "
    "header { white-space: nowrap; overflow: hidden; text-overflow: ellipsis; } "
    "#scene { min-height: 0 !important; }"
)
SET_VIDEO_STYLE = (
    "(() => { const s = document.createElement('style'); s.textContent = %s; document.head.appendChild(s); "
    "window.dispatchEvent(new Event('resize')); })()"
)


def read_page(directory: Path) -> bytes:
    """The bytes of ``DIR/viewer3d.html`` (a bounded regular file).

    Raises:
        InputError: the directory has no viewer page, or it is not a regular file within its limit.
    """
    path = Path(directory) / PAGE
    if not path.exists() and not path.is_symlink():
        raise InputError(
            str(directory), "DIR", str(directory), f"a spatial run directory written by `uneven run` (no {PAGE} in it)"
        )
    return read_input(path, PAGE)


class ViewerCapture:
    """The viewer page of a spatial run open in headless Chromium at ``size`` [px]; a context manager.

    Args:
        page: the bytes of a ``viewer3d.html``.
        size: ``(width, height)`` of each frame [px].
        source: the page's path, for messages.
    """

    def __init__(self, page: bytes, size: tuple[int, int], source: str) -> None:
        self.source = source
        self._folder = tempfile.TemporaryDirectory(prefix="uneven-viewer3d-")
        copy = Path(self._folder.name) / PAGE  # the bytes checked above, whatever happens to the run directory
        copy.write_bytes(page)
        try:
            self.browser = Browser(*size)
            self.browser.call("Page.addScriptToEvaluateOnNewDocument", source=STOP_PLAYBACK)
            self.browser.navigate(copy, settle=False)  # no animation frames: setTime draws
            api = "typeof window.unevenViewer3d === 'object' && typeof window.unevenViewer3d.setTime === 'function'"
            if not self.browser.js(api) or self.browser.errors():
                raise InputError(
                    source,
                    PAGE,
                    "<damaged>",
                    f"a 3D viewer page as `uneven run` writes it (in Chromium: {self._problem()}; rerun the scenario)",
                )
            self.browser.js(SET_VIDEO_STYLE % json.dumps(VIDEO_STYLE))
            #: first and last sample's time [s]
            self.start, self.end = (float(self.frame_time(t)) for t in (-1e300, 1e300))
        except BaseException:
            self.close()
            raise

    def _problem(self) -> str:
        errors = self.browser.errors()
        return errors[0][:200] if errors else "no window.unevenViewer3d"

    def frame_time(self, time: float) -> float:
        """Show the sample at or before ``time`` [s] and return its time [s]."""
        return self.browser.js(f"window.unevenViewer3d.setTime({float(time)!r}), window.unevenViewer3d.state().time")

    def frame(self, time: float) -> np.ndarray:
        """The page at simulated time ``time`` [s] (the last sample at or before it), RGB ``(h, w, 3)``."""
        self.browser.js(f"window.unevenViewer3d.setTime({float(time)!r})")
        return self.browser.screenshot()

    def orbit(self, angle: float) -> None:
        """Turn the camera about the vertical through its target by ``angle`` [rad]."""
        self.browser.js(f"window.unevenViewer3d.orbit({float(angle)!r})")

    def frames(self, times: np.ndarray, orbit_rad: float = 0.0) -> Iterator[np.ndarray]:
        """Each time's frame; the camera turns by ``orbit_rad`` [rad] over the frames (the last one short of it)."""
        for k, time in enumerate(times):
            if k and orbit_rad:
                self.orbit(orbit_rad / len(times))
            image = self.frame(time)
            if self.browser.errors():
                raise BrowserError(f"{self.source} failed in Chromium at t = {time:.3f} s: {self._problem()}")
            yield image

    def close(self) -> None:
        """End the browser, remove the page's copy."""
        browser = getattr(self, "browser", None)
        if browser is not None:
            browser.close()
        self._folder.cleanup()

    def __enter__(self) -> ViewerCapture:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def write_spatial_video(
    directory: Path,
    path: Path,
    fmt: str = "mp4",
    fps: float = DEFAULT_FPS,
    speed: float = 1.0,
    camera: str = "fixed",
    orbit_deg: float = DEFAULT_ORBIT_DEG,
    size: tuple[int, int] = DEFAULT_SIZE,
) -> int:
    """Write the video of the spatial run in ``directory``; return its number of frames.

    Args:
        directory: a spatial run directory (has ``viewer3d.html``).
        path: the video file.
        fmt: ``gif`` or ``mp4``.
        fps: frames per second [1/s].
        speed: simulated seconds per second of video [-].
        camera: ``fixed`` (the viewer's camera) or ``orbit`` (turning ``orbit_deg`` over the video).
        orbit_deg: the orbiting camera's turn over the whole video [deg].
        size: ``(width, height)`` of the frames [px].

    Raises:
        BrowserError: no Chromium is installed, or it failed.
        InputError: the page is missing or damaged, or the video would have too many frames.
    """
    page = read_page(directory)
    find_chromium()  # before anything starts: the missing browser is one line
    with ViewerCapture(page, size, str(Path(directory) / PAGE)) as capture:
        times = frame_times(capture.start, capture.end, fps, speed)
        orbit = math.radians(orbit_deg) if camera == "orbit" else 0.0
        return encode_video(capture.frames(times, orbit), path, fmt, fps)
