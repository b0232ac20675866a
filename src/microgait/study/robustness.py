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
"""

from __future__ import annotations

import csv
import json
import math
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from microgait.disturbances import KINDS, Disturbances, parse_disturbances
from microgait.errors import ConfigError
from microgait.planning.gait import GaitParams
from microgait.study.config import (
    BASELINE,
    DISTURBANCE_KEY,
    Condition,
    StudyDefinition,
    study_from_dict,
)

Row = Mapping[str, Any]

#: The principal field of each kind and the factor from a level to its value.
LEVEL_FIELDS: dict[str, tuple[str, float]] = {
    "impulse": ("magnitude_n", 1.0),
    "constant": ("force_n", 1.0),
    "payload": ("mass_kg", 1.0),
    "noise": ("position_std_m", 1.0e-3),
}
#: Unit of a level, per kind.
LEVEL_UNITS: dict[str, str] = {"impulse": "N", "constant": "N", "payload": "kg", "noise": "mm"}
#: A kind's template when none is given: what the level scales.
DEFAULT_TEMPLATES: dict[str, dict[str, Any]] = {
    "impulse": {"kind": "impulse", "rate_hz": 0.5, "magnitude_n": 1.0, "duration_s": 0.05},
    "constant": {"kind": "constant", "force_n": [0.0, 1.0, 0.0]},
    "payload": {"kind": "payload", "mass_kg": 1.0},
    "noise": {"kind": "noise", "position_std_m": 0.001, "rotation_std_rad": 0.001},
}
#: Most levels of one curve.
MAX_LEVELS = 50
#: CSV columns before the failure reasons.
CSV_COLUMNS = ("robot", "condition", "kind", "level", "unit", "trials", "successes", "rate")


def parse_levels(text: str, field_name: str = "--levels") -> tuple[float, ...]:
    """``"0,50,100,200"`` -> (0.0, 50.0, 100.0, 200.0): distinct, finite, >= 0.

    Raises:
        ConfigError: naming ``field_name``.
    """
    parts = [p.strip() for p in str(text).split(",") if p.strip()]
    if not parts:
        raise ConfigError(field_name, "expected comma-separated levels, e.g. 0,50,100,200")
    if len(parts) > MAX_LEVELS:
        raise ConfigError(field_name, f"{len(parts)} levels (at most {MAX_LEVELS})")
    levels = []
    for part in parts:
        try:
            value = float(part)
        except ValueError:
            raise ConfigError(field_name, f"not a number: {part!r}") from None
        if not math.isfinite(value) or value < 0.0:
            raise ConfigError(field_name, f"levels are finite and >= 0, got {part!r}")
        levels.append(value)
    if len(set(levels)) != len(levels):
        raise ConfigError(field_name, f"duplicate levels in {text!r}")
    return tuple(sorted(levels))


def level_label(level: float) -> str:
    """A level in a condition name: ``50``, ``2p5`` (names allow no dots)."""
    return f"{level:g}".replace(".", "p").replace("+", "")


def level_disturbance(
    kind: str, level: float, template: Mapping[str, Any] | None = None
) -> Disturbances:
    """The disturbance of one level: ``template`` (default :data:`DEFAULT_TEMPLATES`) with
    its principal field set to the level (see the module docstring).

    Raises:
        ConfigError: an unknown kind, a template of another kind, or a level the kind's
            limits refuse.
    """
    if kind not in LEVEL_FIELDS:
        raise ConfigError("--kind", f"expected one of {', '.join(KINDS)}, got {kind!r}")
    table = dict(template if template is not None else DEFAULT_TEMPLATES[kind])
    if table.get("kind") != kind:
        raise ConfigError(
            "--disturbance", f"the template's kind is {table.get('kind')!r}, not {kind!r}"
        )
    name, factor = LEVEL_FIELDS[kind]
    if kind == "constant":
        force = [float(v) for v in table.get("force_n", (0.0, 1.0, 0.0))]
        norm = math.sqrt(sum(v * v for v in force))
        if norm == 0.0:
            raise ConfigError("--disturbance", "the constant template needs a nonzero force_n")
        table["force_n"] = [v / norm * level for v in force]
    elif kind == "noise":
        table["position_std_m"] = level * factor
        table["rotation_std_rad"] = level * factor
    else:
        table[name] = level * factor
    return parse_disturbances(table, "--levels")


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


# -- curves -------------------------------------------------------------------------------
@dataclass
class CurvePoint:
    """One level of a curve."""

    condition: str
    level: float
    trials: int = 0
    successes: int = 0
    reasons: Counter[str] = field(default_factory=Counter)

    @property
    def rate(self) -> float:
        return self.successes / self.trials if self.trials else float("nan")


@dataclass
class Curve:
    """Success against level for one robot, one gait and one disturbance kind."""

    robot: str
    name: str
    """The gait's name: its undisturbed condition, else its first condition."""
    kind: str
    points: list[CurvePoint]

    @property
    def unit(self) -> str:
        return LEVEL_UNITS[self.kind]


def condition_level(disturbances: Sequence[Mapping[str, Any]]) -> tuple[str, float] | None:
    """(kind, level) of a condition's disturbance list, or None unless it holds one
    disturbance of one kind ((``""``, 0) for none)."""
    if not disturbances:
        return ("", 0.0)
    if len(disturbances) != 1:
        return None
    table = disturbances[0]
    kind = str(table.get("kind"))
    if kind not in LEVEL_FIELDS:
        return None
    name, factor = LEVEL_FIELDS[kind]
    value = table.get(name)
    if kind == "constant":
        level = math.sqrt(sum(float(v) ** 2 for v in value or ()))
    else:
        level = float(value or 0.0) / factor
    return (kind, level)


