"""The SQLite ledger: one row per key, atomic and idempotent writes, plain JSON results."""

from __future__ import annotations

import json
import math
import sqlite3
from pathlib import Path

import pytest
from study_fakes import fake_trial

from microgait.errors import ConfigError
from microgait.study.config import apply_overrides, default_study
from microgait.study.jobs import current_versions, expand_jobs, trial_key
from microgait.study.ledger import COLUMNS, FLAT_COLUMNS, Ledger, ledger_path
from microgait.study.results import METRIC_NAMES, error_result, normalize_result


@pytest.fixture(scope="module")
def jobs() -> list[dict]:
    return expand_jobs(apply_overrides(default_study(), conditions="baseline,amble", courses="0:3"))


def record(ledger: Ledger, job: dict) -> bool:
    return ledger.record(
        trial_key(job, current_versions()), job, normalize_result(job, fake_trial(job))
    )


def test_same_key_twice_is_one_row(tmp_path: Path, jobs: list[dict]) -> None:
    with Ledger(ledger_path(tmp_path)) as ledger:
        assert record(ledger, jobs[0]) is True
        assert record(ledger, jobs[0]) is False
        # a different result under the same key does not replace the first
        key = trial_key(jobs[0], current_versions())
        assert ledger.record(key, jobs[0], error_result(jobs[0], "late duplicate")) is False
        assert len(ledger) == 1
        assert ledger.results()[0]["failure_reason"] != "error"


def test_rows_results_and_keys(tmp_path: Path, jobs: list[dict]) -> None:
    versions = current_versions()
    with Ledger(ledger_path(tmp_path)) as ledger:
        for job in jobs:
            record(ledger, job)
    with Ledger(ledger_path(tmp_path), readonly=True) as ledger:  # reopened: persisted
        assert ledger.finished_keys() == {trial_key(job, versions) for job in jobs}
        rows = ledger.rows()
        results = ledger.results()
    assert len(rows) == len(results) == len(jobs)
    assert list(rows[0]) == list(FLAT_COLUMNS)
    assert [(r["robot"], r["condition"], r["course_seed"]) for r in rows] == [
        (j["robot_name"], j["condition"], j["course_seed"]) for j in jobs
    ]
    for row, result, job in zip(rows, results, jobs):
        expected = normalize_result(job, fake_trial(job))
        assert result == {**expected, "key": row["key"]}
        assert isinstance(row["success"], bool) and row["success"] == expected["success"]
        for name in METRIC_NAMES:
            assert row[name] == expected["metrics"][name]
        if not row["success"]:  # NaN metrics of failed trials are stored as NULL / null
            assert all(row[name] is None for name in METRIC_NAMES)


def test_result_json_is_plain_json(tmp_path: Path, jobs: list[dict]) -> None:
    job = jobs[0]
    raw = {**fake_trial(job), "success": False, "failure_reason": "diverged"}
    raw["metrics"] = {**raw["metrics"], "wb_force_rms": math.inf, "contact_score": math.nan}
    with Ledger(ledger_path(tmp_path)) as ledger:
        ledger.record("k", job, normalize_result(job, raw))
    conn = sqlite3.connect(ledger_path(tmp_path))
    text, mode = (
        conn.execute("SELECT result_json FROM trials").fetchone()[0],
        conn.execute("PRAGMA journal_mode").fetchone()[0],
    )
    conn.close()
    data = json.loads(text, parse_constant=lambda c: pytest.fail(f"non-standard JSON {c}"))
    assert data["metrics"]["wb_force_rms"] is None and data["metrics"]["contact_score"] is None
    assert mode == "wal"


def test_schema_columns() -> None:
    assert list(COLUMNS)[:8] == [
        "key",
        "robot",
        "condition",
        "course_seed",
        "study_seed",
        "success",
        "failure_reason",
        "failure_detail",
    ]
    assert COLUMNS["key"] == "TEXT PRIMARY KEY"
    assert set(METRIC_NAMES) <= set(COLUMNS) and list(COLUMNS)[-2:] == ["result_json", "created_at"]


def test_foreign_database_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "trials.sqlite"
    conn = sqlite3.connect(path)
    conn.execute("PRAGMA user_version=7")
    conn.close()
    with pytest.raises(ConfigError, match="schema version 7"):
        Ledger(path)


def test_bad_results_are_recorded_as_errors(jobs: list[dict]) -> None:
    job = jobs[0]
    good = fake_trial(job)
    cases = {
        "not a dict": [1, 2],
        "other trial": {**good, "course_seed": 99},
        "success not bool": {**good, "success": "yes"},
        "no reason": {**good, "success": False, "failure_reason": None},
        "reason on success": {**good, "success": True, "failure_reason": "timeout"},
        "object": {**good, "extra": object()},
        "string metric": {**good, "metrics": {**good["metrics"], "contact_score": "high"}},
    }
    for name, raw in cases.items():
        result = normalize_result(job, raw)
        assert result["failure_reason"] == "error" and result["success"] is False, name
        assert result["failure_detail"], name
