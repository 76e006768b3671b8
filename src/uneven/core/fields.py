"""Scenario keys: one :class:`Field` per key, with its kind, bounds, default and documented unit.

Shared by :mod:`uneven.scenarios` and the controllers, which declare their own
keys (:mod:`uneven.controllers.registry`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from uneven.core import config as cfg

REQUIRED = object()
#: list length placeholders, resolved against the robot's number of joints
N_JOINTS, N_JOINTS_MINUS_1 = "n", "n-1"
#: per-link list length placeholder: the foot and the n links driven by the joints
N_LINKS = "n+1"


@dataclass(frozen=True)
class Field:
    """One scenario key: its kind, bounds, default and documentation (with unit)."""

    doc: str
    kind: str = "number"  # number | integer | bool | text | string | choice | robot | joints
    default: Any = REQUIRED
    low: float | None = None
    low_open: bool = False
    high: float | None = None
    allow_inf: bool = False
    options: tuple[str, ...] = ()
    length: str = N_JOINTS

    def parse(self, source: cfg.Source, key: str, value: Any, n: int) -> Any:
        """Validate ``value``; return it in its resolved (JSON-able) form."""
        bounds = {"low": self.low, "low_open": self.low_open, "high": self.high, "allow_inf": self.allow_inf}
        if self.kind == "number":
            return cfg.number(source, key, value, **bounds)
        if self.kind == "integer":
            high = cfg.INT_HIGH if self.high is None else int(self.high)
            return cfg.integer(source, key, value, low=int(self.low or 0), high=high)
        if self.kind == "bool":
            return cfg.boolean(source, key, value)
        if self.kind == "text":
            return cfg.text(source, key, value)
        if self.kind == "string":
            return cfg.string(source, key, value)
        if self.kind == "choice":
            return cfg.choice(source, key, value, list(self.options))
        if self.kind == "robot":
            return value if isinstance(value, dict) else cfg.text(source, key, value)
        if self.kind == "joints":
            length = {N_JOINTS: n, N_JOINTS_MINUS_1: n - 1, N_LINKS: n + 1}[self.length]
            each = "link, foot first" if self.length == N_LINKS else "joint"
            return list(cfg.number_list(source, key, value, length, each, **bounds))
        raise AssertionError(self.kind)


NONNEG = {"low": 0.0}
POSITIVE = {"low": 0.0, "low_open": True}


class FieldProblem(Exception):
    """A key whose value is valid on its own but not with the rest of the scenario.

    Raised by a controller's ``resolve``; the scenario turns it into an
    :class:`~uneven.core.errors.InputError` naming the file (or ``--set`` option).

    Args:
        key: the key within its section, e.g. ``knee``.
        value: the offending value.
        expected: what would be valid, in words.
    """

    def __init__(self, key: str, value: Any, expected: str) -> None:
        self.key = key
        self.value = value
        self.expected = expected
        super().__init__(f"{key}: {value!r}: {expected}")
