"""``compare.png``: every controller's recovered boundary over the swept parameters, on one map.

Two parameters: per controller, the robust basin of the second parameter
against the first (:func:`uneven.studies.compare.robust_extent`: its largest
value solid, its smallest dashed, the band between them shaded), the largest
and smallest value that recovered, pockets or not, dotted, and every recovered
grid point as a dot (offset sideways per controller, so a gap inside a band
shows). One parameter: per controller a bar over the robust basin, a thin line
from the smallest to the largest recovered value, and its recovered points.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from uneven.core import textsafe  # noqa: E402


def draw_compare(
    rows: list[dict[str, Any]],
    columns: list[str],
    fractions: dict[str, float],
    title: str,
    path: Path,
    points: dict[str, tuple[np.ndarray, ...]] | None = None,
    cannot_run: list[str] | None = None,
    word: str = "recovered",
) -> None:
    """Draw the basin rows of :func:`uneven.studies.compare.basin` into ``path`` (temporary name, then renamed).

    Args:
        rows: the basin rows.
        columns: the swept parameter columns (one or two).
        fractions: controller -> recovered fraction of its grid [-].
        title: the figure's title (the scenario).
        path: the PNG to write.
        points: controller -> its recovered points, ``(x, y)`` for two parameters, ``(y,)`` for one.
        cannot_run: controllers that cannot run the scenario (named in the title).
        word: what the rows count, ``recovered`` or ``completed`` (:data:`uneven.studies.compare.CRITERIA`).
    """
    fig, ax = plt.subplots(figsize=(7.5, 5.2), constrained_layout=True)
    controllers = list(dict.fromkeys(r["controller"] for r in rows))
    colors = plt.get_cmap("tab10")
    last = columns[-1]
    for i, c in enumerate(controllers):
        mine = [r for r in rows if r["controller"] == c]
        label = f"{c} ({100 * fractions[c]:.0f}% of the grid {word})"
        top, low = _column(mine, f"robust_largest_{word} {last}"), _column(mine, f"robust_smallest_{word} {last}")
        top_any, low_any = _column(mine, f"largest_{word} {last}"), _column(mine, f"smallest_{word} {last}")
        if len(columns) == 2:
            x = np.array([r[columns[0]] for r in mine])
            ax.plot(x, top, "o-", color=colors(i), lw=2, label=label)
            ax.plot(x, low, "o--", color=colors(i), lw=1, alpha=0.7)
            ax.fill_between(x, low, top, color=colors(i), alpha=0.12)
            pockets = (top_any != top) | (low_any != low)
            if pockets.any():  # the extreme recovered values beyond a pocket
                ax.plot(x, top_any, ":", color=colors(i), lw=1)
                ax.plot(x, low_any, ":", color=colors(i), lw=1)
            if points and c in points and len(x) > 1:
                px, py = points[c]
                shift = (i - 0.5 * (len(controllers) - 1)) * 0.08 * float(np.min(np.diff(np.unique(x))))
                ax.scatter(px + shift, py, s=10, color=colors(i), zorder=3)
        else:
            ax.plot([i, i], [low[0], top[0]], "-", color=colors(i), lw=8, solid_capstyle="butt", alpha=0.4, label=label)
            ax.plot([i, i], [low_any[0], top_any[0]], "-", color=colors(i), lw=1)
            if points and c in points:
                ax.scatter(np.full(len(points[c][0]), i), points[c][0], s=12, color=colors(i), zorder=3)
    if len(columns) == 2:
        ax.set_xlabel(columns[0])
        ax.set_ylabel(f"{last}: robust basin between the dashed and the solid line")
    else:
        ax.set_xticks(range(len(controllers)), controllers, rotation=15)
        ax.set_ylabel(f"{last}: robust basin (bar), every {word} value (line)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    title = textsafe.figure_text(title)
    heading = f"{title}: recovered region of each controller"
    if word != "recovered":
        heading = f"{title}: region of each controller that {word} the run without failing (stayed up)"
    if cannot_run:
        heading += f"\ncannot run this scenario (not shown): {', '.join(cannot_run)}"
    ax.set_title(heading, fontsize=10)
    tmp = path.with_name(f".{path.stem}.tmp-{os.getpid()}{path.suffix}")
    fig.savefig(tmp, dpi=120)
    plt.close(fig)
    os.replace(tmp, path)


def _column(rows: list[dict[str, Any]], name: str) -> np.ndarray:
    """One basin column as floats, NaN where it is empty."""
    return np.array([np.nan if r[name] is None else r[name] for r in rows], dtype=float)
