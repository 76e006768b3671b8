"""In-process backend: one task after the other (``--workers 1``, tests, baselines)."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from typing import Any


class SerialBackend:
    """Runs every task in the calling process, in order."""

    name = "this process"
    workers = 1
    in_process = True

    def map_unordered(self, fn: Callable[[Any], Any], tasks: Iterable[Any]) -> Iterator[Any]:
        """Yield ``fn(task)`` for each task in turn."""
        for task in tasks:
            yield fn(task)

    def close(self, cancel: bool = False) -> None:
        """Nothing to release."""
