"""Robustness curves: success rate and failure reasons against disturbance level.

A robustness study is an ordinary study (ledger, executors, report) whose conditions
share one gait and differ in the size of one disturbance kind
(:func:`robustness_study`): level 0 is the condition itself, undisturbed (so its trials
are the plain study's, by key), level L is ``<condition>-<kind>-<L>`` with the level's
disturbance. The level is the kind's principal size:

====================  ===========================================================
kind                  level
====================  ===========================================================
``impulse``           ``magnitude_n`` [N] (the template's rate, duration, directions)
``constant``          ``|force_n|`` [N] along the template's force (default +y)
``payload``           ``mass_kg`` [kg]
``noise``             ``position_std_m`` in mm, and ``rotation_std_rad`` in mrad
====================  ===========================================================

:func:`curves` finds such groups in any study's rows (conditions of equal gait
parameters whose disturbance is one of a kind, plus an undisturbed one of the same gait
as level 0), so the report draws the curves of every condition side by side.

The levels are read and made in :mod:`microgait.study.disturbance_levels`, the curves
found in :mod:`microgait.study.robustness_curves` and written in
:mod:`microgait.study.robustness_report` (their names are re-exported here).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from microgait.planning.gait import GaitParams
from microgait.study.config import DISTURBANCE_KEY, Condition, StudyDefinition, study_from_dict
from microgait.study.disturbance_levels import (
    DEFAULT_TEMPLATES,
    LEVEL_FIELDS,
    LEVEL_UNITS,
    MAX_LEVELS,
    condition_level,
    level_disturbance,
    level_label,
    parse_levels,
)
from microgait.study.robustness_curves import Curve, CurvePoint, Row, condition_disturbances, curves
from microgait.study.robustness_report import (
    CSV_COLUMNS,
    curves_markdown,
    write_curves_csv,
    write_curves_plot,
)

__all__ = [  # the robustness study and what its callers import from here (re-exported)
    "CSV_COLUMNS",
    "DEFAULT_TEMPLATES",
    "LEVEL_FIELDS",
    "LEVEL_UNITS",
    "MAX_LEVELS",
    "Curve",
    "CurvePoint",
    "Row",
    "condition_disturbances",
    "condition_level",
    "curves",
    "curves_markdown",
    "level_disturbance",
    "level_label",
    "parse_levels",
    "robustness_study",
    "write_curves_csv",
    "write_curves_plot",
]


def robustness_study(
    robot: str,
    condition: Condition,
    courses: Sequence[int],
    kind: str,
    levels: Sequence[float],
    template: Mapping[str, Any] | None = None,
    seed: int = 0,
    traversal_m: float | None = None,
    **study: Any,
) -> StudyDefinition:
    """A study of one robot and gait at every level of one disturbance kind.

    Args:
        robot: built-in name or robot TOML path.
        condition: the gait condition (its own disturbance is replaced).
        courses: course seeds.
        kind: the disturbance kind the level sizes.
        levels: the levels (0: the undisturbed condition, named as the condition).
        template: the disturbance table the level scales (default per kind).
        seed: the study seed (the impacts' and the noise's streams).
        traversal_m: the traversal distance [m] (None: the study default, 10 m).
        **study: other ``[study]`` keys (``wall_time_budget_s``, ``workers``, ...).
    """
    gait = {k: v for k, v in condition.params.to_dict().items() if v != _defaults()[k]}
    tables: dict[str, dict[str, Any]] = {}
    for level in levels:
        if level == 0.0:
            tables[condition.name] = {**gait, DISTURBANCE_KEY: []}
        else:
            name = f"{condition.name}-{kind}-{level_label(level)}"
            dist = level_disturbance(kind, level, template)
            tables[name] = {**gait, DISTURBANCE_KEY: dist.to_list()}
    section: dict[str, Any] = {
        "name": f"robustness {condition.name} {kind}",
        "seed": seed,
        "courses": list(courses),
        "robots": [robot],
        **study,
    }
    if traversal_m is not None:
        section["traversal_m"] = traversal_m
    return study_from_dict({"study": section, "conditions": tables})


def _defaults() -> dict[str, Any]:
    return GaitParams().to_dict()
