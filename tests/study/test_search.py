"""Design-space search: Sobol' indices of a function with known ones, a tiny real grid,
and an Optuna search that resumes after a kill without re-running finished points."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

pytest.importorskip("SALib")
optuna = pytest.importorskip("optuna")

from microgait.errors import ConfigError  # noqa: E402
from microgait.search import space_from_dict  # noqa: E402
from microgait.search.run import OPTUNA_FILE, PointResult, run_search  # noqa: E402
from microgait.study.executors import SerialExecutor  # noqa: E402

#: Ishigami's function (a = 7, b = 0.1) on [-pi, pi]^3: its Sobol' indices in closed form.
ISHIGAMI_S1 = (0.3139, 0.4424, 0.0)
ISHIGAMI_ST = (0.5576, 0.4424, 0.2437)
WEIGHTS = ("score_w_a", "score_w_s", "score_w_b")  # three GaitParams fields on [0, 2 pi]


def _ishigami(points):
    out = []
    for p in points:
        if p.id == "baseline":
            x = np.zeros(3)
        else:
            x = np.array([p.values[w] for w in WEIGHTS]) - math.pi
        y = math.sin(x[0]) + 7.0 * math.sin(x[1]) ** 2 + 0.1 * x[2] ** 4 * math.sin(x[0])
        out.append(PointResult(p, 1, 1, {"mechanical_work": y, "traversal_time": -y}))
    return out


def test_sobol_indices_of_the_ishigami_function(tmp_path):
    space = space_from_dict(
        {
            "strategy": "sobol",
            "samples": 1024,
            "objectives": ["mechanical_work"],
            "params": {w: [0.0, 2.0 * math.pi] for w in WEIGHTS},
        }
    )
    outcome = run_search(space, tmp_path, evaluate=_ishigami)
    assert len(outcome.results) == 1024 * (3 + 2)
    with open(tmp_path / "sensitivity.csv", newline="") as fh:
        rows = [r for r in csv.DictReader(fh) if r["metric"] == "mechanical_work"]
    assert [r["param"] for r in rows] == list(WEIGHTS)
    for row, s1, st in zip(rows, ISHIGAMI_S1, ISHIGAMI_ST):
        assert float(row["S1"]) == pytest.approx(s1, abs=0.05)
        assert float(row["ST"]) == pytest.approx(st, abs=0.05)
        # the interval is reported and covers the closed form within twice its width
        assert 0.0 < float(row["S1_conf"]) < 0.15
        assert abs(float(row["ST"]) - st) < 2.0 * float(row["ST_conf"]) + 0.01
    assert (tmp_path / "sensitivity.png").stat().st_size > 1000
    assert (tmp_path / "pareto.csv").exists()


def test_space_errors_name_the_key():
    with pytest.raises(ConfigError) as info:
        space_from_dict({"params": {"stride_length": [0.4, 0.7]}})
    assert info.value.field == "params.stride_length"
    with pytest.raises(ConfigError) as info:
        space_from_dict({"params": {"stride_length_m": [0.7, 0.4]}})
    assert info.value.field == "params.stride_length_m"
    with pytest.raises(ConfigError) as info:
        space_from_dict({"objectives": ["speed"], "params": {"overlap": [0.0, 0.5]}})
    assert info.value.field == "objectives.0"


def test_robot_template_parameter():
    space = space_from_dict({"params": {"robot.limbs.*.link_lengths_m.1": [0.5, 0.6]}})
    [(name, spec)] = space.robots_for({"robot.limbs.*.link_lengths_m.1": 0.55})
    assert name.startswith("ypp-") and name == spec.name
    assert {limb.link_lengths_m[1] for limb in spec.limbs} == {0.55}


@pytest.mark.slow
def test_tiny_real_grid(tmp_path):
    space = space_from_dict(
        {
            "strategy": "grid",
            "courses": [0],
            "distance_m": 0.6,
            "objectives": ["mechanical_work", "traversal_time"],
            "params": {"max_base_speed_m_s": [0.12, 0.18]},
            "grid_levels": 2,
        }
    )
    outcome = run_search(space, tmp_path, executor=SerialExecutor())
    assert outcome.trials_run == 3  # two points and the paper's baseline
    assert outcome.baseline.successes == 1
    with open(tmp_path / "points.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["id"] for r in rows] == ["baseline", "p00000", "p00001"]
    fast, slow = float(rows[2]["traversal_time"]), float(rows[1]["traversal_time"])
    assert fast < slow  # a faster base traverses sooner
    assert any(r["pareto"] == "True" for r in rows)
    assert (tmp_path / "pareto.png").stat().st_size > 1000
    again = run_search(space, tmp_path, executor=SerialExecutor())
    assert again.trials_run == 0  # every trial is in the ledger


CALLS: list[tuple] = []


def fake_trial(job: dict) -> dict:
    """Objectives from the gait: work grows with speed, time falls with it."""
    CALLS.append((job["condition"], job["course_seed"], job["params"]["max_base_speed_m_s"]))
    v = job["params"]["max_base_speed_m_s"]
    return {
        "robot": job["robot_name"],
        "condition": job["condition"],
        "course_seed": job["course_seed"],
        "success": True,
        "failure_reason": None,
        "metrics": {"mechanical_work": 100.0 * v + job["course_seed"], "traversal_time": 1.0 / v},
    }


def test_optuna_resumes_after_a_kill(tmp_path):
    table = {
        "strategy": "optuna",
        "name": "resume",
        "samples": 4,
        "courses": [0, 1],
        "objectives": ["mechanical_work", "traversal_time"],
        "params": {"max_base_speed_m_s": [0.05, 0.3]},
    }
    CALLS.clear()
    run_search(space_from_dict(table), tmp_path, executor=SerialExecutor(), trial_fn=fake_trial)
    assert len(CALLS) == 2 * (4 + 1)  # four points and the baseline, two courses each
    # a kill in the middle of a point: its trial stays RUNNING, one course done
    study = optuna.load_study(study_name="resume", storage=f"sqlite:///{tmp_path / OPTUNA_FILE}")
    cut = study.ask()
    speed = cut.suggest_float("max_base_speed_m_s", 0.05, 0.3)
    job_done = next(c for c in CALLS if c[0] == "p00000")
    assert job_done  # (the ledger holds the finished points' trials)
    CALLS.clear()
    run_search(
        space_from_dict({**table, "samples": 6}),
        tmp_path,
        executor=SerialExecutor(),
        trial_fn=fake_trial,
    )
    # only new trials ran: the interrupted point again (same values), then one more point
    assert len(CALLS) == 2 * 2
    assert {c[2] for c in CALLS[:2]} == {speed}
    study = optuna.load_study(study_name="resume", storage=f"sqlite:///{tmp_path / OPTUNA_FILE}")
    states = [t.state.name for t in study.trials]
    assert states.count("COMPLETE") == 6 and states.count("FAIL") == 1
