"""Tables of a study: success counts, paired statistics and the flat trial table.

Each writer takes ledger rows (``Ledger.rows()``: flat dicts) and writes one file.
CSV floats are written with ``repr`` (full precision); NaN is written ``nan``, a missing
value an empty cell.
"""

from __future__ import annotations

import csv
import math
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import fields
from pathlib import Path
from typing import Any

from microgait.study.ledger import FLAT_COLUMNS
from microgait.study.paths import output_path, write_atomic
from microgait.study.results import FAILURE_REASONS
from microgait.study.stability import (
    StabilitySummary,
    stability_markdown,
    stability_summaries,
)
from microgait.study.stats import PairedComparison

Row = Mapping[str, Any]

#: Columns of ``stats.csv`` (the fields of ``stats.PairedComparison``).
STATS_COLUMNS: tuple[str, ...] = tuple(f.name for f in fields(PairedComparison))
#: Columns of ``success.csv`` between the success rate and the failure reasons.
STABILITY_CSV_COLUMNS: tuple[str, ...] = (
    "modification_known",
    "modified",
    "modified_share",
    "margin_trials",
    "margin_min_n",
    "margin_q25_n",
    "margin_median_n",
    "margin_q75_n",
    "margin_max_n",
    "wrench_thresholds_n",
    "below_threshold",
    "time_outside_set_median_s",
)


def success_counts(
    rows: Iterable[Row], robots: Sequence[str], conditions: Sequence[str]
) -> dict[tuple[str, str], dict[str, Any]]:
    """Per (robot, condition): trials, succeeded and a Counter of failure reasons."""
    table: dict[tuple[str, str], dict[str, Any]] = {
        (r, c): {"trials": 0, "succeeded": 0, "reasons": Counter()}
        for r in robots
        for c in conditions
    }
    for row in rows:
        cell = table.get((row["robot"], row["condition"]))
        if cell is None:
            continue
        cell["trials"] += 1
        if row["success"]:
            cell["succeeded"] += 1
        else:
            cell["reasons"][row["failure_reason"] or "unknown"] += 1
    return table


def success_markdown(
    rows: Sequence[Row],
    robots: Sequence[str],
    conditions: Sequence[str],
    margins_figure: str | None = None,
) -> str:
    """The paper's success table (conditions × robots), the margins figure when given (its
    file name), failures by reason, then plan modifications and wrench margins."""
    table = success_counts(rows, robots, conditions)
    lines = [
        "## Successful trials",
        "",
        "| condition | " + " | ".join(robots) + " |",
        "|---|" + "---:|" * len(robots),
    ]
    for c in conditions:
        cells = []
        for r in robots:
            cell = table[(r, c)]
            rate = 100.0 * cell["succeeded"] / cell["trials"] if cell["trials"] else math.nan
            cells.append(
                f"{cell['succeeded']}/{cell['trials']} ({rate:.0f} %)" if cell["trials"] else "–"
            )
        lines.append(f"| {c} | " + " | ".join(cells) + " |")
    if margins_figure:
        lines += ["", f"![Minimum wrench margin per condition]({margins_figure})"]
    lines += ["", *_failure_lines(table, robots, conditions), ""]
    lines += stability_markdown(stability_summaries(rows, robots, conditions), robots, conditions)
    return "\n".join(lines)


def _failure_lines(
    table: Mapping[tuple[str, str], Mapping[str, Any]],
    robots: Sequence[str],
    conditions: Sequence[str],
) -> list[str]:
    reasons = failure_reasons_found(table)
    lines = ["## Failures by reason", ""]
    if not reasons:
        return [*lines, "No trial failed."]
    lines += [
        "| robot | condition | failed | " + " | ".join(reasons) + " |",
        "|---|---|---:|" + "---:|" * len(reasons),
    ]
    for r in robots:
        for c in conditions:
            cell = table[(r, c)]
            failed = cell["trials"] - cell["succeeded"]
            counts = " | ".join(str(cell["reasons"].get(k, 0)) for k in reasons)
            lines.append(f"| {r} | {c} | {failed} | {counts} |")
    return lines


