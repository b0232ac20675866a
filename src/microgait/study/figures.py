"""Figures of the report: heatmaps of the paired comparisons, and the wrench margins.

Heatmaps (the paper's Fig. "result heatmap"): rows are variants, columns are metrics; each
cell shows the % change against the reference. Colour is the % change on a diverging map
centred at 0, clipped symmetrically; cells whose change is not significant under the
chosen correction (its p > 0.05) or not testable are grey.

Margins (``margins.png``): the minimum wrench margin of every trial, a box per condition
and one panel per robot, with the monitor's failure bound (``-threshold``) drawn.

matplotlib is imported here only, through its object API and the Agg canvas: no pyplot,
no global backend switch.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from microgait.study.corrections import Correction
from microgait.study.results import METRIC_NAMES
from microgait.study.stability import failure_margin_n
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
    correction: Correction | str = Correction.NONE,
    n_tests: int | None = None,
) -> Path:
    """Draw one heatmap (rows: variants in order of appearance; columns: ``metrics``).

    Args:
        comparisons: the cells (each with its p, p_holm, q_bh).
        path: the PNG to write.
        title: the figure title.
        metrics: the columns, in order.
        alpha: significance level.
        correction: which p-value greys out a cell (its value > ``alpha``).
        n_tests: the size of the correction's family of tests (named in the caption).

    Returns:
        the PNG path.
    """
    correction = Correction(correction)
    from matplotlib import colormaps
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure

    rows = list(dict.fromkeys(_row_label(c) for c in comparisons))
    if not rows:
        raise ValueError("no comparisons to draw")
    index: dict[tuple[str, str], PairedComparison | None] = {
        (label, m): None for label in rows for m in metrics
    }
    for c in comparisons:
        if c.metric in metrics:
            index[(_row_label(c), c.metric)] = c
    pct = np.full((len(rows), len(metrics)), np.nan)
    significant = np.zeros_like(pct, dtype=bool)
    n_pairs = {label: 0 for label in rows}
    for (label, metric), cell in index.items():
        if cell is None:
            continue
        i, j = rows.index(label), list(metrics).index(metric)
        pct[i, j] = cell.pct_change
        significant[i, j] = cell.significant(alpha, correction) and math.isfinite(cell.pct_change)
        n_pairs[label] = max(n_pairs[label], cell.n)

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
        f"grey: {significance_rule(correction, alpha, n_tests, holds=False)} or not testable; "
        f"colour clipped at ±{limit:g} %",
        fontsize=8,
        color="#333333",
    )
    path = Path(path)
    fig.savefig(path, dpi=DPI)
    return path


def significance_rule(
    correction: Correction, alpha: float = ALPHA, n_tests: int | None = None, holds: bool = True
) -> str:
    """The significance rule in words, e.g. ``"Holm–Bonferroni p ≤ 0.05 over 195 tests"``
    (``holds=False``: its negation, ``>``)."""
    sign = "≤" if holds else ">"
    family = f" over {n_tests} tests" if n_tests is not None else ""
    if correction is Correction.NONE:
        return f"p {sign} {alpha:g} (paired t-test, uncorrected)"
    return f"{correction.label} {correction.column} {sign} {alpha:g}{family}"


def write_margins_plot(
    rows: Sequence[Mapping[str, Any]],
    robots: Sequence[str],
    conditions: Sequence[str],
    path: str | Path,
    thresholds_n: Mapping[tuple[str, str], Sequence[float]],
) -> Path | None:
    """``margins.png``: per robot a panel, per condition a box of the trials' minimum wrench
    margins [N] with every trial as a dot (filled: succeeded, cross: failed), the
    feasible-set boundary (0) and each condition's failure bound (``-threshold``).

    Args:
        rows: ledger rows (``min_wrench_margin_n``, ``success``).
        robots: one panel each, in order.
        conditions: the x axis, in order.
        path: the PNG to write.
        thresholds_n: per (robot, condition) the stability thresholds [N] to draw.

    Returns:
        the PNG path, or None when no trial has a margin (nothing is written).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    values: dict[tuple[str, str], list[tuple[float, bool]]] = {}
    for row in rows:
        margin = row.get("min_wrench_margin_n")
        if margin is not None and math.isfinite(margin):
            key = (row["robot"], row["condition"])
            values.setdefault(key, []).append((float(margin), bool(row["success"])))
    if not values:
        return None
    fig = Figure(
        figsize=(max(6.0, 1.1 * len(conditions) + 2.0), 3.4 * len(robots) + 0.8),
        layout="constrained",
    )
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(robots), 1, squeeze=False, sharex=True)[:, 0]
    jitter = np.random.default_rng(0)  # dot positions only: the figure is reproducible
    for ax, robot in zip(axes, robots):
        ax.axhline(0.0, color="#777777", linewidth=0.8, linestyle=":")
        for i, condition in enumerate(conditions):
            trials = values.get((robot, condition), [])
            if trials:
                margins = np.array([m for m, _ in trials])
                ok = np.array([s for _, s in trials])
                ax.boxplot(margins, positions=[i], widths=0.6, showfliers=False)
                x = i + jitter.uniform(-0.18, 0.18, margins.size)
                ax.scatter(x[ok], margins[ok], s=9, color="#1f77b4", alpha=0.7, zorder=3)
                ax.scatter(x[~ok], margins[~ok], s=14, color="#d62728", marker="x", zorder=3)
            for threshold in thresholds_n.get((robot, condition), ()):
                bound = failure_margin_n(threshold)
                ax.hlines(bound, i - 0.45, i + 0.45, color="#d62728", linestyle="--")
        ax.set_title(robot)
        ax.set_ylabel("min wrench margin [N]")
    axes[-1].set_xticks(range(len(conditions)))
    axes[-1].set_xticklabels(conditions, rotation=30, ha="right")
    axes[-1].set_xlim(-0.6, len(conditions) - 0.4)
    fig.suptitle("Minimum wrench margin per trial (box: quartiles and range)")
    fig.legend(handles=_margin_legend(), loc="outside lower center", ncol=4, fontsize=8)
    path = Path(path)
    fig.savefig(path, dpi=DPI)
    return path


def _margin_legend() -> list[Any]:
    from matplotlib.lines import Line2D

    return [
        Line2D([], [], color="#1f77b4", marker="o", linestyle="", label="succeeded"),
        Line2D([], [], color="#d62728", marker="x", linestyle="", label="failed"),
        Line2D([], [], color="#777777", linestyle=":", label="feasible-set boundary (0)"),
        Line2D([], [], color="#d62728", linestyle="--", label="failure bound (−threshold)"),
    ]


def _row_label(c: PairedComparison) -> str:
    return c.variant if c.comparison == "gait" else f"{c.variant} vs {c.reference}"
