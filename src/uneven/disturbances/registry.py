"""The disturbance family: ``disturbance[i].type`` -> its module's :class:`~uneven.disturbances.base.DisturbanceType`.

A new disturbance is one module in this package that defines ``TYPE`` and one
line in :data:`MODULES`; ``uneven keys`` lists every type's keys.
"""

from __future__ import annotations

from importlib import import_module

from uneven.disturbances.base import DisturbanceType

#: every disturbance's module in this package, in the order ``uneven keys`` lists them
MODULES = (
    "sensor_noise",
    "delay",
    "model_error",
    "push",
    "support_motion",
)


def _load() -> dict[str, DisturbanceType]:
    types = [import_module(f"uneven.disturbances.{name}").TYPE for name in MODULES]
    return {t.name: t for t in types}


#: disturbance.type -> its type
DISTURBANCE_TYPES: dict[str, DisturbanceType] = _load()
