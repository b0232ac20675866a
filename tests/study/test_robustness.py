"""Robustness curves: the level study, the curves from a ledger, the CLI end to end."""

from __future__ import annotations

import csv
import subprocess
import sys

import pytest

from microgait.errors import ConfigError
from microgait.planning.gait import condition_params
from microgait.study.config import Condition, study_from_dict
from microgait.study.executors import SerialExecutor
from microgait.study.jobs import current_versions, expand_jobs, trial_key
from microgait.study.robustness import (
    level_disturbance,
    parse_levels,
    robustness_study,
)
from microgait.study.runner import run_study

BASE = Condition("baseline", condition_params("baseline"))


def test_parse_levels():
    assert parse_levels("200, 0,50") == (0.0, 50.0, 200.0)
    for bad in ("", "a", "-1", "1,1", "nan"):
        with pytest.raises(ConfigError):
            parse_levels(bad)


@pytest.mark.parametrize(
    ("kind", "key", "value"),
    [
        ("impulse", "magnitude_n", 150.0),
        ("payload", "mass_kg", 150.0),
        ("noise", "position_std_m", 0.15),
        ("constant", "force_n", [0.0, 150.0, 0.0]),
    ],
)
def test_level_sets_the_principal_field(kind, key, value):
    table = level_disturbance(kind, 150.0).to_list()[0]
    assert table[key] == pytest.approx(value)


def test_template_of_another_kind_is_refused():
    with pytest.raises(ConfigError, match="template"):
        level_disturbance("impulse", 1.0, {"kind": "noise"})


def test_level_zero_is_the_plain_trial():
    study = robustness_study("ypp", BASE, [0, 1], "impulse", [0.0, 50.0], seed=2)
    assert [c.name for c in study.conditions] == ["baseline", "baseline-impulse-50"]
    assert study.conditions[0].disturbance is None
    plain = study_from_dict(
        {"study": {"courses": [0, 1], "robots": ["ypp"], "seed": 2}, "conditions": {"baseline": {}}}
    )
    versions = current_versions()
    keys = [trial_key(j, versions) for j in expand_jobs(study)]
    plain_keys = [trial_key(j, versions) for j in expand_jobs(plain)]
    assert keys[:2] == plain_keys


#: The fake's breaking level [N]: impacts at or above it make every trial fail.
BREAKS_AT_N = 100.0


def fake_trial(job: dict) -> dict:
    magnitude = (job.get("disturbance") or [{}])[0].get("magnitude_n", 0.0)
    ok = magnitude < BREAKS_AT_N or (magnitude < 2 * BREAKS_AT_N and job["course_seed"] == 0)
    return {
        "robot": job["robot_name"],
        "condition": job["condition"],
        "course_seed": job["course_seed"],
        "success": ok,
        "failure_reason": None if ok else "grasp_lost",
        "metrics": {},
    }


def test_curves_in_the_report(tmp_path):
    study = robustness_study("ypp", BASE, [0, 1], "impulse", [0.0, 50.0, 150.0, 300.0])
    run_study(study, tmp_path, executor=SerialExecutor(), trial_fn=fake_trial, progress=False)
    with open(tmp_path / "robustness.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [(r["level"], r["successes"], r["trials"], r["grasp_lost"]) for r in rows] == [
        ("0", "2", "2", "0"),
        ("50", "2", "2", "0"),
        ("150", "1", "2", "1"),
        ("300", "0", "2", "2"),
    ]
    assert (tmp_path / "robustness.png").stat().st_size > 1000
    report = (tmp_path / "report.md").read_text()
    assert "## Robustness curves" in report
    assert "| 150 | baseline-impulse-150 | 1/2 (50 %) | grasp_lost 1 |" in report


def test_no_curve_without_levels(tmp_path):
    study = study_from_dict({"study": {"courses": [0], "robots": ["ypp"]}})
    run_study(study, tmp_path, executor=SerialExecutor(), trial_fn=fake_trial, progress=False)
    assert not (tmp_path / "robustness.csv").exists()


@pytest.mark.slow
def test_cli_end_to_end(tmp_path):
    out = tmp_path / "rob"
    proc = subprocess.run(
        [
            sys.executable, "-m", "microgait.cli", "robustness", "--robot", "ypp",
            "--courses", "0:2", "--kind", "impulse", "--levels", "0,2000",
            "--distance", "0.6", "--workers", "1", "--out", str(out), "--no-progress",
        ],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    with open(out / "robustness.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["level"] for r in rows] == ["0", "2000"]
    assert rows[0]["successes"] == "2"
    assert int(rows[1]["successes"]) < 2  # 2 kN pushes of 50 ms: the grasps give way
    assert "impulse level [N]" in proc.stdout
