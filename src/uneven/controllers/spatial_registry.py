"""The spatial controller family (``model = "spatial"``): ``controller.type`` -> its module's ``TYPE``.

A spatial controller is one module that defines ``TYPE``, a :class:`SpatialControllerType` (its keys with
units and defaults, and a factory from the resolved ``[controller]`` table and the run's setup), and one
line in :data:`MODULES`. ``uneven keys`` lists every type's keys.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from importlib import import_module
from typing import Any

from uneven.core.fields import Field


@dataclass(frozen=True)
class SpatialControllerType:
    """One member of the spatial controller family.

    Attributes:
        name: the ``controller.type`` string.
        summary: one line for ``uneven keys``.
        keys: its scenario keys (units and defaults in each field's doc).
        make: the controller from the resolved keys and the run's
            :class:`~uneven.simulation.spatial.setup.SpatialSetup`-like object (``model``, ``q0``, ``mode0``);
            returns ``(controller, record)``, ``record`` being what ``run.json`` keeps of it (its gains).
    """

    name: str
    summary: str
    keys: Mapping[str, Field]
    make: Callable[[dict[str, Any], Any], tuple[Any, dict[str, Any]]]


#: every spatial controller's module
MODULES = ("uneven.controllers.spatial_joint_pd",)
#: the type a spatial scenario gets without ``controller.type``
DEFAULT_TYPE = "joint-pd"


def _load() -> dict[str, SpatialControllerType]:
    types = [import_module(name).TYPE for name in MODULES]
    return {t.name: t for t in types}


#: controller.type -> its type
SPATIAL_CONTROLLER_TYPES: dict[str, SpatialControllerType] = _load()
