"""Fast deterministic stand-ins for the trial simulation (module level: they pickle).

Metrics are a course-level value shared by every condition of a course (so pairs are
tight) times a per-(condition, metric) effect, plus a little per-trial noise; about one
trial in six fails. Everything derives from (robot, condition, course seed, study seed).
About one trial in three used a modified plan (one ``ik_failure`` modification); the
minimum wrench margin is spread over [MARGIN_LOW_N, MARGIN_HIGH_N).
:func:`old_fake_trial` returns a result as it was before the stability fields existed,
:func:`write_v1_ledger` writes a ledger as it was then (schema version 1).
"""

from __future__ import annotations

import hashlib
import json
import os
import sqlite3
import time
from pathlib import Path

import numpy as np

from microgait.study.jobs import trial_seed_sequence
from microgait.study.results import METRIC_NAMES

#: Seconds a fast fake trial sleeps (it must look like work to the pool).
FAST_SLEEP_S = 0.003
#: Seconds a slow fake trial sleeps (the resume test kills the study mid-way).
SLOW_SLEEP_S = 0.2
#: Relative effect of each gait condition on every metric (0: none).
EFFECTS = {
    "baseline": 0.0,
    "amble": 0.12,
    "trot": -0.2,
    "overlap-opt": 0.0,
    "overlap-50": 0.05,
    "stride-short": 0.3,
    "speed-slow": -0.1,
    "posture-low": 0.0,
}
_REASONS = ("planning", "grasp_lost", "timeout")
#: Range of the fake minimum wrench margins [N].
MARGIN_LOW_N, MARGIN_HIGH_N = -100.0, 60.0
#: The fields a result had before the stability fields (ledger schema version 1).
OLD_FIELDS = (
    "robot", "condition", "course_seed", "success", "failure_reason", "distance_m",
    "traversal_time_s", "strides", "sim_steps", "wall_time_s", "params", "versions", "metrics",
)  # fmt: skip


def _hash(*parts: object) -> int:
    return int(hashlib.sha256("|".join(map(str, parts)).encode()).hexdigest()[:12], 16)


def fake_trial(job: dict) -> dict:
    time.sleep(FAST_SLEEP_S)
    robot, condition, seed = job["robot_name"], job["condition"], job["course_seed"]
    h = _hash(robot, condition, seed, job["study_seed"])
    success = h % 6 != 0
    course_rng = np.random.default_rng(trial_seed_sequence(seed, job["study_seed"]))
    course_level = course_rng.uniform(1.0, 3.0, size=len(METRIC_NAMES))
    trial_rng = np.random.default_rng(h)
    robot_factor = 1.0 if robot == "ypp" else 1.25
    effect = EFFECTS.get(condition, 0.0)
    values = (
        course_level
        * robot_factor
        * (1.0 + effect)
        * (1.0 + 0.01 * trial_rng.standard_normal(len(METRIC_NAMES)))
    )
    metrics = {
        name: (float(v) if success else float("nan")) for name, v in zip(METRIC_NAMES, values)
    }
    modified = h % 3 == 0
    margin = MARGIN_LOW_N + (MARGIN_HIGH_N - MARGIN_LOW_N) * float(trial_rng.random())
    return {
        "robot": robot,
        "condition": condition,
        "course_seed": seed,
        "success": success,
        "failure_reason": None if success else _REASONS[(h // 6) % len(_REASONS)],
        "distance_m": 10.0 if success else float((h % 90) / 10.0),
        "traversal_time_s": float(values[-1] * 30.0) if success else float("nan"),
        "strides": int(h % 20 + 10),
        "sim_steps": int(h % 100000),
        "wall_time_s": float((h % 1000) / 100.0),
        "params": job["params"],
        "versions": {"microgait": "fake", "mujoco": "fake", "numpy": np.__version__},
        "metrics": metrics,
        "min_wrench_margin_n": margin,
        "wrench_threshold_n": float(job["params"]["wrench_residual_threshold_n"]),
        "time_outside_set_s": max(0.0, -margin / 100.0),
        "modifications": (
            [
                {
                    "stride": int(h % 7),
                    "limb": "LF",
                    "trigger": "ik_failure",
                    "from_anchor": "a3",
                    "to_anchor": "a5",
                }
            ]
            if modified
            else []
        ),
        "nominal_failure": "ik_failure: no IK solution at the nominal anchor" if modified else None,
    }


def old_fake_trial(job: dict) -> dict:
    """:func:`fake_trial` without the stability and plan-modification fields."""
    result = fake_trial(job)
    return {name: result[name] for name in OLD_FIELDS}


def slow_fake_trial(job: dict) -> dict:
    time.sleep(SLOW_SLEEP_S)
    return fake_trial(job)


def raising_trial(job: dict) -> dict:
    """Raises on course 1; dies (like a segfault) on course 2; else a fake trial."""
    if job["course_seed"] == 1:
        raise ValueError(f"boom on course {job['course_seed']}")
    if job["course_seed"] == 2:
        os._exit(3)
    return fake_trial(job)


#: The version-1 table exactly as microgait wrote it (before the stability columns).
V1_COLUMNS: dict[str, str] = {
    "key": "TEXT PRIMARY KEY",
    "robot": "TEXT NOT NULL",
    "condition": "TEXT NOT NULL",
    "course_seed": "INTEGER NOT NULL",
    "study_seed": "INTEGER NOT NULL",
    "success": "INTEGER NOT NULL",
    "failure_reason": "TEXT",
    "failure_detail": "TEXT",
    "distance_m": "REAL",
    "traversal_time_s": "REAL",
    "strides": "INTEGER",
    "sim_steps": "INTEGER",
    "wall_time_s": "REAL",
    **{name: "REAL" for name in METRIC_NAMES},
    "result_json": "TEXT NOT NULL",
    "created_at": "TEXT NOT NULL",
}


def write_v1_ledger(path: Path, results: list[tuple[dict, dict]]) -> None:
    """A version-1 ledger holding ``(job, result)`` pairs (keys ``k0``, ``k1``, ...), written
    as microgait wrote it before the stability columns."""
    conn = sqlite3.connect(path)
    conn.execute(
        "CREATE TABLE trials (" + ", ".join(f"{k} {v}" for k, v in V1_COLUMNS.items()) + ")"
    )
    for i, (job, result) in enumerate(results):
        metrics = result["metrics"]
        row = {
            "key": f"k{i}",
            "robot": job["robot_name"],
            "condition": job["condition"],
            "course_seed": job["course_seed"],
            "study_seed": job["study_seed"],
            "success": int(result["success"]),
            "failure_reason": result["failure_reason"],
            "failure_detail": result.get("failure_detail"),
            **{k: result.get(k) for k in ("distance_m", "traversal_time_s", "strides")},
            **{k: result.get(k) for k in ("sim_steps", "wall_time_s")},
            **{name: metrics.get(name) for name in METRIC_NAMES},
            "result_json": json.dumps(result, sort_keys=True),
            "created_at": "2026-01-01T00:00:00+00:00",
        }
        conn.execute(
            f"INSERT INTO trials ({', '.join(row)}) VALUES ({', '.join('?' for _ in row)})",
            list(row.values()),
        )
    conn.execute("PRAGMA user_version=1")
    conn.commit()
    conn.close()
