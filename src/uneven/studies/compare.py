"""``uneven compare``: the same sweep for several controllers, one table, basin sizes, ``compare.png``.

Layout of ``DIR``::

    runs/<controller>/   one sweep per controller (sweep.json, results.parquet, map.png), resumable
    results.parquet      every run of every controller; column ``controller`` first (units in the metadata)
    basin.csv            per controller and value of the first parameter: the largest and smallest value
                         of the second that recovered, and the recovered fraction (one parameter: one
                         row per controller)
    compare.json         the command, the controllers, the basin table, each controller's recovered
                         fraction of the whole grid, and ``cannot_run``: the controllers that cannot run
                         this scenario at all, each with the one-line reason
    compare.png          every controller's recovered boundary on one map (its title names those that
                         cannot run)

``--criterion completed`` counts the runs that completed without failing (the
robot stayed up: ``recovered`` or ``not recovered``) instead of those that
recovered: for disturbances that go on to the end of the run (a moving floor,
a tilting deck), where no run can be at rest at its end. The column names
then say ``completed`` (``largest_completed KEY``, ``completed_fraction``).

``--controllers all`` is every registered controller type. A controller that
cannot run the scenario at all (its own validation refuses it: ``com-knee``
needs a knee joint, for example) is not dropped silently: it is left out of
the runs, and the reason is printed, recorded in ``compare.json`` and named in
``compare.png``; every other controller still runs. If none can run, the
first one's error is raised, before any run.

Each controller's sweep is ``uneven sweep SCENARIO ... --set controller.type=T``:
a type other than the scenario's starts from a fresh ``[controller]`` table
(automatic gains); the scenario's own type keeps its table (e.g. the paper's gains).
"""

from __future__ import annotations

import csv
import os
import shlex
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from uneven.core import textsafe
from uneven.core.errors import InputError
from uneven.core.files import check_not_root, check_output_kind
from uneven.core.interrupts import signal_number
from uneven.reports.outdir import temp_path
from uneven.reports.outputs import write_json
from uneven.studies.sweep.runner import SweepInterrupted, SweepResult, run_options, run_sweep
from uneven.studies.sweep.spec import SweepSpec, plan

#: what a comparison counts: criterion -> the statuses that count
CRITERIA = {"recovered": ("recovered",), "completed": ("recovered", "not recovered")}


class CompareResult(NamedTuple):
    """A finished comparison.

    Attributes:
        out: the comparison directory.
        table: every row, column ``controller`` first.
        basin: the rows of ``basin.csv``.
        fractions: controller -> fraction of its grid meeting the criterion (recovered, or completed) [-].
        sweeps: controller -> its sweep's result.
        cannot_run: controller -> why it cannot run the scenario (one line); it has no sweep.
    """

    out: Path
    table: pa.Table
    basin: list[dict[str, Any]]
    fractions: dict[str, float]
    sweeps: dict[str, SweepResult]
    cannot_run: dict[str, str]


def parse_controllers(text: str) -> list[str]:
    """``A,B,...`` -> distinct registered controller types, in the order given; ``all``: every one, registry order."""
    from uneven.controllers.registry import CONTROLLER_TYPES

    known = list(CONTROLLER_TYPES)
    if text.strip() == "all":
        return known
    names = [p.strip() for p in text.split(",") if p.strip()]
    if not names or any(n not in known for n in names) or len(set(names)) != len(names):
        raise InputError(
            "--controllers", "A,B,...", text, f"all, or distinct controller types out of: {', '.join(known)}"
        )
    return names


def counted(table: pa.Table, criterion: str = "recovered") -> np.ndarray:
    """Which rows of a sweep table meet ``criterion`` (:data:`CRITERIA`)."""
    return np.isin(np.array(table.column("status").to_pylist()), CRITERIA[criterion])


def basin(table: pa.Table, controller: str, columns: list[str], criterion: str = "recovered") -> list[dict[str, Any]]:
    """The basin rows of one controller's sweep table (see the module docstring)."""
    rec = counted(table, criterion)
    if len(columns) == 1:
        x = np.array(table.column(columns[0]).to_pylist(), dtype=float)
        return [_extent({"controller": controller}, columns[0], x, rec, criterion)]
    x = np.array(table.column(columns[0]).to_pylist(), dtype=float)
    y = np.array(table.column(columns[1]).to_pylist(), dtype=float)
    return [
        _extent({"controller": controller, columns[0]: float(xv)}, columns[1], y[x == xv], rec[x == xv], criterion)
        for xv in np.unique(x)
    ]


def _extent(row: dict[str, Any], name: str, values: np.ndarray, rec: np.ndarray, criterion: str) -> dict[str, Any]:
    return {
        **row,
        f"largest_{criterion} {name}": float(values[rec].max()) if rec.any() else None,
        f"smallest_{criterion} {name}": float(values[rec].min()) if rec.any() else None,
        f"{criterion}_fraction": float(rec.mean()) if rec.size else 0.0,
        "runs": int(rec.size),
    }


