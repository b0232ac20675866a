"""Divergence: a bad simulation state ends the trial ``diverged`` at once, with the simulated
time in the detail, never a silent MuJoCo auto-reset; a study carries on with its next
trial.

The unstable state is injected into real trials: NaN written into ``data.qvel`` or
``data.qpos`` through ``TrialOptions.frame_callback``, or NaN torques from the controller.
An absurd gain (``kp_per_s2=1e9``) is not a divergence here: the torques saturate at the
actuator limits and the trial fails as a grasp or wrench failure, which is checked too.
"""

from __future__ import annotations

import json
import math
import os
import re
from pathlib import Path

import mujoco
import numpy as np
import pytest
from reliability_support import BAD_COURSE, FIGURES, INJECT_AT_S, diverging_trial, nan_injector

from microgait.control.computed_torque import ComputedTorqueController
from microgait.execution import kernel
from microgait.execution.trial import TrialOptions, TrialRunner, run_trial
from microgait.planning.gait import condition_params
from microgait.robots import load_robot
from microgait.study.config import study_from_dict
from microgait.study.ledger import Ledger, ledger_path
from microgait.study.results import FAILURE_REASONS
from microgait.study.runner import run_study

#: How late after the bad state the trial may notice it [s]: the monitors run on chunks of
#: 10 steps (10 ms); one more chunk of slack.
DETECTION_SLACK_S = 0.025
_DETAIL_TIME = re.compile(r"t=([0-9.]+) s")


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """MuJoCo writes MUJOCO_LOG.TXT into the working directory on a bad state."""
    monkeypatch.chdir(tmp_path)


def detail_time(detail: str | None) -> float:
    match = _DETAIL_TIME.search(detail or "")
    assert match, f"no simulated time in the failure detail {detail!r}"
    return float(match.group(1))


#: (robot, state field, value written): a NaN state, and a finite velocity blow-up.
INJECTIONS = [("ypp", "qvel", math.nan), ("rpp", "qvel", 1.0e6)]


@pytest.fixture(scope="module", params=INJECTIONS, ids=lambda p: f"{p[0]}-{p[1]}={p[2]:g}")
def nan_trial(request, tmp_path_factory: pytest.TempPathFactory):
    """(runner, result, injection record) of a 1-stride trial whose state is overwritten at
    INJECT_AT_S (run once per injection, shared by the tests below)."""
    robot, field, value = request.param
    cwd = Path.cwd()
    os.chdir(tmp_path_factory.mktemp("mujoco-log"))
    try:
        callback, injected = nan_injector(field, value=value)
        options = TrialOptions(max_strides=1, frame_callback=callback, frame_rate_hz=1000.0)
        runner = TrialRunner(
            load_robot(robot), 0, condition_params("baseline"), "baseline", options
        )
        result = runner.run()
    finally:
        os.chdir(cwd)
    FIGURES["divergence: cases"] += 1
    return runner, result, injected


def test_nan_state_ends_the_trial_diverged(nan_trial) -> None:
    runner, result, injected = nan_trial
    assert runner.model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_AUTORESET
    assert "t" in injected, "the trial ended before the injection"
    assert (result.success, result.failure_reason) == (False, "diverged")
    t_detail = detail_time(result.failure_detail)
    assert injected["t"] < t_detail <= injected["t"] + DETECTION_SLACK_S
    # no auto-reset: the clock and the step count went on from the bad state
    assert runner.data.time == pytest.approx(t_detail, abs=1e-3)
    assert result.sim_steps == round(runner.data.time / runner.dt)
    assert result.traversal_time_s == pytest.approx(t_detail, abs=1e-3)
    assert runner.data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0


def test_divergence_is_caught_at_the_next_step(nan_trial) -> None:
    runner, result, injected = nan_trial
    assert detail_time(result.failure_detail) == pytest.approx(injected["t"] + runner.dt, abs=1e-6)


def test_diverged_result_is_standard_json(nan_trial) -> None:
    _, result, _ = nan_trial
    json.dumps(result.to_dict(), allow_nan=False)


