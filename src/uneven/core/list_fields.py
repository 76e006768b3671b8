"""Scenario key kinds beyond :class:`~uneven.core.fields.Field`'s: fixed-length lists, raw tables."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from uneven.core import config as cfg
from uneven.core.fields import Field


@dataclass(frozen=True)
class ListField(Field):
    """A list of ``count`` numbers (``count`` 0: a number or a list of any length is not allowed)."""

    count: int = 2
    each: str = "component"

    def parse(self, source: cfg.Source, key: str, value: Any, n: int) -> Any:
        """Exactly ``count`` numbers, each within the bounds."""
        bounds = {"low": self.low, "low_open": self.low_open, "high": self.high, "allow_inf": self.allow_inf}
        return list(cfg.number_list(source, key, value, self.count, self.each, **bounds))


@dataclass(frozen=True)
class TableField(Field):
    """A TOML table (or, with ``lists``, a list) checked by the code that uses it."""

    lists: bool = False

    def parse(self, source: cfg.Source, key: str, value: Any, n: int) -> Any:
        """The table as given."""
        if isinstance(value, dict) or (self.lists and isinstance(value, list)):
            return value
        raise cfg.fail(source, key, value, "a table" + (" or a list" if self.lists else ""))


@dataclass(frozen=True)
class NumberOrListField(Field):
    """A number, or a list of at most ``count`` numbers (e.g. one tilt, or a ball's two)."""

    count: int = 2

    def parse(self, source: cfg.Source, key: str, value: Any, n: int) -> Any:
        """The number, or the list of numbers."""
        if isinstance(value, list):
            if not 1 <= len(value) <= self.count:
                raise cfg.fail(source, key, value, f"a number or a list of 1 to {self.count} numbers")
            return [cfg.number(source, f"{key}[{i}]", v) for i, v in enumerate(value)]
        return cfg.number(source, key, value)
