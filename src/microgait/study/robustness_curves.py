"""Robustness curves in a study's rows: success and failure reasons against level.

:func:`curves` groups the conditions of equal gait parameters whose disturbance is one of
a kind, plus an undisturbed one of the same gait as level 0, and counts each level's
trials per robot: a :class:`Curve` of :class:`CurvePoint`. It reads the manifest alone,
so a hand-written study gets its curves too.
"""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from microgait.study.config import BASELINE, DISTURBANCE_KEY
from microgait.study.disturbance_levels import LEVEL_UNITS, condition_level

Row = Mapping[str, Any]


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
