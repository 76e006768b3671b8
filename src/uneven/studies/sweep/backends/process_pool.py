"""Local backend: a pool of worker processes (standard library only).

Workers are started with the ``spawn`` method (a fresh interpreter that
imports ``uneven``; no state is inherited from the parent) and ignore SIGINT,
so that Ctrl-C reaches only the parent, which then terminates them. On Linux
each worker asks the kernel to kill it when its parent dies (``kill -9`` of the
sweep): it ends at once and silently, never with a ``BrokenPipeError``
traceback from writing a result nobody reads.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
from collections.abc import Callable, Iterable, Iterator
from typing import Any


def _worker_init(parent: int) -> None:
    """In each worker: ignore SIGINT; die with the parent (``PR_SET_PDEATHSIG``, Linux)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        pass
    if os.getppid() != parent:  # the parent died before prctl took effect
        os._exit(0)


def default_workers() -> int:
    """Number of cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


class ProcessPoolBackend:
    """A :class:`multiprocessing.pool.Pool` of ``workers`` processes.

    Args:
        workers: number of processes (default: every core available).
    """

    in_process = False

    def __init__(self, workers: int | None = None) -> None:
        self.workers = workers or default_workers()
        self.name = f"local pool ({self.workers} processes)"
        self._pool = multiprocessing.get_context("spawn").Pool(
            self.workers, initializer=_worker_init, initargs=(os.getpid(),)
        )

    def map_unordered(self, fn: Callable[[Any], Any], tasks: Iterable[Any]) -> Iterator[Any]:
        """Yield ``fn(task)`` as each finishes (one task per message, so the order is by completion).

        A sweep's task is a chunk of points (:mod:`uneven.studies.sweep.batch`).
        """
        yield from self._pool.imap_unordered(fn, tasks, chunksize=1)

    def close(self, cancel: bool = False) -> None:
        """Stop the workers: at once if ``cancel``, else after their last task."""
        if cancel:
            self._pool.terminate()
        else:
            self._pool.close()
        self._pool.join()
