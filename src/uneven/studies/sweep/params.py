"""Sweep parameters: ``--param KEY=START:STOP:COUNT`` (grid) or ``KEY=START:STOP`` (random).

``KEY`` is any scenario key, as for ``--set`` (see ``uneven keys``). A key whose
value is a per-joint list may select entries by index, and the sweep value
then sets each selected entry while the others keep the scenario's value::

    robot_options.torque_limits[0]=5:40:8      # ankle only
    robot_options.torque_limits[0,1]=5:40:8    # ankle and hip, the same value

A section that is an array of tables is addressed by its entry, as with ``--set``::

    disturbance[0].std_phi_deg=0:1:5           # the first [[disturbance]] table

Indices count from 0 in the robot's joint order. Parameters on disjoint
entries of the same list (``torque_limits[0]`` and ``torque_limits[1]``) are
merged into one override; parameters that overlap (``torque_limits[0]`` and
``torque_limits[0,1]``, or ``torque_limits`` and ``torque_limits[0]``) are
refused, so every row's values are the values its run used. The value of each
point is passed to the scenario as a ``--set`` override (a float written with
``repr``, so it round-trips exactly; a whole number as an integer where the key
is an integer, such as ``substeps``), and validated like one.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from uneven.core.errors import InputError

#: a dotted key whose sections may pick an entry of an array of tables (``disturbance[0].std_phi_deg``)
_KEY = re.compile(
    r"^(?P<key>(?:[A-Za-z_][A-Za-z0-9_]*(?:\[[0-9]+\])?\.)*[A-Za-z_][A-Za-z0-9_]*)(?:\[(?P<idx>[0-9 ,]+)\])?$"
)
_ENTRY = re.compile(r"^(?P<name>[A-Za-z_][A-Za-z0-9_]*)\[(?P<index>[0-9]+)\]$")


@dataclass(frozen=True)
class Param:
    """One swept scenario key.

    Attributes:
        text: the option as given, e.g. ``initial.phi_deg=90:92:5`` (used in messages).
        key: dotted scenario key, e.g. ``robot_options.torque_limits``.
        indices: selected list entries, or ``()`` for a plain value.
        start: lower end of the range [unit of the key].
        stop: upper end of the range [unit of the key].
        count: number of grid values, or ``None`` for random sampling.
    """

    text: str
    key: str
    indices: tuple[int, ...]
    start: float
    stop: float
    count: int | None

    @property
    def column(self) -> str:
        """Column name in the results table: the key with its index selector."""
        if not self.indices:
            return self.key
        return f"{self.key}[{','.join(str(i) for i in self.indices)}]"

    @property
    def source(self) -> str:
        """Label of this option in error messages."""
        return f"--param {self.text}"

    def overlaps(self, other: Param) -> bool:
        """Whether both parameters set the same value (the same key, and a shared or whole-list entry)."""
        if self.key != other.key:
            return False
        return not self.indices or not other.indices or bool(set(self.indices) & set(other.indices))

    def base_list(self, resolved: dict[str, Any]) -> list[Any]:
        """The scenario's list this parameter selects entries of, checked against its indices."""
        base = lookup(resolved, self.key)
        if not isinstance(base, list):
            raise InputError(
                self.source, self.column, base, "a list-valued key for KEY[i] (e.g. robot_options.torque_limits[0])"
            )
        if max(self.indices) >= len(base):
            raise InputError(
                self.source,
                self.column,
                list(self.indices),
                f"indices within 0..{len(base) - 1} (the list has {len(base)} entries)",
            )
        return base

    def override(self, value: float, resolved: dict[str, Any]) -> str:
        """The ``--set`` override that gives this parameter ``value`` (alone on its key).

        Args:
            value: the swept value [unit of the key].
            resolved: the base scenario's resolved keys, which supply the
                unselected entries of an indexed list.
        """
        return point_overrides([self], [value], resolved)[0][1]


def format_value(value: float, like: Any = None) -> str:
    """A swept value as TOML: ``repr`` of the float (exact), or an integer where the key's value ``like`` is one."""
    if isinstance(like, int) and not isinstance(like, bool) and value.is_integer() and abs(value) < 2**53:
        return str(int(value))
    return repr(float(value))


