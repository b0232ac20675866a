"""The study's trial function: a job (plain data) in, a result (plain data) out."""

from __future__ import annotations

from typing import Any

from microgait.constants import TRAVERSAL_M
from microgait.execution.options import TrialOptions


def run_trial_job(job: dict[str, Any]) -> dict[str, Any]:
    """Run a study job (a plain dict, see :mod:`microgait.study.jobs`) and return its result.

    The job carries the robot spec as data, the gait parameters, the course seed and the
    budgets; the result is ``TrialResult.to_dict()``.
    """
    from microgait.disturbances import parse_disturbances
    from microgait.planning.gait import gait_from_dict
    from microgait.robots.spec import robot_from_dict

    robot = robot_from_dict(job["robot"])
    gait = gait_from_dict(job["params"])
    options = TrialOptions(
        wall_time_budget_s=job.get("wall_time_budget_s"),
        sim_time_budget_s=job.get("sim_time_budget_s"),
        max_strides=job.get("max_strides"),
        traversal_m=float(job.get("traversal_m", TRAVERSAL_M)),
        disturbance=parse_disturbances(job["disturbance"]) if job.get("disturbance") else None,
        study_seed=int(job.get("study_seed", 0)),
    )
    from microgait.execution.trial import run_trial

    result = run_trial(
        robot, int(job["course_seed"]), gait, job.get("condition", "custom"), options
    )
    out = result.to_dict()
    out["robot"] = job.get("robot_name", out["robot"])
    return out
