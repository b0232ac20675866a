"""A search's files: points, Sobol' indices, the Pareto front (CSV and PNG).

* ``points.csv`` (and ``points.parquet`` with pandas and pyarrow): one row per point, the
  paper's baseline first: id, parameter values, robots, trials, success rate, failure
  reasons, the mean of every metric over the point's successful trials, ``feasible``,
  ``pareto``;
* ``sensitivity.csv`` (sobol): ``param, metric, S1, S1_conf, ST, ST_conf, n_missing``
  (``*_conf``: half-width of the 95 % interval), and ``sensitivity.png``, bars per metric;
* ``pareto.csv``: the non-dominated feasible points over the objectives (all minimized);
  ``pareto.png``: the objectives' first pair, every point, the front highlighted, the
  paper's baseline marked.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from microgait.metrics.accumulators import METRIC_NAMES
from microgait.study.paths import output_path, write_atomic

if TYPE_CHECKING:
    from microgait.search.run import PointResult, SearchOutcome

SENSITIVITY_COLUMNS = ("param", "metric", "S1", "S1_conf", "ST", "ST_conf", "n_missing")


def feasible(result: PointResult, objectives: Sequence[str], min_success_rate: float) -> bool:
    """Success rate at least the minimum and every objective defined."""
    rate = result.success_rate
    return (
        math.isfinite(rate)
        and rate >= min_success_rate - 1e-12
        and all(math.isfinite(result.objective(o)) for o in objectives)
    )


def pareto_mask(values: np.ndarray) -> np.ndarray:
    """(n,) bool: the rows of (n, k) ``values`` no other row dominates (all minimized)."""
    n = len(values)
    mask = np.ones(n, dtype=bool)
    for i in range(n):
        others = np.delete(values, i, axis=0)
        dominated = np.all(others <= values[i], axis=1) & np.any(others < values[i], axis=1)
        mask[i] = not dominated.any()
    return mask


def _table(outcome: SearchOutcome) -> tuple[list[str], list[dict[str, Any]]]:
    space = outcome.space
    everything = [outcome.baseline, *outcome.results]
    ok = [feasible(r, space.objectives, space.min_success_rate) for r in everything]
    front = np.zeros(len(everything), dtype=bool)
    idx = [i for i, good in enumerate(ok) if good]
    if idx:
        values = np.array([[everything[i].objective(o) for o in space.objectives] for i in idx])
        front[idx] = pareto_mask(values)
    names = [p.name for p in space.params]
    columns = ["id", *names, "trials", "successes", "success_rate", "failure_reasons",
               *METRIC_NAMES, "feasible", "pareto"]  # fmt: skip
    rows = []
    for r, good, best in zip(everything, ok, front):
        row: dict[str, Any] = {"id": r.point.id}
        for name in names:
            row[name] = r.point.values.get(name)
        row.update(
            trials=r.trials,
            successes=r.successes,
            success_rate=r.success_rate,
            failure_reasons=json.dumps(dict(sorted(r.reasons.items()))),
            **{m: r.metrics.get(m, float("nan")) for m in METRIC_NAMES},
            feasible=good,
            pareto=bool(best),
        )
        rows.append(row)
    return columns, rows


def _csv(path: Path, columns: Sequence[str], rows: Sequence[dict[str, Any]]) -> Path:
    with open(path, "w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(columns))
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _cell(row.get(k)) for k in columns})
    return path


def _cell(value: Any) -> Any:
    if isinstance(value, float):
        return "" if not math.isfinite(value) else repr(value)
    return value


def write_outputs(out: Path, outcome: SearchOutcome) -> list[Path]:
    """Every output file of the search (see the module docstring)."""
    columns, rows = _table(outcome)
    files = [_write(out, "points.csv", lambda tmp: _csv(tmp, columns, rows))]
    try:
        import pandas as pd

        frame = pd.DataFrame(rows, columns=columns)
        parquet = write_atomic(output_path(out, "points.parquet"), frame.to_parquet)
        files += [parquet] if parquet else []
    except ImportError:  # pandas or pyarrow missing: the CSV is the table
        pass
    if outcome.sensitivity:
        sens = outcome.sensitivity
        files.append(
            _write(out, "sensitivity.csv", lambda tmp: _csv(tmp, SENSITIVITY_COLUMNS, sens))
        )
        files.append(_write(out, "sensitivity.png", lambda tmp: _sensitivity_plot(tmp, sens)))
    front = [row for row in rows if row["pareto"]]
    files.append(_write(out, "pareto.csv", lambda tmp: _csv(tmp, columns, front)))
    if len(outcome.space.objectives) >= 2:
        files.append(_write(out, "pareto.png", lambda tmp: _pareto_plot(tmp, outcome, rows)))
    return files


def _write(out: Path, name: str, write: Any) -> Path:
    path = write_atomic(output_path(out, name), write)
    assert path is not None
    return path


def _figure(width: float, height: float) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _sensitivity_plot(path: Path, rows: Sequence[dict[str, Any]]) -> Path:
    """Bars of S1 and ST with their 95 % intervals, a panel per metric."""
    metrics = list(dict.fromkeys(r["metric"] for r in rows))
    params = list(dict.fromkeys(r["param"] for r in rows))
    fig = _figure(
        max(5.0, 1.0 * len(params) + 2.0) * min(len(metrics), 3), 3.6 * math.ceil(len(metrics) / 3)
    )
    axes = fig.subplots(math.ceil(len(metrics) / 3), min(len(metrics), 3), squeeze=False).ravel()
    x = np.arange(len(params))
    for ax, metric in zip(axes, metrics):
        mine = {r["param"]: r for r in rows if r["metric"] == metric}
        for shift, key, label in ((-0.2, "S1", "first order S1"), (0.2, "ST", "total ST")):
            values = [mine[p][key] for p in params]
            conf = [mine[p][f"{key}_conf"] for p in params]
            ax.bar(x + shift, values, 0.4, yerr=conf, capsize=3, label=label)
        ax.set_xticks(x)
        ax.set_xticklabels(params, rotation=30, ha="right", fontsize=8)
        ax.set_title(metric)
        ax.axhline(0.0, color="#777777", linewidth=0.8)
        ax.legend(fontsize=7)
    for ax in axes[len(metrics) :]:
        ax.set_visible(False)
    fig.suptitle("Sobol' indices (95 % intervals)")
    fig.savefig(path, dpi=150)
    return path


def _pareto_plot(path: Path, outcome: SearchOutcome, rows: Sequence[dict[str, Any]]) -> Path:
    """The first two objectives: every point (grey: infeasible), the front (red line),
    the paper's baseline (a black star)."""
    a, b = outcome.space.objectives[:2]
    fig = _figure(6.0, 4.6)
    ax = fig.subplots()
    results = [outcome.baseline, *outcome.results]

    def xy(r: PointResult) -> tuple[float, float]:
        return r.objective(a), r.objective(b)

    ok = [(xy(r), row) for r, row in zip(results, rows) if row["feasible"]]
    bad = [xy(r) for r, row in zip(results, rows) if not row["feasible"]]
    bad = [p for p in bad if all(math.isfinite(v) for v in p)]
    if bad:
        ax.scatter(*zip(*bad), s=14, color="#bbbbbb", label="infeasible (success below minimum)")
    if ok:
        ax.scatter(*zip(*(p for p, _ in ok)), s=18, color="#1f77b4", label="feasible")
        front = sorted(p for p, row in ok if row["pareto"])
        ax.plot(*zip(*front), color="#d62728", marker="o", linewidth=1.5, label="Pareto front")
    base = xy(outcome.baseline)
    if all(math.isfinite(v) for v in base):
        ax.scatter([base[0]], [base[1]], s=160, marker="*", color="black", zorder=5,
                   label="paper baseline")  # fmt: skip
    ax.set_xlabel(a)
    ax.set_ylabel(b)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"{outcome.space.name}: {len(outcome.results)} points ({outcome.space.strategy})")
    fig.savefig(path, dpi=150)
    return path
