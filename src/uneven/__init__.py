"""uneven: humanoid balance on uneven ground by inertial-coupling (reaction null-space) control.

The main entry points::

    uneven.run(name_or_path, overrides=None)  -> RunResult
    uneven.load_scenario(name_or_path, overrides=None) -> Scenario
    uneven.load_robot(name_or_path) -> Robot
    uneven.plots.figure / snapshots / animation / viewer (result, path)

``uneven.plots`` (matplotlib) is imported on first use.
"""

import importlib
from typing import Any

from uneven.errors import (
    ArgumentError,
    InputError,
    PostureError,
    SimulationError,
    UnevenError,
    UnknownNameError,
)
from uneven.robot import Robot, load_robot
from uneven.run import RunResult, run
from uneven.scenario import Scenario, load_scenario

__version__ = "0.1.0"

__all__ = [
    "ArgumentError",
    "InputError",
    "PostureError",
    "Robot",
    "RunResult",
    "Scenario",
    "SimulationError",
    "UnevenError",
    "UnknownNameError",
    "__version__",
    "load_robot",
    "load_scenario",
    "plots",
    "run",
]


def __getattr__(name: str) -> Any:
    """``uneven.plots`` on first use (it imports matplotlib)."""
    if name == "plots":
        return importlib.import_module("uneven.plots")
    raise AttributeError(f"module 'uneven' has no attribute {name!r}")
