"""``uneven compare``: the same sweep for several controllers, one table, basin sizes, ``compare.png``.

Layout of ``DIR``::

    runs/<controller>/   one sweep per controller (sweep.json, results.parquet, map.png), resumable
    results.parquet      every run of every controller; column ``controller`` first (units in the metadata)
    basin.csv            per controller and value of the first parameter: the largest and smallest value
                         of the second that recovered, the robust basin (below), and the recovered
                         fraction (one parameter: one row per controller)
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

**Robust basin.** A recovered region can have pockets: a larger push recovered,
a smaller one not. ``largest_recovered`` and ``smallest_recovered`` are the
extreme values that recovered, pockets or not; the robust basin stops at the
first pocket. On each line of the last parameter, with ``--origin V`` its
undisturbed value (default 0: no push, a level deck; 90 for a tilt in
``initial.phi_deg`` on the rotating surface, 120 for a heel raise on the
jointed toe), ``robust_smallest_recovered`` .. ``robust_largest_recovered`` is
the longest run of consecutive grid values that holds the grid value nearest
``V`` and of which every value recovered, and ``robust_magnitude_recovered``
the largest ``|v - V|`` such that every grid value at most that far from ``V``
recovered (:func:`robust_extent`); all empty when the value nearest ``V``
does not recover. With sensor noise, ``--replicas COLUMN:K`` names a swept
seed (``--param 'disturbance[0].seed=0:4:5'``: 5 replicas) and a point counts
when at least ``K`` of its replicas recover (the plain extent and the fraction
in ``basin.csv`` then count points, not runs).

``--controllers all`` is every registered controller type (with any installed
entry point of group ``uneven.controllers``); a controller of your own is
``PATH.py:NAME`` (relative to the current directory) or ``MODULE:NAME``, and is
labelled ``STEM.NAME`` (``MODULE.NAME``) in the table and in ``runs/``. A controller that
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
from uneven.core.fields import FieldProblem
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
    """``A,B,...`` -> distinct controller types, in the order given; ``all``: every registered one, registry order.

    A type is a registered name (built-in, or an installed entry point) or a controller of the user's own,
    ``PATH.py:NAME`` (relative to the current directory) or ``MODULE:NAME``: each is loaded now, so that a
    missing file or a broken plug-in is one error before any run.
    """
    from uneven.controllers.registry import controller_type, registered

    known = registered()
    if text.strip() == "all":
        return known
    names = [p.strip() for p in text.split(",") if p.strip()]
    plugin = [n for n in names if n not in known and ":" in n]
    if not names or any(n not in known and ":" not in n for n in names) or len(set(names)) != len(names):
        raise InputError(
            "--controllers",
            "A,B,...",
            text,
            f"all, or distinct controller types out of: {', '.join(known)}; or PATH.py:NAME, MODULE:NAME",
        )
    for name in plugin:
        try:
            controller_type(name)
        except FieldProblem as exc:
            raise InputError("--controllers", "A,B,...", name, exc.expected) from None
    labels = [controller_label(n) for n in names]
    if len(set(labels)) != len(labels):
        raise InputError(
            "--controllers", "A,B,...", text, "controllers whose labels (runs/LABEL/) differ: " + ", ".join(labels)
        )
    return names


def controller_label(spec: str) -> str:
    """A controller's name in the table, ``basin.csv``, the figure and ``runs/LABEL/``.

    A registered type is its name; ``PATH.py:NAME`` is ``STEM.NAME`` (the file's stem), ``MODULE:NAME`` is
    ``MODULE.NAME``.
    """
    where, sep, attr = spec.rpartition(":")
    if not sep:
        return spec
    stem = Path(where).stem if where.endswith(".py") else where
    return f"{stem}.{attr}"


def counted(table: pa.Table, criterion: str = "recovered") -> np.ndarray:
    """Which rows of a sweep table meet ``criterion`` (:data:`CRITERIA`)."""
    return np.isin(np.array(table.column("status").to_pylist()), CRITERIA[criterion])


def basin(
    table: pa.Table,
    controller: str,
    columns: list[str],
    criterion: str = "recovered",
    origin: float = 0.0,
    replicas: tuple[str, int] | None = None,
) -> list[dict[str, Any]]:
    """The basin rows of one controller's sweep table (see the module docstring).

    Args:
        table: the controller's sweep table.
        controller: its label.
        columns: the swept parameter columns, in ``--param`` order.
        criterion: what counts (:data:`CRITERIA`).
        origin: the undisturbed value of the last parameter, where the robust basin starts [its unit].
        replicas: ``(column, k)``: ``column`` (one of ``columns``) numbers seeded replicas of each point,
            and a point counts when at least ``k`` of its replicas meet the criterion.
    """
    params, values, met = grid_points(table, columns, criterion, replicas)
    if len(params) == 1:
        return [_extent({"controller": controller}, params[0], values[:, 0], met, criterion, origin, table.num_rows)]
    x, y = values[:, 0], values[:, 1]
    per_x = table.num_rows // max(1, len(np.unique(x)))
    return [
        _extent(
            {"controller": controller, params[0]: float(xv)},
            params[1],
            y[x == xv],
            met[x == xv],
            criterion,
            origin,
            per_x,
        )
        for xv in np.unique(x)
    ]


def grid_points(
    table: pa.Table, columns: list[str], criterion: str = "recovered", replicas: tuple[str, int] | None = None
) -> tuple[list[str], np.ndarray, np.ndarray]:
    """``(params, values, met)``: the basin's parameters, its points (points, params) and which meet the criterion.

    Without ``replicas`` one point per run; with ``(column, k)``, one per combination of the other
    parameters, met when at least ``k`` of its runs (its replicas) meet the criterion.
    """
    met = counted(table, criterion)
    params = [c for c in columns if replicas is None or c != replicas[0]]
    values = np.column_stack([np.array(table.column(c).to_pylist(), dtype=float) for c in params])
    if replicas is not None:
        points, inverse = np.unique(values, axis=0, return_inverse=True)
        met = np.bincount(inverse.reshape(-1), weights=met.astype(float), minlength=len(points)) >= replicas[1]
        values = points
    return params, values, met


def check_replicas(replicas: str | None, columns: list[str], counts: list[int]) -> tuple[str, int] | None:
    """``--replicas COLUMN:K``: a swept column that numbers seeded replicas, and how many must meet the criterion.

    Raises:
        InputError: not ``COLUMN:K`` with ``COLUMN`` a ``--param`` column and ``1 <= K <=`` its count.
    """
    if replicas is None:
        return None
    column, sep, k = replicas.rpartition(":")
    if not sep or column not in columns or not k.isdigit():
        raise InputError(
            "--replicas",
            "COLUMN:K",
            replicas,
            f"COLUMN:K with COLUMN one of the --param columns ({', '.join(columns)})",
        )
    n = counts[columns.index(column)]
    if not 1 <= int(k) <= n:
        raise InputError("--replicas", "COLUMN:K", replicas, f"K from 1 to the {n} replicas of {column}")
    if len(columns) - 1 not in (1, 2):
        raise InputError("--param", "KEY=START:STOP:COUNT", columns, "one or two grid parameters besides the replicas")
    return column, int(k)


def robust_extent(
    values: np.ndarray, met: np.ndarray, origin: float = 0.0
) -> tuple[float | None, float | None, float | None]:
    """The robust basin on a line of grid values: ``(smallest, largest, magnitude)``, or ``None`` each.

    ``[smallest, largest]`` is the longest run of consecutive grid values that holds the grid value(s)
    nearest ``origin`` and of which every value meets the criterion; ``magnitude`` is the largest
    ``|v - origin|`` such that every grid value at most that far from ``origin`` meets it. A pocket (a
    value that fails between two that meet it) ends the run: the values beyond count in the plain extent
    (:func:`basin`'s ``largest_``/``smallest_``), not here. All ``None`` when a value nearest ``origin``
    fails.

    Args:
        values: the grid values of one line [unit of the key], distinct.
        met: whether each meets the criterion.
        origin: the undisturbed value [unit of the key].
    """
    order = np.argsort(values, kind="stable")
    v, m = np.asarray(values, dtype=float)[order], np.asarray(met, dtype=bool)[order]
    if v.size == 0:
        return None, None, None
    d = np.abs(v - origin)
    nearest = np.flatnonzero(np.isclose(d, d.min(), rtol=0.0, atol=1e-12 * max(1.0, float(np.abs(v).max()))))
    if not m[nearest].all():
        return None, None, None
    lo, hi = int(nearest.min()), int(nearest.max())
    while lo > 0 and m[lo - 1]:
        lo -= 1
    while hi < v.size - 1 and m[hi + 1]:
        hi += 1
    failing = d[~m]
    magnitude = float(d.max()) if failing.size == 0 else float(d[d < failing.min()].max())
    return float(v[lo]), float(v[hi]), magnitude


def _extent(
    row: dict[str, Any],
    name: str,
    values: np.ndarray,
    rec: np.ndarray,
    criterion: str,
    origin: float = 0.0,
    runs: int | None = None,
) -> dict[str, Any]:
    low, high, magnitude = robust_extent(values, rec, origin)
    return {
        **row,
        f"largest_{criterion} {name}": float(values[rec].max()) if rec.any() else None,
        f"smallest_{criterion} {name}": float(values[rec].min()) if rec.any() else None,
        f"robust_largest_{criterion} {name}": high,
        f"robust_smallest_{criterion} {name}": low,
        f"robust_magnitude_{criterion} {name}": magnitude,
        f"{criterion}_fraction": float(rec.mean()) if rec.size else 0.0,
        "runs": int(rec.size if runs is None else runs),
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
    origin: float = 0.0,
    replicas: str | None = None,
) -> CompareResult:
    """Run the sweep for every controller into ``out/runs/<controller>`` and combine them.

    ``origin`` is ``--origin`` (the undisturbed value of the last parameter, where the robust basin
    starts), ``replicas`` ``--replicas COLUMN:K`` (:func:`check_replicas`).

    Raises:
        InputError: bad controllers, parameters or directory, before any run.
    """
    out = Path(out)
    if criterion not in CRITERIA:
        raise InputError("--criterion", "NAME", criterion, " or ".join(CRITERIA))
    labels = {controller_label(c): c for c in controllers}
    specs = {
        label: SweepSpec.from_options(scenario, params, [*(overrides or []), f"controller.type={c}"])
        for label, c in labels.items()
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
    if first.kind != "grid" or len(first.params) > (2 if replicas is None else 3):
        raise InputError("--param", "KEY=START:STOP:COUNT", params, "one or two grid parameters")
    reps = check_replicas(replicas, first.columns, [p.count or 1 for p in first.params])
    if isinstance(origin, bool) or not isinstance(origin, (int, float)) or not np.isfinite(origin):
        raise InputError("--origin", "VALUE", origin, "a finite number: the undisturbed value of the last parameter")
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
    if origin != 0.0:
        argv += ["--origin", f"{origin:g}"]
    if replicas is not None:
        argv += ["--replicas", replicas]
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
        rows = [
            r for c, result in sweeps.items() for r in basin(result.table, c, first.columns, criterion, origin, reps)
        ]
        shown = [c for c in first.columns if reps is None or c != reps[0]]
        fractions = {c: float(np.mean(counted(r.table, criterion))) for c, r in sweeps.items()}
        _write_csv(out / "basin.csv", rows)
        robust = (
            f"robust_largest_ / robust_smallest_: the longest run of consecutive grid values of {shown[-1]} that "
            f"holds the grid value nearest the origin {origin:g} and of which every value {criterion}; "
            f"robust_magnitude_: the largest |value - {origin:g}| such that every grid value at most that far "
            f"{criterion}; a pocket (a value that fails between two that do) ends them, where largest_ / smallest_ "
            f"(the extreme values that {criterion}) go past it"
        )
        if reps is not None:
            robust += f"; a point counts when at least {reps[1]} of its replicas ({reps[0]}) {criterion}"
        write_json(
            out / "compare.json",
            {
                "command": shlex.join([*argv, "--out", str(out)]),
                "scenario": scenario,
                "controllers": controllers,
                "controller_types": {c: spec.overrides[-1].partition("=")[2] for c, spec in specs.items()},
                "params": first.columns,
                "origin": origin,
                "replicas": None if reps is None else {"column": reps[0], "at_least": reps[1]},
                "robust": robust,
                "set": list(overrides or []),
                "criterion": f"{criterion}: status in {list(CRITERIA[criterion])}",
                f"{criterion}_fraction": fractions,
                "cannot_run": cannot_run,
                "basin": rows,
                "files": {
                    "runs/<controller>/": "that controller's sweep "
                    "(uneven sweep ... --set controller.type=<controller>)",
                    "results.parquet": "every run, column controller first; units in the schema metadata",
                    "basin.csv": f"largest / smallest {criterion} value of the last parameter per value of the "
                    "first, and the robust basin (see robust)",
                    "compare.png": f"every controller's {criterion} boundary on one map",
                },
            },
        )
        from uneven.studies.compare_plot import draw_compare

        points = {}
        for c, result in sweeps.items():
            _, values, met = grid_points(result.table, first.columns, criterion, reps)
            points[c] = tuple(values[met, j] for j in range(values.shape[1]))
        title = first.scenario.rsplit("/", 1)[-1]
        draw_compare(
            rows, shown, fractions, title, out / "compare.png", points, cannot_run=list(cannot_run), word=criterion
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
