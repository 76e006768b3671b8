"""Controllers from outside the package: a module attribute, a ``.py`` file, or an entry point.

A plug-in is a :class:`~uneven.controllers.base.ControllerType` (keys, a
factory, optionally ``resolve``: the built-ins' own interface) or a controller
class, found by one of three spec forms (:mod:`uneven.controllers.registry`
tries them in turn):

- ``PATH.py:NAME``: attribute ``NAME`` of the Python file ``PATH`` (relative to
  the scenario file, or to the current directory when given with ``--set`` or
  on the command line); the file is imported on its own, once per process (again
  when it changes), as module ``uneven_plugin_<stem>_<hash of its path>``;
- ``MODULE:NAME``: attribute ``NAME`` of an importable module (a package on
  ``sys.path``/``PYTHONPATH``);
- ``NAME``: an entry point ``NAME`` in the group ``uneven.controllers`` of an
  installed distribution (``[project.entry-points."uneven.controllers"]``),
  whose object is one of the two above.

A controller class has a ``compute(ControlInput) -> ControlOutput`` method and
is built as ``cls(keys, context)`` (the resolved ``[controller]`` table and the
:class:`~uneven.controllers.base.ControllerContext`); its keys are its
``KEYS`` (a mapping of key name to :class:`~uneven.core.fields.Field`, default
none), its computed defaults its ``resolve(keys, context)`` (a static or class
method; default: none), the kinds of model it serves its ``MODELS`` (default
``("planar",)``), its summary the first line of its docstring.

Every problem is a :class:`~uneven.core.fields.FieldProblem` on key ``type``
with one line: the file missing, no such attribute, not a controller, or the
exception the import raised (its first line, with the line of the file).
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.metadata
import importlib.util
import inspect
import re
import sys
import threading
import traceback
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from types import ModuleType
from typing import Any

from uneven.controllers.base import ControllerType
from uneven.core.fields import Field, FieldProblem

#: the entry-point group of installed controller plug-ins
ENTRY_POINT_GROUP = "uneven.controllers"

_IDENT = r"[A-Za-z_]\w*"
_DOTTED = rf"{_IDENT}(?:\.{_IDENT})*"
MODULE_SPEC = re.compile(rf"^({_DOTTED}):({_DOTTED})$")

_files: dict[Path, tuple[tuple[int, int], ModuleType]] = {}
_lock = threading.RLock()


def _split(spec: str) -> tuple[str, str]:
    where, _, attr = spec.rpartition(":")
    return where, attr


def is_file_spec(spec: str) -> bool:
    """``PATH.py:NAME``."""
    where, attr = _split(spec)
    return where.endswith(".py") and re.fullmatch(_DOTTED, attr) is not None


def is_module_spec(spec: str) -> bool:
    """``MODULE:NAME`` (dotted names)."""
    return MODULE_SPEC.match(spec) is not None


def file_canonical(spec: str, base_dir: Path | None) -> str:
    """The spec with its file's path absolute (relative paths from ``base_dir``, default the current directory)."""
    where, attr = _split(spec)
    path = Path(where).expanduser()
    if not path.is_absolute():
        path = (base_dir or Path.cwd()) / path
    return f"{path.resolve()}:{attr}"


def load_file(spec: str) -> ControllerType:
    """The controller named by a canonical ``PATH.py:NAME`` spec."""
    where, attr = _split(spec)
    path = Path(where)
    if not path.is_file():
        raise FieldProblem("type", spec, f"a controller in an existing Python file (there is no file {path})")
    module = _import_file(spec, path)
    return adapt(spec, _attribute(spec, module, attr, str(path)), f"{attr} in {path}")


def load_module(spec: str) -> ControllerType:
    """The controller named by a ``MODULE:NAME`` spec."""
    name, attr = _split(spec)
    try:
        module = importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if exc.name is not None and (name == exc.name or name.startswith(exc.name + ".")):
            raise FieldProblem(
                "type",
                spec,
                f"a controller in an importable module (no module named {exc.name!r} on sys.path; install its "
                "package or add its directory to PYTHONPATH)",
            ) from None
        raise FieldProblem("type", spec, _import_failure(f"module {name}", exc, None)) from None
    except Exception as exc:  # noqa: BLE001 - the user's module: its error in one line
        raise FieldProblem("type", spec, _import_failure(f"module {name}", exc, None)) from None
    return adapt(spec, _attribute(spec, module, attr, f"module {name}"), f"{attr} in module {name}")


_entry_points: dict[tuple[str, ...], dict[str, importlib.metadata.EntryPoint]] = {}


def entry_points() -> dict[str, importlib.metadata.EntryPoint]:
    """The installed entry points of :data:`ENTRY_POINT_GROUP`, by name (the first of a name wins).

    Scanning the installed distributions takes tens of milliseconds: the result is kept per ``sys.path``.
    """
    key = tuple(sys.path)
    if key not in _entry_points:
        found: dict[str, importlib.metadata.EntryPoint] = {}
        for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
            found.setdefault(ep.name, ep)
        _entry_points[key] = found
    return _entry_points[key]


