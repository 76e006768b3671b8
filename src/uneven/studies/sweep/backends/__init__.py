"""Execution backends of a sweep, behind one small interface (:class:`Backend`).

- :class:`SerialBackend`: in this process (``--workers 1``);
- :class:`ProcessPoolBackend`: local processes, every core by default (``--backend processes``);
- :class:`ThreadBackend`: threads of this process, for compiled runs (``--backend threads``);
- :class:`RayBackend`: a Ray cluster (``--ray auto|ADDRESS``), Ray imported only then.

``--backend auto`` (the default) takes threads when the sweep's runs are
wholly compiled (the engine releases the GIL for a whole run: no worker
processes to start) and there are at most :data:`AUTO_THREADS` workers, and
processes otherwise: the Python engine and controllers in Python hold the GIL,
and even a compiled run holds it for 11-13% of its time (scenario, set-up,
metrics; a 3-s rotating-surface run, ``python benchmarks/bench_engine.py
--gil``), so beyond a few threads the GIL, not the cores, would set the pace.
"""

from __future__ import annotations

from uneven.core.errors import InputError
from uneven.studies.sweep.backends.base import Backend, BackendError
from uneven.studies.sweep.backends.process_pool import ProcessPoolBackend, default_workers
from uneven.studies.sweep.backends.serial import SerialBackend
from uneven.studies.sweep.backends.threads import ThreadBackend

#: ``--backend`` values
KINDS = ("auto", "processes", "threads")
#: ``auto`` takes threads for compiled runs on at most this many workers
AUTO_THREADS = 4
#: ``--workers`` is at most this many per core this process may use
MAX_WORKERS_PER_CORE = 4


def check_workers(workers: int | None, ray: str | None = None) -> int | None:
    """``--workers K``: a whole number from 1 to :data:`MAX_WORKERS_PER_CORE` x the cores (None: every core).

    Checked before any work; a sweep then uses at most as many workers as it has points to run.

    Raises:
        InputError: anything else, or ``--workers`` with ``--ray``.
    """
    if workers is None:
        return None
    most = MAX_WORKERS_PER_CORE * default_workers()
    if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= most:
        raise InputError(
            "--workers",
            "K",
            workers,
            f"a whole number of processes or threads from 1 to {most} ({MAX_WORKERS_PER_CORE} per core, "
            f"{default_workers()} cores)",
        )
    if ray is not None:
        raise InputError("--workers", "K", workers, "not with --ray (the cluster's CPUs are the workers)")
    return workers


def check_kind(kind: str | None, ray: str | None = None) -> str:
    """``--backend``: one of :data:`KINDS` (default ``auto``), and only ``auto`` with ``--ray``.

    Raises:
        InputError: anything else.
    """
    kind = kind or "auto"
    if kind not in KINDS:
        raise InputError("--backend", "KIND", kind, " | ".join(KINDS))
    if ray is not None and kind != "auto":
        raise InputError("--backend", "KIND", kind, "not with --ray (the cluster runs the tasks)")
    return kind


def make_backend(
    workers: int | None = None,
    ray: str | None = None,
    kind: str | None = None,
    native: bool = False,
    points: int | None = None,
) -> Backend:
    """The backend for ``--workers K`` / ``--ray ADDRESS`` / ``--backend KIND`` (default: every local core).

    Args:
        workers: processes or threads (default: every core; 1 runs in this process).
        ray: ``auto`` or a Ray cluster address.
        kind: ``auto`` (default), ``processes`` or ``threads``.
        native: the runs are wholly compiled (``auto`` then takes threads).
        points: the number of points to run (at most that many workers), if known.
    """
    workers = check_workers(workers, ray)
    kind = check_kind(kind, ray)
    if ray is not None:
        from uneven.studies.sweep.backends.ray_backend import RayBackend

        return RayBackend(ray)
    workers = workers or default_workers()
    if points is not None:
        workers = max(1, min(workers, points))  # never more workers than points to run
    chosen = choose(kind, workers, native)
    if chosen == "serial":
        return SerialBackend()
    if chosen == "threads":
        return ThreadBackend(workers)
    return ProcessPoolBackend(workers)


def choose(kind: str, workers: int, native: bool) -> str:
    """``serial``, ``threads`` or ``processes`` for ``--backend kind`` on ``workers`` local workers.

    Args:
        kind: ``auto``, ``processes`` or ``threads``.
        workers: local workers (1 runs in this process).
        native: the runs are wholly compiled (see :func:`uneven.simulation.engine.native`).
    """
    if workers == 1:
        return "serial"
    if kind == "auto":
        return "threads" if native and workers <= AUTO_THREADS else "processes"
    return kind


__all__ = [
    "AUTO_THREADS",
    "KINDS",
    "MAX_WORKERS_PER_CORE",
    "Backend",
    "BackendError",
    "ProcessPoolBackend",
    "SerialBackend",
    "ThreadBackend",
    "check_kind",
    "check_workers",
    "choose",
    "default_workers",
    "make_backend",
]
