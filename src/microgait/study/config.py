"""Study definition as data: robots × gait conditions × courses, read from TOML.

A study file has two sections (every other key is rejected)::

    [study]
    name = "paper"
    seed = 0                    # study seed (non-negative integer)
    courses = "0:100"           # half-open range "A:B", or a list [0, 3, 7]
    robots = ["ypp", "rpp"]     # built-in names or robot TOML files
    workers = 8                 # optional; default os.cpu_count()
    wall_time_budget_s = 600.0
    sim_time_budget_s = 400.0

    [conditions.baseline]       # the reference of every paired comparison
    [conditions.speed-slow]     # one change from the baseline
    max_base_speed_m_s = 0.10

Each condition's table lists changes from the ``baseline`` condition (which itself lists
changes from the :class:`~microgait.planning.gait.GaitParams` defaults). Without a
``[conditions]`` section the study runs the paper's eight conditions (``CONDITIONS``).

Disturbances (W_others, docs/disturbances.md): a top-level ``[disturbance]`` table (or
``[[disturbance]]`` array) applies to every condition; a condition's own
``[conditions.<name>.disturbance]`` replaces it (the baseline's is inherited like its
gait changes; ``disturbance = []`` in a condition means none).
"""

from __future__ import annotations

import json
import math
import re
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, Strict, StrictInt, ValidationError

from microgait.constants import TRAVERSAL_M
from microgait.courses.handrails import MAX_SEED
from microgait.disturbances import Disturbances, parse_disturbances
from microgait.errors import ConfigError
from microgait.planning.gait import CONDITIONS, GaitParams, gait_from_dict
from microgait.robots.builtin import BUILTIN_ROBOTS, load_robot
from microgait.robots.spec import parse_toml, read_config_text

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

_CONDITION_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]*")  # fullmatch: no trailing newline
_COURSE_RANGE = re.compile(r"\s*([0-9]+)\s*:\s*([0-9]+)\s*")  # fullmatch, ASCII digits
_SECTIONS = ("study", "conditions", "disturbance")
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

    Build it with :func:`default_study`, :func:`quick_study`, :func:`load_study` or
    :func:`study_from_dict` (they validate); change it with :func:`apply_overrides`.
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
        """The study as a TOML file that :func:`load_study` reads back to an equal study."""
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


