"""The search strategies: Sobol' (SALib), grid, Optuna; see :mod:`microgait.search.run`."""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from microgait.metrics.accumulators import METRIC_NAMES
from microgait.search.run import Point, PointResult, point_id
from microgait.search.space import SearchSpace

#: Confidence level of the Sobol' indices' intervals (bootstrap).
CONFIDENCE = 0.95
#: Bootstrap resamples of the Sobol' indices.
RESAMPLES = 200


def _problem(space: SearchSpace) -> dict[str, Any]:
    """SALib's problem: every parameter on [0, 1] (mapped by ``Parameter.value``)."""
    return {
        "num_vars": len(space.params),
        "names": [p.name for p in space.params],
        "bounds": [[0.0, 1.0]] * len(space.params),
    }


def sobol_points(space: SearchSpace) -> list[Point]:
    """Saltelli's design (``SALib.sample.sobol``, no second order): N (D + 2) points."""
    from SALib.sample import sobol

    unit = sobol.sample(_problem(space), space.samples, calc_second_order=False, seed=space.seed)
    return [
        Point(point_id(i), {p.name: p.value(float(u)) for p, u in zip(space.params, row)})
        for i, row in enumerate(unit)
    ]


def sobol_indices(
    space: SearchSpace, results: Sequence[PointResult], metrics: Sequence[str] | None = None
) -> list[dict[str, Any]]:
    """First-order and total Sobol' indices per (parameter, metric), with the half-widths
    of their 95 % intervals. A metric undefined at some points (no successful trial) has
    those filled with its mean elsewhere (``n_missing`` says how many); ``success_rate``
    is analysed too."""
    from SALib.analyze import sobol

    problem = _problem(space)
    names = list(metrics) if metrics is not None else [*space.objectives, "success_rate"]
    names = list(dict.fromkeys(names))
    out: list[dict[str, Any]] = []
    for metric in names:
        y = np.array(
            [r.success_rate if metric == "success_rate" else r.objective(metric) for r in results]
        )
        missing = ~np.isfinite(y)
        if missing.all() or np.nanstd(y) == 0.0:
            indices = None
        else:
            y = np.where(missing, np.nanmean(y), y)
            indices = sobol.analyze(
                problem,
                y,
                calc_second_order=False,
                num_resamples=RESAMPLES,
                conf_level=CONFIDENCE,
                seed=space.seed,
            )
        for j, param in enumerate(problem["names"]):
            row = {"param": param, "metric": metric}
            for key in ("S1", "S1_conf", "ST", "ST_conf"):
                row[key] = float(indices[key][j]) if indices is not None else float("nan")
            row["n_missing"] = int(missing.sum())
            out.append(row)
    return out


def grid_points(space: SearchSpace) -> list[Point]:
    """Every combination: ``grid_levels`` evenly spaced values per range (ends included),
    every choice."""
    axes = []
    for p in space.params:
        if p.choices is not None:
            axes.append(list(p.choices))
        else:
            assert p.low is not None and p.high is not None
            axes.append([float(v) for v in np.linspace(p.low, p.high, space.grid_levels)])
    names = [p.name for p in space.params]
    return [
        Point(point_id(i), dict(zip(names, combo)))
        for i, combo in enumerate(itertools.product(*axes))
    ]


def optuna_search(
    space: SearchSpace, storage_path: Path, evaluate: Callable[[Sequence[Point]], list[PointResult]]
) -> list[PointResult]:
    """Multi-objective Optuna search, resumable from ``storage_path``.

    Every objective is minimized; a point is feasible when its success rate is at least
    ``min_success_rate`` (the constraint ``min_success_rate - success_rate <= 0``); a
    point without a successful trial is told FAIL (its objectives are undefined). A trial
    left RUNNING by a kill is told FAIL and its values are asked again first.
    """
    import optuna
    from optuna.trial import TrialState

    optuna.logging.set_verbosity(optuna.logging.WARNING)

    def constraints(trial: optuna.trial.FrozenTrial) -> Sequence[float]:
        return [float(trial.user_attrs.get("constraint", 1.0))]

    study = optuna.create_study(
        study_name=space.name,
        storage=f"sqlite:///{storage_path}",
        directions=["minimize"] * len(space.objectives),
        load_if_exists=True,
    )
    # optuna >= 5 takes constraints per trial (set_constraint); older ones a function
    modern = hasattr(optuna.trial.Trial, "set_constraint")
    extra: dict[str, Any] = {} if modern else {"constraints_func": constraints}
    # a resumed search draws on from where it stood, not the same random start again
    seed = space.seed + len(study.trials)
    if space.sampler == "nsga2":
        study.sampler = optuna.samplers.NSGAIISampler(seed=seed, **extra)
    else:
        study.sampler = optuna.samplers.TPESampler(
            seed=seed, n_startup_trials=min(10, space.samples), **extra
        )
    for stale in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        study.tell(stale.number, state=TrialState.FAIL)
        study.enqueue_trial(stale.params, skip_if_exists=False)
    done = lambda: len(  # noqa: E731
        study.get_trials(deepcopy=False, states=(TrialState.COMPLETE, TrialState.FAIL))
    )
    while done() - _stale_count(study) < space.samples:
        trial = study.ask()
        values = {p.name: _suggest(trial, p) for p in space.params}
        result = evaluate([Point(point_id(trial.number), values)])[0]
        violation = space.min_success_rate - result.success_rate
        trial.set_user_attr("constraint", violation)
        if modern:
            trial.set_constraint("success_rate", violation)
        trial.set_user_attr("success_rate", result.success_rate)
        objectives = [result.objective(name) for name in space.objectives]
        if all(math.isfinite(v) for v in objectives):
            study.tell(trial, objectives)
        else:
            study.tell(trial, state=TrialState.FAIL)
    return _results(space, study, evaluate)


def _stale_count(study: Any) -> int:
    """Trials told FAIL because a kill left them running (they do not count)."""
    return sum(
        1
        for t in study.get_trials(deepcopy=False)
        if t.user_attrs.get("constraint") is None and t.state.name == "FAIL"
    )


def _suggest(trial: Any, p: Any) -> Any:
    if p.choices is not None:
        return trial.suggest_categorical(p.name, list(p.choices))
    return trial.suggest_float(p.name, p.low, p.high)


def _results(
    space: SearchSpace, study: Any, evaluate: Callable[[Sequence[Point]], list[PointResult]]
) -> list[PointResult]:
    """Every evaluated point of the study (read back through the ledger: no trial runs)."""
    points = [
        Point(point_id(t.number), dict(t.params))
        for t in study.get_trials(deepcopy=False)
        if t.user_attrs.get("constraint") is not None
    ]
    return evaluate(points) if points else []


__all__ = ["METRIC_NAMES", "grid_points", "optuna_search", "sobol_indices", "sobol_points"]
