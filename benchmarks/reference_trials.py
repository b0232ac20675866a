"""The reference trials: a refactoring must leave them unchanged to the bit.

``python benchmarks/reference_trials.py --write ref.json`` runs them and stores every
result field (floats as ``float.hex``) except the wall time and the versions;
``--check ref.json`` runs them again and lists every field that differs. Both loops run
(the compiled one and the Python reference), and one trial records its time series.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from typing import Any

import numpy as np

from microgait.execution.trial import TrialOptions, TrialRunner
from microgait.planning.gait import condition_params
from microgait.robots import load_robot

#: (robot, condition, course, traversal [m], compiled loop, record every N steps)
TRIALS = (
    ("ypp", "baseline", 0, 2.0, True, 0),
    ("rpp", "trot", 3, 2.0, True, 0),
    ("ypp", "baseline", 0, 2.0, False, 0),
    ("ypp", "amble", 7, 2.0, True, 20),
)


def _exact(value: Any) -> Any:
    if isinstance(value, float):
        return value.hex()
    if isinstance(value, dict):
        return {k: _exact(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_exact(v) for v in value]
    return value


def run_reference() -> dict[str, Any]:
    out: dict[str, Any] = {}
    for robot, condition, course, metres, compiled, every in TRIALS:
        runner = TrialRunner(
            load_robot(robot),
            course,
            condition_params(condition),
            condition,
            TrialOptions(traversal_m=metres, compiled_loop=compiled, record_every=every),
        )
        result = runner.run().to_dict()
        for key in ("wall_time_s", "versions"):
            result.pop(key)
        entry = _exact(result)
        if every:
            series = np.asarray(
                [np.asarray(row, dtype=float) for row in _rows(runner)], dtype=float
            )
            entry["series_sha256"] = hashlib.sha256(series.tobytes()).hexdigest()
        out[f"{robot}/{condition}/{course}/{metres}/{'jit' if compiled else 'py'}"] = entry
    return out


def _rows(runner: TrialRunner) -> list:
    """The series columns the reference has covered from the start: time, distance,
    speed, whole-body wrench, margin, holding flags."""
    series = runner.series
    if isinstance(series, list):  # the row tuples of the code before TrialSeries
        return series
    return [
        (t, d, v, *w, m, *h)
        for t, d, v, w, m, h in zip(
            series["time"],
            series["distance"],
            series["speed"],
            series["wholebody_wrench"],
            series["margin"],
            series["holding"],
        )
    ]


def _diff(a: Any, b: Any, path: str, found: list[str]) -> None:
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b)):
            _diff(a.get(key), b.get(key), f"{path}.{key}", found)
    elif a != b:
        found.append(f"{path}: {a!r} != {b!r}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--write", metavar="FILE")
    group.add_argument("--check", metavar="FILE")
    args = parser.parse_args()
    now = run_reference()
    if args.write:
        with open(args.write, "w") as fh:
            json.dump(now, fh, indent=1, sort_keys=True)
        print(f"wrote {len(now)} reference trials to {args.write}")
        return 0
    with open(args.check) as fh:
        before = json.load(fh)
    found: list[str] = []
    _diff(before, now, "", found)
    for line in found:
        print(line)
    print("identical" if not found else f"{len(found)} fields differ")
    return 0 if not found else 1


if __name__ == "__main__":
    sys.exit(main())
