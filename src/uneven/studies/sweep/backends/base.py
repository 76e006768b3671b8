"""The execution backend interface: run a function over tasks, yield results as they finish.

A backend only moves work; what a run computes is :func:`uneven.studies.sweep.row.run_task`,
which depends on nothing but its task, so every backend gives the same rows.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from typing import Any, Protocol

from uneven.core.errors import UnevenError


class BackendError(UnevenError):
    """An execution backend cannot be used (not installed, cannot connect)."""


class Backend(Protocol):
    """Runs independent tasks somewhere and hands back their results in completion order.

    Attributes:
        name: short description for messages, e.g. ``local pool (2 processes)``.
        workers: how many tasks run at once.
        in_process: tasks run in this process (threads, serial): no messages to amortise.
    """

    name: str
    workers: int
    in_process: bool

    def map_unordered(self, fn: Callable[[Any], Any], tasks: Iterable[Any]) -> Iterator[Any]:
        """Yield ``fn(task)`` for every task, in the order they finish."""
        ...

    def close(self, cancel: bool = False) -> None:
        """Release the workers; ``cancel`` drops unfinished tasks at once (Ctrl-C)."""
        ...
