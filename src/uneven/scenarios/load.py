"""Loading a scenario: a built-in name or a file, with ``--set`` overrides, validated into a :class:`Scenario`."""

from __future__ import annotations

import copy
import os
from dataclasses import replace
from importlib import resources
from pathlib import Path
from typing import Any

from uneven.core import config as cfg
from uneven.core.errors import ArgumentError, UnknownNameError
from uneven.scenarios.files import builtin_scenarios
from uneven.scenarios.overrides import apply_overrides, check_overrides, new_controller_type
from uneven.scenarios.schema import Scenario, parse_scenario

SCENARIO_ACCEPTED = (
    "a built-in scenario name (str, see uneven list), a path to a scenario TOML file (str or os.PathLike)"
)


def load_scenario(name_or_path: str | os.PathLike, overrides: list[str] | str | None = None) -> Scenario:
    """Load a built-in scenario by name or a scenario file by path, then apply ``--set`` overrides.

    Args:
        name_or_path: a built-in scenario name, or a path to a scenario TOML file.
        overrides: ``KEY=VALUE`` strings as ``--set`` (one string is one override).

    Raises:
        ArgumentError: an argument of the wrong type.
        UnknownNameError: no such built-in scenario or file.
        InputError: the file, a key or a value is invalid.
    """
    if isinstance(name_or_path, bool) or not isinstance(name_or_path, (str, os.PathLike)):
        raise ArgumentError("uneven.load_scenario", "name_or_path", name_or_path, SCENARIO_ACCEPTED)
    overrides = check_overrides("uneven.load_scenario", overrides)
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        label, data = str(path), cfg.read_toml(path)
    elif str(name_or_path) in builtin_scenarios():
        res = resources.files("uneven.scenarios") / f"{name_or_path}.toml"
        with resources.as_file(res) as p:
            label, data = str(p), cfg.read_toml(p)
    else:
        raise UnknownNameError("scenario", str(name_or_path), builtin_scenarios())
    return _from_data(label, data, overrides)


def _from_data(label: str, data: dict[str, Any], overrides: list[str]) -> Scenario:
    base = copy.deepcopy(data)
    new_controller_type(data, overrides, Path(label).parent.resolve() if Path(label).is_file() else None)
    origin = apply_overrides(data, overrides)

    def source(key: str) -> str:
        for k, opt in origin.items():
            if key == k or key.startswith(k + ".") or key.startswith(k + "[") or k.startswith(key + "."):
                return opt
        return label

    scenario = parse_scenario(data, source if origin else label)
    return replace(scenario, overrides=tuple(overrides), data=base)


def with_overrides(scenario: Scenario, overrides: list[str] | str | None, function: str = "uneven.run") -> Scenario:
    """A loaded scenario with more ``--set`` overrides applied (validated as if given on the command line).

    Raises:
        ArgumentError: ``overrides`` is of the wrong type, or ``scenario`` was not loaded from a file
            (then its original table is unknown: pass the overrides to :func:`load_scenario`).
    """
    extra = check_overrides(function, overrides)
    if not extra:
        return scenario
    if scenario.data is None:
        raise ArgumentError(
            function,
            "overrides",
            extra,
            "None for a Scenario not loaded by uneven.load_scenario (pass the overrides to it instead)",
        )
    return _from_data(scenario.source, copy.deepcopy(scenario.data), [*scenario.overrides, *extra])
