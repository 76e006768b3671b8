"""Ray backend: the same tasks on a Ray cluster (``--ray auto`` or ``--ray ADDRESS``).

Ray is an optional extra (``pip install 'uneven[ray]'``) imported only here.
``auto`` connects to the cluster in ``RAY_ADDRESS`` or the one started on this
machine with ``ray start --head``; ``ADDRESS`` is ``HOST:PORT`` of a head node
(or a ``ray://`` client address). A task is a chunk of points
(:mod:`uneven.studies.sweep.batch`); each Ray worker process loads the base scenario
once and runs every point on the same engine as a local worker (the compiled
one where it is built on that node), rebuilding each run from its task
(scenario name or path, overrides), so ``uneven`` must be importable on every
node and a scenario given as a file (and a controller of your own given as a
``PATH.py:NAME``: each worker re-imports it from its absolute path) must be
readable there at the same path.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from uneven.studies.sweep.backends.base import BackendError

INSTALL_HINT = "Ray is not installed: pip install 'uneven[ray]' (or pip install 'ray[default]')"


class RayBackend:
    """Tasks as Ray remote functions, one CPU each, at most ``2 x cluster CPUs`` in flight.

    Args:
        address: ``auto`` or the cluster address.
    """

    in_process = False

    def __init__(self, address: str) -> None:
        try:
            import ray
        except ImportError:
            raise BackendError(INSTALL_HINT) from None
        self._ray = ray
        try:
            ray.init(address=address, log_to_driver=False, logging_level=logging.WARNING)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            raise BackendError(
                f"cannot connect to a Ray cluster at {address!r}: {exc}; start one with "
                "`ray start --head --num-cpus=N` or pass --ray HOST:PORT"
            ) from None
        self.workers = max(1, int(ray.cluster_resources().get("CPU", 1)))
        self.name = f"Ray cluster at {address} ({self.workers} CPUs)"
        self._pending: list[Any] = []

    def map_unordered(self, fn: Callable[[Any], Any], tasks: Iterable[Any]) -> Iterator[Any]:
        """Yield ``fn(task)`` as each finishes on the cluster."""
        ray = self._ray
        remote = ray.remote(num_cpus=1, max_retries=0)(fn)
        todo = iter(tasks)
        limit = 2 * self.workers
        for task in todo:
            self._pending.append(remote.remote(task))
            if len(self._pending) >= limit:
                break
        while self._pending:
            done, self._pending = ray.wait(self._pending, num_returns=1)
            for ref in done:
                yield ray.get(ref)
            for task in todo:
                self._pending.append(remote.remote(task))
                break

    def close(self, cancel: bool = False) -> None:
        """Cancel unfinished tasks if ``cancel``, then disconnect (the cluster keeps running)."""
        if cancel:
            for ref in self._pending:
                self._ray.cancel(ref, force=True)
        self._pending = []
        self._ray.shutdown()
