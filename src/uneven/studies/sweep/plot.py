"""``map.png``: a metric over one or two swept parameters, with the recovered boundary.

- one parameter: the metric against it; markers by status; dashed lines where
  the status changes between recovered and not;
- two parameters on a grid: a heat map (x: first ``--param``, y: second), failed
  runs hatched (their metrics are not meaningful), recovered cells dotted, and
  the boundary between recovered and not-recovered cells drawn along cell edges;
- two parameters sampled at random: a scatter coloured by the metric, failed
  runs as crosses, and the 0.5 level of the interpolated recovered indicator;
- ``--metric status``: the outcome itself, one colour per class
  (:data:`OUTCOMES`: recovered, not recovered, fell, other failures), as cells
  of the grid (two parameters), points (random) or a strip (one parameter).
"""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pyarrow as pa  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.colors import LogNorm, Normalize  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch, Rectangle  # noqa: E402

from uneven.core import textsafe
from uneven.studies.sweep.spec import SweepSpec  # noqa: E402

BOUNDARY = {"color": "black", "lw": 2.2}
FAILED = {"facecolor": "0.85", "edgecolor": "0.45", "hatch": "///", "lw": 0.0}

#: the classes of ``--metric status``, in colour order: (label, colour)
OUTCOMES = (
    ("recovered", "tab:green"),
    ("not recovered", "tab:orange"),
    ("fell", "tab:red"),
    ("failed otherwise (diverged, limit, singular, error)", "0.55"),
)


def outcome_class(status: np.ndarray, reason: np.ndarray) -> np.ndarray:
    """Index into :data:`OUTCOMES` of each run, from its ``status`` and ``failure_reason``."""
    out = np.full(status.shape, 3, dtype=int)
    out[status == "recovered"] = 0
    out[status == "not recovered"] = 1
    out[(status == "failed") & (reason == "fell")] = 2
    return out


def _floats(values: list) -> np.ndarray:
    return np.array([np.nan if v is None else float(v) for v in values])


def _label(name: str, units: dict[str, str]) -> str:
    unit = units.get(name, "-")
    return name if unit in ("-", "") else f"{name} [{unit}]"


def _norm(values: np.ndarray) -> Normalize:
    finite = values[np.isfinite(values)]
    if finite.size and finite.min() > 0 and finite.max() / finite.min() > 100:
        return LogNorm(finite.min(), finite.max())
    if finite.size == 0:
        return Normalize(0.0, 1.0)
    return Normalize(finite.min(), finite.max() if finite.max() > finite.min() else finite.min() + 1.0)


def _edges(values: np.ndarray) -> np.ndarray:
    if values.size == 1:
        half = 0.5 * max(abs(values[0]) * 0.05, 1e-9)
        return np.array([values[0] - half, values[0] + half])
    mid = 0.5 * (values[1:] + values[:-1])
    return np.concatenate([[2 * values[0] - mid[0]], mid, [2 * values[-1] - mid[-1]]])


def largest_recovered(table: pa.Table, spec: SweepSpec) -> list[tuple[float, float | None]]:
    """Per value of the first of two parameters: the largest value of the second that recovered."""
    x = _floats(table.column(spec.columns[0]).to_pylist())
    y = _floats(table.column(spec.columns[1]).to_pylist())
    rec = np.array(table.column("status").to_pylist()) == "recovered"
    out = []
    for xv in np.unique(x):
        ok = rec & (x == xv)
        out.append((float(xv), float(y[ok].max()) if ok.any() else None))
    return out


