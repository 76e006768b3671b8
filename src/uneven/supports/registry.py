"""The support family: ``support.type`` -> its module's :class:`SupportType`.

A new support is one module in this package that defines ``TYPE`` (its keys
with units and defaults, and a factory from the resolved ``[support]`` table)
and one line in :data:`MODULES`. ``uneven keys`` lists every type's keys;
:func:`make_support` builds from here.
"""

from __future__ import annotations

from collections.abc import Mapping
from importlib import import_module
from typing import Any

from uneven.supports.base import Support, SupportType

#: every support's module in this package, in the order ``uneven keys`` lists them
MODULES = (
    "rotating_surface",
    "jointed_toe",
    "spatial.board",
    "spatial.toes",
    "spatial.deck",
)


def _load() -> dict[str, SupportType]:
    types = [import_module(f"uneven.supports.{name}").TYPE for name in MODULES]
    return {t.name: t for t in types}


#: support.type -> its type
SUPPORT_TYPES: dict[str, SupportType] = _load()


def make_support(resolved: Mapping[str, Any]) -> Support:
    """The support object of a resolved ``[support]`` table."""
    return SUPPORT_TYPES[resolved["type"]].make(dict(resolved))
