"""Trial jobs of a study, their content-hash keys, and their random streams.

A job is a plain JSON-serialisable dict (it crosses process boundaries)::

    {"robot_name": "ypp", "robot": RobotSpec.to_dict(), "condition": "baseline",
     "params": GaitParams.to_dict(), "course_seed": 7, "study_seed": 0,
     "wall_time_budget_s": 600.0, "sim_time_budget_s": 400.0}

A condition with disturbances adds ``"disturbance": [{...}, ...]`` (the plain specs);
the trial draws them from ``SeedSequence([study_seed, course_seed, ...])``
(``microgait.disturbances.sampling``), which is what gives the study seed its effect.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import json
from collections.abc import Mapping
from typing import Any

import numpy as np

from microgait import __version__
from microgait.constants import TRAVERSAL_M
from microgait.robots.builtin import load_robot
from microgait.study.config import StudyDefinition

#: Packages whose versions enter every trial key (a new version re-runs the study).
KEY_PACKAGES = ("microgait", "mujoco", "numpy")

Job = dict[str, Any]


def expand_jobs(study: StudyDefinition) -> list[Job]:
    """Every trial of the study, ordered by robot, then condition, then course.

    Raises:
        ConfigError: a robot file that no longer loads.
    """
    jobs: list[Job] = []
    for ref in study.robots:
        spec = load_robot(ref)
        robot = spec.to_dict()
        for condition in study.conditions:
            params = condition.params.to_dict()
            extra = (
                {"disturbance": condition.disturbance.to_list()} if condition.disturbance else {}
            )
            for course_seed in study.courses:
                jobs.append(
                    {
                        "robot_name": spec.name,
                        "robot": robot,
                        "condition": condition.name,
                        "params": params,
                        "course_seed": course_seed,
                        "study_seed": study.seed,
                        "wall_time_budget_s": study.wall_time_budget_s,
                        "sim_time_budget_s": study.sim_time_budget_s,
                        "traversal_m": study.traversal_m,
                        **extra,
                    }
                )
    return jobs


def job_label(job: Mapping[str, Any]) -> tuple[str, str, int]:
    """(robot, condition, course seed): unique within one study."""
    return (job["robot_name"], job["condition"], int(job["course_seed"]))


def current_versions() -> dict[str, str]:
    """Versions of the packages that enter the trial keys (read without importing mujoco)."""
    versions = {"microgait": __version__, "numpy": np.__version__}
    try:
        versions["mujoco"] = importlib.metadata.version("mujoco")
    except importlib.metadata.PackageNotFoundError:
        versions["mujoco"] = "not installed"
    return {name: versions[name] for name in KEY_PACKAGES}


def canonical_json(value: Any) -> str:
    """Sorted keys, no whitespace, ASCII, no NaN: the same value always gives the same text."""
    return json.dumps(
        value, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False
    )


def trial_key(job: Mapping[str, Any], versions: Mapping[str, str]) -> str:
    """Content hash of a trial: sha256 of the canonical JSON of what determines its result.

    The key covers the robot spec, the gait parameters, the course and study seeds, the
    simulated-time budget and the versions of microgait, mujoco and numpy. It leaves out
    the condition and robot *labels* (renaming re-runs nothing) and the wall-clock budget
    (a resource limit of the machine, not a parameter of the trial). A job's disturbances
    enter the key when it has any (an undisturbed trial keeps the key it always had).
    """
    payload = {
        "robot": job["robot"],
        "params": job["params"],
        "course_seed": int(job["course_seed"]),
        "study_seed": int(job["study_seed"]),
        "sim_time_budget_s": float(job["sim_time_budget_s"]),
        "traversal_m": float(job.get("traversal_m", TRAVERSAL_M)),
        "versions": {name: versions[name] for name in KEY_PACKAGES},
    }
    if job.get("disturbance"):
        payload["disturbance"] = job["disturbance"]
    return hashlib.sha256(canonical_json(payload).encode("ascii")).hexdigest()


def trial_seed_sequence(course_seed: int, study_seed: int) -> np.random.SeedSequence:
    """Root of a trial's random streams (spawn children for independent streams).

    ``SeedSequence(entropy=study_seed, spawn_key=(course_seed,))``: the same for every robot
    and condition on a course (common random numbers keep the pairing tight), independent
    across courses and study seeds. The course geometry itself comes from the course seed
    alone (``courses.handrails.course_rng``), so every study sees the same courses.
    """
    return np.random.SeedSequence(entropy=int(study_seed), spawn_key=(int(course_seed),))
