"""Ray backend: the same tasks on a Ray cluster (``--ray local``, ``--ray auto`` or ``--ray ADDRESS``).

Ray is an optional extra (``pip install 'uneven[ray]'``) imported only here.

- ``local``: ``uneven`` starts a private Ray head on this machine for the sweep
  and stops it at the end (also on Ctrl-C or an error): free loopback ports,
  its own temporary directory, a fresh random authentication token that lives
  only in this process's environment, one CPU per core. It never attaches to,
  or stops, another Ray running here.
- ``auto``: the cluster in ``RAY_ADDRESS``, or the one started on this machine
  with ``ray start --head``;
- ``ADDRESS``: ``HOST:PORT`` of a head node (or a ``ray://`` client address).

A cluster with token authentication (Ray's default) needs its token: set
``RAY_AUTH_TOKEN`` (``ray get-auth-token`` on the head prints it) or
``RAY_AUTH_TOKEN_PATH``; a refused token is one line saying so. A task is a chunk of points
(:mod:`uneven.studies.sweep.batch`); each Ray worker process loads the base scenario
once and runs every point on the same engine as a local worker (the compiled
one where it is built on that node), rebuilding each run from its task
(scenario name or path, overrides), so ``uneven`` must be importable on every
node and a scenario given as a file (and a controller of your own given as a
``PATH.py:NAME``: each worker re-imports it from its absolute path) must be
readable there at the same path.
"""

from __future__ import annotations

import contextlib
import logging
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

from uneven.studies.sweep.backends.base import BackendError

INSTALL_HINT = "Ray is not installed: pip install 'uneven[ray]' (or pip install 'ray[default]')"
#: ``--ray local``: a private head started and stopped by uneven
LOCAL = "local"
#: seconds to wait for the private head to come up [s]
START_TIMEOUT = 120.0
#: the ports a Ray head listens on (each one free on loopback, chosen at start)
PORT_OPTIONS = (
    "--port",
    "--node-manager-port",
    "--object-manager-port",
    "--ray-client-server-port",
    "--dashboard-agent-listen-port",
    "--dashboard-agent-grpc-port",
    "--metrics-export-port",
    "--runtime-env-agent-port",
    "--dashboard-port",
)


def _free_ports(n: int) -> list[int]:
    """``n`` distinct free TCP ports on loopback (held open together, so they differ)."""
    socks = [socket.socket() for _ in range(n)]
    try:
        for s in socks:
            s.bind(("127.0.0.1", 0))
        return [s.getsockname()[1] for s in socks]
    finally:
        for s in socks:
            s.close()


class PrivateHead:
    """A Ray head of this process alone: free ports, its own directory and token; :meth:`stop` ends it.

    Args:
        num_cpus: CPUs the head offers (default: the cores this process may use).
    """

    def __init__(self, num_cpus: int | None = None) -> None:
        from uneven.studies.sweep.backends.process_pool import default_workers

        self.token = secrets.token_hex(32)
        self.tmp = Path(tempfile.mkdtemp(prefix="uneven-ray-", dir="/tmp" if os.path.isdir("/tmp") else None))
        ports = _free_ports(len(PORT_OPTIONS))
        self.address = f"127.0.0.1:{ports[0]}"
        argv = [sys.executable, "-m", "ray.scripts.scripts", "start", "--head", "--block"]
        argv += ["--node-ip-address=127.0.0.1", f"--temp-dir={self.tmp / 'ray'}"]
        argv += [f"{flag}={port}" for flag, port in zip(PORT_OPTIONS, ports, strict=True)]
        argv += [f"--num-cpus={num_cpus or default_workers()}", "--include-dashboard=false", "--disable-usage-stats"]
        env = {**os.environ, "RAY_AUTH_TOKEN": self.token, "RAY_GRACEFUL_SHUTDOWN_DRAIN_TIMEOUT_S": "0"}
        env.pop("RAY_ADDRESS", None)
        self._log = open(self.tmp / "ray-start.log", "wb")  # noqa: SIM115 - closed by stop()
        # its own session: stop() signals the head's whole process group, never any other Ray
        self.proc = subprocess.Popen(argv, env=env, stdout=self._log, stderr=subprocess.STDOUT, start_new_session=True)
        try:
            self._wait()
        except BaseException:
            self.stop()
            raise

    def _wait(self) -> None:
        marker = self.tmp / "ray" / "ray_current_cluster"
        deadline = time.monotonic() + START_TIMEOUT
        while not (marker.is_file() and marker.stat().st_size > 0):
            if self.proc.poll() is not None or time.monotonic() > deadline:
                from uneven.core.errors import InputError
                from uneven.core.files import read_input

                try:
                    log = read_input(self.tmp / "ray-start.log", "output")[-400:].decode(errors="replace")
                except InputError:
                    log = ""
                last = " ".join(log.split())[-200:]
                raise BackendError(f"--ray local: the private Ray head did not start ({last or 'no output'})")
            time.sleep(0.5)

    def stop(self) -> None:
        """SIGTERM the head's process group (SIGKILL after 30 s), then remove its directory."""
        if self.proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(30)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(self.proc.pid, signal.SIGKILL)  # any child the head left behind
        self._log.close()
        shutil.rmtree(self.tmp, ignore_errors=True)


