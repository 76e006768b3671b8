"""The recoverable set as every controller's reference: basin fractions and ``bound.png`` with overlays.

``uneven bound ... --against LABEL=DIR`` reads the results table of a sweep
(``uneven sweep`` of the same grid with some controller) and reports, for
each, the points it recovers, the fraction of the recoverable set that is
(``recovered and recoverable / recoverable``) and the points it recovers that
``bound`` did not find recoverable (each one is a certificate the search
missed: the consistency test requires none). ``bound.png`` then draws every
controller's recovered extent over the recoverable one.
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
    """Per controller: recovered points, fraction of the recoverable set, and recovered points outside it."""
    ref = _points(bound, columns)
    recoverable = {p for p, ok in ref.items() if ok}
    rows = []
    for label, table in others.items():
        pts = _points(table, columns)
        missing = [c for c in columns if c not in table.column_names]
        if missing:
            raise InputError(label, "columns", missing, f"a sweep over the same parameters ({', '.join(columns)})")
        shared = set(pts) & set(ref)
        recovered = {p for p in shared if pts[p]}
        rows.append(
            {
                "controller": label,
                "points": len(shared),
                "recovered": len(recovered),
                "fraction_of_recoverable": (len(recovered & recoverable) / len(recoverable)) if recoverable else None,
                "outside_recoverable": sorted(recovered - recoverable),
                "largest": max((p[-1] for p in recovered), default=None),
            }
        )
    return rows


def print_table(rows: list[dict[str, Any]]) -> None:
    """The rows of :func:`compare`, one line per controller."""
    print(f"{'controller':22s} {'recovered':>9s} {'of recoverable':>15s} {'largest':>9s}  outside the recoverable set")
    for r in rows:
        frac = "-" if r["fraction_of_recoverable"] is None else f"{r['fraction_of_recoverable']:.0%}"
        largest = "none" if r["largest"] is None else f"{r['largest']:g}"
        outside = ", ".join(str(p) for p in r["outside_recoverable"]) or "none"
        print(f"{r['controller']:22s} {r['recovered']:9d} {frac:>15s} {largest:>9s}  {outside}")


def draw(bound: pa.Table, others: dict[str, pa.Table], columns: list[str], title: str, path: Path) -> None:
    """``bound.png``: the recoverable points and every controller's recovered points (written atomically)."""
    fig, ax = plt.subplots(figsize=(7.5, 4.8), constrained_layout=True)
    sources = {"recoverable (bound, inner estimate)": bound, **others}
    if len(columns) == 1:
        for row, table in enumerate(sources.values()):
            pts = _points(table, columns)
            x = np.array([p[0] for p in pts])
            ok = np.array(list(pts.values()))
            color = "black" if row == 0 else COLORS[(row - 1) % len(COLORS)]
            ax.scatter(x[ok], np.full(ok.sum(), row), color=color, marker="o", s=40)
            ax.scatter(x[~ok], np.full((~ok).sum(), row), color=color, marker="x", s=30, alpha=0.5)
            if ok.any():
                ax.plot([x.min(), x[ok].max()], [row, row], color=color, lw=6, alpha=0.25, solid_capstyle="butt")
                ax.annotate(f"{x[ok].max():g}", (x[ok].max(), row), textcoords="offset points", xytext=(6, 6))
        ax.set_yticks(range(len(sources)), list(sources))
        ax.set_xlabel(columns[0])
        ax.set_ylim(-0.6, len(sources) - 0.4)
        ax.invert_yaxis()
        ax.set_title(f"{Path(title).stem}: recovered (o), not (x); bar to the largest recovered", fontsize=10)
    else:
        for row, (label, table) in enumerate(sources.items()):
            pts = _points(table, columns)
            xs = sorted({p[0] for p in pts})
            best = [max((p[1] for p, ok in pts.items() if ok and p[0] == xv), default=np.nan) for xv in xs]
            color = "black" if row == 0 else COLORS[(row - 1) % len(COLORS)]
            if row == 0:
                ax.fill_between(xs, min(p[1] for p in pts), best, step="mid", color="0.85", label=label)
            ax.step(xs, best, where="mid", color=color, lw=2.2 if row == 0 else 1.6, label=label if row else None)
        ax.set_xlabel(columns[0])
        ax.set_ylabel(columns[1])
        ax.legend(loc="best", fontsize=8)
        ax.set_title(f"{Path(title).stem}: largest recovered {columns[1]} per {columns[0]}", fontsize=10)
    ax.grid(True, alpha=0.3)
    tmp = path.with_name(f".{path.stem}.tmp-{os.getpid()}{path.suffix}")
    fig.savefig(tmp, dpi=120)
    plt.close(fig)
    os.replace(tmp, path)


def load(dirs: dict[str, Path]) -> dict[str, pa.Table]:
    """Every ``--against`` sweep's table."""
    return {label: read_results(path) for label, path in dirs.items()}
