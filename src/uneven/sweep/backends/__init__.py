"""Execution backends of a sweep, behind one small interface (:class:`Backend`).

- :class:`SerialBackend`: in this process (``--workers 1``);
- :class:`ProcessPoolBackend`: local processes, every core by default (``--workers K``);
- :class:`RayBackend`: a Ray cluster (``--ray auto|ADDRESS``), Ray imported only then.
"""

from __future__ import annotations

from uneven.errors import InputError
from uneven.sweep.backends.base import Backend, BackendError
from uneven.sweep.backends.process_pool import ProcessPoolBackend, default_workers
from uneven.sweep.backends.serial import SerialBackend


def make_backend(workers: int | None = None, ray: str | None = None) -> Backend:
    """The backend for ``--workers K`` / ``--ray ADDRESS`` (default: a local pool over all cores)."""
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise InputError("--workers", "K", workers, "a whole number of processes >= 1")
    if ray is not None:
        if workers is not None:
            raise InputError("--workers", "K", workers, "not with --ray (the cluster's CPUs are the workers)")
        from uneven.sweep.backends.ray_backend import RayBackend

        return RayBackend(ray)
    workers = workers or default_workers()
    if workers == 1:
        return SerialBackend()
    return ProcessPoolBackend(workers)


__all__ = ["Backend", "BackendError", "ProcessPoolBackend", "SerialBackend", "default_workers", "make_backend"]
