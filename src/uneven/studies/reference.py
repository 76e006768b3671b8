"""The bound as every controller's reference: basin fractions and ``bound.png`` with overlays.

A bound's table says for every point ``recoverable`` (certified by its own
optimal-control solution), ``not recoverable`` (the outer estimate) or
``unknown`` (column ``bound``; :func:`verdicts`). ``uneven bound ... --against
LABEL=DIR`` reads the results table of a sweep (``uneven sweep`` of the same
grid with some controller) and reports, for each, the points it recovers,
the fraction of the certified set it recovers (``recovered and certified /
certified``), its robust basin on a one-parameter grid (the largest value up
to which every point is recovered), the recovered points outside the
certified set (``outside_recoverable``: in the unknown band, which a
controller's run does not certify) and the recovered points the bound calls
not recoverable (``contradictions``: the consistency test requires none).
``bound.png`` then draws the three regions and every controller's recovered extent.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pyarrow as pa  # noqa: E402

from uneven.core.errors import InputError  # noqa: E402
from uneven.studies.sweep.store import read_results  # noqa: E402

COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown")
#: the bound's answers, in order
VERDICTS = ("recoverable", "not recoverable", "unknown")
#: colour of each answer in bound.png
VERDICT_COLORS = {"recoverable": "tab:green", "not recoverable": "tab:red", "unknown": "0.6"}


def verdicts(table: pa.Table, columns: list[str]) -> dict[tuple[float, ...], str]:
    """The bound's answer at every point: its ``bound`` column (a table without one: ``recoverable`` or unknown)."""
    cols = [table.column(c).to_pylist() for c in columns]
    if "bound" in table.column_names:
        answer = [v or "unknown" for v in table.column("bound").to_pylist()]
    else:
        answer = ["recoverable" if r else "unknown" for r in table.column("recoverable").to_pylist()]
    return {tuple(round(float(v), 9) for v in vals): a for *vals, a in zip(*cols, answer, strict=True)}


def ranges(points: list[float]) -> str:
    """Sorted values as text, e.g. ``90.25-92 (8 points)`` or ``none``."""
    if not points:
        return "none"
    if len(points) == 1:
        return f"{points[0]:g} (1 point)"
    return f"{points[0]:g}-{points[-1]:g} ({len(points)} points)" + (
        "" if len(points) > 2 else f": {', '.join(f'{p:g}' for p in points)}"
    )


def robust_extent(recovered: dict[tuple[float, ...], bool]) -> float | None:
    """One parameter: the largest value up to which every point (grid order) is recovered; ``None``: not the first.

    :func:`uneven.studies.compare.robust_extent` with the grid's first value as the origin.
    """
    from uneven.studies.compare import robust_extent as robust

    if not recovered:
        return None
    points = sorted(recovered)
    values = np.array([p[-1] for p in points], dtype=float)
    return robust(values, np.array([recovered[p] for p in points]), origin=float(values[0]))[1]


def parse_against(texts: list[str] | None) -> dict[str, Path]:
    """``LABEL=DIR`` options as a mapping; DIR must hold a sweep's results."""
    out: dict[str, Path] = {}
    for text in texts or []:
        label, sep, path = text.partition("=")
        if not sep or not label or not path:
            raise InputError(f"--against {text}", "LABEL=DIR", text, "LABEL=DIR, e.g. paper=out/tilt-paper")
        if not (Path(path) / "results.parquet").exists() and not (Path(path) / "rows.jsonl").exists():
            raise InputError(
                f"--against {text}", "DIR", path, "a directory written by `uneven sweep` (results.parquet)"
            )
        out[label] = Path(path)
    return out


def _points(table: pa.Table, columns: list[str]) -> dict[tuple[float, ...], bool]:
    cols = [table.column(c).to_pylist() for c in columns]
    status = table.column("status").to_pylist()
    return {tuple(round(float(v), 9) for v in vals): s == "recovered" for *vals, s in zip(*cols, status, strict=True)}


def compare(bound: pa.Table, others: dict[str, pa.Table], columns: list[str]) -> list[dict[str, Any]]:
    """Per controller: recovered points, fraction of the certified set, robust basin, points outside it."""
    ref = verdicts(bound, columns)
    certified = {p for p, v in ref.items() if v == "recoverable"}
    refuted = {p for p, v in ref.items() if v == "not recoverable"}
    rows = []
    for label, table in others.items():
        missing = [c for c in columns if c not in table.column_names]
        if missing:
            raise InputError(label, "columns", missing, f"a sweep over the same parameters ({', '.join(columns)})")
        pts = _points(table, columns)
        shared = set(pts) & set(ref)
        recovered = {p for p in shared if pts[p]}
        rows.append(
            {
                "controller": label,
                "points": len(shared),
                "recovered": len(recovered),
                "fraction_of_recoverable": (len(recovered & certified) / len(certified)) if certified else None,
                "robust": robust_extent({p: pts[p] for p in shared}) if len(columns) == 1 else None,
                "outside_recoverable": sorted(recovered - certified),
                "contradictions": sorted(recovered & refuted),
                "largest": max((p[-1] for p in recovered), default=None),
            }
        )
    return rows


