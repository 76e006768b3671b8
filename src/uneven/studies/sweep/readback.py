"""Reading a sweep directory back, validated as input: every damaged file is one line naming it.

``sweep.json``, ``results.parquet`` and ``rows.jsonl`` are read with
:func:`uneven.core.files.read_input` (bounded regular files) and checked: a
``sweep.json`` that is not this format's JSON, a table that is not Parquet or
has other columns, a journal line that is not JSON or not a row of this sweep
(its ``run_index`` and ``status``), a value of the wrong type. :func:`read_rows`
returns the intact rows and names each damage; ``--resume`` keeps the intact
rows and runs the others again, and refuses (before touching the directory) a
``sweep.json`` it cannot trust.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from uneven.core import textsafe
from uneven.core.errors import InputError
from uneven.core.files import read_input
from uneven.reports.outputs import jsonable
from uneven.studies.sweep.row import Column

FORMAT = "uneven-sweep/1"
#: the journal of finished rows
JOURNAL = "rows.jsonl"
_TYPES = {"int": pa.int64(), "float": pa.float64(), "bool": pa.bool_(), "str": pa.string()}


def schema(columns: list[Column], metadata: dict[str, Any] | None = None) -> pa.Schema:
    """Arrow schema of a results table; each field carries its unit and meaning."""
    fields = [pa.field(c.name, _TYPES[c.kind], metadata={"unit": c.unit, "meaning": c.meaning}) for c in columns]
    meta = {"uneven.units": json.dumps({c.name: c.unit for c in columns})}
    for key, value in (metadata or {}).items():
        meta[f"uneven.{key}"] = json.dumps(jsonable(value), allow_nan=False)
    return pa.schema(fields, metadata=meta)


#: statuses a row may have
STATUSES = ("recovered", "not recovered", "failed")


class Damaged(InputError):
    """A file of a sweep directory that cannot be read back as ``uneven sweep`` wrote it.

    Args:
        path: the file.
        problem: what is damaged, in words.
        remedy: what ``--resume`` can still recover, or what to do.
    """

    def __init__(self, path: Path, problem: str, remedy: str) -> None:
        super().__init__(str(path), path.name, "<damaged>", f"{problem}; {remedy}")
        self.args = (f"{path}: damaged: {problem}; {remedy}",)
        self.problem = problem

    def __str__(self) -> str:
        return self.args[0]


def _row_ok(row: Any, total: int | None) -> str | None:
    """What is wrong with a journal row (None: nothing)."""
    if not isinstance(row, dict):
        return "not a JSON object"
    index = row.get("run_index")
    if isinstance(index, bool) or not isinstance(index, int) or index < 0 or (total is not None and index >= total):
        return f"run_index {textsafe.short(index, 30)} is not a run of this sweep"
    if row.get("status") not in STATUSES:
        return f"status {textsafe.short(row.get('status'), 30)} is not one of {', '.join(STATUSES)}"
    return None


def read_journal(path: Path, total: int | None = None) -> tuple[list[dict[str, Any]], int, list[str]]:
    """Rows of a journal, the byte length of its intact part (a torn last line is dropped), and damaged lines.

    Each damaged line (not JSON, not a row of this sweep) is named in the third
    list and left out: its run is missing, so ``--resume`` runs it again.
    """
    if not path.exists():
        return [], 0, []
    data = read_input(path, JOURNAL)
    intact = data[: data.rfind(b"\n") + 1]
    rows, damaged = [], []
    for number, line in enumerate(intact.splitlines(), start=1):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except ValueError:
            damaged.append(f"line {number} is not JSON")
            continue
        problem = _row_ok(row, total)
        if problem is None:
            rows.append(row)
        else:
            damaged.append(f"line {number}: {problem}")
    return rows, len(intact), damaged


def read_info(out: Path) -> dict[str, Any]:
    """``sweep.json``, checked: a JSON object of this format with its spec, scenario, runs and columns.

    Raises:
        Damaged: naming the file and what is wrong.
    """
    path = out / "sweep.json"
    data = read_input(path, "sweep.json")
    remedy = (
        "--resume cannot tell which sweep this is; start afresh with --overwrite, or read the rows with "
        "uneven.sweep.read_results if results.parquet is intact"
    )
    try:
        info = json.loads(data)
    except ValueError as exc:
        raise Damaged(path, f"not JSON ({textsafe.short(exc, 80)}; truncated?)", remedy) from None
    if not isinstance(info, dict) or info.get("format") != FORMAT:
        raise Damaged(path, f"not a {FORMAT} file", remedy)
    columns = info.get("columns")
    ok = isinstance(columns, dict) and all(
        isinstance(c, dict) and c.get("type") in _TYPES and isinstance(c.get("unit"), str) for c in columns.values()
    )
    total = info.get("total_runs")
    if not ok or isinstance(total, bool) or not isinstance(total, int) or total < 1:
        raise Damaged(path, "its columns or total_runs are missing or edited", remedy)
    return info


def _read_table(out: Path, declared: dict[str, Any] | None) -> tuple[pa.Table | None, str | None]:
    """``results.parquet`` (None if absent), or what is damaged in it."""
    path = out / "results.parquet"
    if not path.exists():
        return None, None
    data = read_input(path, "results.parquet")
    try:
        table = pq.read_table(pa.BufferReader(data))
    except (pa.ArrowException, OSError, ValueError) as exc:
        return None, f"not a Parquet table ({textsafe.short(exc, 80)})"
    names = table.schema.names
    if "run_index" not in names or "status" not in names or (declared is not None and set(names) != set(declared)):
        return None, "its columns are not the sweep's (see sweep.json)"
    rows = table.select(["run_index", "status"]).to_pylist()
    if any(_row_ok(r, None) is not None for r in rows):
        return None, "a run_index or status is not a sweep's"
    return table, None


def read_rows(out: Path, columns: list[Column] | None = None) -> tuple[pa.Table, list[tuple[Path, str]]]:
    """The intact rows of ``out`` (table and journal merged), and what is damaged: (file, problem) pairs.

    Raises:
        Damaged: ``sweep.json`` is (a table is needed to know the columns).
        InputError: a file is not a bounded regular file; no sweep results at all.
    """
    damaged: list[tuple[Path, str]] = []
    info = read_info(out) if (out / "sweep.json").exists() else None
    declared = info["columns"] if info else None
    total = info["total_runs"] if info else None
    table, problem = _read_table(out, declared)
    if problem is not None:
        damaged.append((out / "results.parquet", problem))
    rows: dict[int, dict[str, Any]] = {}
    if table is not None:
        rows.update((r["run_index"], r) for r in table.to_pylist())
    journal, _, bad = read_journal(out / JOURNAL, total)
    damaged += [(out / JOURNAL, b) for b in bad]
    rows.update((r["run_index"], r) for r in journal)
    if columns is not None:
        target = schema(columns)
    elif table is not None:
        target = table.schema  # the table's own schema, with its units and the sweep's metadata
    elif declared is not None:
        # the schema the writer gave the table: its columns and the sweep's spec and definitions
        meta = {"sweep": info["spec"], "definitions": info["definitions"]} if "definitions" in info else None
        cols = [Column(name, c["type"], c["unit"], c.get("meaning", "")) for name, c in declared.items()]
        target = schema(cols, meta)
    else:
        raise InputError(str(out), "sweep.json", None, "a sweep directory with its sweep.json (none found)")
    if not rows and table is None and not journal and info is None:
        raise InputError(str(out), "results.parquet", None, "a sweep directory with results (none found)")
    ordered = [{f.name: rows[k].get(f.name) for f in target} for k in sorted(rows)]
    try:
        return pa.Table.from_pylist(ordered, schema=target), damaged
    except (pa.ArrowException, ValueError, TypeError):
        pass
    good = []  # some row has a value of the wrong type: keep the rows that fit, name the others
    for r in ordered:
        try:
            pa.Table.from_pylist([r], schema=target)
            good.append(r)
        except (pa.ArrowException, ValueError, TypeError):
            damaged.append((out / JOURNAL, f"the row of run {r['run_index']} has a value of the wrong type"))
    return pa.Table.from_pylist(good, schema=target), damaged


def same_sweep(out: Path, info: dict[str, Any]) -> None:
    """Refuse to resume ``out`` if its ``sweep.json`` is damaged or describes another sweep than ``info``."""
    old = read_info(out)
    for key in ("format", "spec", "scenario", "total_runs"):
        if old.get(key) != jsonable(info[key]):
            raise InputError(
                "--resume",
                key,
                textsafe.short(old.get(key), 80),
                f"the same {key} as the sweep in {out} (now {textsafe.short(jsonable(info[key]), 80)}); "
                "use a new --out DIR for a different sweep",
            )