def failure_reasons_found(table: Mapping[tuple[str, str], Mapping[str, Any]]) -> list[str]:
    """The failure reasons that occur in ``table``: known ones in FAILURE_REASONS order,
    then unknown ones sorted."""
    found: Counter[str] = Counter()
    for cell in table.values():
        found.update(cell["reasons"])
    known = [k for k in FAILURE_REASONS if found[k]]
    return known + sorted(k for k in found if k not in FAILURE_REASONS)


def write_success_csv(
    path: Path, rows: Sequence[Row], robots: Sequence[str], conditions: Sequence[str]
) -> Path:
    """``success.csv``: one line per (robot, condition): counts, plan modifications, the
    minimum wrench margin's distribution [N], then a column per failure reason."""
    table = success_counts(rows, robots, conditions)
    stability = stability_summaries(rows, robots, conditions)
    extra = [k for k in failure_reasons_found(table) if k not in FAILURE_REASONS]
    reasons = list(FAILURE_REASONS) + extra
    with path.open("w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(
            [
                "robot",
                "condition",
                "trials",
                "succeeded",
                "success_rate",
                *STABILITY_CSV_COLUMNS,
                *(f"failed_{k}" for k in reasons),
            ]
        )
        for r in robots:
            for c in conditions:
                cell = table[(r, c)]
                rate = cell["succeeded"] / cell["trials"] if cell["trials"] else math.nan
                writer.writerow(
                    [
                        r,
                        c,
                        cell["trials"],
                        cell["succeeded"],
                        _num(rate),
                        *_stability_cells(stability[(r, c)]),
                        *(cell["reasons"].get(k, 0) for k in reasons),
                    ]
                )
    return path


def _stability_cells(s: StabilitySummary) -> list[Any]:
    """The STABILITY_CSV_COLUMNS of one (robot, condition)."""
    margins = [s.margin_quantile(q) for q in (0.0, 0.25, 0.5, 0.75, 1.0)]
    thresholds = ";".join(repr(t) for t in s.thresholds_n)
    return [
        s.modification_known,
        s.modified,
        _num(s.modified_share),
        len(s.margins_n),
        *(_num(m) for m in margins),
        thresholds,
        s.below_threshold,
        _num(s.median_time_outside_s),
    ]


def write_stats_csv(path: Path, comparisons: Sequence[PairedComparison]) -> Path:
    """``stats.csv``: one line per paired comparison (columns: STATS_COLUMNS)."""
    with path.open("w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(STATS_COLUMNS)
        for c in comparisons:
            d = c.to_dict()
            writer.writerow(
                [_num(d[k]) if isinstance(d[k], float) else d[k] for k in STATS_COLUMNS]
            )
    return path


def write_trials_table(out: Path, rows: Sequence[Row]) -> list[Path]:
    """``trials.csv`` always; ``trials.parquet`` too when pyarrow is importable (each
    written atomically, ``paths.write_atomic``)."""

    def write_csv(path: Path) -> None:
        with path.open("w", newline="", encoding="utf-8") as f:
            writer = csv.writer(f)
            writer.writerow(FLAT_COLUMNS)
            for row in rows:
                writer.writerow([_cell(row[k]) for k in FLAT_COLUMNS])

    files = [write_atomic(output_path(out, "trials.csv"), write_csv)]
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return [f for f in files if f is not None]
    table = pa.Table.from_pylist([{k: row[k] for k in FLAT_COLUMNS} for row in rows])
    files.append(
        write_atomic(output_path(out, "trials.parquet"), lambda p: pq.write_table(table, p))
    )
    return [f for f in files if f is not None]


def _num(value: float) -> str:
    return "nan" if value is None or not math.isfinite(value) else repr(float(value))


def _cell(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, bool):
        return int(value)
    return value