def load_entry_point(ep: importlib.metadata.EntryPoint) -> ControllerType:
    """The controller of an installed entry point, named by the entry point's name."""
    where = f"entry point {ep.name!r} ({ep.value}) of group {ENTRY_POINT_GROUP}"
    try:
        obj = ep.load()
    except Exception as exc:  # noqa: BLE001 - the user's package: its error in one line
        raise FieldProblem("type", ep.name, _import_failure(where, exc, None)) from None
    return adapt(ep.name, obj, where)


def adapt(name: str, obj: Any, where: str) -> ControllerType:
    """``obj`` (a ControllerType or a controller class) as a ControllerType named ``name``, its keys checked."""
    if isinstance(obj, ControllerType):
        _check_keys(name, obj.keys, where)
        return replace(obj, name=name)
    if inspect.isclass(obj) and callable(getattr(obj, "compute", None)):
        keys = getattr(obj, "KEYS", {})
        _check_keys(name, keys, where)
        doc = inspect.getdoc(obj) or ""
        summary = doc.strip().splitlines()[0] if doc.strip() else f"{obj.__name__} (a plug-in)"
        resolve = getattr(obj, "resolve", None)

        def make(c: dict[str, Any], ctx: Any) -> Any:
            return obj(c, ctx)

        models = tuple(getattr(obj, "MODELS", ("planar",)))
        if resolve is None:
            return ControllerType(name, summary, dict(keys), make, models=models)
        return ControllerType(name, summary, dict(keys), make, resolve, models)
    kind = "a class without a compute method" if inspect.isclass(obj) else f"an object of type {type(obj).__name__}"
    raise FieldProblem(
        "type",
        name,
        f"a ControllerType or a controller class (with compute(inp) -> ControlOutput); {where} is {kind}",
    )


def _check_keys(name: str, keys: Any, where: str) -> None:
    if not isinstance(keys, Mapping):
        raise FieldProblem(
            "type",
            name,
            f"keys as a mapping of key name to uneven.core.fields.Field; {where} has a {type(keys).__name__}",
        )
    for key, f in keys.items():
        if not isinstance(key, str) or re.fullmatch(_IDENT, key) is None or key == "type":
            raise FieldProblem("type", name, f"key names that are identifiers other than 'type'; {where} has {key!r}")
        if not isinstance(f, Field):
            raise FieldProblem(
                "type",
                name,
                f"each key declared as an uneven.core.fields.Field; {where} declares {key!r} as a {type(f).__name__}",
            )


def _attribute(spec: str, module: ModuleType, attr: str, where: str) -> Any:
    obj: Any = module
    for part in attr.split("."):
        if not hasattr(obj, part):
            names = sorted(n for n, v in vars(module).items() if not n.startswith("_") and _looks_like_controller(v))
            known = f" (controllers there: {', '.join(names)})" if names else ""
            raise FieldProblem("type", spec, f"an attribute of {where}; it has no {attr!r}{known}")
        obj = getattr(obj, part)
    return obj


def _looks_like_controller(v: Any) -> bool:
    return isinstance(v, ControllerType) or (inspect.isclass(v) and callable(getattr(v, "compute", None)))


def _import_file(spec: str, path: Path) -> ModuleType:
    """Import ``path`` as its own module, once per process while the file is unchanged (thread-safe)."""
    st = path.stat()
    stamp = (st.st_mtime_ns, st.st_size)
    with _lock:
        cached = _files.get(path)
        if cached is not None and cached[0] == stamp:
            return cached[1]
        digest = hashlib.sha1(str(path).encode()).hexdigest()[:10]
        stem = re.sub(r"\W", "_", path.stem)
        name = f"uneven_plugin_{stem}_{digest}"
        loader_spec = importlib.util.spec_from_file_location(name, path)
        if loader_spec is None or loader_spec.loader is None:
            raise FieldProblem("type", spec, f"a controller in an importable Python file ({path} cannot be imported)")
        module = importlib.util.module_from_spec(loader_spec)
        sys.modules[name] = module  # dataclasses and pickling look the module up by name
        try:
            loader_spec.loader.exec_module(module)
        except BaseException as exc:
            sys.modules.pop(name, None)
            if not isinstance(exc, Exception):
                raise
            raise FieldProblem("type", spec, _import_failure(str(path), exc, path)) from None
        _files[path] = (stamp, module)
        return module


def _import_failure(where: str, exc: BaseException, path: Path | None) -> str:
    """``an importable controller (importing WHERE raised E: first line, at FILE line N)``."""
    text = exc.msg if isinstance(exc, SyntaxError) else str(exc)  # str() of a SyntaxError repeats file and line
    lines = str(text).strip().splitlines()
    first = f"{type(exc).__name__}: {lines[0]}" if lines else type(exc).__name__
    frames = traceback.extract_tb(exc.__traceback__)
    mine = [f for f in frames if path is not None and Path(f.filename) == path] or frames[-1:]
    at = ""
    if isinstance(exc, SyntaxError) and exc.lineno is not None:
        at = f", at {Path(exc.filename or str(path)).name} line {exc.lineno}"
    elif mine:
        at = f", at {Path(mine[-1].filename).name} line {mine[-1].lineno}"
    return f"an importable controller (importing {where} raised {first}{at})"