def draw_map(table: pa.Table, spec: SweepSpec, metric: str, units: dict[str, str], title: str, path: Path) -> None:
    """Draw ``metric`` over the swept parameters into ``path`` (written to a temporary name, then renamed)."""
    status = np.array(table.column("status").to_pylist())
    fig, ax = plt.subplots(figsize=(7.5, 5.2), constrained_layout=True)
    if metric == "status":
        reason = np.array([r or "" for r in table.column("failure_reason").to_pylist()])
        _outcomes(ax, spec, table, outcome_class(status, reason), units)
    elif len(spec.params) == 1:
        z = _floats(table.column(metric).to_pylist())
        _line(ax, _floats(table.column(spec.columns[0]).to_pylist()), z, status)
        ax.set_xlabel(_label(spec.columns[0], units))
        ax.set_ylabel(_label(metric, units))
    else:
        z = _floats(table.column(metric).to_pylist())
        x = _floats(table.column(spec.columns[0]).to_pylist())
        y = _floats(table.column(spec.columns[1]).to_pylist())
        mappable = (_heat if spec.kind == "grid" else _scatter)(ax, x, y, z, status)
        fig.colorbar(mappable, ax=ax, label=_label(metric, units) + " (completed runs)")
        ax.set_xlabel(_label(spec.columns[0], units))
        ax.set_ylabel(_label(spec.columns[1], units))
    counts = {s: int((status == s).sum()) for s in ("recovered", "not recovered", "failed")}
    if metric == "status":
        metric = "outcome"
    ax.set_title(
        f"{textsafe.figure_text(title)}: {textsafe.figure_text(metric)}\n"
        f"{len(status)} runs: {counts['recovered']} recovered, "
        f"{counts['not recovered']} not recovered, {counts['failed']} failed",
        fontsize=10,
    )
    tmp = path.with_name(f".{path.stem}.tmp-{os.getpid()}{path.suffix}")
    fig.savefig(tmp, dpi=120)
    plt.close(fig)
    os.replace(tmp, path)


def _outcomes(ax: plt.Axes, spec: SweepSpec, table: pa.Table, cls: np.ndarray, units: dict[str, str]) -> None:
    """Each run coloured by its outcome class (:data:`OUTCOMES`)."""
    from matplotlib.colors import BoundaryNorm, ListedColormap

    cmap = ListedColormap([c for _, c in OUTCOMES])
    norm = BoundaryNorm(np.arange(len(OUTCOMES) + 1) - 0.5, cmap.N)
    x = _floats(table.column(spec.columns[0]).to_pylist())
    if len(spec.params) == 1:
        order = np.argsort(x, kind="stable")
        ax.scatter(x[order], np.zeros(len(x)), c=cls[order], cmap=cmap, norm=norm, marker="s", s=120)
        ax.set_yticks([])
    elif spec.kind == "grid":
        y = _floats(table.column(spec.columns[1]).to_pylist())
        xs, ys = np.unique(x), np.unique(y)
        grid = np.full((ys.size, xs.size), np.nan)
        grid[np.searchsorted(ys, y), np.searchsorted(xs, x)] = cls
        ax.pcolormesh(_edges(xs), _edges(ys), np.ma.masked_invalid(grid), cmap=cmap, norm=norm, shading="flat")
        ax.set_xlim(_edges(xs)[0], _edges(xs)[-1])
        ax.set_ylim(_edges(ys)[0], _edges(ys)[-1])
    else:
        y = _floats(table.column(spec.columns[1]).to_pylist())
        ax.scatter(x, y, c=cls, cmap=cmap, norm=norm, s=28)
    if len(spec.params) == 2:
        ax.set_ylabel(_label(spec.columns[1], units))
    ax.set_xlabel(_label(spec.columns[0], units))
    handles = [
        Patch(color=colour, label=f"{label} ({int((cls == k).sum())})") for k, (label, colour) in enumerate(OUTCOMES)
    ]
    ax.figure.legend(handles=handles, loc="outside lower center", ncol=2, fontsize=8, title="outcome (runs)")


def _line(ax: plt.Axes, x: np.ndarray, z: np.ndarray, status: np.ndarray) -> None:
    order = np.argsort(x, kind="stable")
    x, z, status = x[order], z[order], status[order]
    ok = status != "failed"
    ax.plot(x[ok], z[ok], color="0.5", lw=1.0, zorder=1)
    styles = {"recovered": ("o", "tab:green"), "not recovered": ("s", "tab:orange")}
    for s, (marker, color) in styles.items():
        sel = status == s
        ax.scatter(x[sel], z[sel], marker=marker, color=color, label=s, zorder=2)
    if (~ok).any():
        ax.scatter(
            x[~ok],
            np.zeros((~ok).sum()),
            marker="x",
            color="tab:red",
            label="failed (at the axis)",
            transform=ax.get_xaxis_transform(),
            clip_on=False,
            zorder=3,
        )
    rec = status == "recovered"
    changes = np.flatnonzero(rec[1:] != rec[:-1])
    for k, i in enumerate(changes):
        ax.axvline(0.5 * (x[i] + x[i + 1]), ls="--", **BOUNDARY, label="recovered boundary" if k == 0 else None)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)


