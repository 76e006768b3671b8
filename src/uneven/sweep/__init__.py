"""Robustness maps: run a scenario over a grid or a random sample of parameters.

One concept per module:

- :mod:`~uneven.sweep.params`: ``--param KEY=START:STOP[:COUNT]`` (with ``KEY[i,j]`` list entries);
- :mod:`~uneven.sweep.spec`: the sweep, its deterministic run order, validation of every point;
- :mod:`~uneven.sweep.row`: one run -> one flat table row (columns and units);
- :mod:`~uneven.sweep.store`: the sweep directory, written as runs finish (resumable);
- :mod:`~uneven.sweep.batch`: many runs per task (chunks of points, the base scenario loaded once per worker);
- :mod:`~uneven.sweep.backends`: where runs execute (this process, local threads or processes, Ray);
- :mod:`~uneven.sweep.runner`: the loop; :mod:`~uneven.sweep.plot`: ``map.png``;
- :mod:`~uneven.sweep.cli`: ``uneven sweep``.

Example::

    from uneven.sweep import SweepSpec, run_sweep
    spec = SweepSpec.from_options("rotating-surface", ["initial.phi_deg=90.2:92.6:7"], ["duration=1.0"])
    result = run_sweep(spec, "out/tilt", workers=2)
    result.table.to_pylist()
"""

from uneven.sweep.params import Param, parse_param
from uneven.sweep.row import Outcome, columns, flatten, run_task
from uneven.sweep.runner import DEFAULT_METRIC, SweepInterrupted, SweepResult, run_sweep
from uneven.sweep.spec import Plan, SweepSpec, Task, plan
from uneven.sweep.store import read_results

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
