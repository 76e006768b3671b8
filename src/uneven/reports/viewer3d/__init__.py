"""The 3D replay of a spatial run: one self-contained HTML page (three.js), opened from the file system offline.

:func:`write_viewer3d` writes the page of a :class:`~uneven.reports.viewer3d.scene.Scene3D`:
the shapes (URDF visual meshes, decimated), their pose at every frame, the
overlays (CoM and its ground projection, each foot's contact force and CoP),
the events, a time slider, play/pause/speed and a camera that orbits
(three.js's ``OrbitControls``). The page embeds ``viewer3d.js``, the bundle of
``web/main.js`` with three.js (built by ``scripts/build-viewer3d.sh``), and the
run's data as JSON; it loads nothing else.
"""

from __future__ import annotations

import re
from importlib import resources
from pathlib import Path

from uneven.core import textsafe
from uneven.reports.viewer3d.scene import Arrow, Overlay, Scene3D, geometry_with_fallback, scene_from_pinocchio

__all__ = [
    "Arrow",
    "Overlay",
    "Scene3D",
    "document",
    "geometry_with_fallback",
    "scene_from_pinocchio",
    "write_viewer3d",
]


#: JSON safe inside an HTML ``<script>`` element (the one rule of :mod:`uneven.core.textsafe`)
script_json = textsafe.script_json


def document(scene: Scene3D, title: str) -> str:
    """The HTML page of ``scene`` titled ``title`` (escaped for HTML; shown as text in the page)."""
    folder = resources.files("uneven.reports.viewer3d")
    template = folder.joinpath("viewer3d.html").read_text(encoding="utf-8")
    bundle = folder.joinpath("viewer3d.js").read_text(encoding="utf-8")
    if "</script" in bundle.lower():
        raise RuntimeError("viewer3d.js contains '</script': rebuild it")  # a packaging defect, not a user error
    fill = {
        "__UNEVEN_TITLE__": textsafe.html_text(title),
        "__UNEVEN_DATA__": script_json(scene.payload(title)),
        "__UNEVEN_SCRIPT__": bundle,
    }
    # one pass over the template: a placeholder's text inside a title or name is never substituted again
    return re.sub("|".join(re.escape(k) for k in fill), lambda m: fill[m[0]], template)


def write_viewer3d(scene: Scene3D, path: Path | str, title: str) -> int:
    """Write the page to ``path``; returns its size [bytes]."""
    text = document(scene, title)
    Path(path).write_text(text, encoding="utf-8")
    return len(text.encode("utf-8"))
