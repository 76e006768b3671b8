"""A sweep's directory, written as runs finish so that no finished row is lost.

Layout of ``DIR``::

    sweep.json       spec, scenario, versions, columns with units, state, counts
    results.parquet  the finished rows, sorted by run_index (units in the schema metadata)
    rows.jsonl       journal: one JSON line per finished run, in completion order
                     (removed once results.parquet holds every run)
    map.png          the chosen metric over the swept parameters (at the end)
    sweep.lock       locked (``fcntl.flock``) by the process writing the sweep; the
                     operating system releases it when that process ends, even by kill -9
    uneven-manifest.json  the files uneven writes here (see :mod:`uneven.reports.outdir`)

``DIR`` is written incrementally, so it is not replaced as a whole (unlike
``uneven run``'s output). Instead:

- every row a worker returns is appended to ``rows.jsonl`` at once (one line,
  flushed; floats as ``repr``, so they read back bit for bit);
- ``results.parquet`` and ``sweep.json`` are each written to a temporary name
  in ``DIR`` and renamed into place (:func:`os.replace`), so a reader only ever
  sees a complete file; ``results.parquet`` is rewritten at most every
  :data:`CONSOLIDATE_EVERY` seconds and at the end.

So if the process is killed (even ``kill -9``), ``results.parquet`` is a
readable table of the rows finished up to a second before, ``rows.jsonl``
holds every finished row (a line torn by the kill is ignored), and
:func:`read_results` merges the two; ``--resume`` reruns only the missing
runs. Files are not fsync'ed: this survives the process dying, not a power cut.

One process writes a sweep directory at a time: a second ``uneven sweep``
(``--resume`` or ``--overwrite``) on a directory whose lock is held is
refused. ``sweep.json`` says ``"state": "running"`` only while its writer
lives: if :func:`read_results` (or ``--resume``) finds it ``running`` with the
lock free, the writer died, and the state becomes ``killed`` with the counts
of the rows the journal and table hold.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import shutil
import sys
import time
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from uneven.core.errors import FileSystemError, InputError, OutputExistsError
from uneven.reports import outdir
from uneven.reports.outputs import versions, write_json
from uneven.simulation.metrics import DEFINITIONS
from uneven.studies.sweep.readback import (
    FORMAT,
    JOURNAL,
    Damaged,
    read_info,
    read_journal,
    read_rows,
    same_sweep,
    schema,
)
from uneven.studies.sweep.row import Column

#: seconds between rewrites of results.parquet while a sweep runs [s]
CONSOLIDATE_EVERY = 1.0
#: every file a sweep writes in its directory (listed in its manifest, without hashes: they change)
FILES = ("sweep.json", "results.parquet", JOURNAL, "map.png", outdir.LOCK)
#: files renamed into place from a temporary twin (a stale twin, see outdir.is_stale_temp, is removed on --resume)
TEMPORARIES = ("results.parquet", "sweep.json", outdir.MANIFEST, JOURNAL)


def _write_parquet(path: Path, table: pa.Table) -> None:
    tmp = outdir.temp_path(path)
    try:
        pq.write_table(table, tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def _lock(out: Path, create: bool) -> int | None:
    """Take ``out``'s sweep lock without waiting: its file descriptor, or ``None`` if another process holds it.

    Raises:
        FileNotFoundError: there is no lock file and ``create`` is false.
    """
    fd = os.open(out / outdir.LOCK, os.O_RDWR | (os.O_CREAT if create else 0), 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        return None
    return fd


def _counts(rows: list[dict[str, Any]]) -> dict[str, int]:
    counts = {"finished": len(rows), "recovered": 0, "not_recovered": 0, "failed": 0}
    for r in rows:
        counts[r["status"].replace(" ", "_")] += 1
    return counts


def _write_info_file(out: Path, data: dict[str, Any]) -> None:
    tmp = outdir.temp_path(out / "sweep.json")
    try:
        write_json(tmp, data)
        os.replace(tmp, out / "sweep.json")
    finally:
        tmp.unlink(missing_ok=True)


def _settle_state(out: Path, rows: list[dict[str, Any]]) -> None:
    """If ``sweep.json`` says ``running`` but no process holds the lock, record ``killed`` and the true counts."""
    try:
        info = read_info(out)
    except InputError:
        return
    if info.get("state") != "running":
        return
    try:
        fd = _lock(out, create=False)
    except OSError:
        fd = -1  # no lock file (a sweep of an older uneven): nobody can hold it
    if fd is None:
        return  # the writer is alive
    try:
        info["state"] = "killed"
        info["runs"] = {"total": info.get("total_runs"), **_counts(rows)}
        with contextlib.suppress(OSError):  # a read-only copy stays as it is
            _write_info_file(out, info)
    finally:
        if fd >= 0:
            os.close(fd)


def read_results(out: str | Path) -> pa.Table:
    """Every finished row of a sweep directory (also of one that was killed), sorted by ``run_index``.

    A directory whose writer died (``sweep.json`` says ``running``, the lock is
    free) gets ``"state": "killed"`` and the counts of the rows found.

    Raises:
        InputError: a file of the directory is damaged (names it, and what ``--resume`` can recover).
    """
    out = Path(out)
    table, damaged = read_rows(out)
    if damaged:
        path, problem = damaged[0]
        raise Damaged(
            path,
            problem + (f" (and {len(damaged) - 1} more)" if len(damaged) > 1 else ""),
            f"uneven sweep --resume --out {out} keeps the {table.num_rows} intact rows and reruns the others",
        )
    _settle_state(out, table.select(["status"]).to_pylist())
    return table


class ResultStore:
    """Appends finished rows to a sweep directory; see the module docstring for the layout.

    Use :meth:`create` or :meth:`resume`.

    Args:
        out: the sweep directory.
        columns: the table's columns.
        info: the ``sweep.json`` content (spec, scenario, versions); state and counts are added.
        total: number of runs of the sweep.
        rows: rows already finished (on ``--resume``).
    """

    def __init__(
        self, out: Path, columns: list[Column], info: dict[str, Any], total: int, rows: list[dict[str, Any]]
    ) -> None:
        self.out = out
        self.columns = columns
        self.info = info
        self.total = total
        self.schema = schema(columns, {"sweep": info["spec"], "definitions": DEFINITIONS})
        self._done: set[int] = set()
        self._counts = {"finished": 0, "recovered": 0, "not_recovered": 0, "failed": 0}
        self._remember(rows)
        self._batches = [self._table(sorted(rows, key=lambda r: r["run_index"]))] if rows else []
        self._pending: list[dict[str, Any]] = []
        self._journal = open(out / JOURNAL, "ab")  # kept open for the store's lifetime
        self._last = time.monotonic()
        self._lock_fd: int | None = None
        self._unsaved = False  # rows added since results.parquet was written

    # --- opening -------------------------------------------------------------
    @staticmethod
    def info_for(spec: dict[str, Any], scenario: dict[str, Any], columns: list[Column], total: int) -> dict[str, Any]:
        """The fixed part of ``sweep.json``."""
        return {
            "format": FORMAT,
            "spec": spec,
            "order": (
                "grid: Cartesian product of numpy.linspace(START, STOP, COUNT) per --param, in the order given, "
                "the last varying fastest; random: numpy.random.default_rng(seed).uniform(START, STOP, size=(N, P)), "
                "row i is run i; run_index counts from 0"
            ),
            "total_runs": total,
            "scenario": scenario,
            "versions": versions(("pyarrow",)),
            "columns": {c.name: {"unit": c.unit, "type": c.kind, "meaning": c.meaning} for c in columns},
            "definitions": DEFINITIONS,
            "files": {
                "results.parquet": "one row per finished run, sorted by run_index; units in the schema metadata",
                JOURNAL: "one JSON line per finished run, appended as runs finish; removed when the sweep completes",
                outdir.LOCK: "locked by the process writing the sweep (its pid inside); free when none is",
                outdir.MANIFEST: "the files uneven writes in this directory",
                "state": "running (a process writes it now), complete, interrupted (Ctrl-C, SIGTERM), stopped (an "
                "error), killed (the writer died: found running with the lock free); --resume completes any but "
                "complete",
                "writing": "results.parquet and sweep.json are written under a temporary name and renamed into "
                "place; the directory is written incrementally, not replaced as a whole",
            },
        }

    @staticmethod
    def check_new(out: Path, overwrite: bool = False) -> None:
        """Refuse an ``out`` a new sweep may not write (see :func:`uneven.reports.outdir.check_target`)."""
        outdir.check_target(out, overwrite)

    @staticmethod
    def _take_lock(out: Path) -> int:
        """Lock ``out`` for this process (its pid in the lock file), or refuse a second writer."""
        try:
            fd = _lock(out, create=True)
        except OSError as exc:
            raise FileSystemError.from_os(exc, "lock the sweep directory", str(out)) from None
        if fd is None:
            pid = outdir.sweep_locked(out)
            raise OutputExistsError(
                f"--out {out}",
                f"another uneven sweep (process {pid}) is writing this directory now",
                "one writer at a time: wait for it to finish or stop it, then add --resume to complete the sweep",
            )
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        return fd

    @classmethod
    def _open(cls, out: Path, lock_fd: int, make: Any) -> ResultStore:
        """Build a store with ``make()`` while holding ``lock_fd``; release it if that fails."""
        try:
            store = make()
            outdir.write_manifest(out, "sweep", growing=FILES)
            store._lock_fd = lock_fd
            store._write_info("running")
        except OSError as exc:
            os.close(lock_fd)
            raise FileSystemError.from_os(exc, "write the sweep in", str(out)) from None
        except BaseException:
            os.close(lock_fd)
            raise
        return store

    @classmethod
    def create(
        cls, out: Path, columns: list[Column], info: dict[str, Any], total: int, overwrite: bool = False
    ) -> ResultStore:
        """Start a new sweep in ``out``: a new or empty directory, or an earlier uneven output with ``overwrite``."""
        cls.check_new(out, overwrite)
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise FileSystemError.from_os(exc, "create the sweep directory", str(out)) from None
        fd = cls._take_lock(out)
        try:
            others = [p for p in out.iterdir() if p.name != outdir.LOCK]
            if others and not overwrite:  # appeared since the check
                cls.check_new(out, overwrite)
            foreign = [f for f in outdir.foreign_files(out) if f != outdir.LOCK]
            if foreign:
                raise OutputExistsError(
                    f"--out {out}",
                    f"holds files no uneven command wrote ({', '.join(foreign[: outdir.SHOWN])})",
                    "--overwrite replaces only uneven's files; move them away or choose another directory",
                )
            for p in others:  # every one is uneven's (checked above): the earlier output being replaced
                if p.is_dir():
                    shutil.rmtree(p)
                else:
                    p.unlink()
        except BaseException:
            os.close(fd)
            raise
        return cls._open(out, fd, lambda: cls(out, columns, info, total, []))

    @classmethod
    def resume(cls, out: Path, columns: list[Column], info: dict[str, Any], total: int) -> ResultStore:
        """Reopen the sweep in ``out``; its spec and scenario must be the ones given now."""
        path = out / "sweep.json"
        if not path.is_file():
            raise InputError(
                "--resume", "DIR", str(out), "a directory written by `uneven sweep` (it has no sweep.json)"
            )
        same_sweep(out, info)  # a damaged or different sweep.json is refused before the directory is touched
        fd = cls._take_lock(out)
        try:
            same_sweep(out, info)  # again, holding the lock
            for tmp in out.iterdir():
                if any(outdir.is_stale_temp(tmp, name) for name in TEMPORARIES):
                    tmp.unlink(missing_ok=True)
            good, intact, bad = read_journal(out / JOURNAL, total)
            for problem in bad:
                print(f"uneven: {out / JOURNAL}: damaged: {problem}; its run is run again", file=sys.stderr)
            if bad:  # keep only the intact lines: the damaged ones' runs run again
                tmp = outdir.temp_path(out / JOURNAL)
                try:
                    tmp.write_bytes(b"".join(json.dumps(r).encode() + b"\n" for r in good))
                    os.replace(tmp, out / JOURNAL)
                finally:
                    tmp.unlink(missing_ok=True)
            elif (out / JOURNAL).exists():
                os.truncate(out / JOURNAL, intact)  # drop a line torn by a kill
            rows = []
            if (out / "results.parquet").exists() or intact:
                table, damaged = read_rows(out, columns)
                rows = table.to_pylist()
                for path, problem in damaged:  # left out: those runs are missing, so they run again
                    print(f"uneven: {path}: damaged: {problem}; its run is run again", file=sys.stderr)
        except OSError as exc:
            os.close(fd)
            raise FileSystemError.from_os(exc, "resume the sweep in", str(out)) from None
        except BaseException:
            os.close(fd)
            raise
        return cls._open(out, fd, lambda: cls(out, columns, info, total, rows))

    # --- writing -------------------------------------------------------------
    @property
    def done(self) -> set[int]:
        """Run indices already finished."""
        return set(self._done)

    def add(self, rows: list[dict[str, Any]]) -> None:
        """Record finished rows: journal now, results.parquet when due."""
        self._remember(rows)
        for r in rows:
            self._journal.write(json.dumps({c.name: r.get(c.name) for c in self.columns}).encode() + b"\n")
        self._journal.flush()
        self._pending.extend(rows)
        self._unsaved = True
        if time.monotonic() - self._last >= CONSOLIDATE_EVERY:
            self.consolidate()

    def consolidate(self, state: str = "running") -> None:
        """Rewrite results.parquet with every finished row, and sweep.json's counts."""
        if self._unsaved or not (self.out / "results.parquet").exists():
            _write_parquet(self.out / "results.parquet", self.table())
            self._unsaved = False
            self._write_info(state)
        self._last = time.monotonic()

    def table(self) -> pa.Table:
        """Every finished row, sorted by run index."""
        if self._pending:
            merged = pa.concat_tables([*self._batches, self._table(self._pending)])
            self._batches = [merged.sort_by("run_index")]
            self._pending = []
        return self._batches[0] if self._batches else self._table([])

    def _table(self, rows: list[dict[str, Any]]) -> pa.Table:
        return pa.Table.from_pylist([{c.name: r.get(c.name) for c in self.columns} for r in rows], schema=self.schema)

    def _remember(self, rows: list[dict[str, Any]]) -> None:
        for r in rows:
            if r["run_index"] not in self._done:
                self._done.add(r["run_index"])
                self._counts["finished"] += 1
                self._counts[r["status"].replace(" ", "_")] += 1

    def counts(self) -> dict[str, int]:
        """Finished runs by status."""
        return dict(self._counts)

    def close(self, state: str) -> None:
        """Consolidate, record the state and release the lock; ``complete`` removes the journal."""
        try:
            self.consolidate(state)
            self._journal.close()
            if state == "complete":
                (self.out / JOURNAL).unlink(missing_ok=True)
            self._write_info(state)
        finally:
            self.release()

    def release(self) -> None:
        """Release the directory's lock (the operating system does it too when the process ends)."""
        if self._lock_fd is not None:
            os.close(self._lock_fd)
            self._lock_fd = None

    def _write_info(self, state: str) -> None:
        _write_info_file(self.out, {**self.info, "state": state, "runs": {"total": self.total, **self.counts()}})
