"""The sweep loop: validate every point, hand the unfinished ones to a backend, store rows as they come."""

from __future__ import annotations

import contextlib
import shlex
import signal
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import pyarrow as pa

from uneven.core.errors import FileSystemError, InputError
from uneven.core.interrupts import deferred, signal_number
from uneven.studies.sweep.backends import Backend, check_kind, check_workers, make_backend
from uneven.studies.sweep.batch import check_chunk, chunk_size, chunks, run_chunk, runs_natively
from uneven.studies.sweep.row import Column, Outcome, columns, run_task
from uneven.studies.sweep.spec import SweepSpec, Task, plan
from uneven.studies.sweep.store import ResultStore

#: metric drawn in map.png unless --metric says otherwise
DEFAULT_METRIC = "max_abs_x_g_error"
#: ... and for a spatial scenario, which has no x_g target
SPATIAL_DEFAULT_METRIC = "max_abs_tilt"


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C or SIGTERM stopped a sweep; the finished rows are kept and ``--resume`` completes it.

    Attributes:
        out: the sweep directory.
        finished: runs finished (and stored).
        total: runs in the sweep.
        resume_command: the command that completes the sweep.
        signum: the signal that stopped it (SIGINT for Ctrl-C, SIGTERM).
    """

    def __init__(self, out: Path, finished: int, total: int, resume_command: str, signum: int = signal.SIGINT) -> None:
        self.out = out
        self.signum = signum
        self.finished = finished
        self.total = total
        self.resume_command = resume_command
        super().__init__(f"interrupted: {finished} of {total} runs finished and kept in {out}")


class SweepResult(NamedTuple):
    """A completed sweep.

    Attributes:
        out: the sweep directory.
        table: every row, sorted by ``run_index``.
        counts: finished runs by status.
        ran: runs executed now (the others were finished before ``--resume``).
        backend: description of the backend used.
        wall_time: wall-clock time of this invocation [s].
        map_path: ``map.png``, or ``None`` if the sweep has more than two parameters.
    """

    out: Path
    table: pa.Table
    counts: dict[str, int]
    ran: int
    backend: str
    wall_time: float
    map_path: Path | None


def check_metric(metric: str | None, cols: list[Column], params: list[str]) -> str:
    """The metric to map: a numeric result column, or ``status`` (the outcome: recovered, not recovered, fell, ...)."""
    names = {c.name for c in cols}
    metric = metric or (DEFAULT_METRIC if DEFAULT_METRIC in names else SPATIAL_DEFAULT_METRIC)
    allowed = [c.name for c in cols if c.kind in ("float", "int", "bool") and c.name not in ("run_index", *params)]
    if metric not in (*allowed, "status"):
        raise InputError("--metric", "NAME", metric, f"status or a numeric result column: {', '.join(allowed)}")
    return metric


def run_sweep(
    spec: SweepSpec,
    out: str | Path,
    *,
    workers: int | None = None,
    ray: str | None = None,
    backend: Backend | None = None,
    backend_kind: str | None = None,
    chunk: int | None = None,
    resume: bool = False,
    overwrite: bool = False,
    metric: str | None = None,
    progress: bool = True,
    on_outcome: Callable[[Outcome], None] | None = None,
    task: Callable[[Task], Outcome] | None = None,
    extra_columns: list[Column] = (),
    command: str = "sweep",
    map_name: str = "map.png",
) -> SweepResult:
    """Run (or, with ``resume``, complete) a sweep into ``out``.

    Args:
        spec: what to sweep.
        out: the sweep directory (new or empty; or the earlier one with ``resume``).
        workers: local processes or threads (default: every core; 1 runs in this process).
        ray: ``auto`` or a Ray cluster address, instead of local processes.
        backend: a ready backend, instead of ``workers``/``ray`` (tests, benchmarks); it is closed at the end.
        backend_kind: ``auto`` (default: threads for wholly compiled runs, else processes), ``processes`` or
            ``threads`` (see :mod:`uneven.studies.sweep.backends`).
        chunk: points per task (default: automatic, :func:`uneven.studies.sweep.batch.chunk_size`).
        resume: complete the sweep already in ``out``, running only the missing runs.
        overwrite: replace an earlier ``uneven`` output in ``out`` (never a file uneven did not write).
        metric: column drawn in ``map.png`` (default :data:`DEFAULT_METRIC`).
        progress: show a progress bar on stderr.
        on_outcome: called with each worker's :class:`~uneven.studies.sweep.row.Outcome` after its row is stored.
        task: what each point runs (a module-level function, so that worker processes can import it);
            default :func:`~uneven.studies.sweep.row.run_task`. ``uneven bound`` passes its own.
        extra_columns: columns ``task`` adds to the standard ones.
        command: the ``uneven`` subcommand that reruns this sweep (in the ``--resume`` hint).
        map_name: file name of the map drawn at the end.

    Raises:
        InputError: a bad parameter, value, metric or directory, before any run.
        OutputExistsError: ``out`` holds files (without ``resume``/``overwrite``), or another sweep writes it.
        FileSystemError: the file system refused a write (the rows stored until then are kept).
        SweepInterrupted: on Ctrl-C or SIGTERM, after storing every finished row.
    """
    start = time.perf_counter()
    standard = task is None  # uneven's own runs: their cost is known (chunking, threads)
    task = task or run_task
    out = Path(out)
    chunk = check_chunk(chunk)
    check_kind(backend_kind, ray)
    check_workers(workers, ray)
    validated = plan(spec)
    cols = columns(validated.base, spec.columns) + list(extra_columns)
    metric = check_metric(metric, cols, spec.columns)
    total = len(validated.tasks)
    scenario_info = {"source": validated.base.source, "resolved": validated.base.resolved}
    info = ResultStore.info_for(spec.as_dict(), scenario_info, cols, total)
    info["metric"] = metric
    if resume:
        store = ResultStore.resume(out, cols, info, total)
        todo = [t for t in validated.tasks if t.index not in store.done]
    else:
        ResultStore.check_new(out, overwrite)
        todo = validated.tasks
    native = bool(todo) and standard and runs_natively(todo[0])
    if backend is None and todo:
        try:
            # after validation: bad input never starts workers
            backend = make_backend(workers, ray, backend_kind, native, points=len(todo))
        except BaseException:
            if resume:
                store.close("stopped")
            raise
    if not resume:
        store = ResultStore.create(out, cols, info, total, overwrite)
    options = run_options(workers, ray, backend_kind, chunk, metric if metric != DEFAULT_METRIC else None)
    resume_command = shlex.join([*spec.command(out, command), *options, "--resume"])
    bar = _bar(f"sweep {validated.base.name}", total, total - len(todo), progress, backend)
    ran = 0
    size = 1
    if todo:
        periods = round(validated.base.duration / validated.base.control_period)
        size = chunk_size(chunk, len(todo), backend.workers, getattr(backend, "in_process", False), native, periods)
    try:
        try:
            for outcomes in backend.map_unordered(run_chunk, chunks(task, todo, size)) if todo else ():
                with deferred():  # a chunk's rows are stored whole (journal, table, counts) or not at all
                    store.add([o.row for o in outcomes])
                ran += len(outcomes)
                if bar is not None:
                    c = store.counts()
                    bar.set_postfix_str(
                        f"recovered {c['recovered']}, not {c['not_recovered']}, failed {c['failed']}", refresh=False
                    )
                    bar.update(len(outcomes))
                if on_outcome is not None:
                    for outcome in outcomes:
                        on_outcome(outcome)
        except BaseException:
            if backend is not None:
                backend.close(cancel=True)
            raise
        if backend is not None:
            backend.close()
    except KeyboardInterrupt as exc:
        with deferred():  # a second Ctrl-C must not stop the bookkeeping halfway
            with contextlib.suppress(OSError):
                store.close("interrupted")
            if bar is not None:
                bar.close()
        raise SweepInterrupted(out, len(store.done), total, resume_command, signal_number(exc)) from None
    except BaseException as exc:
        with deferred():
            try:
                store.close("stopped")
            except OSError:
                store.release()
            if bar is not None:
                bar.close()
        if isinstance(exc, OSError):
            raise FileSystemError.from_os(exc, "write the sweep in", str(out)) from None
        raise
    if bar is not None:
        bar.close()
    table = store.table()
    map_path = None
    try:
        if len(spec.params) <= 2:
            from uneven.studies.sweep.plot import draw_map

            map_path = out / map_name
            draw_map(table, spec, metric, {c.name: c.unit for c in cols}, validated.base.name, map_path)
        with deferred():
            store.close("complete")
    except OSError as exc:
        with contextlib.suppress(OSError):
            store.close("stopped")
        store.release()
        raise FileSystemError.from_os(exc, "write the sweep in", str(out)) from None
    finally:
        store.release()
    return SweepResult(
        out, table, store.counts(), ran, backend.name if backend else "none", time.perf_counter() - start, map_path
    )


def run_options(
    workers: int | None, ray: str | None, backend_kind: str | None, chunk: int | None, metric: str | None
) -> list[str]:
    """The options of how a sweep ran (``--workers``, ``--backend``, ``--chunk``, ``--ray``, ``--metric``), as given.

    The ``--resume`` command printed after an interrupt keeps them, so it runs the rest the same way.
    """
    argv: list[str] = []
    for flag, value in (("--workers", workers), ("--chunk", chunk), ("--ray", ray), ("--metric", metric)):
        if value is not None:
            argv += [flag, str(value)]
    if backend_kind not in (None, "auto"):
        argv += ["--backend", str(backend_kind)]
    return argv


def _bar(desc: str, total: int, initial: int, show: bool, backend: Backend | None) -> Any:
    if not show:
        return None
    from uneven.core.progress import progress

    if backend is not None:
        desc = f"{desc} [{backend.name}]"
    return progress(desc, total, "run", initial=initial, leave=True)