def test_nan_torques_end_the_trial_diverged(monkeypatch: pytest.MonkeyPatch) -> None:
    """The Python loop: the controller writes NaN torque commands."""
    apply = ComputedTorqueController.apply

    def nan_after_injection(self, data, *args, **kwargs):
        tau = apply(self, data, *args, **kwargs)
        if data.time >= INJECT_AT_S:
            data.ctrl[self.index.motor] = np.nan  # what a NaN torque command writes
        return tau

    monkeypatch.setattr(ComputedTorqueController, "apply", nan_after_injection)
    result = run_trial(
        load_robot("ypp"),
        0,
        condition_params("baseline"),
        "baseline",
        TrialOptions(max_strides=1, compiled_loop=False),
    )
    FIGURES["divergence: cases"] += 1
    assert result.failure_reason == "diverged", (result.failure_reason, result.failure_detail)
    assert INJECT_AT_S < detail_time(result.failure_detail) <= INJECT_AT_S + DETECTION_SLACK_S


@pytest.mark.parametrize("compiled", [True, False], ids=["compiled-loop", "python-loop"])
def test_nan_command_ends_the_trial_diverged_in_both_loops(compiled: bool) -> None:
    """A NaN joint command (here: the swing correction) gives NaN torques inside the
    loop; both loops stop at the same step with the same detail."""
    holder: dict = {}

    def poison(model, data) -> None:
        if data.time >= INJECT_AT_S and "t" not in holder:
            holder["t"] = data.time
            holder["runner"].correction[:] = np.nan

    options = TrialOptions(
        max_strides=1, frame_callback=poison, frame_rate_hz=1000.0, compiled_loop=compiled
    )
    runner = TrialRunner(load_robot("ypp"), 0, condition_params("baseline"), "baseline", options)
    holder["runner"] = runner
    assert isinstance(runner.loop, kernel.StepLoop) == compiled
    result = runner.run()
    FIGURES["divergence: cases"] += 1
    assert result.failure_reason == "diverged", (result.failure_reason, result.failure_detail)
    # the first step after the injection goes bad and is the last one counted
    assert detail_time(result.failure_detail) == pytest.approx(holder["t"] + runner.dt, abs=1e-6)
    assert result.sim_steps == round(runner.data.time / runner.dt)


def test_absurd_gain_fails_promptly_without_bad_numbers() -> None:
    gait = condition_params("baseline", {"kp_per_s2": 1e9, "kd_per_s": 1e6})
    result = run_trial(load_robot("ypp"), 0, gait, "baseline", TrialOptions(max_strides=1))
    FIGURES["divergence: absurd-gain trials"] += 1
    assert not result.success and result.failure_reason in FAILURE_REASONS
    assert result.traversal_time_s < 2.0, "an unstable controller must end the trial early"
    json.dumps(result.to_dict(), allow_nan=False)


def test_study_records_the_divergence_and_runs_the_next_trial(tmp_path: Path) -> None:
    study = study_from_dict(
        {
            "study": {
                "courses": "0:3",
                "robots": ["ypp"],
                "traversal_m": 0.3,
                "wall_time_budget_s": 120.0,
            },
            "conditions": {"baseline": {}},
        }
    )
    summary = run_study(
        study, tmp_path, workers=1, trial_fn=diverging_trial, progress=False, report=False
    )
    FIGURES["divergence: cases"] += 1
    assert (summary.total, summary.ran) == (3, 3)
    with Ledger(ledger_path(tmp_path), readonly=True) as ledger:
        rows = {row["course_seed"]: row for row in ledger.rows()}
    assert sorted(rows) == [0, 1, 2]
    bad = rows[BAD_COURSE]
    assert (bad["success"], bad["failure_reason"]) == (False, "diverged")
    assert INJECT_AT_S < detail_time(bad["failure_detail"]) <= INJECT_AT_S + DETECTION_SLACK_S
    for seed in (0, 2):  # before and after the diverged one: real trials, not errors
        assert rows[seed]["failure_reason"] != "error", rows[seed]
        assert rows[seed]["sim_steps"] > 0
    assert summary.failure_reasons.get("diverged") == 1
