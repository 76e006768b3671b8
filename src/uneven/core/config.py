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

#: deepest nesting of arrays and tables a TOML file or ``--set`` value may have
MAX_DEPTH = 32
#: integers are TOML's: 64-bit signed
INT_RANGE = (-(2**63), 2**63 - 1)
#: largest integer an integer key accepts (exact as a float and in JSON) [-]
INT_HIGH = 2**53
#: longest text a text key accepts [characters]
MAX_TEXT = 10_000


def read_toml(path: Path, kind: str = "scenario") -> dict[str, Any]:
    """Read a TOML file of ``kind`` (see :data:`uneven.core.files.LIMITS`); a UTF-8 byte-order mark is accepted.

    Raises:
        FileSyntaxError: not valid TOML or not UTF-8 text; names the line and column.
        InputError: the file cannot be read, is not a bounded regular file (key ``<file>``), nests deeper
            than :data:`MAX_DEPTH` or holds an integer beyond 64 bits.
    """
    from uneven.core.files import read_input

    raw = read_input(path, kind)
    try:
        text = raw.decode("utf-8").removeprefix("\ufeff")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        column = exc.start - (raw.rfind(b"\n", 0, exc.start) + 1) + 1
        raise FileSyntaxError(str(path), line, column, f"not UTF-8 text (byte {raw[exc.start]:#04x})") from None
    return parse_toml(text, str(path))


def parse_toml(text: str, label: str) -> dict[str, Any]:
    """Parse TOML ``text`` (from ``label``) with bounded nesting and 64-bit integers.

    The nesting is counted before parsing (:func:`toml_depth`), so a file nested
    thousands deep is refused without recursing; after parsing, every table and
    array is checked again (dotted keys nest too) and every integer is within
    :data:`INT_RANGE`.

    Raises:
        FileSyntaxError: not valid TOML; names the line and column.
        InputError: too deep, or an integer out of range (names the key).
    """
    depth, line = toml_depth(text)
    if depth > MAX_DEPTH:
        raise InputError(
            label, "<file>", f"nesting {depth} deep at line {line}", f"at most {MAX_DEPTH} nested arrays or tables"
        )
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        message = str(exc)
        match = _AT.search(message)
        problem = message[: match.start()] if match else message
        line = int(match[1]) if match and match[1] else None
        column = int(match[2]) if match and match[2] else None
        raise FileSyntaxError(label, line, column, problem) from None
    except ValueError as exc:  # an integer of more digits than Python converts (sys.get_int_max_str_digits)
        raise InputError(label, "<file>", "an integer too long to read", f"integers within 64 bits ({exc})") from None
    except RecursionError:  # pragma: no cover - toml_depth bounds the nesting first
        raise InputError(label, "<file>", "nesting too deep", f"at most {MAX_DEPTH} nested arrays or tables") from None
    check_tree(label, data)
    return data


def toml_depth(text: str) -> tuple[int, int]:
    """Deepest nesting of ``[`` and ``{`` in TOML ``text`` outside strings and comments, and its line."""
    depth = best = 0
    best_line = line = 1
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if c == "\n":
            line += 1
        elif c == "#":
            j = text.find("\n", i)
            i = n if j < 0 else j
            continue
        elif c in "\"'":
            quote = c * 3 if text.startswith(c * 3, i) else c
            j = i + len(quote)
            while j < n and not text.startswith(quote, j):
                if text[j] == "\\" and c == '"':
                    j += 1
                elif text[j] == "\n":
                    if len(quote) == 1:
                        break  # an unterminated string: the parser reports it
                    line += 1
                j += 1
            i = j + len(quote)
            if len(quote) == 3:
                while i < n and text[i] == c:  # up to two quotes may end a multi-line string
                    i += 1
            continue
        elif c in "[{":
            depth += 1
            if depth > best:
                best, best_line = depth, line
        elif c in "]}":
            depth = max(0, depth - 1)
        i += 1
    return best, best_line


def check_tree(label: str, data: Any) -> None:
    """Every table and array of ``data`` at most :data:`MAX_DEPTH` deep, every integer within :data:`INT_RANGE`.

    Iterative (no recursion), so it is safe on any structure.

    Raises:
        InputError: naming the dotted key.
    """
    stack: list[tuple[str, Any, int]] = [("", data, 0)]
    while stack:
        key, value, depth = stack.pop()
        if isinstance(value, dict):
            if depth > MAX_DEPTH:
                raise InputError(label, key, "<nested table>", f"at most {MAX_DEPTH} nested arrays or tables")
            stack.extend((join(key, str(k)), v, depth + 1) for k, v in value.items())
        elif isinstance(value, list):
            if depth > MAX_DEPTH:
                raise InputError(label, key, "<nested array>", f"at most {MAX_DEPTH} nested arrays or tables")
            stack.extend((f"{key}[{i}]", v, depth + 1) for i, v in enumerate(value))
        elif isinstance(value, int) and not isinstance(value, bool) and not INT_RANGE[0] <= value <= INT_RANGE[1]:
            raise InputError(label, key or "<value>", big_number(value), "an integer within 64 bits (TOML's range)")


def big_number(value: int) -> str:
    """A short form of a huge integer for messages: its first digits and its number of digits."""
    digits = len(str(abs(value))) if abs(value) < 10**4000 else None
    if digits is None:
        return "an integer of more than 4000 digits"
    text = str(value)
    return text if len(text) <= 24 else f"{text[:12]}...({digits} digits)"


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
    try:
        x = float(value)
    except OverflowError:  # an integer beyond float range
        raise fail(source, key, big_number(value), expected) from None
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


def integer(source: Source, key: str, value: Any, *, low: int, high: int = INT_HIGH) -> int:
    """An integer within ``low..high`` (every integer key has a finite range: at most :data:`INT_HIGH`)."""
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise fail(source, key, value, f"an integer >= {low}")
    if value > high:
        shown = big_number(value) if value > 10**24 else value
        raise fail(source, key, shown, f"an integer from {low} to {high}")
    return int(value)


def boolean(source: Source, key: str, value: Any) -> bool:
    """``true`` or ``false``."""
    if not isinstance(value, bool):
        raise fail(source, key, value, "true or false")
    return value


def text(source: Source, key: str, value: Any) -> str:
    """A non-empty string of Unicode text, at most :data:`MAX_TEXT` characters."""
    if not isinstance(value, str) or not value.strip():
        raise fail(source, key, value, "a non-empty string")
    return string(source, key, value)


def string(source: Source, key: str, value: Any) -> str:
    """A string of Unicode text (no lone surrogate, no NUL) of at most :data:`MAX_TEXT` characters."""
    if not isinstance(value, str):
        raise fail(source, key, value, "a string")
    if len(value) > MAX_TEXT:
        raise fail(source, key, value[:20] + "...", f"a string of at most {MAX_TEXT} characters (it has {len(value)})")
    if "\x00" in value or any("\ud800" <= c <= "\udfff" for c in value):
        raise fail(source, key, value, "Unicode text without NUL characters or lone surrogates")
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
