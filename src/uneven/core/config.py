"""Validation helpers shared by robot and scenario files.

Each helper takes the ``source`` of the value (a file path, or a function of
the key that says ``--set KEY=VALUE`` for overridden keys) and the dotted
``key``, so that an :class:`~uneven.core.errors.InputError` names both.
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from uneven.core.errors import FileSyntaxError, InputError

#: where a value came from: a fixed label, or a function of the key
Source = str | Callable[[str], str]


def where(source: Source, key: str) -> str:
    """The label of the origin of ``key``."""
    return source(key) if callable(source) else source


def fail(source: Source, key: str, value: Any, expected: str) -> InputError:
    """An :class:`InputError` for ``key`` with the right origin label."""
    return InputError(where(source, key), key, value, expected)


_AT = re.compile(r"\s*\(at (?:line (\d+), column (\d+)|end of document)\)\s*$")


def read_toml(path: Path) -> dict[str, Any]:
    """Read a TOML file.

    Raises:
        FileSyntaxError: not valid TOML or not UTF-8 text; names the line and column.
        InputError: the file cannot be read (key ``<file>``).
    """
    try:
        with open(path, "rb") as f:
            raw = f.read()
    except OSError as exc:
        raise InputError(str(path), "<file>", str(path), f"a readable file ({exc.strerror})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        column = exc.start - (raw.rfind(b"\n", 0, exc.start) + 1) + 1
        raise FileSyntaxError(str(path), line, column, f"not UTF-8 text (byte {raw[exc.start]:#04x})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        message = str(exc)
        match = _AT.search(message)
        problem = message[: match.start()] if match else message
        line = int(match[1]) if match and match[1] else None
        column = int(match[2]) if match and match[2] else None
        raise FileSyntaxError(str(path), line, column, problem) from None


def join(prefix: str, key: str) -> str:
    """Dotted key ``prefix.key`` (just ``key`` at the top level)."""
    return f"{prefix}.{key}" if prefix else key


def check_keys(
    source: Source,
    table: Any,
    prefix: str,
    allowed: set[str],
    required: set[str] | frozenset[str] = frozenset(),
) -> Mapping[str, Any]:
    """Reject a non-table, unknown keys and missing required keys."""
    if not isinstance(table, Mapping):
        raise fail(source, prefix or "<top level>", table, "a table")
    for k in table:
        if k not in allowed:
            raise fail(
                source, join(prefix, k), table[k], f"no such key here; known keys are: {', '.join(sorted(allowed))}"
            )
    for k in sorted(required):
        if k not in table:
            raise fail(source, join(prefix, k), "<missing>", "a required key")
    return table


def number(
    source: Source,
    key: str,
    value: Any,
    *,
    low: float | None = None,
    low_open: bool = False,
    high: float | None = None,
    allow_inf: bool = False,
) -> float:
    """A real number (finite unless ``allow_inf``) within optional bounds."""
    kind = "a number (inf allowed)" if allow_inf else "a finite number"
    expected = kind + _bounds(low, low_open, high)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise fail(source, key, value, expected)
    x = float(value)
    ok = not math.isnan(x) and (allow_inf or math.isfinite(x))
    if ok and low is not None:
        ok = x > low if low_open else x >= low
    if ok and high is not None:
        ok = x <= high
    if not ok:
        raise fail(source, key, value, expected)
    return x


def _bounds(low: float | None, low_open: bool, high: float | None) -> str:
    parts = []
    if low is not None:
        parts.append(f"{'>' if low_open else '>='} {low:g}")
    if high is not None:
        parts.append(f"<= {high:g}")
    return (" " + " and ".join(parts)) if parts else ""


def integer(source: Source, key: str, value: Any, *, low: int) -> int:
    """An integer >= ``low``."""
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise fail(source, key, value, f"an integer >= {low}")
    return int(value)


def boolean(source: Source, key: str, value: Any) -> bool:
    """``true`` or ``false``."""
    if not isinstance(value, bool):
        raise fail(source, key, value, "true or false")
    return value


def text(source: Source, key: str, value: Any) -> str:
    """A non-empty string."""
    if not isinstance(value, str) or not value.strip():
        raise fail(source, key, value, "a non-empty string")
    return value


def choice(source: Source, key: str, value: Any, options: list[str]) -> str:
    """One string out of ``options``."""
    if value not in options:
        raise fail(source, key, value, f"one of: {', '.join(repr(o) for o in options)}")
    return value


def number_list(
    source: Source, key: str, value: Any, length: int, each: str = "joint", **bounds: Any
) -> tuple[float, ...]:
    """A list of exactly ``length`` numbers (one per ``each``), each checked like :func:`number`."""
    if not isinstance(value, list) or len(value) != length:
        raise fail(source, key, value, f"a list of {length} numbers (one per {each})")
    return tuple(number(source, f"{key}[{i}]", v, **bounds) for i, v in enumerate(value))