def point_overrides(
    params: Sequence[Param], values: Sequence[float], resolved: dict[str, Any]
) -> list[tuple[Param, str]]:
    """The ``--set`` overrides of one point, one per key, each with the first parameter it comes from.

    Parameters on entries of the same list are merged into one override, the
    other entries keeping the scenario's values.

    Args:
        params: the swept parameters (no two overlapping, see :meth:`Param.overlaps`).
        values: one value per parameter [unit of its key].
        resolved: the base scenario's resolved keys.
    """
    out: list[tuple[Param, str]] = []
    done: set[str] = set()
    for p, value in zip(params, values, strict=True):
        if p.key in done:
            continue
        done.add(p.key)
        if not p.indices:
            out.append((p, f"{p.key}={format_value(float(value), lookup(resolved, p.key))}"))
            continue
        entries = [float(x) for x in p.base_list(resolved)]
        for q, v in zip(params, values, strict=True):
            if q.key == p.key:
                q.base_list(resolved)
                for i in q.indices:
                    entries[i] = float(v)
        out.append((p, f"{p.key}=[{', '.join(format_value(x) for x in entries)}]"))
    return out


def lookup(resolved: dict[str, Any], key: str) -> Any:
    """The value of a dotted key in a resolved scenario, or ``None`` if absent."""
    node: Any = resolved
    for part in key.split("."):
        entry = _ENTRY.match(part)
        name = part if entry is None else entry["name"]
        if not isinstance(node, dict) or name not in node:
            return None
        node = node[name]
        if entry is not None:  # an entry of an array of tables
            index = int(entry["index"])
            if not isinstance(node, list) or index >= len(node):
                return None
            node = node[index]
    return node


def parse_param(text: str, random: bool) -> Param:
    """Parse one ``--param`` option.

    Args:
        text: ``KEY=START:STOP:COUNT`` for a grid, ``KEY=START:STOP`` with ``--random``.
        random: whether the sweep samples at random (then COUNT is not given).

    Raises:
        InputError: naming the option, the key, the value and the valid form.
    """
    source = f"--param {text}"
    key_text, sep, rhs = text.partition("=")
    key_text, rhs = key_text.strip(), rhs.strip()
    match = _KEY.match(key_text)
    if not sep or match is None:
        raise InputError(
            source,
            key_text or "<missing>",
            text,
            "KEY=START:STOP:COUNT with a dotted scenario KEY, e.g. initial.phi_deg=90:92:5",
        )
    key = match["key"]
    indices: tuple[int, ...] = ()
    if match["idx"] is not None:
        parts = [p.strip() for p in match["idx"].split(",")]
        if any(not p for p in parts) or len(set(parts)) != len(parts):
            raise InputError(source, key_text, match["idx"], "distinct list indices separated by commas, e.g. [0,1]")
        indices = tuple(sorted(int(p) for p in parts))
    form = "START:STOP (with --random)" if random else "START:STOP:COUNT"
    fields = rhs.split(":")
    if len(fields) != (2 if random else 3):
        hint = "; COUNT is not given when sampling with --random" if random else "; or sample with --random N --seed S"
        raise InputError(source, key_text, rhs, f"{form}{hint}")
    start, stop = (_finite(f) for f in fields[:2])
    if start is None or stop is None:
        raise InputError(source, key_text, rhs, f"{form} with finite numbers START and STOP")
    count: int | None = None
    if not random:
        try:
            count = int(fields[2])
        except ValueError:
            count = None
        if count is None or count < 1:
            raise InputError(source, key_text, rhs, f"{form} with a whole number COUNT >= 1")
        if count == 1 and start != stop:
            raise InputError(source, key_text, rhs, f"{form} with START = STOP when COUNT is 1")
        if count > 1 and not start < stop:
            raise InputError(source, key_text, rhs, f"{form} with START < STOP")
    elif not start < stop:
        raise InputError(source, key_text, rhs, f"{form} with START < STOP")
    return Param(text=text, key=key, indices=indices, start=start, stop=stop, count=count)


def _finite(text: str) -> float | None:
    try:
        x = float(text)
    except ValueError:
        return None
    return x if math.isfinite(x) else None
