"""uneven: humanoid balance on uneven ground by inertial-coupling (reaction null-space) control.

The main entry points::

    uneven.run(name_or_path, overrides=None)  -> RunResult
    uneven.load_scenario(name_or_path, overrides=None) -> Scenario
    uneven.load_robot(name_or_path) -> Robot
    uneven.plots.figure / snapshots / animation / viewer (result, path)
    uneven.studies.sweep.run_sweep / read_results ...

This module is the public facade: every name is imported from its layer on
first use (PEP 562), so ``import uneven`` (and the ``uneven`` command) loads no
numerical library until one is needed. The layers, bottom to top: ``core``,
``model``, ``supports``, ``controllers``, ``disturbances``, ``simulation``,
``ocp``, ``scenarios``, ``reports``, ``studies``, ``cli``.
"""

from __future__ import annotations

import importlib
from typing import Any

from uneven.core import proxsuite_build as _proxsuite_build
from uneven.core.version import VERSION as __version__

# whoever imports ProxSuite first in this process gets its plain build (bit-reproducible QP answers);
# nothing is imported here
_proxsuite_build.install()

#: public name -> (module, attribute or None for the module itself)
_API = {
    "ArgumentError": ("uneven.core.errors", "ArgumentError"),
    "InputError": ("uneven.core.errors", "InputError"),
    "PostureError": ("uneven.core.errors", "PostureError"),
    "SimulationError": ("uneven.core.errors", "SimulationError"),
    "UnevenError": ("uneven.core.errors", "UnevenError"),
    "UnknownNameError": ("uneven.core.errors", "UnknownNameError"),
    "Robot": ("uneven.model.robot", "Robot"),
    "load_robot": ("uneven.model.robot", "load_robot"),
    "RunResult": ("uneven.studies.run", "RunResult"),
    "run": ("uneven.studies.run", "run"),
    "Scenario": ("uneven.scenarios.schema", "Scenario"),
    "load_scenario": ("uneven.scenarios.load", "load_scenario"),
    "plots": ("uneven.reports.plots", None),
    "sweep": ("uneven.studies.sweep", None),
}

__all__ = ["__version__", *_API]


def __getattr__(name: str) -> Any:
    """The public name ``name``, imported from its layer on first use."""
    if name not in _API:
        raise AttributeError(f"module 'uneven' has no attribute {name!r}")
    module, attribute = _API[name]
    value = importlib.import_module(module)
    if attribute is not None:
        value = getattr(value, attribute)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
