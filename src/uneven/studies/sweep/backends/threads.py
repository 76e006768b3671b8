"""Local backend: threads of this process (``--backend threads``).

The compiled engine releases the GIL for a whole run, so threads run compiled
runs on every core without starting worker processes (no interpreter start,
imports or pickling per worker; one process's memory). Runs that hold the GIL
(the Python engine, a controller written in Python) gain nothing from
threads: the automatic choice gives them processes.

Ctrl-C and SIGTERM reach the main thread, which stops handing out tasks; the
threads finish the run they are in and the process waits for them (at most
:data:`CANCEL_WAIT`): a thread still inside the compiled engine when the
interpreter shuts down would abort it ("terminate called without an active
exception") instead of exiting with the interrupt's code.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from uneven.studies.sweep.backends.process_pool import default_workers

#: how often the main thread wakes up while waiting for a result [s] (signals are handled then)
POLL = 0.2
#: how long an interrupted sweep waits for its threads to finish the run they are in [s]
CANCEL_WAIT = 60.0

_DONE, _RESULT, _ERROR = range(3)
_END = object()


class ThreadBackend:
    """``workers`` daemon threads taking tasks from a shared iterator.

    Args:
        workers: number of threads (default: every core available).
    """

    in_process = True

    def __init__(self, workers: int | None = None) -> None:
        self.workers = workers or default_workers()
        self.name = f"local threads ({self.workers})"
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []

    def map_unordered(self, fn: Callable[[Any], Any], tasks: Iterable[Any]) -> Iterator[Any]:
        """Yield ``fn(task)`` as each finishes; an exception in a thread stops the others and is raised here."""
        source = iter(tasks)
        lock = threading.Lock()
        results: queue.SimpleQueue = queue.SimpleQueue()

        def work() -> None:
            try:
                while not self._stop.is_set():
                    with lock:
                        task = next(source, _END)
                    if task is _END:
                        break
                    results.put((_RESULT, fn(task)))
            except BaseException as exc:  # noqa: BLE001 - handed to the main thread, which raises it
                results.put((_ERROR, exc))
            finally:
                results.put((_DONE, None))

        self._stop.clear()
        self._threads = [
            threading.Thread(target=work, name=f"uneven-sweep-{i}", daemon=True) for i in range(self.workers)
        ]
        for t in self._threads:
            t.start()
        running = len(self._threads)
        while running:
            try:
                kind, value = results.get(timeout=POLL)
            except queue.Empty:
                continue
            if kind == _DONE:
                running -= 1
            elif kind == _ERROR:
                self._stop.set()
                raise value
            else:
                yield value

    def close(self, cancel: bool = False) -> None:
        """Stop handing out tasks and wait for the threads: done by then, or (cancel) at most :data:`CANCEL_WAIT`."""
        import time

        self._stop.set()
        deadline = time.monotonic() + CANCEL_WAIT
        for t in self._threads:
            t.join(timeout=max(0.0, deadline - time.monotonic()) if cancel else None)
        self._threads = []
