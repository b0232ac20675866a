"""A validated study as data: :class:`StudyDefinition` (robots x conditions x courses),
its :class:`Condition` entries, their limits, and the study's TOML form.

Validation and the entry points (``load_study``, ``study_from_dict``, ...) live in
:mod:`microgait.study.config`, which re-exports every name here.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from typing import Any

from microgait.constants import TRAVERSAL_M
from microgait.disturbances import Disturbances
from microgait.planning.gait import GaitParams

#: Name of the reference condition of the paired statistics.
BASELINE = "baseline"
#: The paper's study: 100 randomized courses.
PAPER_COURSES = range(100)
#: The ``--quick`` preset's courses (both robots, all conditions).
QUICK_COURSES = range(2)
#: Traversal distance of the --quick study [m] (the paper's task is 10 m).
QUICK_TRAVERSAL_M = 2.0
#: Traversal distance of a trial [m] (methods.tex: a 10 m forward traversal).
DEFAULT_TRAVERSAL_M = TRAVERSAL_M
#: Default per-trial budgets: wall-clock [s] and simulated time [s].
DEFAULT_WALL_TIME_BUDGET_S = 600.0
DEFAULT_SIM_TIME_BUDGET_S = 400.0
#: Longest per-trial budgets: a week of wall-clock time [s] and a simulated day [s] (86.4
#: million 1 kHz steps). Larger values are typos, and beyond ~9e9 s the executor's
#: deadlines overflow the platform's timestamps.
MAX_WALL_TIME_BUDGET_S = 7 * 24 * 3600.0
MAX_SIM_TIME_BUDGET_S = 24 * 3600.0
#: Most worker processes of one study (each holds a MuJoCo model and ~250 MB).
MAX_WORKERS = 256

#: Most course seeds a study may hold (a larger study is a typo, e.g. "0:1000000000").
MAX_COURSES = 100_000

#: Longest condition name [characters] (it labels results and report rows).
MAX_CONDITION_NAME_CHARS = 64
#: Longest study name [characters] (the report's title).
MAX_STUDY_NAME_CHARS = 200

CONDITION_NAME_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]*")  # fullmatch: no trailing newline
COURSE_RANGE_RE = re.compile(r"\s*([0-9]+)\s*:\s*([0-9]+)\s*")  # fullmatch, ASCII digits
SECTIONS = ("study", "conditions", "disturbance")
#: The key of a condition's disturbance table (not a gait parameter).
DISTURBANCE_KEY = "disturbance"


@dataclass(frozen=True)
class Condition:
    """A named gait condition, its full parameters and its disturbances (None: none)."""

    name: str
    params: GaitParams
    disturbance: Disturbances | None = None

    def disturbance_list(self) -> list[dict[str, Any]]:
        """The disturbances in plain form ([] for none)."""
        return self.disturbance.to_list() if self.disturbance else []


@dataclass(frozen=True)
class StudyDefinition:
    """A validated study: every robot × condition × course is one trial.

    Build it with :func:`~microgait.study.config.default_study`, ``quick_study``,
    ``load_study`` or ``study_from_dict`` (they validate); change it with
    ``apply_overrides``.
    """

    name: str
    seed: int
    """Study seed: with the course seed, the root of every random stream of a trial."""
    courses: tuple[int, ...]
    """Course seeds, in run order."""
    robots: tuple[str, ...]
    """Built-in robot names or absolute paths of robot TOML files."""
    conditions: tuple[Condition, ...]
    workers: int | None = None
    """Worker processes (None: os.cpu_count())."""
    wall_time_budget_s: float = DEFAULT_WALL_TIME_BUDGET_S
    """Wall-clock budget of one trial [s]."""
    sim_time_budget_s: float = DEFAULT_SIM_TIME_BUDGET_S
    """Simulated-time budget of one trial [s]."""
    traversal_m: float = DEFAULT_TRAVERSAL_M
    """Distance the base must advance for a successful trial [m] (the paper: 10 m)."""
    default_conditions: bool = field(default=False, compare=False)
    """Whether the conditions are the defaults for the robots (no ``[conditions]`` and no
    ``--conditions``): a new robot list (``--robots``) then gets its own defaults."""
    _names: tuple[str, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_names", tuple(c.name for c in self.conditions))

    @property
    def condition_names(self) -> tuple[str, ...]:
        return self._names

    def condition(self, name: str) -> Condition:
        return self.conditions[self._names.index(name)]

    @property
    def n_trials(self) -> int:
        return len(self.robots) * len(self.conditions) * len(self.courses)

    def condition_changes(self) -> dict[str, dict[str, Any]]:
        """Each condition's parameters as changes from the baseline (the file's form).

        The baseline is written as changes from the GaitParams defaults; without a baseline
        condition every condition is written that way. Reloading gives the same study. A
        disturbance is written (a list, ``[]`` for none) where it differs from the
        baseline's (the baseline's where it has one).
        """
        defaults = GaitParams().to_dict()
        base = self.condition(BASELINE) if BASELINE in self._names else None
        reference = base.params.to_dict() if base is not None else defaults
        ref_disturbance = base.disturbance_list() if base is not None else []
        out: dict[str, dict[str, Any]] = {}
        for c in self.conditions:
            ref = defaults if c.name == BASELINE else reference
            params = c.params.to_dict()
            out[c.name] = {k: v for k, v in params.items() if v != ref[k]}
            mine = c.disturbance_list()
            if mine != ([] if c.name == BASELINE else ref_disturbance):
                out[c.name][DISTURBANCE_KEY] = mine
        return out

    def to_dict(self) -> dict[str, Any]:
        """Plain form: ``{"study": {...}, "conditions": {name: changes}}`` (the TOML layout)."""
        study: dict[str, Any] = {
            "name": self.name,
            "seed": self.seed,
            "courses": _courses_value(self.courses),
            "robots": list(self.robots),
        }
        if self.workers is not None:
            study["workers"] = self.workers
        study["wall_time_budget_s"] = self.wall_time_budget_s
        study["sim_time_budget_s"] = self.sim_time_budget_s
        study["traversal_m"] = self.traversal_m
        return {"study": study, "conditions": self.condition_changes()}

    def to_toml(self) -> str:
        """The study as a TOML file that ``load_study`` reads back to an equal study."""
        data = self.to_dict()
        lines = [
            "# microgait study definition (load it with `microgait study --config`)",
            "[study]",
        ]
        lines += [f"{key} = {_toml_value(value)}" for key, value in data["study"].items()]
        for name, changes in data["conditions"].items():
            lines += ["", f"[conditions.{name}]"]
            tables = changes.get(DISTURBANCE_KEY)
            lines += [
                f"{key} = {_toml_value(value)}"
                for key, value in changes.items()
                if key != DISTURBANCE_KEY or not tables
            ]
            for table in tables or []:
                lines += ["", f"[[conditions.{name}.{DISTURBANCE_KEY}]]"]
                lines += [f"{k} = {_toml_value(v)}" for k, v in table.items() if v is not None]
        return "\n".join(lines) + "\n"


def _courses_value(courses: tuple[int, ...]) -> str | list[int]:
    start = courses[0]
    if courses == tuple(range(start, start + len(courses))):
        return f"{start}:{start + len(courses)}"
    return list(courses)


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"non-finite value {value!r} in a study definition")
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)  # a JSON string is a valid TOML basic string
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {type(value).__name__} to a study file")
