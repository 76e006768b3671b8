"""Scenarios: a TOML file that says robot, support, controller, initial state and timing.

The package holds the built-in scenario files (``*.toml``) and, one concept a
module: the key registry (:mod:`~uneven.scenarios.keys`), file resolution
(:mod:`~uneven.scenarios.files`), ``--set`` overrides
(:mod:`~uneven.scenarios.overrides`), validation (:mod:`~uneven.scenarios.schema`),
loading (:mod:`~uneven.scenarios.load`) and building a run's objects
(:mod:`~uneven.scenarios.build`). Data flows in that order.
"""

from __future__ import annotations

import importlib
from typing import Any

#: public name -> its module (imported on first use, so that e.g. the key registry loads alone); the function
#: ``build`` is not among them: once imported, the submodule ``uneven.scenarios.build`` is that attribute
#: (use ``uneven.scenarios.build.build``)
_NAMES = {
    "Setup": "build",
    "make_controller": "build",
    "make_support": "build",
    "builtin_scenarios": "files",
    "SCHEMA": "keys",
    "TOP": "keys",
    "load_scenario": "load",
    "with_overrides": "load",
    "apply_overrides": "overrides",
    "check_overrides": "overrides",
    "parse_override": "overrides",
    "Scenario": "schema",
    "parse_scenario": "schema",
}

__all__ = [
    "SCHEMA",
    "TOP",
    "Scenario",
    "Setup",
    "apply_overrides",
    "builtin_scenarios",
    "check_overrides",
    "load_scenario",
    "make_controller",
    "make_support",
    "parse_override",
    "parse_scenario",
    "with_overrides",
]


def __getattr__(name: str) -> Any:
    """A public name of the scenarios package, imported from its module on first use."""
    if name not in _NAMES:
        raise AttributeError(f"module 'uneven.scenarios' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"uneven.scenarios.{_NAMES[name]}"), name)
    globals()[name] = value
    return value