def _heat(ax: plt.Axes, x: np.ndarray, y: np.ndarray, z: np.ndarray, status: np.ndarray) -> plt.cm.ScalarMappable:
    xs, ys = np.unique(x), np.unique(y)
    ix, iy = np.searchsorted(xs, x), np.searchsorted(ys, y)
    grid = np.full((ys.size, xs.size), np.nan)
    rec = np.zeros_like(grid, dtype=bool)
    fail = np.zeros_like(grid, dtype=bool)
    grid[iy, ix] = np.where(status == "failed", np.nan, z)
    rec[iy, ix] = status == "recovered"
    fail[iy, ix] = status == "failed"
    xe, ye = _edges(xs), _edges(ys)
    mesh = ax.pcolormesh(xe, ye, np.ma.masked_invalid(grid), cmap="viridis", norm=_norm(grid), shading="flat")
    for j, i in zip(*np.nonzero(fail), strict=True):
        ax.add_patch(Rectangle((xe[i], ye[j]), xe[i + 1] - xe[i], ye[j + 1] - ye[j], **FAILED))
    cy, cx = np.nonzero(rec)
    ax.scatter(xs[cx], ys[cy], s=6, color="white", edgecolors="black", linewidths=0.3, zorder=3)
    segments = []
    for j in range(ys.size):
        for i in range(xs.size - 1):
            if rec[j, i] != rec[j, i + 1]:
                segments.append([(xe[i + 1], ye[j]), (xe[i + 1], ye[j + 1])])
    for j in range(ys.size - 1):
        for i in range(xs.size):
            if rec[j, i] != rec[j + 1, i]:
                segments.append([(xe[i], ye[j + 1]), (xe[i + 1], ye[j + 1])])
    if segments:
        ax.add_collection(LineCollection(segments, **BOUNDARY, zorder=4))
    ax.set_xlim(xe[0], xe[-1])
    ax.set_ylim(ye[0], ye[-1])
    handles = [
        Line2D([], [], marker="o", ls="", color="white", markeredgecolor="black", markersize=4, label="recovered"),
        Patch(**FAILED, label="failed (fell, diverged, limit, singular)"),
    ]
    if segments:
        handles.append(Line2D([], [], **BOUNDARY, label="recovered boundary"))
    ax.legend(handles=handles, loc="upper right", fontsize=8, framealpha=0.9)
    return mesh


def _scatter(ax: plt.Axes, x: np.ndarray, y: np.ndarray, z: np.ndarray, status: np.ndarray) -> plt.cm.ScalarMappable:
    ok = status != "failed"
    rec = status == "recovered"
    sc = ax.scatter(
        x[ok], y[ok], c=z[ok], cmap="viridis", norm=_norm(z[ok]), s=28, edgecolors=np.where(rec[ok], "black", "none")
    )
    ax.scatter(x[~ok], y[~ok], marker="x", color="tab:red", s=24, label="failed")
    handles = [
        Line2D([], [], marker="o", ls="", color="0.7", markeredgecolor="black", label="recovered (outlined)"),
        Line2D([], [], marker="x", ls="", color="tab:red", label="failed"),
    ]
    if rec.any() and (~rec).any() and len(x) >= 3:
        try:
            ax.tricontour(x, y, rec.astype(float), levels=[0.5], colors=BOUNDARY["color"], linewidths=BOUNDARY["lw"])
            handles.append(Line2D([], [], **BOUNDARY, label="recovered boundary (interpolated)"))
        except (ValueError, RuntimeError):
            pass  # degenerate triangulation (collinear samples): no boundary
    ax.legend(handles=handles, loc="upper right", fontsize=8, framealpha=0.9)
    return sc
