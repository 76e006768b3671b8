"""Files a scenario names: built-in scenarios, robot files and input files, resolved relative to the scenario."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from uneven.core import config as cfg
from uneven.core import files
from uneven.core.errors import FileSyntaxError, InputError, UnknownNameError
from uneven.model.robot import Robot, builtin_robots, load_robot


def scenario_dir(source: cfg.Source) -> Path | None:
    """The directory of the scenario file (None for a scenario not read from a file)."""
    label = cfg.where(source, "robot")
    return Path(label).parent if Path(label).is_file() else None


def load_named_robot(source: cfg.Source, ref: str) -> Robot:
    """A built-in robot or a robot TOML file (relative to the scenario file)."""
    path = robot_path(ref, source)
    if ref.endswith(".urdf") or ref.startswith("example-robot-data:"):
        expected = (
            "a robot TOML file or built-in robot; a URDF needs its chain: "
            "robot = { urdf = ..., contact = FRAME, joints = [J1, ...] }"
        )
        raise cfg.fail(source, "robot", ref, expected)
    try:
        return load_robot(path)
    except UnknownNameError as exc:
        raise cfg.fail(source, "robot", ref, f"a built-in robot ({', '.join(exc.known)}) or a robot file") from None
    except FileSyntaxError as exc:
        raise FileSyntaxError(
            exc.source,
            exc.line,
            exc.column,
            f"{exc.problem} (the robot file of key 'robot' in {cfg.where(source, 'robot')})",
        ) from None
    except InputError as exc:
        if exc.key != "<file>":
            raise  # the robot file itself is invalid: the error names that file
        known = ", ".join(builtin_robots())
        why = exc.expected.removeprefix("a robot file: ")
        expected = f"a built-in robot ({known}) or a readable robot file (looked for {path}: {why})"
        raise cfg.fail(source, "robot", ref, expected) from None


def robot_path(ref: str, source: cfg.Source) -> str:
    """A robot path is relative to the scenario file that names it."""
    label = cfg.where(source, "robot")
    if ref.endswith(".toml") and not Path(ref).is_absolute() and Path(label).is_file():
        return str(Path(label).parent / ref)
    return ref


def reference_dir(source: cfg.Source, key: str) -> Path:
    """Where a relative path named by ``key`` starts: the scenario file's directory (the current one with --set)."""
    origin = Path(cfg.where(source, key))
    return origin.parent.resolve() if origin.is_file() else Path.cwd()


def input_file(source: cfg.Source, key: str, ref: str) -> str:
    """An existing file named by ``key``: relative to the scenario file (to the current directory with --set)."""
    origin = cfg.where(source, key)
    path = Path(ref).expanduser()
    if not path.is_absolute() and Path(origin).is_file():
        path = Path(origin).parent / path
    if not path.is_file():
        what = files.is_special(path)
        found = f"; it is {what}" if what else ("; it is a directory" if path.is_dir() else "")
        raise InputError(origin, key, ref, f"an existing file (looked for {path.resolve()}{found})")
    return str(path.resolve())


def builtin_scenarios() -> list[str]:
    """Names of the scenarios shipped with the package."""
    files = resources.files("uneven.scenarios").iterdir()
    return sorted(p.name.removesuffix(".toml") for p in files if p.name.endswith(".toml"))
