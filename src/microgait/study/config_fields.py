"""Validation of a study's ``[study]`` fields: course seeds, robots (resolved to a
built-in name or an absolute TOML path, and able to reach the rails at every condition's
base height), comma-separated CLI lists, and the section model's errors.

Every refusal is a :class:`~microgait.errors.ConfigError` naming the field (``study.courses``,
``study.robots.1``, ``--robots``, ...).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from microgait.courses.handrails import MAX_SEED
from microgait.errors import ConfigError
from microgait.robots.builtin import ALL_BUILTIN_ROBOTS, load_robot
from microgait.study.definition import BASELINE, COURSE_RANGE_RE, MAX_COURSES, Condition


def parse_course_range(text: str, field_name: str = "--courses") -> tuple[int, ...]:
    """Course seeds of a half-open range ``"A:B"`` (non-negative integers, A < B)."""
    return parse_courses(text, field_name)


def parse_courses(value: Any, field_name: str) -> tuple[int, ...]:
    if isinstance(value, str):
        match = COURSE_RANGE_RE.fullmatch(value)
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


def resolve_robots(
    entries: Sequence[str], field_name: str, base_dir: Path | None, indexed: bool = True
) -> tuple[str, ...]:
    resolved: list[str] = []
    labels: dict[str, int] = {}
    for i, entry in enumerate(entries):
        where = f"{field_name}.{i}" if indexed else field_name
        ref = entry
        if entry not in ALL_BUILTIN_ROBOTS and entry.endswith(".toml"):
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


def check_reach(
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


def section_error(error: ValidationError) -> ConfigError:
    first = error.errors()[0]
    loc = ".".join(str(p) for p in first["loc"][:1])
    if first["type"] == "extra_forbidden":
        return ConfigError(f"study.{loc}", "unknown key")
    if loc == "courses":
        return ConfigError(
            "study.courses", "expected a range 'A:B' or a list of non-negative integers"
        )
    return ConfigError(f"study.{loc}", first["msg"].removeprefix("Value error, "))


def split_list(value: str | Sequence[str], flag: str) -> list[str]:
    items = value.split(",") if isinstance(value, str) else list(value)
    names = [item.strip() for item in items if item.strip()]
    if not names:
        raise ConfigError(flag, "expected a comma-separated list of names")
    return names
