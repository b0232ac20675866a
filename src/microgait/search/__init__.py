"""Design-space search: Sobol' sensitivity (SALib), grids and multi-objective Optuna
searches over gait parameters and robot spec fields (docs/search.md).

* :mod:`~microgait.search.space`: the space file (parameters, ranges, templates).
* :mod:`~microgait.search.run`: points as ordinary trials in one ledger; :func:`run_search`.
* :mod:`~microgait.search.strategies`: sobol, grid, optuna.
* :mod:`~microgait.search.outputs`: points, sensitivity, Pareto front (CSV, PNG).

SALib and optuna are the ``search`` extra; they are imported only when a search runs.
"""

from microgait.search.run import Point, PointResult, SearchOutcome, run_search
from microgait.search.space import Parameter, SearchSpace, load_space, space_from_dict

__all__ = [
    "Parameter",
    "Point",
    "PointResult",
    "SearchOutcome",
    "SearchSpace",
    "load_space",
    "run_search",
    "space_from_dict",
]
