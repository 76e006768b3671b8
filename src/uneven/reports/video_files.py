"""The video files ``uneven animate`` writes: formats, frame rates, and the marker that proves a file is ours.

No numerical import here: the command line reads these for its help.
"""

from __future__ import annotations

from pathlib import Path

FORMATS = ("gif", "mp4")
#: written into every GIF (comment) and MP4 (metadata) this module writes; --overwrite replaces only such files
MARKER = "written by uneven animate"
#: default frame rate [1/s]
DEFAULT_FPS = 25
#: bounds of --fps [1/s]
FPS_RANGE = (1, 120)


def written_by_uneven(path: Path) -> bool:
    """Whether ``path`` is a GIF or MP4 this module wrote (it carries :data:`MARKER`)."""
    try:
        return MARKER.encode() in Path(path).read_bytes()
    except OSError:
        return False
