"""The robustness curves' outputs: ``robustness.csv``, ``robustness.png``, a report section."""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path

from microgait.study.disturbance_levels import LEVEL_UNITS
from microgait.study.robustness_curves import Curve

#: CSV columns before the failure reasons.
CSV_COLUMNS = ("robot", "condition", "kind", "level", "unit", "trials", "successes", "rate")


def write_curves_csv(path: Path, found: Sequence[Curve]) -> Path:
    """One row per (curve, level): counts, success rate and one column per failure reason."""
    reasons = sorted({r for c in found for p in c.points for r in p.reasons})
    with open(path, "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow([*CSV_COLUMNS, *reasons])
        for curve in found:
            for p in curve.points:
                writer.writerow(
                    [
                        curve.robot,
                        p.condition,
                        curve.kind,
                        f"{p.level:g}",
                        curve.unit,
                        p.trials,
                        p.successes,
                        f"{p.rate:.4f}" if p.trials else "",
                        *(p.reasons.get(r, 0) for r in reasons),
                    ]
                )
    return path


def write_curves_plot(path: Path, found: Sequence[Curve]) -> Path | None:
    """Success rate against level, a panel per (robot, kind) with a line per gait side by
    side, and under it the failures per reason at each level (stacked bars)."""
    if not found:
        return None
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    panels = list(dict.fromkeys((c.robot, c.kind) for c in found))
    fig = Figure(figsize=(4.6 * len(panels), 6.4), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, len(panels), squeeze=False, sharex="col")
    for j, (robot, kind) in enumerate(panels):
        top, bottom = axes[0, j], axes[1, j]
        mine = [c for c in found if (c.robot, c.kind) == (robot, kind)]
        width = 0.8 / max(1, len(mine))
        for i, curve in enumerate(mine):
            xs = [p.level for p in curve.points]
            top.plot(xs, [100.0 * p.rate for p in curve.points], marker="o", label=curve.name)
            spacing = min((b - a for a, b in zip(xs, xs[1:])), default=1.0) or 1.0
            reasons = sorted({r for p in curve.points for r in p.reasons})
            base = [0] * len(xs)
            for reason in reasons:
                counts = [p.reasons.get(reason, 0) for p in curve.points]
                offset = (i - (len(mine) - 1) / 2) * width * spacing
                bottom.bar(
                    [x + offset for x in xs],
                    counts,
                    width * spacing,
                    bottom=base,
                    label=f"{curve.name}: {reason}" if len(mine) > 1 else reason,
                )
                base = [a + b for a, b in zip(base, counts)]
        top.set_ylim(-5, 105)
        top.set_ylabel("success [%]")
        top.set_title(f"{robot}: {kind}")
        top.grid(alpha=0.3)
        top.legend(fontsize=8)
        bottom.set_xlabel(f"{kind} level [{LEVEL_UNITS[kind]}]")
        bottom.set_ylabel("failed trials")
        if bottom.has_data():
            bottom.legend(fontsize=7)
    fig.suptitle("Robustness against disturbance level")
    fig.savefig(path, dpi=150)
    return path


def curves_markdown(found: Sequence[Curve], plot_name: str | None) -> list[str]:
    """The report's section: a table per curve (level, success, failure reasons)."""
    if not found:
        return []
    lines = ["## Robustness curves", ""]
    if plot_name:
        lines += [f"![robustness]({plot_name})", ""]
    for curve in found:
        lines += [
            f"### {curve.robot} / {curve.name}: {curve.kind} [{curve.unit}]",
            "",
            "| level | condition | success | failure reasons |",
            "|---|---|---|---|",
        ]
        for p in curve.points:
            reasons = ", ".join(f"{r} {n}" for r, n in sorted(p.reasons.items())) or "-"
            rate = f"{p.successes}/{p.trials} ({100 * p.rate:.0f} %)" if p.trials else "-"
            lines.append(f"| {p.level:g} | {p.condition} | {rate} | {reasons} |")
        lines.append("")
    return lines
