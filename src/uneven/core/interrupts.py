"""Ctrl-C and SIGTERM: both stop a command the same way, and never halfway through storing a result.

:func:`sigterm_as_interrupt` makes SIGTERM raise :class:`Terminated` (a
:class:`KeyboardInterrupt`), so every ``except KeyboardInterrupt`` and
``finally`` that cleans up after Ctrl-C also runs for ``kill``/``systemd``/a
batch scheduler stopping the process. :func:`deferred` holds both signals
while a block runs (a sweep row being stored, an output directory being
renamed into place) and delivers them after it.

``kill -9`` cannot be caught; what it leaves is handled where the files are
(:func:`uneven.reports.outdir.clean_stale`, a sweep's journal and lock).
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from typing import Any

#: the signals handled like Ctrl-C
SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Terminated(KeyboardInterrupt):
    """SIGTERM asked the process to stop; handled like Ctrl-C.

    Attributes:
        signum: the signal number (:data:`signal.SIGTERM`).
    """

    signum = signal.SIGTERM


def signal_number(exc: BaseException) -> int:
    """The signal behind an interrupt: SIGTERM for :class:`Terminated`, else SIGINT."""
    return int(getattr(exc, "signum", signal.SIGINT))


def _raise_terminated(signum: int, frame: Any) -> None:
    raise Terminated


@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """Within the block, SIGTERM raises :class:`Terminated` (main thread only; elsewhere a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """Hold SIGINT and SIGTERM until the block is done, then deliver them to the previous handlers.

    Main thread only; elsewhere a no-op.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = {s: signal.signal(s, lambda signum, frame: caught.append(signum)) for s in SIGNALS}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler if handler is not None else signal.SIG_DFL)
        for s in dict.fromkeys(caught):
            signal.raise_signal(s)
