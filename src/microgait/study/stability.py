"""Plan modifications and wrench margins per (robot, condition): the report's stability view.

Each trial row (``Ledger.rows()``) carries ``n_modifications`` (None: the result predates
the field or the trial raised), ``min_wrench_margin_n`` (the smallest margin of the motion
wrench to the feasible set [N], negative outside), ``wrench_threshold_n`` (the monitor's
stability threshold [N]) and ``time_outside_set_s``. The monitor ends a trial as
``wrench_infeasible`` when the wrench lies farther than the threshold outside the set
(``execution/monitor.py``), i.e. when the margin drops below :func:`failure_margin_n`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

Row = Mapping[str, Any]
Cell = tuple[str, str]


def failure_margin_n(threshold_n: float) -> float:
    """The margin below which the monitor fails a trial [N]: ``-threshold_n`` (the residual
    outside the set, ``-margin``, exceeds the threshold)."""
    return -threshold_n


@dataclass(frozen=True)
class StabilitySummary:
    """Plan modifications and wrench margins of one (robot, condition)."""

    trials: int
    modification_known: int
    """Trials whose result lists its plan modifications (0 for old results)."""
    modified: int
    """Trials that needed at least one plan modification."""
    margins_n: tuple[float, ...]
    """Finite minimum wrench margins of the trials [N]."""
    thresholds_n: tuple[float, ...]
    """Distinct stability thresholds the trials report [N] (empty for old results)."""
    below_threshold: int
    """Trials whose minimum margin fell below their failure margin (``-threshold``)."""
    times_outside_s: tuple[float, ...]
    """Finite times the wrench spent outside the feasible set [s]."""

    @property
    def modified_share(self) -> float:
        """Share of the trials with a modification record that used a modified plan."""
        return self.modified / self.modification_known if self.modification_known else math.nan

    def margin_quantile(self, q: float) -> float:
        """Quantile ``q`` in [0, 1] of the minimum margins [N] (NaN without margins)."""
        return float(np.quantile(self.margins_n, q)) if self.margins_n else math.nan

    @property
    def median_time_outside_s(self) -> float:
        """Median time outside the feasible set [s] (NaN without times)."""
        return float(np.median(self.times_outside_s)) if self.times_outside_s else math.nan


def stability_summaries(
    rows: Iterable[Row], robots: Sequence[str], conditions: Sequence[str]
) -> dict[Cell, StabilitySummary]:
    """A :class:`StabilitySummary` per (robot, condition) of the given order."""
    groups: dict[Cell, list[Row]] = {(r, c): [] for r in robots for c in conditions}
    for row in rows:
        group = groups.get((row["robot"], row["condition"]))
        if group is not None:
            group.append(row)
    return {cell: _summary(group) for cell, group in groups.items()}


def _summary(rows: Sequence[Row]) -> StabilitySummary:
    known = [int(r["n_modifications"]) for r in rows if r.get("n_modifications") is not None]
    margins, below = [], 0
    for r in rows:
        margin = _finite(r.get("min_wrench_margin_n"))
        if margin is None:
            continue
        margins.append(margin)
        threshold = _finite(r.get("wrench_threshold_n"))
        below += threshold is not None and margin < failure_margin_n(threshold)
    thresholds = {t for r in rows if (t := _finite(r.get("wrench_threshold_n"))) is not None}
    times = [t for r in rows if (t := _finite(r.get("time_outside_set_s"))) is not None]
    return StabilitySummary(
        trials=len(rows),
        modification_known=len(known),
        modified=sum(n > 0 for n in known),
        margins_n=tuple(margins),
        thresholds_n=tuple(sorted(thresholds)),
        below_threshold=below,
        times_outside_s=tuple(times),
    )


def stability_markdown(
    summaries: Mapping[Cell, StabilitySummary], robots: Sequence[str], conditions: Sequence[str]
) -> list[str]:
    """Markdown lines: one table row per (robot, condition)."""
    lines = [
        "## Plan modifications and wrench margins",
        "",
        (
            "Plan modified: trials that needed at least one plan modification, of those whose "
            "result records it. Margin: each trial's minimum wrench margin to the feasible set "
            "(negative: outside); below threshold: trials whose margin fell below −threshold "
            "(the monitor's failure bound)."
        ),
        "",
        (
            "| robot | condition | plan modified | min margin [N]: median (min … max) "
            "| below threshold | threshold [N] | time outside the set [s]: median |"
        ),
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    for r in robots:
        for c in conditions:
            s = summaries[(r, c)]
            modified = (
                f"{s.modified}/{s.modification_known} ({100 * s.modified_share:.0f} %)"
                if s.modification_known
                else "–"
            )
            margin = (
                f"{s.margin_quantile(0.5):.1f} ({min(s.margins_n):.1f} … {max(s.margins_n):.1f})"
                if s.margins_n
                else "–"
            )
            thresholds = ", ".join(f"{t:g}" for t in s.thresholds_n) or "–"
            below = f"{s.below_threshold}/{len(s.margins_n)}" if s.thresholds_n else "–"
            outside = f"{s.median_time_outside_s:.2f}" if s.times_outside_s else "–"
            lines.append(
                f"| {r} | {c} | {modified} | {margin} | {below} | {thresholds} | {outside} |"
            )
    return lines + [""]


def _finite(value: Any) -> float | None:
    if value is None:
        return None
    number = float(value)
    return number if math.isfinite(number) else None
