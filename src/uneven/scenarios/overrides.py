"""``--set KEY=VALUE`` overrides: parsed as TOML (a bare word as a string) and applied to a scenario table."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from uneven.controllers.registry import DEFAULT_TYPE, canonical
from uneven.core import config as cfg
from uneven.core import textsafe
from uneven.core.errors import ArgumentError, FileSyntaxError, InputError
from uneven.core.fields import FieldProblem

#: longest --set option [characters]
MAX_OVERRIDE = 100_000


def parse_override(text: str) -> tuple[str, Any]:
    """Split ``KEY=VALUE``; the value is read as TOML, else kept as a string."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not key or any(not part for part in key.split(".")):
        raise InputError(f"--set {text}", "<option>", text, "KEY=VALUE with a dotted KEY, e.g. controller.kpx=1000")
    if key.count(".") >= cfg.MAX_DEPTH:
        raise InputError(f"--set {text[:60]}...", "<option>", key[:60], f"a KEY of at most {cfg.MAX_DEPTH} parts")
    if len(text) > MAX_OVERRIDE:
        raise InputError(
            f"--set {text[:40]}...", key[:40], f"{len(text)} characters", f"at most {MAX_OVERRIDE} characters"
        )
    try:
        value = cfg.parse_toml(f"v = {raw.strip()}", f"--set {text}")["v"]
    except FileSyntaxError:
        value = raw.strip()
    except InputError as exc:  # nested too deep, or an integer beyond 64 bits
        raise InputError(label(text), key, exc.value, textsafe.short(exc.expected, 200)) from None
    return key, value


def label(text: str) -> str:
    """How messages name the option ``--set text`` (a very long one shortened)."""
    return f"--set {text}" if len(text) <= 200 else f"--set {text[:100]}...({len(text)} characters)"


def apply_overrides(data: dict[str, Any], overrides: list[str]) -> dict[str, str]:
    """Apply ``--set`` overrides in place; return which key came from which option."""
    origin: dict[str, str] = {}
    for text in overrides:
        key, value = parse_override(text)
        parts = key.split(".")
        node = data
        for i, part in enumerate(parts[:-1]):
            if (entry := _ARRAY_ENTRY.match(part)) is not None:  # disturbance[0].KEY: an entry of [[disturbance]]
                node = _array_entry(node, entry["name"], int(entry["index"]), text, ".".join(parts[:i]))
                continue
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise InputError(
                    f"--set {text}", ".".join(parts[: i + 1]), child, "a table (it is a value, not a section)"
                )
            node = child
        node[parts[-1]] = value
        origin[key] = label(text)
    return origin


_ARRAY_ENTRY = re.compile(r"^(?P<name>[A-Za-z_][A-Za-z0-9_]*)\[(?P<index>[0-9]+)\]$")


def _array_entry(node: dict[str, Any], name: str, index: int, text: str, above: str) -> dict[str, Any]:
    """Entry ``index`` of the array of tables ``name`` for ``--set name[i].KEY`` (``i`` = its length appends one)."""
    array = node.setdefault(name, [])
    key = cfg.join(above, name)
    if not isinstance(array, list) or not all(isinstance(t, dict) for t in array):
        raise InputError(f"--set {text}", key, array, "an array of tables (e.g. [[disturbance]])")
    if index > len(array):
        raise InputError(
            f"--set {text}",
            f"{key}[{index}]",
            index,
            f"an index within 0..{len(array)} ({len(array)} tables; {len(array)} adds one)",
        )
    if index == len(array):
        array.append({})
    return array[index]


def new_controller_type(data: dict[str, Any], overrides: list[str], scenario_dir: Path | None = None) -> None:
    """``--set controller.type=T`` naming another type than the file's starts a fresh ``[controller]`` table.

    The file's gains belong to its own type; the new type gets its defaults
    (automatic gains), and any ``--set controller.KEY`` applies on top. A plug-in
    file is the same type whichever way its path is written (the file's relative
    to ``scenario_dir``, the option's to the current directory).
    """
    for text in overrides:
        key, value = parse_override(text)
        table = data.get("controller")
        if key != "controller.type" or not isinstance(table, dict):
            continue
        if _type_of(table.get("type", DEFAULT_TYPE), scenario_dir) != _type_of(value, None):
            data["controller"] = {}


def absolute_controller_type(overrides: tuple[str, ...] | list[str]) -> tuple[str, ...]:
    """The overrides with a ``controller.type`` plug-in path made absolute (from the current directory).

    What a sweep sends to its workers: a Ray worker (or any process) may run in
    another directory, and re-imports the plug-in from this path.
    """
    out = []
    for text in overrides:
        key, value = parse_override(text)
        if key == "controller.type" and isinstance(value, str) and _type_of(value, None) != value:
            text = f"controller.type={_type_of(value, None)}"
        out.append(text)
    return tuple(out)


def _type_of(spec: Any, base_dir: Path | None) -> Any:
    try:
        return canonical(spec, base_dir)
    except FieldProblem:  # not a type: the scenario's validation says so
        return spec


OVERRIDES_ACCEPTED = "None, one 'KEY=VALUE' string, or a list or tuple of 'KEY=VALUE' strings (as --set)"


def check_overrides(function: str, overrides: Any) -> list[str]:
    """The ``overrides`` argument of an API function as a list of strings.

    Raises:
        ArgumentError: it is not None, a string or a list/tuple of strings.
    """
    if overrides is None:
        return []
    if isinstance(overrides, str):
        return [overrides]
    if not isinstance(overrides, (list, tuple)):
        raise ArgumentError(function, "overrides", overrides, OVERRIDES_ACCEPTED)
    for i, text in enumerate(overrides):
        if not isinstance(text, str):
            raise ArgumentError(function, f"overrides[{i}]", text, "a 'KEY=VALUE' string, e.g. 'controller.kpx=1000'")
    return list(overrides)
