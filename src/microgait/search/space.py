"""A design space: parameters with ranges, read from a TOML space file.

::

    strategy = "sobol"           # sobol | optuna | grid
    samples = 64                 # sobol: base sample N (N (D + 2) points); optuna: trials
    robots = ["ypp"]
    courses = "0:4"
    distance_m = 1.5
    objectives = ["mechanical_work", "traversal_time"]
    [params]
    stride_length_m = [0.4, 0.7]           # a range [low, high]: any numeric GaitParams field
    swing_order = ["opt", "amble", "trot"] # a list of choices (text, or 3+ numbers)
    "robot.limbs.*.link_lengths_m.1" = [0.45, 0.6]   # a robot spec field (template)

A ``robot.<path>`` key changes the robot spec of each robot in ``robots`` (its
``RobotSpec.to_dict()`` is the template): the path's parts are dict keys and list indices,
``*`` is every element of a list. ``robot = ["ypp", "rpp"]`` chooses the robot itself.
Other keys: ``name``, ``seed`` (the study seed and the samplers'), ``condition`` (the base
gait, default ``baseline``), ``grid_levels`` (values per range of a grid, default 3),
``sampler`` (optuna: ``tpe`` or ``nsga2``), ``min_success_rate`` (a point is feasible
when at least this share of its trials succeed, default 1.0), ``wall_time_budget_s``,
``sim_time_budget_s``.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from microgait.errors import ConfigError
from microgait.metrics.accumulators import METRIC_NAMES
from microgait.planning.gait import GaitParams, condition_params, gait_from_dict
from microgait.robots.builtin import load_robot
from microgait.robots.spec import RobotSpec, parse_toml, read_config_text, robot_from_dict
from microgait.study.config import parse_course_range

#: Strategies of a search.
STRATEGIES = ("sobol", "optuna", "grid")
#: Objectives besides the metrics (``METRIC_NAMES``), all minimized.
EXTRA_OBJECTIVES = ("failure_rate",)
#: Prefix of a robot spec parameter.
ROBOT_PREFIX = "robot."
#: Most evaluated points of one search (a typo guard).
MAX_POINTS = 100_000
_KEYS = {
    "name", "strategy", "samples", "robots", "courses", "distance_m", "objectives", "params",
    "seed", "condition", "grid_levels", "sampler", "min_success_rate", "wall_time_budget_s",
    "sim_time_budget_s",
}  # fmt: skip


@dataclass(frozen=True)
class Parameter:
    """One dimension: a range ``[low, high]`` or a list of ``choices``."""

    name: str
    low: float | None = None
    high: float | None = None
    choices: tuple[Any, ...] | None = None

    @property
    def categorical(self) -> bool:
        return self.choices is not None

    def value(self, u: float) -> Any:
        """The parameter's value at ``u`` in [0, 1] (a choice: the ``floor(u k)``-th)."""
        if self.choices is not None:
            return self.choices[min(int(u * len(self.choices)), len(self.choices) - 1)]
        assert self.low is not None and self.high is not None
        return self.low + (self.high - self.low) * u


@dataclass(frozen=True)
class SearchSpace:
    """A validated space file (see the module docstring)."""

    name: str
    strategy: Literal["sobol", "optuna", "grid"]
    samples: int
    robots: tuple[str, ...]
    courses: tuple[int, ...]
    distance_m: float
    objectives: tuple[str, ...]
    params: tuple[Parameter, ...]
    seed: int = 0
    condition: str = "baseline"
    grid_levels: int = 3
    sampler: Literal["tpe", "nsga2"] = "tpe"
    min_success_rate: float = 1.0
    wall_time_budget_s: float = 600.0
    sim_time_budget_s: float = 400.0

    @property
    def base_gait(self) -> GaitParams:
        return condition_params(self.condition)

    def gait(self, values: Mapping[str, Any]) -> GaitParams:
        """The base gait with the point's gait parameters."""
        changes = {
            k: v for k, v in values.items() if k != "robot" and not k.startswith(ROBOT_PREFIX)
        }
        return gait_from_dict({**self.base_gait.to_dict(), **changes}, "params")

    def robots_for(self, values: Mapping[str, Any]) -> list[tuple[str, RobotSpec]]:
        """(name, spec) of each robot of the point: its templates with the point's spec
        changes (the name gets a hash of them)."""
        refs = [values["robot"]] if "robot" in values else list(self.robots)
        changes = {
            k[len(ROBOT_PREFIX) :]: v for k, v in values.items() if k.startswith(ROBOT_PREFIX)
        }
        out = []
        for ref in refs:
            spec = load_robot(ref)
            if not changes:
                out.append((spec.name, spec))
                continue
            data = copy.deepcopy(spec.to_dict())
            for path, value in changes.items():
                _set_path(data, path.split("."), value, f"params.{ROBOT_PREFIX}{path}")
            digest = hashlib.sha256(json.dumps(changes, sort_keys=True).encode()).hexdigest()[:8]
            data["name"] = f"{spec.name}-{digest}"
            out.append((data["name"], robot_from_dict(data, f"params.{ROBOT_PREFIX}")))
        return out


def _set_path(node: Any, parts: list[str], value: Any, where: str) -> None:
    head, rest = parts[0], parts[1:]
    if isinstance(node, list):
        indices = range(len(node)) if head == "*" else [_index(head, len(node), where)]
        for i in indices:
            if rest:
                _set_path(node[i], rest, value, where)
            else:
                node[i] = value
    elif isinstance(node, dict):
        if head not in node:
            raise ConfigError(
                where, f"no field {head!r} in the robot spec (fields: {', '.join(node)})"
            )
        if rest:
            _set_path(node[head], rest, value, where)
        else:
            node[head] = value
    else:
        raise ConfigError(where, f"{head!r} goes below a value")


