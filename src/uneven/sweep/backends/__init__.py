"""Execution backends of a sweep, behind one small interface (:class:`Backend`).

- :class:`SerialBackend`: in this process (``--workers 1``);
- :class:`ProcessPoolBackend`: local processes, every core by default (``--backend processes``);
- :class:`ThreadBackend`: threads of this process, for compiled runs (``--backend threads``);
- :class:`RayBackend`: a Ray cluster (``--ray auto|ADDRESS``), Ray imported only then.

``--backend auto`` (the default) takes threads when the sweep's runs are
wholly compiled (the engine releases the GIL for a whole run: no worker
processes to start) and processes otherwise (the Python engine, a controller
in Python: they hold the GIL).
"""

from __future__ import annotations

from uneven.errors import InputError
from uneven.sweep.backends.base import Backend, BackendError
from uneven.sweep.backends.process_pool import ProcessPoolBackend, default_workers
from uneven.sweep.backends.serial import SerialBackend
from uneven.sweep.backends.threads import ThreadBackend

#: ``--backend`` values
KINDS = ("auto", "processes", "threads")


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
    workers: int | None = None, ray: str | None = None, kind: str | None = None, native: bool = False
) -> Backend:
    """The backend for ``--workers K`` / ``--ray ADDRESS`` / ``--backend KIND`` (default: every local core).

    Args:
        workers: processes or threads (default: every core; 1 runs in this process).
        ray: ``auto`` or a Ray cluster address.
        kind: ``auto`` (default), ``processes`` or ``threads``.
        native: the runs are wholly compiled (``auto`` then takes threads).
    """
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise InputError("--workers", "K", workers, "a whole number of processes or threads >= 1")
    kind = check_kind(kind, ray)
    if ray is not None:
        if workers is not None:
            raise InputError("--workers", "K", workers, "not with --ray (the cluster's CPUs are the workers)")
        from uneven.sweep.backends.ray_backend import RayBackend

        return RayBackend(ray)
    workers = workers or default_workers()
    if workers == 1:
        return SerialBackend()
    if kind == "threads" or (kind == "auto" and native):
        return ThreadBackend(workers)
    return ProcessPoolBackend(workers)


__all__ = [
    "KINDS",
    "Backend",
    "BackendError",
    "ProcessPoolBackend",
    "SerialBackend",
    "ThreadBackend",
    "check_kind",
    "default_workers",
    "make_backend",
]
