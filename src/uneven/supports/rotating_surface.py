"""Rotating surface (paper Fig. 2): the contact is pinned, the foot turns freely about it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from uneven.model.planar import XF
from uneven.supports.base import Mode, SupportType
from uneven.supports.contact import Contact


@dataclass(frozen=True)
class RotatingSurface:
    """Passive pivot at the origin: ``x_f`` locked at 0, ``phi`` passive, no events."""

    name: str = "rotating-surface"
    #: the coordinates some mode locks
    lockable: ClassVar[tuple[int, ...]] = (XF,)

    def initial_mode(self, model: object = None) -> Mode:
        """The only mode: ``pivot``."""
        return Mode(name="pivot", locked=(XF,), contact=Contact("pivot"))

    def pinned_coordinates(self) -> dict[int, float]:
        """The contact sits at ``x_f = 0`` [m]."""
        return {XF: 0.0}


def _make(resolved: dict) -> RotatingSurface:
    return RotatingSurface()


#: the registry entry (:mod:`uneven.supports.registry`)
TYPE = SupportType(
    name="rotating-surface",
    summary="the paper's rotating surface: the contact pinned, the foot turning freely about it",
    keys={},
    make=_make,
)
