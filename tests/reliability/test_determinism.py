"""Determinism: the same trial gives bitwise-identical results in one process, in fresh
processes, and in a study with one or two workers; every result carries the versions of
microgait, MuJoCo and numpy.

Results are compared as canonical JSON text without ``wall_time_s``: ``repr`` of a float
round-trips exactly, so equal text means bitwise-equal numbers.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from reliability_support import FIGURES, microgait_command

from microgait import __version__
from microgait.execution.trial import run_trial_job
from microgait.study.config import study_from_dict
from microgait.study.executors import SerialExecutor
from microgait.study.jobs import expand_jobs
from microgait.study.ledger import Ledger, ledger_path
from microgait.study.results import METRIC_NAMES
from microgait.study.runner import run_study

#: The compared trial: 1 stride of ypp on course 1.
TRIAL_ARGS = ["trial", "--robot", "ypp", "--course-seed", "1", "--strides", "1", "--json"]
VERSIONS = {"microgait": __version__, "mujoco": mujoco.__version__, "numpy": np.__version__}
#: 1 course x 2 robots x 1 condition, 0.3 m each (one stride ~ 0.6 s of wall time).
SMALL_STUDY = {
    "study": {"courses": "1:2", "robots": ["ypp", "rpp"], "traversal_m": 0.3},
    "conditions": {"baseline": {}},
}


def canonical(result: dict[str, Any]) -> str:
    """The result as sorted JSON text, without the (machine-dependent) wall time."""
    return json.dumps({k: v for k, v in result.items() if k != "wall_time_s"}, sort_keys=True)


def one_stride_job(course_seed: int) -> dict[str, Any]:
    study = study_from_dict(
        {"study": {"courses": [course_seed], "robots": ["ypp"]}, "conditions": {"baseline": {}}}
    )
    (job,) = expand_jobs(study)
    return {**job, "max_strides": 1}


def test_same_trial_twice_in_one_process_is_bitwise_identical() -> None:
    first = run_trial_job(one_stride_job(1))
    run_trial_job(one_stride_job(2))  # another trial in between: no state may leak
    again = run_trial_job(one_stride_job(1))
    FIGURES["determinism: trial runs"] += 3
    assert first["outcome"] == "completed_strides" and first["sim_steps"] > 1000, first
    assert canonical(first) == canonical(again)
    assert first["versions"] == VERSIONS


def test_same_trial_in_fresh_processes_is_bitwise_identical(tmp_path: Path) -> None:
    from click.testing import CliRunner

    from microgait.cli import main

    outputs = []
    for _ in range(2):
        proc = subprocess.run(
            [*microgait_command(), *TRIAL_ARGS],
            capture_output=True,
            text=True,
            timeout=300,
            cwd=tmp_path,
            check=False,
        )
        assert proc.returncode == 0, proc.stderr
        outputs.append(json.loads(proc.stdout))
    here = CliRunner().invoke(main, TRIAL_ARGS)  # and in this (warm) process
    assert here.exit_code == 0, here.stderr
    outputs.append(json.loads(here.stdout))
    FIGURES["determinism: trial runs"] += 3
    assert canonical(outputs[0]) == canonical(outputs[1]) == canonical(outputs[2])
    assert outputs[0]["strides"] == 1 and outputs[0]["versions"] == VERSIONS


def _ledger(out: Path) -> tuple[dict[str, str], dict[str, tuple]]:
    """Per key: the canonical result JSON, and the flat metric columns."""
    with Ledger(ledger_path(out), readonly=True) as ledger:
        results = {
            r["key"]: canonical({k: v for k, v in r.items() if k != "key"})
            for r in ledger.results()
        }
        columns = {row["key"]: tuple(row[m] for m in METRIC_NAMES) for row in ledger.rows()}
    return results, columns


def test_study_with_one_or_two_workers_gives_identical_ledgers(tmp_path: Path) -> None:
    study = study_from_dict(SMALL_STUDY)
    for name, kwargs in (
        ("one", {"workers": 1}),
        ("two", {"workers": 2}),
        ("serial", {"executor": SerialExecutor()}),
    ):
        summary = run_study(study, tmp_path / name, progress=False, report=False, **kwargs)
        assert summary.ran == 2
    FIGURES["determinism: trial runs"] += 6
    one, one_columns = _ledger(tmp_path / "one")
    two, two_columns = _ledger(tmp_path / "two")
    serial, _ = _ledger(tmp_path / "serial")
    assert len(one) == 2 and one == two == serial
    assert one_columns == two_columns
    for text in one.values():
        result = json.loads(text)
        assert result["versions"] == VERSIONS  # stored with every result
        assert result["success"], result  # a real trial ran (0.3 m)
