"""Disturbances in a trial: applied and logged, reproducible, and nothing when zero."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from microgait.disturbances import parse_disturbances
from microgait.errors import ConfigError
from microgait.execution.trial import TrialOptions, TrialRunner, run_trial_job
from microgait.planning.gait import condition_params
from microgait.robots import load_robot

METRES = 0.6


def _result(disturbance=None, study_seed=0, course=0) -> dict:
    options = TrialOptions(
        traversal_m=METRES,
        disturbance=None if disturbance is None else parse_disturbances(disturbance),
        study_seed=study_seed,
    )
    runner = TrialRunner(load_robot("ypp"), course, condition_params("baseline"), "b", options)
    out = runner.run().to_dict()
    out.pop("wall_time_s")
    return out


@pytest.fixture(scope="module")
def plain() -> dict:
    return _result()


def test_zero_disturbances_change_nothing(plain):
    zero = _result(
        [
            {"kind": "constant", "force_n": [0.0, 0.0, 0.0]},
            {"kind": "noise", "position_std_m": 0.0, "rotation_std_rad": 0.0},
        ]
    )
    log = zero.pop("disturbances")
    assert zero == plain
    assert log[0]["kind"] == "constant" and {e["kind"] for e in log[1:]} == {"noise"}
    assert len(log) > 10  # a pose estimate per feedback call and rebase


def test_impulses_are_logged_and_reproducible(plain):
    table = {"kind": "impulse", "rate_hz": 2.0, "magnitude_n": 80.0, "duration_s": 0.03}
    first, again, other = _result(table), _result(table), _result(table, study_seed=1)
    assert first == again
    assert first["disturbances"] != other["disturbances"]
    assert first["metrics"] != plain["metrics"]
    log = first["disturbances"]
    assert len(log) >= 3
    for entry in log:
        assert entry["kind"] == "impulse" and entry["body"] == "base"
        assert entry["time_s"] >= entry["due_s"] > entry["time_s"] - 0.01 - 1e-9
        assert np.linalg.norm(entry["force_n"]) == pytest.approx(80.0)
        assert entry["duration_s"] == pytest.approx(0.03, abs=1e-9)
        assert entry["impulse_ns"] == pytest.approx(80.0 * entry["duration_s"])


def test_payload_is_welded_and_counted():
    table = {"kind": "payload", "mass_kg": 30.0, "offset_m": [0.1, 0.0, 0.15]}
    robot = load_robot("ypp")
    options = TrialOptions(traversal_m=METRES, disturbance=parse_disturbances(table))
    runner = TrialRunner(robot, 0, condition_params("baseline"), "b", options)
    model = runner.model
    base = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "base")
    payload = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "payload")
    assert model.body_parentid[payload] == base
    assert model.body_subtreemass[base] == pytest.approx(robot.total_mass_kg + 30.0)
    np.testing.assert_allclose(model.body_pos[payload], [0.1, 0.0, 0.15])
    # the metric measures the true momentum; the unknowing monitor the nominal mass
    assert runner.metrics.mass == pytest.approx(robot.total_mass_kg + 30.0)
    assert runner.recorder.mass == robot.total_mass_kg
    result = runner.run()
    assert result.disturbances is not None and result.disturbances[0]["kind"] == "payload"
    known = parse_disturbances({**table, "payload_known": True})
    runner = TrialRunner(
        robot, 0, condition_params("baseline"), "b", TrialOptions(disturbance=known)
    )
    assert runner.recorder.mass == pytest.approx(robot.total_mass_kg + 30.0)


def test_unknown_body_names_the_field():
    table = {"kind": "constant", "force_n": [1.0, 0.0, 0.0], "body": "tail"}
    with pytest.raises(ConfigError) as info:
        _result(table)
    assert info.value.field == "disturbance.body"


def test_study_job_carries_the_disturbance():
    robot = load_robot("ypp")
    job = {
        "robot_name": "ypp",
        "robot": robot.to_dict(),
        "condition": "pushed",
        "params": condition_params("baseline").to_dict(),
        "course_seed": 0,
        "study_seed": 4,
        "sim_time_budget_s": 100.0,
        "traversal_m": METRES,
        "disturbance": [{"kind": "constant", "force_n": [0.0, 10.0, 0.0]}],
    }
    out = run_trial_job(job)
    assert out["disturbances"][0]["force_n"] == [0.0, 10.0, 0.0]
