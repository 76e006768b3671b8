"""Many runs per task: chunks of points, and the base scenario loaded once per worker.

A worker (a process of the local pool, a Ray worker, a thread, or this
process) keeps the sweep's base scenario -- the file read and validated with
the sweep's fixed ``--set`` overrides -- and gives each point only its own
overrides (:func:`uneven.scenarios.load.with_overrides`): the scenario file is not
read again, and the robot file is read once per process (its load is cached
while the file is unchanged). Each point is still validated and built as
``uneven run`` would, so a row does not depend on which worker ran it or
what it ran before.

A task sent to a worker is a :class:`Chunk` of points; its rows come back
together. :func:`chunk_size` picks the size when ``--chunk`` does not: one
point for in-process backends (threads, this process: nothing to amortise)
and for runs that call into Python every period; for compiled runs on
processes or Ray, about :data:`CHUNKS_PER_WORKER` chunks per worker and at
most :data:`MAX_CHUNK_PERIODS` control periods per chunk (about half a second
of simulation on a 2-core machine), so that an interruption loses little work
and the progress bar moves.
"""

from __future__ import annotations

import math
import os
import threading
from collections.abc import Callable, Iterator, Sequence
from typing import Any, NamedTuple

from uneven.core.errors import InputError, UnevenError
from uneven.scenarios.load import load_scenario, with_overrides
from uneven.scenarios.schema import Scenario
from uneven.studies.sweep.spec import Task

#: automatic chunking aims at this many chunks per worker (load balance at the end of a sweep)
CHUNKS_PER_WORKER = 8
#: ... and at most this many control periods of compiled runs per chunk (50 runs of 3 s at 2 ms)
MAX_CHUNK_PERIODS = 75_000
#: base scenarios kept per worker process
MAX_BASES = 8

_bases: dict[tuple[Any, ...], Scenario] = {}
_bases_lock = threading.Lock()


class Chunk(NamedTuple):
    """Points run by one worker, one after the other.

    Attributes:
        fn: what each point runs (a module-level function, so that a worker process can import it).
        tasks: the points, in run-index order.
    """

    fn: Callable[[Task], Any]
    tasks: tuple[Task, ...]


def run_chunk(chunk: Chunk) -> list[Any]:
    """``[chunk.fn(task) for task in chunk.tasks]``: the outcomes of a chunk's points, in order."""
    return [chunk.fn(task) for task in chunk.tasks]


def chunks(fn: Callable[[Task], Any], tasks: Sequence[Task], size: int) -> Iterator[Chunk]:
    """The tasks cut into consecutive chunks of ``size`` points (the last may be shorter)."""
    for start in range(0, len(tasks), size):
        yield Chunk(fn, tuple(tasks[start : start + size]))


def check_chunk(chunk: Any) -> int | None:
    """``--chunk N``: ``None`` (automatic) or a whole number of points >= 1.

    Raises:
        InputError: anything else.
    """
    if chunk is not None and (isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1):
        raise InputError("--chunk", "N", chunk, "a whole number of points per task >= 1 (default: automatic)")
    return chunk


def chunk_size(requested: int | None, todo: int, workers: int, in_process: bool, native: bool, periods: int) -> int:
    """Points per task: ``requested`` (``--chunk``) or the automatic choice of the module docstring.

    Args:
        requested: ``--chunk N``, or ``None``.
        todo: points still to run.
        workers: tasks the backend runs at once.
        in_process: the backend runs tasks in this process (threads, serial).
        native: every point runs on the compiled engine without calling Python each period.
        periods: control periods per run.
    """
    if requested is not None:
        return requested
    if in_process or not native or todo == 0:
        return 1
    balanced = math.ceil(todo / (workers * CHUNKS_PER_WORKER))
    return max(1, min(balanced, MAX_CHUNK_PERIODS // max(periods, 1)))


def point_scenario(task: Task) -> Scenario:
    """The scenario of one point: the worker's base scenario with the point's own overrides.

    The same scenario as ``load_scenario(task.scenario, task.overrides)`` (same
    validation, same messages); the base (``task.overrides[:task.fixed]``) is
    loaded once per process and reloaded when its file changes.

    Raises:
        InputError: the point's overrides are invalid (as ``uneven run`` would say).
    """
    fixed, own = list(task.overrides[: task.fixed]), list(task.overrides[task.fixed :])
    if not own:
        return load_scenario(task.scenario, fixed)
    key = (task.scenario, tuple(fixed), _stamp(task.scenario))
    base = _bases.get(key)
    if base is None:
        base = load_scenario(task.scenario, fixed)
        with _bases_lock:
            if len(_bases) >= MAX_BASES:
                _bases.pop(next(iter(_bases)))
            _bases[key] = base
    return with_overrides(base, own, "uneven sweep")


def _stamp(scenario: str) -> tuple[int, int]:
    """A scenario file's modification time and size ((0, 0) for a built-in name)."""
    try:
        st = os.stat(scenario)
    except OSError:
        return (0, 0)
    return (st.st_mtime_ns, st.st_size)


def runs_natively(task: Task) -> bool:
    """Whether a point runs wholly in the compiled engine (no Python controller called each period).

    Such runs release the GIL for the whole run, so threads run them on every
    core; other runs (the Python engine, a controller in Python) hold it most
    of the time and run in processes. Judged on one point (normally the first).
    """
    from uneven.scenarios.build import build
    from uneven.simulation.engine import native

    try:
        scenario = point_scenario(task)
        return scenario.resolved.get("engine") == "compiled" and native(build(scenario))
    except UnevenError:  # a point that cannot be built: its row says why; judge nothing from it
        return False
