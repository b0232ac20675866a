"""The public Python API: a trial, a robot, a course, a stride plan, a scene, a stance, a study.

Everything here is also importable from :mod:`microgait` itself::

    import microgait

    result = microgait.run_trial("ypp", course_seed=0, strides=2)
    print(result.outcome, result.metrics["wb_force_rms"], result.units["wb_force_rms"])
    result.series["time"], result.series["margin"]          # numpy arrays, one per signal
    result.series.to_dataframe()                            # pandas (the [data] extra)

The command line calls the same functions (``microgait trial`` is :func:`trial_runner`
plus video, viewer and file outputs). Heavy modules (MuJoCo, the planner, the study) are
imported when a function first needs them, so ``import microgait`` stays light.

The functions live by concept in neighbouring modules, all re-exported here:
:mod:`microgait.api_inputs` (robot, conditions, gait parameters, disturbances),
:mod:`microgait.api_trial` (a trial, whole or stepped), :mod:`microgait.api_inspect` (a
stride's plan, a scene, a stance) and :mod:`microgait.api_study` (a design study).

Errors: every invalid input (an unknown robot, condition or gait parameter, a bad value)
raises :class:`~microgait.errors.ConfigError` naming the field; a trial that fails is a
result (``result.success`` is False, ``result.failure_reason`` says why), not an error.
"""

from __future__ import annotations

from microgait.api_inputs import (
    check_gait_keys,
    check_study_seed,
    conditions,
    disturbances,
    gait_params,
    load_robot,
)
from microgait.api_inspect import analyse_stance, build_scene, plan_stride
from microgait.api_study import run_study
from microgait.api_trial import RECORD_EVERY_STEPS, run_trial, runner_for, trial_runner

__all__ = [
    "RECORD_EVERY_STEPS",
    "analyse_stance",
    "build_scene",
    "check_gait_keys",
    "check_study_seed",
    "conditions",
    "disturbances",
    "gait_params",
    "load_robot",
    "plan_stride",
    "run_study",
    "run_trial",
    "runner_for",
    "trial_runner",
]
