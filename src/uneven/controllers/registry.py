"""The controller family: ``controller.type`` -> its module's :class:`~uneven.controllers.base.ControllerType`.

A new controller is one module in this package that defines ``TYPE`` (its
keys with units and defaults, a factory, optionally a ``resolve`` for computed
defaults) and one line in :data:`MODULES`. ``uneven keys`` lists every type's
keys; :func:`uneven.scenarios.build.make_controller` builds from here.
"""

from __future__ import annotations

from importlib import import_module

from uneven.controllers.base import ControllerType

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


#: controller.type -> its type
CONTROLLER_TYPES: dict[str, ControllerType] = _load()

#: the controllers of spatial models (``model = "spatial"``), in the order ``uneven keys`` lists them; their types
#: declare ``models = ("spatial",)`` and are built from a :class:`~uneven.controllers.spatial_tasks.SpatialContext`
SPATIAL_MODULES = (
    "uneven.controllers.spatial_inertial_coupling",
    "uneven.controllers.spatial_inertial_coupling_qp",
    "uneven.controllers.spatial_joint_pd",
)

#: the type a spatial scenario gets when its ``[controller]`` table is empty or has no ``type``
SPATIAL_DEFAULT_TYPE = "inertial-coupling"


def _load_spatial() -> dict[str, ControllerType]:
    types = [import_module(name).TYPE for name in SPATIAL_MODULES]
    return {t.name: t for t in types}


#: controller.type -> its type, for spatial models
SPATIAL_CONTROLLER_TYPES: dict[str, ControllerType] = _load_spatial()
