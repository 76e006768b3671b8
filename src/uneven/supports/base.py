"""What a support (the ground under the foot) says to the simulator.

A support has *modes*. A mode names the base coordinates that are locked
(held at their value, zero velocity); every other base coordinate is passive
(unactuated, moved only by reaction). A mode may have *events*: scalar
functions of the state whose sign change, in a given direction, triggers a
*reset map* (e.g. an impact) and a switch to another mode.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, NamedTuple, Protocol

import numpy as np

from uneven.core.fields import Field
from uneven.supports.contact import Contact

if TYPE_CHECKING:
    from uneven.model.planar import PlanarModel


@dataclass(frozen=True)
class Mode:
    """A contact mode.

    Attributes:
        name: short label written to ``timeseries.csv`` (column ``mode``).
        locked: indices of locked coordinates in ``q`` (their velocity is 0).
        events: the events that can end this mode.
        contact: the passive contact with the ground in this mode (:mod:`uneven.supports.contact`), whose force
            the fall criteria check; None: none checked.
    """

    name: str
    locked: tuple[int, ...]
    events: tuple[Event, ...] = field(default=())
    contact: Contact | None = None


class Reset(NamedTuple):
    """Result of a reset map.

    Attributes:
        q: configuration after the event.
        v: velocity after the event.
        mode: the mode the run continues in.
        info: event-specific data for ``run.json`` (e.g. the impulse [N s]).
    """

    q: np.ndarray
    v: np.ndarray
    mode: Mode
    info: dict[str, Any]


@dataclass(frozen=True)
class Event:
    """A guard surface ``function(q, v) = 0`` and what happens on crossing it.

    Attributes:
        name: event type, e.g. ``heel_strike``.
        function: the guard; the event fires when its sign changes.
        direction: +1 fires only on a crossing from negative to non-negative,
            -1 only from positive to non-positive, 0 on both.
        reset: maps the state at the crossing to the state after it.
        timed: the guard and the reset also take the time [s] as their third
            argument (a support moving on a prescribed trajectory).
    """

    name: str
    function: Callable[..., float]
    direction: int
    reset: Callable[..., Reset]
    timed: bool = False

    def value(self, q: np.ndarray, v: np.ndarray, t: float) -> float:
        """The guard at ``(q, v)`` and time ``t`` [s] (the time only for a timed guard)."""
        return self.function(q, v, t) if self.timed else self.function(q, v)

    def crossed(self, before: float, after: float) -> bool:
        """Whether going from guard value ``before`` to ``after`` fires the event."""
        if self.direction >= 0 and before < 0.0 <= after:
            return True
        return self.direction <= 0 and before > 0.0 >= after


class Support(Protocol):
    """The ground model: initial mode and the coordinates it pins."""

    name: str
    #: the coordinates some mode of the support locks (a moving support can prescribe them)
    lockable: tuple[int, ...]

    def initial_mode(self, model: PlanarModel) -> Mode:
        """The mode a run starts in; its events may use ``model`` (e.g. for an impact)."""
        ...

    def pinned_coordinates(self) -> dict[int, float]:
        """Locked coordinates with the value they are held at, at the start."""
        ...


@dataclass(frozen=True)
class SupportType:
    """One member of the support family, as the registry knows it.

    Attributes:
        name: the ``support.type`` string.
        summary: one line for ``uneven keys``.
        keys: its scenario keys (units and defaults in each field's doc).
        make: the support object of a resolved ``[support]`` table.
        model: the kind of model it carries (``"planar"`` or ``"spatial"``).
    """

    name: str
    summary: str
    keys: Mapping[str, Field]
    make: Callable[[dict[str, Any]], Support]
    model: str = "planar"
