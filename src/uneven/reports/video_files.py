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
#: bounds of --speed: simulated seconds per second of video [-]
SPEED_RANGE = (0.01, 100.0)
#: cameras of a spatial run's video: the viewer's, or the viewer's turning about the vertical through its target
CAMERAS = ("fixed", "orbit")
#: default turn of the orbiting camera over the whole video [deg], and its bounds
DEFAULT_ORBIT_DEG, ORBIT_RANGE = 360.0, (-3600.0, 3600.0)
#: default size of a spatial run's video [px] (width, height), and the bounds of each side (multiples of 16)
DEFAULT_SIZE, SIZE_RANGE = (960, 720), (160, 3840)


#: bytes searched for :data:`MARKER` at each end of a video [bytes]
SEARCHED = 1 << 20


def written_by_uneven(path: Path) -> bool:
    """Whether ``path`` is a GIF or MP4 this module wrote: a regular file, a GIF or MP4 header, and :data:`MARKER`.

    The GIF comment comes first, the MP4 metadata at either end, so the first
    and last :data:`SEARCHED` bytes are read (never the whole file, never a FIFO
    or device). A text file that merely contains the marker phrase is not a video.
    """
    import os
    import stat

    try:
        st = os.lstat(path)
        if not stat.S_ISREG(st.st_mode):
            return False
        with open(path, "rb") as f:
            head = f.read(SEARCHED)
            f.seek(max(0, st.st_size - SEARCHED))
            tail = f.read(SEARCHED)
    except OSError:
        return False
    video = head[:6] in (b"GIF87a", b"GIF89a") or head[4:8] == b"ftyp"
    return video and (MARKER.encode() in head or MARKER.encode() in tail)
