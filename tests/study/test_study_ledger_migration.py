"""Ledger schema 2: the stability columns, and version-1 ledgers read and migrated intact."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import pytest
from study_fakes import V1_COLUMNS, fake_trial, old_fake_trial, write_v1_ledger

from microgait.errors import ConfigError
from microgait.study.config import apply_overrides, default_study
from microgait.study.jobs import expand_jobs
from microgait.study.ledger import FLAT_COLUMNS, SCHEMA_VERSION, Ledger, ledger_path
from microgait.study.results import (
    DERIVED_COLUMNS,
    FAILURE_REASONS,
    error_result,
    normalize_result,
)


@pytest.fixture(scope="module")
def jobs() -> list[dict]:
    return expand_jobs(apply_overrides(default_study(), conditions="baseline", courses="0:4"))


def v1_results(jobs: list[dict]) -> list[tuple[dict, dict]]:
    """Old results: one with the margin that version 1 already recorded, one without it,
    one error, one with a modifications list (a newer trial written into an old ledger)."""
    old = [normalize_result(j, old_fake_trial(j)) for j in jobs[:2]]
    old[0]["min_wrench_margin_n"] = -12.5
    crashed = error_result(jobs[2], "RuntimeError: boom")
    newer = normalize_result(jobs[3], fake_trial(jobs[3]))
    newer["modifications"] = [{"stride": 2, "limb": "RH", "trigger": "near_singular"}] * 2
    return list(zip(jobs, [*old, crashed, newer]))


def expected_derived(results: list[tuple[dict, dict]]) -> list[dict]:
    newer = results[3][1]
    return [
        {"n_modifications": None, "min_wrench_margin_n": -12.5, "wrench_threshold_n": None,
         "time_outside_set_s": None, "nominal_failure": None},
        dict.fromkeys(DERIVED_COLUMNS),
        dict.fromkeys(DERIVED_COLUMNS),
        {"n_modifications": 2, **{k: newer[k] for k in DERIVED_COLUMNS if k != "n_modifications"}},
    ]  # fmt: skip


def table_columns(path: Path) -> list[str]:
    conn = sqlite3.connect(path)
    names = [r[1] for r in conn.execute("PRAGMA table_info(trials)")]
    conn.close()
    return names


def user_version(path: Path) -> int:
    conn = sqlite3.connect(path)
    version = conn.execute("PRAGMA user_version").fetchone()[0]
    conn.close()
    return version


def test_version_1_is_read_as_it_is_then_migrated(tmp_path: Path, jobs: list[dict]) -> None:
    path = ledger_path(tmp_path)
    results = v1_results(jobs)
    write_v1_ledger(path, results)
    expected = expected_derived(results)
    assert expected[3]["n_modifications"] == 2 and expected[3]["wrench_threshold_n"] is not None

    with Ledger(path, readonly=True) as ledger:  # the report: nothing is written
        before = ledger.rows()
        old_results = ledger.results()
    assert user_version(path) == 1 and table_columns(path) == list(V1_COLUMNS)
    assert [list(row) for row in before] == [list(FLAT_COLUMNS)] * 4
    assert [{k: row[k] for k in DERIVED_COLUMNS} for row in before] == expected

    with Ledger(path) as ledger:  # a resumed study: migrated in place
        assert ledger.rows() == before
        assert ledger.results() == old_results
        assert ledger.finished_keys() == {"k0", "k1", "k2", "k3"}
        assert ledger.record("k4", jobs[0], normalize_result(jobs[0], fake_trial(jobs[0])))
    assert user_version(path) == SCHEMA_VERSION == 2
    assert set(table_columns(path)) == set(FLAT_COLUMNS) | {"result_json"}
    conn = sqlite3.connect(path)  # the stored columns, not a read-time derivation
    stored = conn.execute(
        f"SELECT {', '.join(DERIVED_COLUMNS)} FROM trials ORDER BY rowid"
    ).fetchall()
    conn.close()
    assert [dict(zip(DERIVED_COLUMNS, r)) for r in stored[:4]] == expected
    with Ledger(path, readonly=True) as ledger:
        rows = ledger.rows()
    assert rows[:4] == before and len(rows) == 5
    assert rows[4]["wrench_threshold_n"] == jobs[0]["params"]["wrench_residual_threshold_n"]


def test_a_failed_migration_leaves_the_version_1_ledger(tmp_path: Path, jobs: list[dict]) -> None:
    path = ledger_path(tmp_path)
    write_v1_ledger(path, v1_results(jobs))
    conn = sqlite3.connect(path)
    conn.execute("UPDATE trials SET result_json = '{not json' WHERE key = 'k2'")
    conn.commit()
    conn.close()
    with pytest.raises(ConfigError, match="cannot open the trial ledger"):
        Ledger(path)
    assert user_version(path) == 1 and table_columns(path) == list(V1_COLUMNS)
    conn = sqlite3.connect(path)
    assert conn.execute("SELECT COUNT(*) FROM trials").fetchone()[0] == 4
    conn.close()


def test_newer_schema_is_refused_read_only(tmp_path: Path) -> None:
    path = ledger_path(tmp_path)
    Ledger(path).close()
    conn = sqlite3.connect(path)
    conn.execute(f"PRAGMA user_version={SCHEMA_VERSION + 1}")
    conn.close()
    for readonly in (True, False):
        with pytest.raises(ConfigError, match=f"schema version {SCHEMA_VERSION + 1}"):
            Ledger(path, readonly=readonly)


def test_new_columns_from_a_new_result(tmp_path: Path, jobs: list[dict]) -> None:
    job = jobs[0]
    raw = {**fake_trial(job), "min_wrench_margin_n": -3.25, "time_outside_set_s": 0.5}
    raw["modifications"] = [
        {"stride": 0, "limb": "LF", "trigger": "ik_failure", "from_anchor": "3", "to_anchor": "5"},
        {"stride": 4, "limb": None, "trigger": "swing_order", "from_anchor": None, "to_anchor": None},
    ]  # fmt: skip
    raw["nominal_failure"] = "ik_failure"
    with Ledger(ledger_path(tmp_path)) as ledger:
        ledger.record("k", job, normalize_result(job, raw))
        (row,) = ledger.rows()
    assert {k: row[k] for k in DERIVED_COLUMNS} == {
        "n_modifications": 2,
        "min_wrench_margin_n": -3.25,
        "wrench_threshold_n": job["params"]["wrench_residual_threshold_n"],
        "time_outside_set_s": 0.5,
        "nominal_failure": "ik_failure",
    }
    nominal = {**raw, "modifications": [], "nominal_failure": None}
    assert normalize_result(job, nominal)["modifications"] == []


@pytest.mark.parametrize(
    "field, value",
    [
        ("modifications", {"stride": 1}),
        ("modifications", ["ik_failure"]),
        ("nominal_failure", 3),
        ("time_outside_set_s", "long"),
        ("wrench_threshold_n", True),
    ],
)
def test_bad_stability_fields_are_errors(jobs: list[dict], field: str, value: object) -> None:
    result = normalize_result(jobs[0], {**fake_trial(jobs[0]), field: value})
    assert result["failure_reason"] == "error" and field in result["failure_detail"]


def test_failure_reasons() -> None:
    assert {"rail_collision", "worker_lost", "error", "wrench_infeasible"} <= set(FAILURE_REASONS)
    assert len(set(FAILURE_REASONS)) == len(FAILURE_REASONS)
