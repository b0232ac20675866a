"""Heatmaps of the paired comparisons (the paper's Fig. "result heatmap").

Rows are variants, columns are metrics; each cell shows the % change against the
reference. Colour is the % change on a diverging map centred at 0, clipped symmetrically;
cells whose change is not significant (p > 0.05) or not testable are grey.

matplotlib is imported here only, through its object API and the Agg canvas: no pyplot,
no global backend switch.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from microgait.study.results import METRIC_NAMES
from microgait.study.stats import ALPHA, PairedComparison

#: Diverging colormap (blue: decrease, red: increase).
COLORMAP = "RdBu_r"
#: Colour of non-significant or untestable cells.
GREY = "#c8c8c8"
#: The colour scale saturates at ± this many percent at most, and never below the minimum.
MAX_CLIP_PCT = 100.0
MIN_CLIP_PCT = 5.0
#: Output resolution [dots per inch].
DPI = 150

#: Short column labels of the metrics.
METRIC_LABELS: dict[str, str] = {
    "contact_score": "contact score",
    "wb_force_rms": "WB force RMS",
    "wb_force_peak": "WB force peak",
    "wb_torque_rms": "WB torque RMS",
    "wb_torque_peak": "WB torque peak",
    "swing_force_rms": "swing force RMS",
    "swing_force_peak": "swing force peak",
    "swing_torque_rms": "swing torque RMS",
    "swing_torque_peak": "swing torque peak",
    "mechanical_work": "mechanical work",
    "joint_torque_rms": "joint torque RMS",
    "joint_velocity_rms": "joint velocity RMS",
    "traversal_time": "traversal time",
}


def clip_limit(pct: np.ndarray, significant: np.ndarray) -> float:
    """Symmetric colour limit [%]: the largest significant |change| rounded up to a 5 % step,
    within [MIN_CLIP_PCT, MAX_CLIP_PCT] (outliers saturate instead of washing out the rest)."""
    values = np.abs(pct[significant & np.isfinite(pct)])
    if values.size == 0:
        return MIN_CLIP_PCT
    limit = 5.0 * math.ceil(float(np.max(values)) / 5.0)
    return float(min(MAX_CLIP_PCT, max(MIN_CLIP_PCT, limit)))


def write_heatmap(
    comparisons: Sequence[PairedComparison],
    path: str | Path,
    title: str,
    metrics: Sequence[str] = METRIC_NAMES,
    alpha: float = ALPHA,
) -> Path:
    """Draw one heatmap (rows: variants in order of appearance; columns: ``metrics``).

    Returns:
        the PNG path.
    """
    from matplotlib import colormaps
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure

    rows = list(dict.fromkeys(_row_label(c) for c in comparisons))
    if not rows:
        raise ValueError("no comparisons to draw")
    index = {(label, m): None for label in rows for m in metrics}
    for c in comparisons:
        if c.metric in metrics:
            index[(_row_label(c), c.metric)] = c
    pct = np.full((len(rows), len(metrics)), np.nan)
    significant = np.zeros_like(pct, dtype=bool)
    n_pairs = {label: 0 for label in rows}
    for (label, metric), c in index.items():
        if c is None:
            continue
        i, j = rows.index(label), list(metrics).index(metric)
        pct[i, j] = c.pct_change
        significant[i, j] = c.significant(alpha) and math.isfinite(c.pct_change)
        n_pairs[label] = max(n_pairs[label], c.n)

    limit = clip_limit(pct, significant)
    cmap = colormaps[COLORMAP].with_extremes(bad=GREY)
    shown = np.ma.masked_array(pct, mask=~significant)

    fig = Figure(figsize=(1.0 * len(metrics) + 3.0, 0.6 * len(rows) + 2.6), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    norm = Normalize(vmin=-limit, vmax=limit)
    image = ax.imshow(shown, cmap=cmap, norm=norm, aspect="auto", interpolation="nearest")
    for i in range(len(rows)):
        for j in range(len(metrics)):
            value = pct[i, j]
            text = "n/a" if not math.isfinite(value) else f"{value:+.1f}%"
            if significant[i, j]:
                colour = "white" if abs(value) > 0.6 * limit else "black"
            else:
                colour = "#555555"
            ax.text(j, i, text, ha="center", va="center", fontsize=8, color=colour)
    ax.set_xticks(range(len(metrics)))
    ax.set_xticklabels([METRIC_LABELS.get(m, m) for m in metrics], rotation=40, ha="right")
    ax.set_yticks(range(len(rows)))
    ax.set_yticklabels([f"{label} (n={n_pairs[label]})" for label in rows])
    ax.set_xticks(np.arange(-0.5, len(metrics)), minor=True)
    ax.set_yticks(np.arange(-0.5, len(rows)), minor=True)
    ax.grid(which="minor", color="white", linewidth=1.5)
    ax.tick_params(which="minor", length=0)
    ax.set_title(title)
    bar = fig.colorbar(image, ax=ax, extend="both", fraction=0.04, pad=0.02)
    bar.set_label("% change vs reference")
    fig.supxlabel(
        f"grey: p > {alpha:g} (paired t-test) or not testable; colour clipped at ±{limit:g} %",
        fontsize=8,
        color="#333333",
    )
    path = Path(path)
    fig.savefig(path, dpi=DPI)
    return path


def _row_label(c: PairedComparison) -> str:
    return c.variant if c.comparison == "gait" else f"{c.variant} vs {c.reference}"