def condition_disturbances(manifest: Mapping[str, Any] | None) -> dict[str, list[Any]]:
    """Each condition's disturbance list, from the manifest's study definition (a
    condition without its own inherits the baseline's)."""
    changes = ((manifest or {}).get("study") or {}).get("conditions") or {}
    base = (changes.get(BASELINE) or {}).get(DISTURBANCE_KEY, [])
    out: dict[str, list[Any]] = {}
    for name, table in changes.items():
        table = table or {}
        own = table.get(DISTURBANCE_KEY, [] if name == BASELINE else base)
        out[name] = list(own) if isinstance(own, list) else [own]
    return out


def curves(rows: Sequence[Row], manifest: Mapping[str, Any] | None) -> list[Curve]:
    """Every robustness curve in a study's rows (see the module docstring); a curve has
    at least two levels."""
    params = (manifest or {}).get("conditions") or {}
    levels = {
        name: found
        for name, dist in condition_disturbances(manifest).items()
        if (found := condition_level(dist)) is not None
    }
    by_gait: dict[str, list[str]] = {}
    for name in levels:
        if name in params:
            by_gait.setdefault(json.dumps(params[name], sort_keys=True), []).append(name)
    robots = list(dict.fromkeys(str(row["robot"]) for row in rows))
    out: list[Curve] = []
    for names in by_gait.values():
        plain = [n for n in names if levels[n][0] == ""]
        kinds = list(dict.fromkeys(levels[n][0] for n in names if levels[n][0]))
        for kind in kinds:
            members = plain[:1] + [n for n in names if levels[n][0] == kind]
            if len(members) < 2:
                continue
            for robot in robots:
                points = {
                    n: CurvePoint(n, levels[n][1])
                    for n in sorted(members, key=lambda n: levels[n][1])
                }
                for row in rows:
                    point = points.get(str(row["condition"]))
                    if point is None or row["robot"] != robot:
                        continue
                    point.trials += 1
                    if row["success"]:
                        point.successes += 1
                    else:
                        point.reasons[str(row.get("failure_reason"))] += 1
                if any(p.trials for p in points.values()):
                    out.append(Curve(robot, (plain or members)[0], kind, list(points.values())))
    return out


def write_curves_csv(path: Path, found: Sequence[Curve]) -> Path:
    """One row per (curve, level): counts, success rate and one column per failure reason."""
    reasons = sorted({r for c in found for p in c.points for r in p.reasons})
    with open(path, "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow([*CSV_COLUMNS, *reasons])
        for curve in found:
            for p in curve.points:
                writer.writerow(
                    [
                        curve.robot,
                        p.condition,
                        curve.kind,
                        f"{p.level:g}",
                        curve.unit,
                        p.trials,
                        p.successes,
                        f"{p.rate:.4f}" if p.trials else "",
                        *(p.reasons.get(r, 0) for r in reasons),
                    ]
                )
    return path


def write_curves_plot(path: Path, found: Sequence[Curve]) -> Path | None:
    """Success rate against level, a panel per (robot, kind) with a line per gait side by
    side, and under it the failures per reason at each level (stacked bars)."""
    if not found:
        return None
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    panels = list(dict.fromkeys((c.robot, c.kind) for c in found))
    fig = Figure(figsize=(4.6 * len(panels), 6.4), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, len(panels), squeeze=False, sharex="col")
    for j, (robot, kind) in enumerate(panels):
        top, bottom = axes[0, j], axes[1, j]
        mine = [c for c in found if (c.robot, c.kind) == (robot, kind)]
        width = 0.8 / max(1, len(mine))
        for i, curve in enumerate(mine):
            xs = [p.level for p in curve.points]
            top.plot(xs, [100.0 * p.rate for p in curve.points], marker="o", label=curve.name)
            spacing = min((b - a for a, b in zip(xs, xs[1:])), default=1.0) or 1.0
            reasons = sorted({r for p in curve.points for r in p.reasons})
            base = [0] * len(xs)
            for reason in reasons:
                counts = [p.reasons.get(reason, 0) for p in curve.points]
                offset = (i - (len(mine) - 1) / 2) * width * spacing
                bottom.bar(
                    [x + offset for x in xs],
                    counts,
                    width * spacing,
                    bottom=base,
                    label=f"{curve.name}: {reason}" if len(mine) > 1 else reason,
                )
                base = [a + b for a, b in zip(base, counts)]
        top.set_ylim(-5, 105)
        top.set_ylabel("success [%]")
        top.set_title(f"{robot}: {kind}")
        top.grid(alpha=0.3)
        top.legend(fontsize=8)
        bottom.set_xlabel(f"{kind} level [{LEVEL_UNITS[kind]}]")
        bottom.set_ylabel("failed trials")
        if bottom.has_data():
            bottom.legend(fontsize=7)
    fig.suptitle("Robustness against disturbance level")
    fig.savefig(path, dpi=150)
    return path


def curves_markdown(found: Sequence[Curve], plot_name: str | None) -> list[str]:
    """The report's section: a table per curve (level, success, failure reasons)."""
    if not found:
        return []
    lines = ["## Robustness curves", ""]
    if plot_name:
        lines += [f"![robustness]({plot_name})", ""]
    for curve in found:
        lines += [
            f"### {curve.robot} / {curve.name}: {curve.kind} [{curve.unit}]",
            "",
            "| level | condition | success | failure reasons |",
            "|---|---|---|---|",
        ]
        for p in curve.points:
            reasons = ", ".join(f"{r} {n}" for r, n in sorted(p.reasons.items())) or "-"
            rate = f"{p.successes}/{p.trials} ({100 * p.rate:.0f} %)" if p.trials else "-"
            lines.append(f"| {p.level:g} | {p.condition} | {rate} | {reasons} |")
        lines.append("")
    return lines
