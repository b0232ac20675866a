"""Running a search: points -> ordinary trials in one ledger -> per-point figures.

Every point is a set of ordinary study trials (robot x course, condition label = the
point's id) keyed like a study's, recorded in ``DIR/trials.sqlite``: a killed search
loses only the trials in flight, and a rerun finds the rest in the ledger. The paper's
baseline (the base gait and robots, condition ``baseline``) is always evaluated too.

Strategies:

* ``sobol``: Saltelli's design from SALib (``SALib.sample.sobol``, scipy's
  ``stats.qmc.Sobol`` sequence), ``samples`` = N gives N (D + 2) points; first-order and
  total indices with 95 % confidence intervals per metric (``SALib.analyze.sobol``);
* ``grid``: every combination of ``grid_levels`` values per range and every choice;
* ``optuna``: multi-objective TPE or NSGA-II over ``objectives`` (minimized), success as
  the constraint ``success_rate >= min_success_rate``, ``samples`` trials, its study in
  ``DIR/optuna.sqlite3``: a rerun resumes; a point a kill interrupted is asked again with
  the same values (its finished trials come from the ledger).
"""

from __future__ import annotations

import importlib.util
import math
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from microgait.errors import MicrogaitError
from microgait.metrics.accumulators import METRIC_NAMES
from microgait.search.space import SearchSpace
from microgait.study.executors import Executor, LocalExecutor, TrialFn
from microgait.study.folder import StudyLock, prepare_out_dir
from microgait.study.jobs import current_versions, trial_key
from microgait.study.ledger import Ledger, ledger_path
from microgait.study.results import normalize_result
from microgait.study.runner import resolve_trial_fn

#: The condition label of the paper's baseline point.
BASELINE_ID = "baseline"
#: The Optuna storage file of a search folder.
OPTUNA_FILE = "optuna.sqlite3"


@dataclass(frozen=True)
class Point:
    """One point of the space: its id (the trials' condition label) and its values."""

    id: str
    values: dict[str, Any]


@dataclass
class PointResult:
    """A point's trials summed up: success and the metrics' means over its successes."""

    point: Point
    trials: int = 0
    successes: int = 0
    metrics: dict[str, float] = field(default_factory=dict)
    reasons: Counter[str] = field(default_factory=Counter)

    @property
    def success_rate(self) -> float:
        return self.successes / self.trials if self.trials else float("nan")

    def objective(self, name: str) -> float:
        if name == "failure_rate":
            return 1.0 - self.success_rate
        return self.metrics.get(name, float("nan"))


#: Evaluates a batch of points (the default runs trials; a test may pass a function).
Evaluate = Callable[[Sequence[Point]], list[PointResult]]


class TrialEvaluator:
    """Runs the trials of points through the folder's ledger.

    Args:
        space: the search space.
        ledger: the open ledger of the search folder.
        executor: where trials run.
        trial_fn: job -> result (default the real trial).
    """

    def __init__(
        self, space: SearchSpace, ledger: Ledger, executor: Executor, trial_fn: TrialFn
    ) -> None:
        self.space = space
        self.ledger = ledger
        self.executor = executor
        self.trial_fn = trial_fn
        self.versions = current_versions()
        self.ran = 0

    def jobs(self, point: Point) -> list[dict[str, Any]]:
        space = self.space
        params = (
            space.base_gait if point.id == BASELINE_ID else space.gait(point.values)
        ).to_dict()
        values = {} if point.id == BASELINE_ID else point.values
        return [
            {
                "robot_name": name,
                "robot": spec.to_dict(),
                "condition": point.id,
                "params": params,
                "course_seed": course,
                "study_seed": space.seed,
                "wall_time_budget_s": space.wall_time_budget_s,
                "sim_time_budget_s": space.sim_time_budget_s,
                "traversal_m": space.distance_m,
            }
            for name, spec in space.robots_for(values)
            for course in space.courses
        ]

    def __call__(self, points: Sequence[Point]) -> list[PointResult]:
        keyed = [(p, trial_key(job, self.versions), job) for p in points for job in self.jobs(p)]
        done = self.ledger.finished_keys()
        todo: dict[str, dict[str, Any]] = {}
        for _, key, job in keyed:
            if key not in done:
                todo.setdefault(key, job)
        if todo:
            key_of = {id(job): key for key, job in todo.items()}
            results = self.executor.submit_all(list(todo.values()), self.trial_fn)
            try:
                for job, raw in results:
                    self.ledger.record(key_of[id(job)], job, normalize_result(job, raw))
                    self.ran += 1
            finally:
                close = getattr(results, "close", None)
                if close is not None:
                    close()
        rows = {row["key"]: row for row in self.ledger.rows()}
        out = {p.id: PointResult(p) for p in points}
        sums: dict[str, dict[str, list[float]]] = {p.id: {} for p in points}
        for point, key, _ in keyed:
            row = rows[key]
            res = out[point.id]
            res.trials += 1
            if row["success"]:
                res.successes += 1
                for name in METRIC_NAMES:
                    value = row.get(name)
                    if value is not None and math.isfinite(value):
                        sums[point.id].setdefault(name, []).append(float(value))
            else:
                res.reasons[str(row["failure_reason"])] += 1
        for pid, res in out.items():
            res.metrics = {
                name: float(np.mean(sums[pid][name])) if sums[pid].get(name) else float("nan")
                for name in METRIC_NAMES
            }
        return [out[p.id] for p in points]


