"""Budgets and hangs: a trial past its wall-clock or simulated-time budget ends ``timeout``,
and a trial that hangs must not stall the study.

``study/executors.py`` has no per-trial watchdog today: ``LocalExecutor._run_pool`` waits
for the first finished future with no timeout, so one hung worker stalls the study for
ever. The hang test is an ``xfail(strict=True)`` that flips when a watchdog exists.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from reliability_support import BAD_COURSE, FIGURES, ledger_rows

from microgait.execution.trial import TrialOptions, run_trial, run_trial_job
from microgait.planning.gait import condition_params
from microgait.robots import load_robot
from microgait.study.config import study_from_dict
from microgait.study.jobs import expand_jobs
from microgait.study.ledger import Ledger, ledger_path

HERE = Path(__file__).resolve().parent
SRC = HERE.parents[1] / "src"
#: Tiny budgets [s].
WALL_BUDGET_S = 0.5
SIM_BUDGET_S = 0.5
#: How far past its budget a trial may run [s]: the budgets are checked every 0.1 s of
#: simulated time, and planning the first stride (before the first check) takes ~0.5 s.
WALL_SLACK_S = 2.0
SIM_SLACK_S = 0.11
#: How long the hang test waits for a study with one hung trial [s].
HANG_WAIT_S = 15.0


def test_wall_time_budget_ends_the_trial_as_timeout() -> None:
    started = time.perf_counter()
    result = run_trial(
        load_robot("ypp"),
        0,
        condition_params("baseline"),
        "baseline",
        TrialOptions(wall_time_budget_s=WALL_BUDGET_S),
    )  # a 10 m traversal
    elapsed = time.perf_counter() - started
    FIGURES["budgets: trials"] += 1
    assert (result.success, result.failure_reason) == (False, "timeout")
    assert "wall-time budget" in result.failure_detail
    assert WALL_BUDGET_S < result.wall_time_s < WALL_BUDGET_S + WALL_SLACK_S
    assert elapsed < WALL_BUDGET_S + WALL_SLACK_S + 2.0  # + building the scene


#: Wall budget of the planning test [s]: well below the time the failing search takes
#: (its candidates cost milliseconds each; the whole search took ~0.4 s in 2025 and 0.065 s
#: on a fresh CI machine after the planning rounds of December 2026).
PLANNING_BUDGET_S = 0.005


def test_wall_time_budget_also_bounds_planning() -> None:
    gait = condition_params("baseline", {"singularity_threshold": 0.99})  # a slow, failing search
    result = run_trial(
        load_robot("ypp"), 0, gait, "baseline", TrialOptions(wall_time_budget_s=PLANNING_BUDGET_S)
    )
    FIGURES["budgets: trials"] += 1
    assert result.failure_reason == "timeout", (result.failure_reason, result.wall_time_s)
    assert "while planning" in result.failure_detail
    assert result.wall_time_s < PLANNING_BUDGET_S + 1.0


@pytest.fixture(scope="module")
def sim_budget_result() -> dict:
    """A study job (10 m) with a tiny simulated-time budget, run by the study's trial fn."""
    study = study_from_dict(
        {
            "study": {"courses": "0:1", "robots": ["rpp"], "sim_time_budget_s": SIM_BUDGET_S},
            "conditions": {"baseline": {}},
        }
    )
    (job,) = expand_jobs(study)
    FIGURES["budgets: trials"] += 1
    return run_trial_job(job)


def test_sim_time_budget_ends_the_trial_as_timeout(sim_budget_result: dict) -> None:
    result = sim_budget_result
    assert (result["success"], result["failure_reason"]) == (False, "timeout")
    assert "simulated-time budget" in result["failure_detail"]
    assert SIM_BUDGET_S < result["traversal_time_s"] <= SIM_BUDGET_S + SIM_SLACK_S


def test_timeout_detail_states_the_budget(sim_budget_result: dict) -> None:
    assert f"{SIM_BUDGET_S:g} s" in sim_budget_result["failure_detail"]


HANG_DRIVER = textwrap.dedent(
    """
    import sys
    from microgait.study.config import study_from_dict
    from microgait.study.executors import LocalExecutor
    from microgait.study.runner import run_study
    from reliability_support import hanging_trial

    study = study_from_dict({"study": {"courses": "0:4", "robots": ["ypp"],
                                       "wall_time_budget_s": 1.0},
                             "conditions": {"baseline": {}}})
    try:  # the watchdog this test asks for: deadline = the job's wall budget + grace
        executor = LocalExecutor(workers=2, watchdog_grace_s=1.0)
    except TypeError:  # no watchdog yet
        executor = LocalExecutor(workers=2)
    summary = run_study(study, sys.argv[1], executor=executor, trial_fn=hanging_trial,
                        progress=False, report=False)
    print(summary.failure_reasons)
    """
)


def test_a_hung_trial_does_not_stall_the_study(tmp_path: Path) -> None:
    out = tmp_path / "study"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(SRC), str(HERE)])}
    proc = subprocess.Popen(
        [sys.executable, "-c", HANG_DRIVER, str(out)],
        env=env,
        cwd=tmp_path,
        start_new_session=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    FIGURES["budgets: hung-worker studies"] += 1
    try:
        stdout, stderr = proc.communicate(timeout=HANG_WAIT_S)
    except subprocess.TimeoutExpired:
        stdout, stderr = "", "still running"
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the driver and its (hung) workers
        proc.wait()
    done = ledger_rows(out)
    assert proc.returncode == 0, f"study stalled ({done} of 4 trials recorded): {stderr[-500:]}"
    with Ledger(ledger_path(out), readonly=True) as ledger:
        rows = {row["course_seed"]: row for row in ledger.rows()}
    assert sorted(rows) == [0, 1, 2, 3]
    assert rows[BAD_COURSE]["failure_reason"] == "timeout", rows[BAD_COURSE]
    assert "no result" in rows[BAD_COURSE]["failure_detail"]
    # the other trials ran normally (the fake's own outcome, whatever it is)
    assert all(
        rows[s]["success"] or rows[s]["failure_detail"].startswith("fake failure")
        for s in (0, 2, 3)
    ), stdout
