"""URDF files of the ``example-robot-data`` package, found from its installed files (no Python module needed).

``example-robot-data`` 6 ships the robot files only (its Python loaders moved
to ``example-robot-data-loaders``); 5 ships both. Either way the files are
installed under ``share/example-robot-data/robots/`` of the package's prefix,
and the package's own file list (:func:`importlib.metadata.files`) says
where. ``example-robot-data:NAME`` is the URDF :data:`ROBOTS` names for
``NAME`` (the loaders' paths, for the legged robots and humanoids); if the
loaders happen to be installed, their other robots are known too.
"""

from __future__ import annotations

import functools
import os
from importlib import metadata
from pathlib import Path

#: the distribution holding the robot files
DISTRIBUTION = "example-robot-data"
#: where the robot files are, inside the distribution's prefix
ROBOTS_DIR = "share/example-robot-data/robots/"
#: NAME -> URDF path below :data:`ROBOTS_DIR` (as example-robot-data's loaders name them)
ROBOTS = {
    "a1": "a1_description/urdf/a1.urdf",
    "alexander": "alexander_description/urdf/alexander_v1.lowerBodyOnly.urdf",
    "anymal": "anymal_b_simple_description/robots/anymal.urdf",
    "anymal_c": "anymal_c_simple_description/urdf/anymal.urdf",
    "b1": "b1_description/urdf/b1.urdf",
    "bolt": "bolt_description/robots/bolt.urdf",
    "double_pendulum": "double_pendulum_description/urdf/double_pendulum.urdf",
    "g1": "g1_description/urdf/g1_29dof_rev_1_0.urdf",
    "go1": "go1_description/urdf/go1.urdf",
    "go2": "go2_description/urdf/go2.urdf",
    "human": "human_description/robots/human.urdf",
    "hyq": "hyq_description/robots/hyq_no_sensors.urdf",
    "icub": "icub_description/robots/icub.urdf",
    "icub_reduced": "icub_description/robots/icub_reduced.urdf",
    "laikago": "laikago_description/urdf/laikago.urdf",
    "quadruped": "quadruped_description/urdf/quadruped.urdf",
    "romeo": "romeo_description/urdf/romeo.urdf",
    "simple_humanoid": "simple_humanoid_description/urdf/simple_humanoid.urdf",
    "solo12": "solo_description/robots/solo12.urdf",
    "solo8": "solo_description/robots/solo.urdf",
    "talos": "talos_data/robots/talos_reduced.urdf",
    "talos_full": "talos_data/robots/talos_full_v2.urdf",
    "talos_legs": "talos_data/robots/talos_reduced.urdf",
}


class NotInstalled(LookupError):
    """``example-robot-data`` is not installed (or holds no robot files)."""


@functools.lru_cache(maxsize=1)
def robots_root() -> Path:
    """The installed ``.../share/example-robot-data/robots`` directory.

    Raises:
        NotInstalled: the distribution is not installed, or lists no robot files.
    """
    try:
        files = metadata.files(DISTRIBUTION)
    except metadata.PackageNotFoundError:
        raise NotInstalled(DISTRIBUTION) from None
    for entry in files or ():
        text = entry.as_posix()
        at = text.find(ROBOTS_DIR)
        if at >= 0 and text.endswith(".urdf"):
            located = Path(os.path.normpath(entry.locate()))
            depth = text[at + len(ROBOTS_DIR) :].count("/") + 1
            return located.parents[depth - 1]
    raise NotInstalled(DISTRIBUTION)


def known_robots() -> dict[str, str]:
    """NAME -> path below the robots directory, of every robot whose URDF is installed."""
    root = robots_root()
    table = dict(ROBOTS)
    try:  # the optional loaders name more robots; their table is only read, never required
        from example_robot_data.robots_loader import ROBOTS as LOADERS  # type: ignore[import-not-found]

        for name, loader in LOADERS.items():
            if getattr(loader, "urdf_filename", None):
                path = os.path.join(loader.path, loader.urdf_subpath, loader.urdf_filename)
                table.setdefault(name, os.path.normpath(path))
    except Exception:  # noqa: BLE001 - a broken optional package must not hide the data files
        pass
    return {name: rel for name, rel in sorted(table.items()) if (root / rel).is_file()}


def urdf_path(name: str) -> Path | None:
    """The URDF file of ``example-robot-data:NAME``, or None if no such robot is installed.

    Raises:
        NotInstalled: the distribution is not installed.
    """
    rel = known_robots().get(name)
    return None if rel is None else robots_root() / rel


def srdf_and_posture(name: str) -> tuple[Path | None, str | None]:
    """The SRDF of ``example-robot-data:NAME`` (reference configurations) and its reference posture's name.

    From the loaders when they are installed; else the data package's layout:
    ``<robot package>/srdf/<prefix>.srdf`` (e.g. ``talos_data/srdf/talos.srdf``), posture
    ``half_sitting`` (the loaders' default).

    Raises:
        NotInstalled: the distribution is not installed.
    """
    root = robots_root()
    rel = known_robots().get(name)
    if rel is None:
        return None, None
    package = rel.split("/", 1)[0]
    candidates, posture = [f"{package.split('_')[0]}.srdf"], "half_sitting"
    subdir = "srdf"
    try:
        from example_robot_data.robots_loader import ROBOTS as LOADERS  # type: ignore[import-not-found]

        loader = LOADERS.get(name)
        if loader is not None:
            candidates.insert(0, getattr(loader, "srdf_filename", "") or "")
            subdir = getattr(loader, "srdf_subpath", "srdf") or "srdf"
            posture = getattr(loader, "ref_posture", posture)
    except Exception:  # noqa: BLE001 - a broken optional package must not hide the data files
        pass
    for fname in candidates:
        if fname and (root / package / subdir / fname).is_file():
            return root / package / subdir / fname, posture
    return None, None
