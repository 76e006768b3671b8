"""What a spatial controller is, as the spatial controller registry knows it."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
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