def _reload_token() -> None:
    """Make Ray read its token from the environment again.

    Ray's C++ token loader keeps the first token it read for the whole process: without this, a process that
    used one cluster (a private head's token) sends that stale token to the next one, which refuses it.
    """
    try:
        from ray._raylet import AuthenticationTokenLoader
    except ImportError:  # a Ray without token authentication
        return
    AuthenticationTokenLoader.instance().reset_cache()


def _auth_failed(exc: BaseException) -> bool:
    text = f"{type(exc).__name__} {exc}".lower()
    return "authentication" in text or "auth token" in text or "token" in text and "invalid" in text


class RayBackend:
    """Tasks as Ray remote functions, one CPU each, at most ``2 x cluster CPUs`` in flight.

    Args:
        address: ``local`` (a private head, see :class:`PrivateHead`), ``auto`` or the cluster address.
    """

    in_process = False

    def __init__(self, address: str) -> None:
        try:
            import ray
        except ImportError:
            raise BackendError(INSTALL_HINT) from None
        self._ray = ray
        self._head: PrivateHead | None = None
        self._saved_token = os.environ.get("RAY_AUTH_TOKEN")
        target = address
        if address == LOCAL:
            self._head = PrivateHead()
            target = self._head.address
            os.environ["RAY_AUTH_TOKEN"] = self._head.token  # this process's client only; put back by close()
        try:
            self._connect(target)
        except Exception as exc:  # noqa: BLE001 - Ray raises many kinds; each becomes one line
            self._stop_head()
            reason = " ".join(str(exc).split())[:300]
            if _auth_failed(exc):
                raise BackendError(
                    f"the Ray cluster at {address!r} refused this client's authentication ({reason}): set "
                    "RAY_AUTH_TOKEN to the cluster's token (`ray get-auth-token` on its head prints it), or use "
                    "--ray local for a private cluster uneven starts and stops"
                ) from None
            raise BackendError(
                f"cannot connect to a Ray cluster at {address!r}: {reason}; use --ray local (a private cluster), "
                "start one with `ray start --head --num-cpus=N`, or pass --ray HOST:PORT"
            ) from None
        self.workers = max(1, int(ray.cluster_resources().get("CPU", 1)))
        where = f"private Ray head at {target}" if self._head else f"Ray cluster at {address}"
        self.name = f"{where} ({self.workers} CPUs)"
        self._pending: list[Any] = []

    def _connect(self, target: str) -> None:
        """``ray.init`` on ``target`` with the token in the environment.

        A private head that is alive but not answering yet (a loaded machine) is tried again every second until
        :data:`START_TIMEOUT`; a refused token is not tried again.
        """
        ray = self._ray
        deadline = time.monotonic() + START_TIMEOUT
        while True:
            _reload_token()  # the token of this cluster, not one cached from an earlier one
            try:
                ray.init(address=target, log_to_driver=False, logging_level=logging.WARNING)
                return
            except Exception as exc:
                with contextlib.suppress(Exception):
                    ray.shutdown()
                alive = self._head is not None and self._head.proc.poll() is None
                if not alive or _auth_failed(exc) or time.monotonic() > deadline:
                    raise
                time.sleep(1.0)

    def _stop_head(self) -> None:
        if self._head is not None:
            self._head.stop()
            self._head = None
            if self._saved_token is None:
                os.environ.pop("RAY_AUTH_TOKEN", None)
            else:
                os.environ["RAY_AUTH_TOKEN"] = self._saved_token
            _reload_token()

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
        try:
            self._ray.shutdown()
        finally:
            self._stop_head()