def print_table(rows: list[dict[str, Any]]) -> None:
    """The rows of :func:`compare`, one line per controller."""
    print(
        f"{'controller':22s} {'recovered':>9s} {'of certified':>13s} {'robust':>8s} {'largest':>9s}  "
        "recovered, not certified (unknown band) | recovered where the bound says not recoverable"
    )
    for r in rows:
        frac = "-" if r["fraction_of_recoverable"] is None else f"{r['fraction_of_recoverable']:.0%}"
        largest = "none" if r["largest"] is None else f"{r['largest']:g}"
        robust = "none" if r.get("robust") is None else f"{r['robust']:g}"
        outside = ", ".join(f"{p[-1]:g}" if len(p) == 1 else str(p) for p in r["outside_recoverable"]) or "none"
        contra = ", ".join(str(p) for p in r["contradictions"]) or "none"
        print(f"{r['controller']:22s} {r['recovered']:9d} {frac:>13s} {robust:>8s} {largest:>9s}  {outside} | {contra}")


def draw(bound: pa.Table, others: dict[str, pa.Table], columns: list[str], title: str, path: Path) -> None:
    """``bound.png``: the bound's three regions and every controller's recovered points (written atomically)."""
    fig, ax = plt.subplots(figsize=(7.5, 1.6 + 0.55 * (len(others) + 1)), constrained_layout=True)
    ref = verdicts(bound, columns)
    if len(columns) == 1:
        x = np.array([p[0] for p in ref])
        v = np.array(list(ref.values()))
        step = np.min(np.diff(np.sort(x))) if len(x) > 1 else 0.25
        for verdict in VERDICTS:
            sel = v == verdict
            for xv in x[sel]:
                ax.axvspan(xv - step / 2, xv + step / 2, ymin=0.0, ymax=1.0, color=VERDICT_COLORS[verdict], alpha=0.18)
            ax.scatter(
                x[sel],
                np.zeros(sel.sum()),
                color=VERDICT_COLORS[verdict],
                marker="s",
                s=44,
                label=f"{verdict} ({sel.sum()})",
            )
        for row, (_label, table) in enumerate(others.items(), start=1):
            pts = _points(table, columns)
            xs = np.array([p[0] for p in pts])
            ok = np.array(list(pts.values()))
            color = COLORS[(row - 1) % len(COLORS)]
            ax.scatter(xs[ok], np.full(ok.sum(), row), color=color, marker="o", s=36)
            ax.scatter(xs[~ok], np.full((~ok).sum(), row), color=color, marker="x", s=28, alpha=0.6)
            robust = robust_extent(pts)
            if robust is not None:
                ax.plot([xs.min(), robust], [row, row], color=color, lw=6, alpha=0.3, solid_capstyle="butt")
                ax.annotate(
                    f"robust to {robust:g}", (robust, row), textcoords="offset points", xytext=(6, 6), fontsize=8
                )
        ax.set_yticks(range(len(others) + 1), ["bound", *others])
        ax.set_xlabel(columns[0])
        ax.set_ylim(-0.6, len(others) + 0.6)
        ax.invert_yaxis()
        ax.legend(
            loc="upper center", bbox_to_anchor=(0.5, -0.35 if others else -0.6), ncol=3, fontsize=8, frameon=False
        )
        ax.set_title(
            f"{Path(title).stem}: bound (certified / outer estimate / unknown); controllers: recovered (o), not (x)",
            fontsize=9,
        )
    else:
        xs = sorted({p[0] for p in ref})
        for verdict in VERDICTS:
            pts = [p for p, a in ref.items() if a == verdict]
            ax.scatter(
                [p[0] for p in pts], [p[1] for p in pts], color=VERDICT_COLORS[verdict], marker="s", s=30, label=verdict
            )
        for row, (label, table) in enumerate(others.items()):
            pts = _points(table, columns)
            best = [max((p[1] for p, ok in pts.items() if ok and p[0] == xv), default=np.nan) for xv in xs]
            ax.step(xs, best, where="mid", color=COLORS[row % len(COLORS)], lw=1.6, label=label)
        ax.set_xlabel(columns[0])
        ax.set_ylabel(columns[1])
        ax.legend(loc="best", fontsize=8)
        ax.set_title(
            f"{Path(title).stem}: bound per point; largest recovered {columns[1]} per {columns[0]}", fontsize=10
        )
    ax.grid(True, alpha=0.3)
    tmp = path.with_name(f".{path.stem}.tmp-{os.getpid()}{path.suffix}")
    fig.savefig(tmp, dpi=120)
    plt.close(fig)
    os.replace(tmp, path)


def load(dirs: dict[str, Path]) -> dict[str, pa.Table]:
    """Every ``--against`` sweep's table."""
    return {label: read_results(path) for label, path in dirs.items()}
