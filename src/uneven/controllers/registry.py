"""The controller family: ``controller.type`` -> its :class:`~uneven.controllers.base.ControllerType`.

A built-in controller is one module in this package that defines ``TYPE``
(its keys with units and defaults, a factory, optionally a ``resolve`` for
computed defaults) and one line in :data:`MODULES`. A controller outside the
package is named by a spec (:mod:`uneven.controllers.plugins`): ``PATH.py:NAME``,
``MODULE:NAME``, or the name of an entry point in the group ``uneven.controllers``.
:data:`RESOLVERS` holds one resolver per spec form, tried in order;
:func:`controller_type` is the one lookup the scenario parser, the builder,
``uneven keys`` and ``uneven compare`` use.
"""

from __future__ import annotations

from collections.abc import Callable
from importlib import import_module
from pathlib import Path
from typing import NamedTuple

from uneven.controllers import plugins
from uneven.controllers.base import ControllerType
from uneven.core.fields import FieldProblem

#: every controller's module, in the order ``uneven keys`` lists them; a member may live in a higher layer
#: (``mpc`` solves an optimal-control problem, so it is in :mod:`uneven.ocp`): the registry loads it by name
MODULES = (
    "uneven.controllers.inertial_coupling",
    "uneven.controllers.com_knee",
    "uneven.controllers.inertial_coupling_qp",
    "uneven.controllers.joint_pd",
    "uneven.controllers.wbc_qp",
    "uneven.ocp.mpc",
)

#: the type a scenario gets when its ``[controller]`` table is empty or absent
DEFAULT_TYPE = "inertial-coupling-qp"


def _load() -> dict[str, ControllerType]:
    types = [import_module(name).TYPE for name in MODULES]
    return {t.name: t for t in types}


#: controller.type -> its type (the built-ins)
CONTROLLER_TYPES: dict[str, ControllerType] = _load()


class Resolver(NamedTuple):
    """One form of ``controller.type``.

    Attributes:
        form: the form, for messages (``PATH.py:NAME``).
        matches: whether a spec has this form.
        canonical: the spec as ``run.json`` records it and any worker can load it (a path made absolute,
            relative to the given directory); no import.
        load: the type of a canonical spec.
    """

    form: str
    matches: Callable[[str], bool]
    canonical: Callable[[str, Path | None], str]
    load: Callable[[str], ControllerType]


def _same(spec: str, base_dir: Path | None) -> str:
    return spec


def _entry_point(spec: str) -> ControllerType:
    return plugins.load_entry_point(plugins.entry_points()[spec])


#: the spec forms, tried in this order (a built-in name wins over an entry point of the same name; the two
#: forms with a colon are told by their text alone, before the installed distributions are looked at)
RESOLVERS = (
    Resolver("a built-in type", lambda s: s in CONTROLLER_TYPES, _same, lambda s: CONTROLLER_TYPES[s]),
    Resolver("PATH.py:NAME", plugins.is_file_spec, plugins.file_canonical, plugins.load_file),
    Resolver("MODULE:NAME", plugins.is_module_spec, _same, plugins.load_module),
    Resolver(
        f"an entry point of group {plugins.ENTRY_POINT_GROUP}",
        lambda s: s in plugins.entry_points(),
        _same,
        _entry_point,
    ),
)


def _resolver(spec: str) -> Resolver:
    if isinstance(spec, str):
        for r in RESOLVERS:
            if r.matches(spec):
                return r
    raise FieldProblem("type", spec, expected_types())


def expected_types() -> str:
    """What ``controller.type`` may be, in words (the built-ins, the installed entry points, the plug-in forms)."""
    names = [*CONTROLLER_TYPES, *(n for n in plugins.entry_points() if n not in CONTROLLER_TYPES)]
    return (
        f"one of: {', '.join(repr(n) for n in names)}; or a controller of your own: "
        f"'PATH.py:NAME' (relative to the scenario file), 'MODULE:NAME', or an entry point of group "
        f"{plugins.ENTRY_POINT_GROUP}"
    )


def canonical(spec: str, base_dir: Path | None = None) -> str:
    """``spec`` as recorded and sent to workers: a ``PATH.py:NAME`` with its path absolute.

    A relative path starts from ``base_dir`` (default: the current directory); any other form is unchanged.

    Raises:
        FieldProblem: on key ``type``: ``spec`` has none of the forms.
    """
    return _resolver(spec).canonical(spec, base_dir)


def controller_type(spec: str, base_dir: Path | None = None) -> ControllerType:
    """The type named by ``spec`` (a built-in or a plug-in; see the module docstring), its name canonical.

    Raises:
        FieldProblem: on key ``type``, one line: no such type, file or attribute, an import that failed,
            or an object that is not a controller.
    """
    resolver = _resolver(spec)
    try:
        return resolver.load(resolver.canonical(spec, base_dir))
    except FieldProblem as exc:  # the value as given; the message names the absolute path
        raise FieldProblem("type", spec, exc.expected) from None


def registered() -> list[str]:
    """The built-in types, then the installed entry points (``--controllers all``, ``uneven keys``)."""
    return [*CONTROLLER_TYPES, *(n for n in plugins.entry_points() if n not in CONTROLLER_TYPES)]
