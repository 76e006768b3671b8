"""A headless Chromium driven over the DevTools protocol on a pipe: a page opened offline, its screenshots.

``uneven animate`` of a spatial run captures the run's own ``viewer3d.html``
frame by frame with it (the scene is rendered once, by the viewer; WebGL runs
on SwiftShader, so no GPU is needed). The browser is Debian's ``chromium`` (or
any Chromium or Chrome on ``PATH``); it is started with
``--remote-debugging-pipe`` (the protocol's JSON messages, NUL-terminated, on
file descriptors 3 and 4), so no port is opened and no WebSocket client is
needed. The network is switched off before the page loads.
"""

from __future__ import annotations

import io
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from uneven.core.errors import UnevenError

#: executables looked for on PATH, in order
NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
INSTALL_HINT = (
    "headless Chromium is needed to capture the 3D viewer and none is on PATH "
    f"({', '.join(NAMES)}): install it (Debian/Ubuntu: apt-get install chromium)"
)
FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--hide-scrollbars",
    "--mute-audio",
    "--force-device-scale-factor=1",
    "--remote-debugging-pipe",
)
#: seconds a DevTools command may take before the browser is given up [s]
TIMEOUT = 120.0


class BrowserError(UnevenError):
    """Chromium is missing, did not start, or the page failed in it; the message says which, in one line."""


def find_chromium() -> str:
    """The path of a Chromium executable on PATH.

    Raises:
        BrowserError: none is installed (the message says how to install one).
    """
    for name in NAMES:
        path = shutil.which(name)
        if path:
            return path
    raise BrowserError(INSTALL_HINT)


