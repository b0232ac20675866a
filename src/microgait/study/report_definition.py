"""The report's study-definition section: budgets, robots, courses and the gait settings.

The gait settings are shown twice over: per condition, every ``GaitParams`` field that
differs from the defaults, then the full default set once. Together they give every value
every trial ran with (a reader sees which threshold or repair radius a condition used).
The settings come from ``manifest.json`` (the full parameters of each condition); without
it, from the ``params`` the trials' results recorded.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from microgait.planning.gait import GaitParams
from microgait.study.runner import STUDY_FILE

Row = Mapping[str, Any]


def definition_markdown(
    manifest: Mapping[str, Any] | None,
    rows: Sequence[Row],
    results: Sequence[Mapping[str, Any]],
    robots: Sequence[str],
    conditions: Sequence[str],
) -> list[str]:
    """Markdown lines of the ``## Study definition`` section."""
    study = (manifest or {}).get("study", {}).get("study", {})
    courses = sorted({int(row["course_seed"]) for row in rows})
    lines = ["## Study definition", ""]
    if study:
        lines += [
            f"- study seed: {study.get('seed')}",
            (
                f"- per-trial budgets: {study.get('wall_time_budget_s')} s wall clock, "
                f"{study.get('sim_time_budget_s')} s simulated"
            ),
        ]
    lines += [
        f"- robots: {', '.join(robots)}",
        f"- courses: {len(courses)} (seeds {seed_summary(courses)})",
        f"- definition file: `{STUDY_FILE}`" if manifest else "- definition file: none",
        "",
        "| condition | changes from the baseline |",
        "|---|---|",
    ]
    changes = (manifest or {}).get("study", {}).get("conditions", {})
    for c in conditions:
        text = ", ".join(f"`{k} = {v}`" for k, v in changes.get(c, {}).items())
        lines.append(f"| {c} | {text or '—'} |")
    return lines + ["", *gait_settings_markdown(condition_params(manifest, results, conditions))]


def condition_params(
    manifest: Mapping[str, Any] | None,
    results: Sequence[Mapping[str, Any]],
    conditions: Sequence[str],
) -> dict[str, list[dict[str, Any]]]:
    """Per condition, the distinct gait parameter sets its trials ran with (the manifest's
    one set, else those the results recorded, in order of appearance)."""
    from_manifest = (manifest or {}).get("conditions") or {}
    out: dict[str, list[dict[str, Any]]] = {}
    for c in conditions:
        if isinstance(from_manifest.get(c), Mapping):
            out[c] = [dict(from_manifest[c])]
            continue
        sets: list[dict[str, Any]] = []
        for result in results:
            params = result.get("params")
            if result.get("condition") == c and isinstance(params, Mapping) and params not in sets:
                sets.append(dict(params))
        out[c] = sets
    return out


def gait_settings_markdown(params: Mapping[str, Sequence[Mapping[str, Any]]]) -> list[str]:
    """The gait settings per condition (fields that differ from the defaults), then the
    defaults (``GaitParams()`` of this microgait)."""
    defaults = GaitParams().to_dict()
    lines = [
        "### Gait settings",
        "",
        (
            "Every `GaitParams` field that differs from the defaults below; all other fields "
            "have their default value."
        ),
        "",
        "| condition | settings that differ from the defaults |",
        "|---|---|",
    ]
    for condition, sets in params.items():
        if not sets:
            lines.append(f"| {condition} | unknown (no manifest, no recorded parameters) |")
        for i, values in enumerate(sets):
            label = condition if len(sets) == 1 else f"{condition} (set {i + 1} of {len(sets)})"
            lines.append(f"| {label} | {_differences(values, defaults) or '— (the defaults)'} |")
    lines += ["", "Defaults (`GaitParams()`):", "", "| parameter | default |", "|---|---|"]
    lines += [f"| `{k}` | `{v}` |" for k, v in defaults.items()]
    return lines + [""]


def _differences(values: Mapping[str, Any], defaults: Mapping[str, Any]) -> str:
    """``key = value`` of every field that differs from (or is missing in) the defaults,
    and ``key absent`` for a default field the trials did not have (another version)."""
    parts = [f"`{k} = {v}`" for k, v in values.items() if k not in defaults or defaults[k] != v]
    parts += [f"`{k}` absent" for k in defaults if k not in values]
    return ", ".join(parts)


def seed_summary(courses: Sequence[int]) -> str:
    """``"0–99"`` for a contiguous range, else the first ten seeds."""
    if not courses:
        return "none"
    if courses == list(range(courses[0], courses[-1] + 1)):
        return f"{courses[0]}–{courses[-1]}"
    return ", ".join(map(str, courses[:10])) + (", …" if len(courses) > 10 else "")