def _index(text: str, n: int, where: str) -> int:
    if not text.isdigit() or int(text) >= n:
        raise ConfigError(where, f"{text!r} is no index of a list of {n}")
    return int(text)


def load_space(path: str | Path) -> SearchSpace:
    """Read and validate a space file.

    Raises:
        ConfigError: naming the file or the first offending key.
    """
    path = Path(path)
    return space_from_dict(parse_toml(read_config_text(path, "space"), path, "space"))


def space_from_dict(data: Mapping[str, Any]) -> SearchSpace:
    """Validate a space given as a dict (the TOML file's content).

    Raises:
        ConfigError: naming the first offending key.
    """
    for key in data:
        if key not in _KEYS:
            raise ConfigError(str(key), f"unknown key (expected one of {', '.join(sorted(_KEYS))})")
    strategy = data.get("strategy", "sobol")
    if strategy not in STRATEGIES:
        raise ConfigError("strategy", f"expected one of {', '.join(STRATEGIES)}, got {strategy!r}")
    samples = _int(data.get("samples", 16), "samples", 1, MAX_POINTS)
    robots = data.get("robots", ["ypp"])
    if not isinstance(robots, list) or not robots or not all(isinstance(r, str) for r in robots):
        raise ConfigError("robots", "expected a list of robot names or files")
    for i, ref in enumerate(robots):
        try:
            load_robot(ref)
        except ConfigError as error:
            raise ConfigError(f"robots.{i}", error.message) from None
    courses = data.get("courses", "0:4")
    course_seeds = parse_course_range(courses, "courses") if isinstance(courses, str) else None
    if course_seeds is None:
        if not isinstance(courses, list) or not all(isinstance(c, int) for c in courses):
            raise ConfigError("courses", "expected a range 'A:B' or a list of seeds")
        course_seeds = tuple(courses)
    distance = _float(data.get("distance_m", 10.0), "distance_m", 0.0, 10.0)
    objectives = data.get("objectives", ["mechanical_work", "traversal_time"])
    if not isinstance(objectives, list) or not objectives:
        raise ConfigError("objectives", "expected a list of metric names")
    for i, name in enumerate(objectives):
        if name not in METRIC_NAMES and name not in EXTRA_OBJECTIVES:
            raise ConfigError(
                f"objectives.{i}",
                f"unknown objective {name!r} (metrics: {', '.join(METRIC_NAMES)}; or failure_rate)",
            )
    raw = data.get("params")
    if not isinstance(raw, Mapping) or not raw:
        raise ConfigError("params", "at least one parameter: [params] name = [low, high]")
    params = tuple(_parameter(str(k), v) for k, v in raw.items())
    condition = data.get("condition", "baseline")
    try:
        condition_params(condition)
    except ConfigError as error:
        raise ConfigError("condition", error.message) from None
    space = SearchSpace(
        name=str(data.get("name", "search")),
        strategy=strategy,
        samples=samples,
        robots=tuple(robots),
        courses=course_seeds,
        distance_m=distance,
        objectives=tuple(objectives),
        params=params,
        seed=_int(data.get("seed", 0), "seed", 0, 2**31 - 1),
        condition=condition,
        grid_levels=_int(data.get("grid_levels", 3), "grid_levels", 2, 1000),
        sampler=_choice(data.get("sampler", "tpe"), "sampler", ("tpe", "nsga2")),
        min_success_rate=_float(
            data.get("min_success_rate", 1.0), "min_success_rate", 0.0, 1.0, True
        ),
        wall_time_budget_s=_float(
            data.get("wall_time_budget_s", 600.0), "wall_time_budget_s", 0.0, 7 * 86400.0
        ),
        sim_time_budget_s=_float(
            data.get("sim_time_budget_s", 400.0), "sim_time_budget_s", 0.0, 86400.0
        ),
    )
    # every corner must make a valid gait (catches a field name or a range at once)
    for p in params:
        if not p.name.startswith(ROBOT_PREFIX) and p.name != "robot":
            for u in (0.0, 1.0 - 1e-12):
                try:
                    space.gait({p.name: p.value(u)})
                except ConfigError as error:
                    raise ConfigError(f"params.{p.name}", error.message) from None
    return space


def _parameter(name: str, value: Any) -> Parameter:
    where = f"params.{name}"
    if not isinstance(value, list) or not value:
        raise ConfigError(where, "expected [low, high] or a list of choices")
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
    if numeric and len(value) == 2:
        low, high = float(value[0]), float(value[1])
        if not (math.isfinite(low) and math.isfinite(high) and low < high):
            raise ConfigError(where, f"a range needs finite low < high, got {value}")
        return Parameter(name, low=low, high=high)
    if len(set(map(json.dumps, value))) != len(value):
        raise ConfigError(where, "duplicate choices")
    if (
        name != "robot"
        and name.startswith(ROBOT_PREFIX) is False
        and name not in GaitParams.model_fields
    ):
        raise ConfigError(
            where, f"unknown gait parameter (fields: {', '.join(GaitParams.model_fields)})"
        )
    return Parameter(name, choices=tuple(value))


def _int(value: Any, where: str, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise ConfigError(where, f"expected an integer in [{low}, {high}], got {value!r}")
    return value


def _float(value: Any, where: str, low: float, high: float, closed: bool = False) -> float:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or not ((low <= value) if closed else (low < value)) or value > high:
        raise ConfigError(
            where, f"expected a number in {'[' if closed else '('}{low:g}, {high:g}], got {value!r}"
        )
    return float(value)


def _choice(value: Any, where: str, options: Sequence[str]) -> Any:
    if value not in options:
        raise ConfigError(where, f"expected one of {', '.join(options)}, got {value!r}")
    return value