class Browser:
    """One headless Chromium with one page, over the DevTools pipe; a context manager that ends the browser.

    Args:
        width: viewport width [px].
        height: viewport height [px].
    """

    def __init__(self, width: int, height: int) -> None:
        executable = find_chromium()
        self.profile = tempfile.mkdtemp(prefix="uneven-chromium-")
        to_browser_r, self._to_browser = os.pipe()
        self._from_browser, from_browser_w = os.pipe()
        # the protocol's pipe is the browser's fds 3 (commands in) and 4 (replies out): a small Python
        # trampoline places them there and becomes the browser (no shell: POSIX sh places fds 0-9 only)
        place = (
            "import fcntl, os, sys; a, b = (fcntl.fcntl(int(fd), fcntl.F_DUPFD, 5) for fd in sys.argv[1:3]); "
            "[os.close(int(fd)) for fd in sys.argv[1:3]]; os.dup2(a, 3); os.dup2(b, 4); os.close(a); os.close(b); "
            "os.execv(sys.argv[3], sys.argv[3:])"
        )
        command = [executable, *FLAGS, f"--user-data-dir={self.profile}", f"--window-size={width},{height}"]
        try:
            self.proc = subprocess.Popen(
                [
                    sys.executable,
                    "-I",
                    "-S",
                    "-c",
                    place,
                    str(to_browser_r),
                    str(from_browser_w),
                    *command,
                    "about:blank",
                ],
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                pass_fds=(to_browser_r, from_browser_w),
            )
        except OSError as exc:
            os.close(self._to_browser)
            os.close(self._from_browser)
            shutil.rmtree(self.profile, ignore_errors=True)
            raise BrowserError(f"cannot start {executable}: {exc.strerror or exc}") from None
        finally:
            os.close(to_browser_r)
            os.close(from_browser_w)
        self._buffer = b""
        self._next_id = 0
        self.events: list[dict] = []
        self.session: str | None = None
        try:
            target = self.call("Target.createTarget", url="about:blank")["targetId"]
            self.session = self.call("Target.attachToTarget", targetId=target, flatten=True)["sessionId"]
            for domain in ("Page", "Runtime", "Network"):
                self.call(f"{domain}.enable")
            self.call(
                "Network.emulateNetworkConditions", offline=True, latency=0, downloadThroughput=-1, uploadThroughput=-1
            )
            self.call(
                "Emulation.setDeviceMetricsOverride", width=width, height=height, deviceScaleFactor=1, mobile=False
            )
        except BaseException:
            self.close()
            raise

    def __enter__(self) -> Browser:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _receive(self, deadline: float, waiting_for: str) -> dict:
        import select

        while b"\0" not in self._buffer:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self._from_browser], [], [], left)[0]:
                raise BrowserError(f"Chromium did not answer {waiting_for} within {TIMEOUT:g} s")
            chunk = os.read(self._from_browser, 1 << 20)
            if not chunk:
                raise BrowserError(f"Chromium ended (exit status {self.proc.poll()})")
            self._buffer += chunk
        message, self._buffer = self._buffer.split(b"\0", 1)
        return json.loads(message)

    def call(self, method: str, **params: Any) -> dict:
        """Send one DevTools command (to the page once attached) and return its result."""
        self._next_id += 1
        message = {"id": self._next_id, "method": method, "params": params}
        if self.session is not None:
            message["sessionId"] = self.session
        try:
            os.write(self._to_browser, json.dumps(message).encode() + b"\0")
        except BrokenPipeError:
            raise BrowserError(f"Chromium ended (exit status {self.proc.poll()})") from None
        deadline = time.monotonic() + TIMEOUT
        while True:
            reply = self._receive(deadline, method)
            if reply.get("id") == self._next_id:
                if "error" in reply:
                    raise BrowserError(f"Chromium refused {method}: {reply['error'].get('message', reply['error'])}")
                return reply["result"]
            self.events.append(reply)

    def wait_for(self, method: str) -> dict:
        """The first event ``method`` (already received or next)."""
        for event in self.events:
            if event.get("method") == method:
                return event
        deadline = time.monotonic() + TIMEOUT
        while True:
            event = self._receive(deadline, f"(waiting for {method})")
            self.events.append(event)
            if event.get("method") == method:
                return event

    def navigate(self, path: Path, settle: bool = True) -> None:
        """Load the page at ``path`` (file system, offline); with ``settle``, wait until it has drawn twice."""
        self.events.clear()
        self.call("Page.navigate", url=Path(path).resolve().as_uri())
        self.wait_for("Page.loadEventFired")
        if settle:
            self.js("new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")

    def js(self, expression: str) -> Any:
        """The value of a JavaScript expression in the page (promises awaited)."""
        out = self.call("Runtime.evaluate", expression=expression, returnByValue=True, awaitPromise=True)
        if "exceptionDetails" in out:
            details = out["exceptionDetails"]
            text = details.get("exception", {}).get("description") or details.get("text", "")
            raise BrowserError(f"the page failed: {text.splitlines()[0] if text else details}")
        return out["result"].get("value")

    def errors(self) -> list[str]:
        """Uncaught exceptions the page threw, one line each."""
        return [
            (e["params"]["exceptionDetails"].get("exception", {}).get("description") or "").split("\n")[0]
            for e in self.events
            if e.get("method") == "Runtime.exceptionThrown"
        ]

    def screenshot(self) -> np.ndarray:
        """The viewport as RGB pixels (height, width, 3) of ``uint8``."""
        import base64

        from PIL import Image

        png = base64.b64decode(self.call("Page.captureScreenshot", format="png")["data"])
        with Image.open(io.BytesIO(png)) as image:
            return np.asarray(image.convert("RGB"))

    def close(self) -> None:
        """End the browser and remove its profile."""
        for name in ("_to_browser", "_from_browser"):
            fd = getattr(self, name, -1)
            setattr(self, name, -1)  # closed once: the number may be reused by another file
            if fd >= 0:
                os.close(fd)
        proc = getattr(self, "proc", None)
        if proc is not None and proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        shutil.rmtree(self.profile, ignore_errors=True)