def run_compare(
    scenario: str,
    controllers: list[str],
    params: list[str],
    overrides: list[str] | None,
    out: str | Path,
    *,
    workers: int | None = None,
    ray: str | None = None,
    backend_kind: str | None = None,
    chunk: int | None = None,
    resume: bool = False,
    metric: str | None = None,
    progress: bool = True,
    criterion: str = "recovered",
) -> CompareResult:
    """Run the sweep for every controller into ``out/runs/<controller>`` and combine them.

    Raises:
        InputError: bad controllers, parameters or directory, before any run.
    """
    out = Path(out)
    if criterion not in CRITERIA:
        raise InputError("--criterion", "NAME", criterion, " or ".join(CRITERIA))
    specs = {
        c: SweepSpec.from_options(scenario, params, [*(overrides or []), f"controller.type={c}"]) for c in controllers
    }
    cannot_run: dict[str, str] = {}
    errors: dict[str, InputError] = {}
    sizes: dict[str, int] = {}
    for c, spec in specs.items():
        try:
            sizes[c] = len(plan(spec).tasks)  # every point validated (or a representative set), no run
        except InputError as exc:
            errors[c] = exc
            cannot_run[c] = str(exc)
    if len(errors) == len(specs):
        raise next(iter(errors.values()))
    specs = {c: spec for c, spec in specs.items() if c not in cannot_run}
    first = next(iter(specs.values()))
    if first.kind != "grid" or len(first.params) > 2:
        raise InputError("--param", "KEY=START:STOP:COUNT", params, "one or two grid parameters")
    check_not_root(out)
    check_output_kind(out)
    if not resume and out.exists() and (not out.is_dir() or any(out.iterdir())):
        hint = " (it holds a comparison: add --resume to complete it)" if (out / "compare.json").exists() else ""
        raise InputError("--out", "DIR", str(out), f"a new or empty directory{hint}")
    argv = ["uneven", "compare", scenario, "--controllers", ",".join(controllers)]
    for p in params:
        argv += ["--param", p]
    for o in overrides or []:
        argv += ["--set", o]
    if criterion != "recovered":
        argv += ["--criterion", criterion]
    how = run_options(workers, ray, backend_kind, chunk, metric)
    resume_command = shlex.join([*argv, "--out", str(out), *how, "--resume"])
    total = sum(sizes[c] for c in specs)
    sweeps = {}
    try:
        for c, spec in specs.items():
            sub = out / "runs" / c
            again = resume and (sub / "sweep.json").exists()
            sweeps[c] = run_sweep(
                spec,
                sub,
                workers=workers,
                ray=ray,
                backend_kind=backend_kind,
                chunk=chunk,
                resume=again,
                metric=metric,
                progress=progress,
            )
        tables = []
        for c, result in sweeps.items():
            t = result.table
            tables.append(t.add_column(0, pa.field("controller", pa.string()), pa.array([c] * t.num_rows, pa.string())))
        table = pa.concat_tables(tables, promote_options="default")
        _write_parquet(out / "results.parquet", table)
        rows = [r for c, result in sweeps.items() for r in basin(result.table, c, first.columns, criterion)]
        fractions = {c: float(np.mean(counted(r.table, criterion))) for c, r in sweeps.items()}
        _write_csv(out / "basin.csv", rows)
        write_json(
            out / "compare.json",
            {
                "command": shlex.join([*argv, "--out", str(out)]),
                "scenario": scenario,
                "controllers": controllers,
                "params": first.columns,
                "set": list(overrides or []),
                "criterion": f"{criterion}: status in {list(CRITERIA[criterion])}",
                f"{criterion}_fraction": fractions,
                "cannot_run": cannot_run,
                "basin": rows,
                "files": {
                    "runs/<controller>/": "that controller's sweep "
                    "(uneven sweep ... --set controller.type=<controller>)",
                    "results.parquet": "every run, column controller first; units in the schema metadata",
                    "basin.csv": f"largest / smallest {criterion} value of the last parameter per value of the first",
                    "compare.png": f"every controller's {criterion} boundary on one map",
                },
            },
        )
        from uneven.studies.compare_plot import draw_compare

        points = {}
        for c, result in sweeps.items():
            rec = counted(result.table, criterion)
            cols = [np.array(result.table.column(name).to_pylist(), dtype=float)[rec] for name in first.columns]
            points[c] = tuple(cols)
        title = first.scenario.rsplit("/", 1)[-1]
        draw_compare(
            rows,
            first.columns,
            fractions,
            title,
            out / "compare.png",
            points,
            cannot_run=list(cannot_run),
            word=criterion,
        )
    except KeyboardInterrupt as exc:  # also between two sweeps: the finished ones are kept, --resume completes
        done = sum(r.counts["finished"] for r in sweeps.values()) + getattr(exc, "finished", 0)
        raise SweepInterrupted(out, done, total, resume_command, signal_number(exc)) from None
    return CompareResult(out, table, rows, fractions, sweeps, cannot_run)


def _write_parquet(path: Path, table: pa.Table) -> None:
    tmp = temp_path(path)
    try:
        pq.write_table(table, tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def _write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    """The rows as CSV; header cells from inputs (parameter keys) made one line by :func:`textsafe.csv_header`."""
    tmp = temp_path(path)
    try:
        with open(tmp, "w", newline="", encoding="utf-8") as f:
            writer = csv.writer(f)
            writer.writerow([textsafe.csv_header(k) for k in rows[0]])
            writer.writerows([["" if v is None else v for v in r.values()] for r in rows])
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
