"""The spatial controller family (``model = "spatial"``): ``controller.type`` -> its module's ``TYPE``.

A spatial controller is one module that defines ``TYPE``, a :class:`SpatialControllerType` (its keys with
units and defaults, and a factory from the resolved ``[controller]`` table and the run's setup), and one
line in :data:`MODULES`. ``uneven keys`` lists every type's keys.
"""

from __future__ import annotations

from importlib import import_module

from uneven.controllers.base import SpatialControllerType

__all__ = ["DEFAULT_TYPE", "MODULES", "SPATIAL_CONTROLLER_TYPES", "SpatialControllerType"]


#: every spatial controller's module
MODULES = (
    "uneven.controllers.spatial_inertial_coupling",
    "uneven.controllers.spatial_inertial_coupling_qp",
    "uneven.controllers.spatial_joint_pd",
)
#: the type a spatial scenario gets without ``controller.type``
DEFAULT_TYPE = "inertial-coupling"


def _load() -> dict[str, SpatialControllerType]:
    types = [import_module(name).TYPE for name in MODULES]
    return {t.name: t for t in types}


#: controller.type -> its type
SPATIAL_CONTROLLER_TYPES: dict[str, SpatialControllerType] = _load()
