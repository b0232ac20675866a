"""A study's gait conditions: the ``[conditions]`` tables parsed into
:class:`~microgait.study.definition.Condition` entries, the default conditions of a set
of robots, and the check that every condition applies to every robot.

A condition's swing order may be defined for some limb counts only (``amble`` and
``trot`` for quadrupeds, ``tripod``, ``ripple`` and ``wave`` for hexapods:
:data:`~microgait.planning.gait.CONDITION_LIMB_COUNTS`). Without conditions of its own a
study runs the named conditions that apply to every one of its robots
(:func:`default_condition_tables`): the paper's eight for ypp and rpp. A condition the
user wrote that does not apply to one of the robots is refused before any trial runs
(:func:`check_conditions_apply`), naming the field.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from microgait.disturbances import Disturbances, parse_disturbances
from microgait.errors import ConfigError
from microgait.planning.coordination import canonical_order
from microgait.planning.gait import (
    ALL_CONDITIONS,
    CONDITIONS,
    check_condition,
    conditions_for,
    gait_from_dict,
)
from microgait.robots.spec import RobotSpec
from microgait.study.definition import (
    BASELINE,
    CONDITION_NAME_RE,
    DISTURBANCE_KEY,
    MAX_CONDITION_NAME_CHARS,
    Condition,
)

#: The gait parameter that makes a condition apply to some robots only.
SWING_ORDER_KEY = "swing_order"


def default_condition_tables(robots: Sequence[RobotSpec]) -> dict[str, dict[str, Any]]:
    """The named conditions that apply to every robot of ``robots``, in the order of
    :data:`~microgait.planning.gait.ALL_CONDITIONS` (the paper's eight first): each
    robot's :func:`~microgait.planning.gait.conditions_for` its limb count, and a
    canonical order only where the robot's sides have its limbs."""
    tables = dict(ALL_CONDITIONS)
    for spec in robots:
        own = conditions_for(len(spec.limbs))
        tables = {
            name: changes
            for name, changes in tables.items()
            if name in own and _not_applicable(spec, changes.get(SWING_ORDER_KEY, "opt")) is None
        }
    return {name: dict(changes) for name, changes in tables.items()}


def named_condition_tables(
    names: Sequence[str], robots: Sequence[RobotSpec], field_name: str
) -> dict[str, dict[str, Any]]:
    """The tables of named conditions (``--conditions`` of a study without its own),
    each checked against every robot (:func:`~microgait.planning.gait.check_condition`).

    Raises:
        ConfigError: naming ``field_name``: an unknown name, or one that does not apply
            to a robot of the study.
    """
    for name in names:
        for spec in robots:
            try:
                check_condition(name, len(spec.limbs), repr(spec.name))
            except ConfigError as error:
                raise ConfigError(field_name, error.message) from None
            why = _not_applicable(spec, ALL_CONDITIONS[name].get(SWING_ORDER_KEY, "opt"))
            if why is not None:  # the limb count fits, the sides do not
                raise ConfigError(
                    field_name, f"{name} does not apply to robot {spec.name!r}: {why}"
                )
    return {name: dict(ALL_CONDITIONS[name]) for name in ALL_CONDITIONS if name in names}


def _not_applicable(spec: RobotSpec, swing_order: str) -> str | None:
    """Why ``swing_order`` has no order for ``spec`` (None: it has one)."""
    if swing_order == "opt":
        return None
    try:
        canonical_order(spec, swing_order)
    except ConfigError as error:
        return error.message
    return None


def check_conditions_apply(
    robots: Sequence[RobotSpec],
    conditions: Sequence[Condition],
    where: Callable[[Condition], str],
) -> None:
    """Every condition's swing order is defined for every robot (else each of its trials
    would end as an ``error`` when its first stride is planned).

    Args:
        where: the field to name for a condition that does not apply.

    Raises:
        ConfigError: the first condition that does not apply, naming the robot and the
            orders it has.
    """
    for spec in robots:
        for condition in conditions:
            why = _not_applicable(spec, condition.params.swing_order)
            if why is not None:
                raise ConfigError(
                    where(condition),
                    f"condition {condition.name!r} does not apply to robot {spec.name!r}: {why}",
                )


def swing_order_field(
    tables: Mapping[str, Any], robots_field: str | None = None
) -> Callable[[Condition], str]:
    """The field that set a condition's swing order: its own table's, else the
    baseline's; ``robots_field`` (``--robots``) where the robots were the change."""

    def where(condition: Condition) -> str:
        if robots_field is not None:
            return robots_field
        if SWING_ORDER_KEY in (tables.get(condition.name) or {}):
            return f"conditions.{condition.name}.{SWING_ORDER_KEY}"
        return f"conditions.{BASELINE}.{SWING_ORDER_KEY}"

    return where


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


def parse_conditions(
    raw: Any, default_disturbance: Disturbances | None = None
) -> tuple[Condition, ...]:
    """``[conditions]`` tables as conditions (None: the paper's eight), each a change
    from the baseline's table, which is a change from the GaitParams defaults.

    Raises:
        ConfigError: naming the first offending ``conditions.<name>`` field.
    """
    if raw is None:
        tables: Mapping[str, Any] = CONDITIONS
    elif not isinstance(raw, Mapping):
        raise ConfigError("conditions", "must be a table of [conditions.<name>] tables")
    else:
        tables = raw
    if not tables:
        raise ConfigError("conditions", "at least one condition is needed")
    for name, changes in tables.items():
        if not isinstance(name, str) or not CONDITION_NAME_RE.fullmatch(name):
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
