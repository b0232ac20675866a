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
``[conditions]`` section the study runs the named conditions that apply to every one of
its robots: the paper's eight (``CONDITIONS``) for ypp and rpp, without amble and trot
once a robot is not a quadruped (:mod:`microgait.study.conditions`); a condition written
in the file that does not apply to one of the robots is refused, naming its field.

Disturbances (W_others, docs/disturbances.md): a top-level ``[disturbance]`` table (or
``[[disturbance]]`` array) applies to every condition; a condition's own
``[conditions.<name>.disturbance]`` replaces it (the baseline's is inherited like its
gait changes; ``disturbance = []`` in a condition means none).

This module reads and changes studies; the definition itself is in
:mod:`microgait.study.definition`, the field checks in :mod:`microgait.study.config_fields`
and the conditions in :mod:`microgait.study.conditions` (their public names are
re-exported here).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, Strict, StrictInt, ValidationError

from microgait.courses.handrails import MAX_SEED
from microgait.disturbances import Disturbances, parse_disturbances
from microgait.errors import ConfigError
from microgait.robots.builtin import BUILTIN_ROBOTS, load_robot
from microgait.robots.spec import RobotSpec, parse_toml, read_config_text
from microgait.study.conditions import (
    check_conditions_apply,
    default_condition_tables,
    named_condition_tables,
    parse_conditions,
    swing_order_field,
)
from microgait.study.config_fields import (
    check_reach,
    parse_courses,
    resolve_robots,
    section_error,
    split_list,
)
from microgait.study.definition import (
    BASELINE,
    COURSE_RANGE_RE,
    DEFAULT_SIM_TIME_BUDGET_S,
    DEFAULT_TRAVERSAL_M,
    DEFAULT_WALL_TIME_BUDGET_S,
    DISTURBANCE_KEY,
    MAX_CONDITION_NAME_CHARS,
    MAX_COURSES,
    MAX_SIM_TIME_BUDGET_S,
    MAX_STUDY_NAME_CHARS,
    MAX_WALL_TIME_BUDGET_S,
    MAX_WORKERS,
    PAPER_COURSES,
    QUICK_COURSES,
    QUICK_TRAVERSAL_M,
    SECTIONS,
    Condition,
    StudyDefinition,
)

__all__ = [
    "BASELINE",
    "DEFAULT_SIM_TIME_BUDGET_S",
    "DEFAULT_TRAVERSAL_M",
    "DEFAULT_WALL_TIME_BUDGET_S",
    "DISTURBANCE_KEY",
    "MAX_CONDITION_NAME_CHARS",
    "MAX_COURSES",
    "MAX_SIM_TIME_BUDGET_S",
    "MAX_STUDY_NAME_CHARS",
    "MAX_WALL_TIME_BUDGET_S",
    "MAX_WORKERS",
    "PAPER_COURSES",
    "QUICK_COURSES",
    "QUICK_TRAVERSAL_M",
    "Condition",
    "StudyDefinition",
    "apply_overrides",
    "default_study",
    "load_study",
    "parse_course_range",
    "quick_study",
    "study_from_dict",
]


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

    Without ``conditions`` the study runs the named conditions that apply to every robot
    (:func:`~microgait.study.conditions.default_condition_tables`).

    Raises:
        ConfigError: naming the first offending field (a condition that does not apply to
            a robot: ``conditions.<name>.swing_order``).
    """
    if not isinstance(data, Mapping):
        raise ConfigError("study", "must be a table")
    for key in data:
        if key not in SECTIONS:
            raise ConfigError(str(key), f"unknown section (expected {' or '.join(SECTIONS)})")
    raw_study = data.get("study", {})
    if not isinstance(raw_study, Mapping):
        raise ConfigError("study", "must be a table")
    try:
        section = _StudySection.model_validate(dict(raw_study))
    except ValidationError as error:
        raise section_error(error) from None
    courses = parse_courses(section.courses, "study.courses")
    robots = resolve_robots(section.robots, "study.robots", base_dir)
    specs = _specs(robots)
    default_disturbance = (
        parse_disturbances(data[DISTURBANCE_KEY], DISTURBANCE_KEY)
        if DISTURBANCE_KEY in data
        else None
    )
    raw_conditions = data.get("conditions")
    defaults = raw_conditions is None
    tables = default_condition_tables(specs) if defaults else raw_conditions
    conditions = parse_conditions(tables, default_disturbance or None)
    assert isinstance(tables, Mapping)  # parse_conditions refuses anything else
    if not defaults:
        check_conditions_apply(specs, conditions, swing_order_field(tables))
    check_reach(robots, conditions, tables, "study.robots")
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
        default_conditions=defaults,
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
    working directory); a study whose conditions are the defaults gets the defaults of the
    new robots, one with conditions of its own keeps them (each must apply to every new
    robot). ``conditions`` restricts a study with conditions of its own to some of them
    (study order is kept); in a study of default conditions it picks any named condition
    that applies to every robot (``tripod`` for hexapods, ...). ``courses`` is a half-open
    range ``A:B`` of course seeds, 0 <= A < B.

    Raises:
        ConfigError: naming the flag.
    """
    if robots is not None:
        refs = resolve_robots(split_list(robots, "--robots"), "--robots", None, indexed=False)
        if study.default_conditions:
            new = parse_conditions(default_condition_tables(_specs(refs)), _inherited(study))
        else:
            check_conditions_apply(
                _specs(refs), study.conditions, swing_order_field({}, "--robots")
            )
            new = study.conditions
        study = replace(study, robots=refs, conditions=new)
        check_reach(study.robots, study.conditions, study.condition_changes(), "--robots", False)
    changes: dict[str, Any] = {}
    if conditions is not None:
        wanted = split_list(conditions, "--conditions")
        if study.default_conditions:
            tables = named_condition_tables(wanted, _specs(study.robots), "--conditions")
            changes["conditions"] = parse_conditions(tables, _inherited(study))
            changes["default_conditions"] = False
        else:
            for name in wanted:
                if name not in study.condition_names:
                    raise ConfigError(
                        "--conditions",
                        f"unknown condition {name!r} (this study has: "
                        f"{', '.join(study.condition_names)})",
                    )
            changes["conditions"] = tuple(c for c in study.conditions if c.name in wanted)
    if courses is not None:
        if not isinstance(courses, str) or not COURSE_RANGE_RE.fullmatch(courses):
            raise ConfigError("--courses", f"expected a range A:B of course seeds, got {courses!r}")
        changes["courses"] = parse_courses(courses, "--courses")
    if workers is not None:
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ConfigError("--workers", f"must be a positive integer, got {workers!r}")
        if workers > MAX_WORKERS:
            raise ConfigError("--workers", f"must be at most {MAX_WORKERS}, got {workers}")
        changes["workers"] = workers
    return replace(study, **changes)


def _specs(robots: Sequence[str]) -> list[RobotSpec]:
    """The specs of resolved robot references (built-in names, absolute TOML paths)."""
    return [load_robot(ref) for ref in robots]


def _inherited(study: StudyDefinition) -> Disturbances | None:
    """The study-level disturbance default conditions carry (they share one)."""
    return study.conditions[0].disturbance if study.conditions else None


def parse_course_range(text: str, field_name: str = "--courses") -> tuple[int, ...]:
    """Course seeds of a half-open range ``"A:B"`` (non-negative integers, A < B)."""
    return parse_courses(text, field_name)