class _StudySection(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    name: Annotated[
        str, Field(min_length=1, max_length=MAX_STUDY_NAME_CHARS, pattern=r"^[^\n\r]+$")
    ] = "study"
    seed: Annotated[StrictInt, Field(ge=0, le=MAX_SEED)] = 0
    courses: str | list[StrictInt] = f"{PAPER_COURSES.start}:{PAPER_COURSES.stop}"
    robots: Annotated[list[str], Field(min_length=1)] = list(BUILTIN_ROBOTS)
    workers: Annotated[StrictInt, Field(ge=1, le=MAX_WORKERS)] | None = None
    wall_time_budget_s: Annotated[
        float, Strict(), Field(gt=0.0, le=MAX_WALL_TIME_BUDGET_S, allow_inf_nan=False)
    ] = DEFAULT_WALL_TIME_BUDGET_S
    sim_time_budget_s: Annotated[
        float, Strict(), Field(gt=0.0, le=MAX_SIM_TIME_BUDGET_S, allow_inf_nan=False)
    ] = DEFAULT_SIM_TIME_BUDGET_S
    traversal_m: Annotated[float, Strict(), Field(gt=0.0, le=10.0, allow_inf_nan=False)] = (
        DEFAULT_TRAVERSAL_M
    )


def default_study() -> StudyDefinition:
    """The paper's study: ypp and rpp, the eight conditions of CONDITIONS, courses 0..99."""
    return study_from_dict({"study": {"name": "paper"}})


def quick_study() -> StudyDefinition:
    """The ``--quick`` preset: both robots, all eight conditions, a few courses, and a
    shortened traversal (QUICK_TRAVERSAL_M) so that it finishes in minutes."""
    return study_from_dict(
        {
            "study": {
                "name": "quick",
                "courses": f"{QUICK_COURSES.start}:{QUICK_COURSES.stop}",
                "traversal_m": QUICK_TRAVERSAL_M,
            }
        }
    )


def load_study(path: str | Path) -> StudyDefinition:
    """Load and validate a study TOML file (safe parser: tomllib).

    Relative robot paths are resolved against the file's directory.

    Raises:
        ConfigError: unreadable or malformed file, a file that sets nothing (naming the
            file: the paper's study is ``default_study()``, ``--paper``), or the first
            invalid field (e.g. ``conditions.speed-slow.max_base_speed_m_s: Input should be
            greater than 0``).
    """
    path = Path(path)
    text = read_config_text(path, "study")
    data = parse_toml(text, path, "study")
    if not data or data == {"study": {}}:  # (an empty [conditions] table is an error below)
        raise ConfigError(
            str(path),
            "the study file sets nothing, and an empty study would be the paper's 1600-trial "
            "study: set [study] keys (courses, robots, ...) or [conditions.<name>] tables, or "
            "ask for the paper's study with --paper",
        )
    return study_from_dict(data, base_dir=path.parent)


def study_from_dict(data: Mapping[str, Any], base_dir: Path | None = None) -> StudyDefinition:
    """Validate a study given as ``{"study": {...}, "conditions": {...}}``.

    Raises:
        ConfigError: naming the first offending field.
    """
    if not isinstance(data, Mapping):
        raise ConfigError("study", "must be a table")
    for key in data:
        if key not in _SECTIONS:
            raise ConfigError(str(key), f"unknown section (expected {' or '.join(_SECTIONS)})")
    raw_study = data.get("study", {})
    if not isinstance(raw_study, Mapping):
        raise ConfigError("study", "must be a table")
    try:
        section = _StudySection.model_validate(dict(raw_study))
    except ValidationError as error:
        raise _section_error(error) from None
    courses = _parse_courses(section.courses, "study.courses")
    robots = _resolve_robots(section.robots, "study.robots", base_dir)
    default_disturbance = (
        parse_disturbances(data[DISTURBANCE_KEY], DISTURBANCE_KEY)
        if DISTURBANCE_KEY in data
        else None
    )
    conditions = _parse_conditions(data.get("conditions"), default_disturbance or None)
    raw_conditions = data.get("conditions")
    tables = raw_conditions if isinstance(raw_conditions, Mapping) else CONDITIONS
    _check_reach(robots, conditions, tables, "study.robots")
    return StudyDefinition(
        name=section.name,
        seed=section.seed,
        courses=courses,
        robots=robots,
        conditions=conditions,
        workers=section.workers,
        wall_time_budget_s=section.wall_time_budget_s,
        sim_time_budget_s=section.sim_time_budget_s,
        traversal_m=section.traversal_m,
    )


def apply_overrides(
    study: StudyDefinition,
    *,
    robots: str | Sequence[str] | None = None,
    conditions: str | Sequence[str] | None = None,
    courses: str | None = None,
    workers: int | None = None,
) -> StudyDefinition:
    """Apply the CLI flags ``--robots``, ``--conditions``, ``--courses A:B``, ``--workers N``.

    ``robots`` replaces the robot list (built-in names or robot TOML files, relative to the
    working directory); ``conditions`` restricts the study to some of its conditions (study
    order is kept); ``courses`` is a half-open range ``A:B`` of course seeds, 0 <= A < B.

    Raises:
        ConfigError: naming the flag.
    """
    changes: dict[str, Any] = {}
    if robots is not None:
        names = _split_list(robots, "--robots")
        changes["robots"] = _resolve_robots(names, "--robots", None, indexed=False)
        _check_reach(
            changes["robots"], study.conditions, study.condition_changes(), "--robots", False
        )
    if conditions is not None:
        wanted = _split_list(conditions, "--conditions")
        for name in wanted:
            if name not in study.condition_names:
                raise ConfigError(
                    "--conditions",
                    f"unknown condition {name!r} (this study has: {', '.join(study.condition_names)})",
                )
        changes["conditions"] = tuple(c for c in study.conditions if c.name in wanted)
    if courses is not None:
        if not isinstance(courses, str) or not _COURSE_RANGE.fullmatch(courses):
            raise ConfigError("--courses", f"expected a range A:B of course seeds, got {courses!r}")
        changes["courses"] = _parse_courses(courses, "--courses")
    if workers is not None:
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ConfigError("--workers", f"must be a positive integer, got {workers!r}")
        if workers > MAX_WORKERS:
            raise ConfigError("--workers", f"must be at most {MAX_WORKERS}, got {workers}")
        changes["workers"] = workers
    return replace(study, **changes)


def parse_course_range(text: str, field_name: str = "--courses") -> tuple[int, ...]:
    """Course seeds of a half-open range ``"A:B"`` (non-negative integers, A < B)."""
    return _parse_courses(text, field_name)


def _parse_courses(value: Any, field_name: str) -> tuple[int, ...]:
    if isinstance(value, str):
        match = _COURSE_RANGE.fullmatch(value)
        if not match or any(len(g.lstrip("0")) > len(str(MAX_SEED)) for g in match.groups()):
            raise ConfigError(
                field_name, f"expected a range 'A:B' or a list of seeds, got {value!r}"
            )
        # leading zeros stripped first: int() refuses more than 4300 digits, zeros too
        start, stop = (int(g.lstrip("0") or "0") for g in match.groups())
        if not start < stop:
            raise ConfigError(field_name, f"empty range {value!r} (need A < B)")
        if stop - 1 > MAX_SEED:
            raise ConfigError(field_name, f"course seeds must be at most {MAX_SEED}, got {value!r}")
        if stop - start > MAX_COURSES:
            raise ConfigError(
                field_name, f"{stop - start} courses in {value!r} (at most {MAX_COURSES})"
            )
        return tuple(range(start, stop))
    seeds = list(value)
    if not seeds:
        raise ConfigError(field_name, "at least one course seed is needed")
    if len(seeds) > MAX_COURSES:
        raise ConfigError(field_name, f"{len(seeds)} courses (at most {MAX_COURSES})")
    for i, seed in enumerate(seeds):
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ConfigError(f"{field_name}.{i}", f"must be a non-negative integer, got {seed!r}")
        if seed > MAX_SEED:
            raise ConfigError(f"{field_name}.{i}", f"must be at most {MAX_SEED}, got {seed}")
    duplicates = sorted(s for s, n in Counter(seeds).items() if n > 1)  # O(n): 1e5 seeds
    if duplicates:
        raise ConfigError(field_name, f"duplicate course seeds {duplicates}")
    return tuple(seeds)


def _resolve_robots(
    entries: Sequence[str], field_name: str, base_dir: Path | None, indexed: bool = True
) -> tuple[str, ...]:
    resolved: list[str] = []
    labels: dict[str, int] = {}
    for i, entry in enumerate(entries):
        where = f"{field_name}.{i}" if indexed else field_name
        ref = entry
        if entry not in BUILTIN_ROBOTS and entry.endswith(".toml"):
            path = Path(entry)
            if not path.is_absolute():
                path = (base_dir or Path.cwd()) / path
            try:
                ref = str(path.resolve())
            except (OSError, RuntimeError, ValueError) as error:  # a symlink loop, a NUL byte
                raise ConfigError(where, f"cannot resolve robot file {entry!r}: {error}") from None
        try:
            spec = load_robot(ref)
        except ConfigError as error:
            message = error.message if error.field == "robot" else str(error)
            raise ConfigError(where, message) from None
        if spec.name in labels:
            raise ConfigError(
                where, f"duplicate robot name {spec.name!r} (robot names label results)"
            )
        labels[spec.name] = i
        resolved.append(ref)
    return tuple(resolved)


def _check_reach(
    robots: Sequence[str],
    conditions: Sequence[Condition],
    tables: Mapping[str, Any],
    robots_field: str,
    indexed: bool = True,
) -> None:
    """Every robot can reach the rails at every condition's base height (else every trial
    of the pair would end as an ``error`` when its start stance is built).

    A necessary condition, cheap to check: each hip lies at most its limb's length plus
    the gripper radius above the contact plane.

    Raises:
        ConfigError: naming the ``base_height_m`` the user wrote (the condition's, else the
            baseline's), or the robot when the height is the default.
    """
    for i, ref in enumerate(robots):
        spec = load_robot(ref)
        for condition in conditions:
            height = condition.params.base_height_m
            for limb in spec.limbs:
                reach = sum(limb.link_lengths_m) + spec.gripper.sphere_radius_m
                if height + limb.mount_position_m[2] <= reach:
                    continue
                own = tables.get(condition.name) or {}
                if "base_height_m" in own:
                    where = f"conditions.{condition.name}.base_height_m"
                elif "base_height_m" in (tables.get(BASELINE) or {}):
                    where = f"conditions.{BASELINE}.base_height_m"
                else:
                    where = f"{robots_field}.{i}" if indexed else robots_field
                raise ConfigError(
                    where,
                    f"base height {height:g} m is beyond the reach of robot {spec.name!r} "
                    f"(its limb {limb.name} reaches the rails from at most "
                    f"{reach - limb.mount_position_m[2]:.3f} m)",
                )


def _condition_disturbance(
    name: str, changes: Mapping[str, Any], inherited: Disturbances | None
) -> tuple[dict[str, Any], Disturbances | None]:
    """A condition's gait changes without its disturbance table, and its disturbances
    (its own, else ``inherited``; an empty one is None)."""
    changes = dict(changes)
    if DISTURBANCE_KEY not in changes:
        return changes, inherited
    own = parse_disturbances(changes.pop(DISTURBANCE_KEY), f"conditions.{name}.{DISTURBANCE_KEY}")
    return changes, own if own else None


def _parse_conditions(
    raw: Any, default_disturbance: Disturbances | None = None
) -> tuple[Condition, ...]:
    if raw is None:
        tables: Mapping[str, Any] = CONDITIONS
    elif not isinstance(raw, Mapping):
        raise ConfigError("conditions", "must be a table of [conditions.<name>] tables")
    else:
        tables = raw
    if not tables:
        raise ConfigError("conditions", "at least one condition is needed")
    for name, changes in tables.items():
        if not isinstance(name, str) or not _CONDITION_NAME.fullmatch(name):
            raise ConfigError(
                f"conditions.{name}", "names use letters, digits, '-' and '_' (no spaces or dots)"
            )
        if len(name) > MAX_CONDITION_NAME_CHARS:
            raise ConfigError(
                f"conditions.{name}", f"names are at most {MAX_CONDITION_NAME_CHARS} characters"
            )
        if not isinstance(changes, Mapping):
            raise ConfigError(f"conditions.{name}", "must be a table of gait parameter changes")
    base_changes, base_disturbance = _condition_disturbance(
        BASELINE, tables.get(BASELINE, {}), default_disturbance
    )
    baseline = gait_from_dict(base_changes, f"conditions.{BASELINE}")
    out: list[Condition] = []
    seen: dict[str, str] = {}
    for name, raw_changes in tables.items():
        if name == BASELINE:
            params, disturbance = baseline, base_disturbance
        else:
            changes, disturbance = _condition_disturbance(name, raw_changes, base_disturbance)
            params = gait_from_dict({**base_changes, **changes}, f"conditions.{name}")
        disturbances = disturbance.to_list() if disturbance else []
        fingerprint = json.dumps([params.to_dict(), disturbances], sort_keys=True)
        if fingerprint in seen:
            also = " and disturbances" if disturbances else ""
            raise ConfigError(
                f"conditions.{name}",
                f"same gait parameters{also} as conditions.{seen[fingerprint]} "
                "(conditions must differ)",
            )
        seen[fingerprint] = name
        out.append(Condition(name=name, params=params, disturbance=disturbance))
    return tuple(out)


def _section_error(error: ValidationError) -> ConfigError:
    first = error.errors()[0]
    loc = ".".join(str(p) for p in first["loc"][:1])
    if first["type"] == "extra_forbidden":
        return ConfigError(f"study.{loc}", "unknown key")
    if loc == "courses":
        return ConfigError(
            "study.courses", "expected a range 'A:B' or a list of non-negative integers"
        )
    return ConfigError(f"study.{loc}", first["msg"].removeprefix("Value error, "))


def _split_list(value: str | Sequence[str], flag: str) -> list[str]:
    items = value.split(",") if isinstance(value, str) else list(value)
    names = [item.strip() for item in items if item.strip()]
    if not names:
        raise ConfigError(flag, "expected a comma-separated list of names")
    return names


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
