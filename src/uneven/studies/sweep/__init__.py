"""Robustness maps: run a scenario over a grid or a random sample of parameters.

One concept per module:

- :mod:`~uneven.studies.sweep.params`: ``--param KEY=START:STOP[:COUNT]`` (with ``KEY[i,j]`` list entries);
- :mod:`~uneven.studies.sweep.spec`: the sweep, its deterministic run order, validation of every point;
- :mod:`~uneven.studies.sweep.row`: one run -> one flat table row (columns and units);
- :mod:`~uneven.studies.sweep.store`: the sweep directory, written as runs finish (resumable);
- :mod:`~uneven.studies.sweep.batch`: many runs per task (chunks of points, the base scenario loaded once per worker);
- :mod:`~uneven.studies.sweep.backends`: where runs execute (this process, local threads or processes, Ray);
- :mod:`~uneven.studies.sweep.runner`: the loop; :mod:`~uneven.studies.sweep.plot`: ``map.png``;
- :mod:`uneven.cli.sweep`: ``uneven sweep``.

Example::

    from uneven.studies.sweep import SweepSpec, run_sweep
    spec = SweepSpec.from_options("rotating-surface", ["initial.phi_deg=90.2:92.6:7"], ["duration=1.0"])
    result = run_sweep(spec, "out/tilt", workers=2)
    result.table.to_pylist()
"""

from __future__ import annotations

import importlib
from typing import Any

#: public name -> its module (imported on first use: the package's own modules, e.g. the backends,
#: can be imported without loading the whole sweep machinery)
_NAMES = {
    "Param": "params",
    "parse_param": "params",
    "Outcome": "row",
    "columns": "row",
    "flatten": "row",
    "run_task": "row",
    "DEFAULT_METRIC": "runner",
    "SweepInterrupted": "runner",
    "SweepResult": "runner",
    "run_sweep": "runner",
    "Plan": "spec",
    "SweepSpec": "spec",
    "Task": "spec",
    "plan": "spec",
    "read_results": "store",
}

__all__ = [
    "DEFAULT_METRIC",
    "Outcome",
    "Param",
    "Plan",
    "SweepInterrupted",
    "SweepResult",
    "SweepSpec",
    "Task",
    "columns",
    "flatten",
    "parse_param",
    "plan",
    "read_results",
    "run_sweep",
    "run_task",
]


def __getattr__(name: str) -> Any:
    """A public name of the sweep package, imported from its module on first use."""
    if name not in _NAMES:
        raise AttributeError(f"module 'uneven.studies.sweep' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"uneven.studies.sweep.{_NAMES[name]}"), name)
    globals()[name] = value
    return value