@dataclass
class SearchOutcome:
    """What :func:`run_search` evaluated and found."""

    space: SearchSpace
    results: list[PointResult]
    baseline: PointResult
    sensitivity: list[dict[str, Any]] = field(default_factory=list)
    trials_run: int = 0
    files: list[Path] = field(default_factory=list)


def run_search(
    space: SearchSpace,
    out_dir: str | Path,
    *,
    workers: int | None = None,
    executor: Executor | None = None,
    trial_fn: TrialFn | str | None = None,
    evaluate: Evaluate | None = None,
    force: bool = False,
    keep: Sequence[Path] = (),
) -> SearchOutcome:
    """Run (or resume) a search into ``out_dir`` and write its outputs.

    Args:
        space: the search space.
        out_dir: the folder: ``trials.sqlite``, ``points.csv`` (and ``.parquet`` with
            pandas), ``sensitivity.csv`` and ``.png`` (sobol), ``pareto.csv`` and
            ``pareto.png``, ``optuna.sqlite3`` (optuna).
        workers: processes of the default executor.
        executor: where trials run (a :class:`~microgait.study.dask_executor.DaskExecutor`
            works unchanged).
        trial_fn: job -> result (default the real trial).
        evaluate: evaluates points without trials (tests of the pipeline); the ledger is
            then not used.
        force: write into a non-empty folder that is not a study.
        keep: the user's files in the folder (the space file).
    """
    from microgait.search.outputs import write_outputs
    from microgait.search.strategies import grid_points, optuna_search, sobol_indices, sobol_points

    out = prepare_out_dir(out_dir, force=force, keep=keep)
    with StudyLock(out):
        ledger = None if evaluate is not None else Ledger(ledger_path(out))
        try:
            evaluator: Any
            if evaluate is not None:
                evaluator = evaluate
            else:
                assert ledger is not None
                evaluator = TrialEvaluator(
                    space, ledger, executor or LocalExecutor(workers), resolve_trial_fn(trial_fn)
                )
            baseline = evaluator([Point(BASELINE_ID, {})])[0]
            sensitivity: list[dict[str, Any]] = []
            if space.strategy == "optuna":
                results = optuna_search(space, out / OPTUNA_FILE, evaluator)
            else:
                points = sobol_points(space) if space.strategy == "sobol" else grid_points(space)
                results = evaluator(points)
                if space.strategy == "sobol":
                    sensitivity = sobol_indices(space, results)
            outcome = SearchOutcome(
                space, results, baseline, sensitivity, getattr(evaluator, "ran", 0)
            )
        finally:
            if ledger is not None:
                ledger.close()
        outcome.files = write_outputs(out, outcome)
    return outcome


def point_id(index: int) -> str:
    """``p00007``: a point's condition label."""
    return f"p{index:05d}"


def check_extras() -> None:
    """Raise a one-line error when SALib or optuna is missing (the ``search`` extra)."""
    missing = [m for m in ("SALib", "optuna") if importlib.util.find_spec(m) is None]
    if missing:
        raise MicrogaitError(
            f"{' and '.join(missing)} not installed: pip install 'microgait[search]'"
        )


__all__ = [
    "BASELINE_ID",
    "Point",
    "PointResult",
    "SearchOutcome",
    "TrialEvaluator",
    "check_extras",
    "point_id",
    "run_search",
]
