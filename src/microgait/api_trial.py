"""A trial through the API: run whole, or stepped stride by stride.

:func:`run_trial` runs one; :func:`trial_runner` (gait by condition and overrides) and
:func:`runner_for` (a built ``GaitParams``) give the
:class:`~microgait.execution.trial.TrialRunner` to step yourself. The CLI's ``microgait
trial`` builds its runner with :func:`runner_for` too, so both run the same trial.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from microgait.api_inputs import check_study_seed, disturbances, gait_params, load_robot
from microgait.constants import TRAVERSAL_M
from microgait.errors import ConfigError

if TYPE_CHECKING:
    from microgait.disturbances import Disturbances
    from microgait.execution.result import TrialResult
    from microgait.execution.trial import TrialRunner
    from microgait.planning.gait import GaitParams
    from microgait.robots.spec import RobotSpec

#: Simulation steps between two samples of a recorded series (10 steps of 1 ms: 100 Hz).
RECORD_EVERY_STEPS = 10


def trial_runner(
    robot: str | Path | RobotSpec,
    course_seed: int,
    condition: str = "baseline",
    *,
    strides: int | None = None,
    distance_m: float = TRAVERSAL_M,
    record: bool = True,
    disturbance: Disturbances | str | Path | dict | list | None = None,
    study_seed: int = 0,
    **gait_overrides: Any,
) -> TrialRunner:
    """A trial ready to run whole (``runner.run()``) or stride by stride.

    Takes the arguments of :func:`run_trial`. Use it to step a trial yourself::

        runner = microgait.trial_runner("ypp", 0, strides=3)
        while runner.stride():          # plan the next stride and execute it
            print(runner.strides, runner.stance.base_position)
        result = runner.result()

    ``runner.stance`` (a :class:`~microgait.planning.stride.StanceState`) is where the
    next stride starts: the input of :func:`plan_stride`.
    """
    gait = gait_params(condition, **gait_overrides)
    return runner_for(
        robot,
        course_seed,
        gait,
        condition,
        strides=strides,
        distance_m=distance_m,
        record=record,
        disturbance=disturbance,
        study_seed=study_seed,
    )


def runner_for(
    robot: str | Path | RobotSpec,
    course_seed: int,
    gait: GaitParams,
    condition: str = "custom",
    *,
    strides: int | None = None,
    distance_m: float = TRAVERSAL_M,
    record: bool = True,
    disturbance: Disturbances | str | Path | dict | list | None = None,
    study_seed: int = 0,
) -> TrialRunner:
    """:func:`trial_runner` with the gait parameters already built (a ``GaitParams``;
    ``condition`` is then only the name the result carries)."""
    from microgait.execution.trial import TrialOptions, TrialRunner

    if strides is not None and (
        isinstance(strides, bool) or not isinstance(strides, int) or strides < 1
    ):
        raise ConfigError("strides", f"must be a positive integer or None, got {strides!r}")
    if (
        isinstance(distance_m, bool)
        or not isinstance(distance_m, (int, float))
        or not distance_m > 0
    ):
        raise ConfigError("distance_m", f"must be a positive number, got {distance_m!r}")
    options = TrialOptions(
        max_strides=strides,
        traversal_m=float(distance_m),
        record_every=RECORD_EVERY_STEPS if record else 0,
        disturbance=disturbances(disturbance),
        study_seed=check_study_seed(study_seed),
    )
    return TrialRunner(load_robot(robot), course_seed, gait, condition, options)


def run_trial(
    robot: str | Path | RobotSpec,
    course_seed: int,
    condition: str = "baseline",
    *,
    strides: int | None = None,
    distance_m: float = TRAVERSAL_M,
    record: bool = True,
    disturbance: Disturbances | str | Path | dict | list | None = None,
    study_seed: int = 0,
    **gait_overrides: Any,
) -> TrialResult:
    """Run one trial: plan stride by stride and execute at 1 kHz until the base advanced
    ``distance_m`` (or ``strides`` strides ran, or a failure ended it).

    Args:
        robot: ``"ypp"``, ``"rpp"``, a robot TOML path or a ``RobotSpec``.
        course_seed: the handrail course (:func:`~microgait.courses.generate_course`).
        condition: a gait condition (:func:`conditions`).
        strides: stop after this many strides; the outcome is then
            ``completed_strides``, not a traversal (None: go the distance).
        distance_m: the traversal distance [m] (the paper's 10 m).
        record: keep the time series (``result.series``, 100 Hz); off, trials run a
            little faster and ``result.series`` is None.
        disturbance: W_others (docs/disturbances.md): a disturbance TOML file, a
            ``[disturbance]`` table as a dict (or a list of them); the log is
            ``result.disturbances``.
        study_seed: with ``course_seed``, the seed of the disturbances' random draws.
        **gait_overrides: gait parameters to change, e.g. ``stride_length_m=0.4``.

    Returns:
        The :class:`~microgait.execution.result.TrialResult`: ``success`` and ``outcome``
        (``traversed``, ``completed_strides`` or ``failed`` with ``failure_reason``),
        ``metrics`` (units in ``result.units`` and docs/metrics.md), ``modifications``
        (the plan modification module's changes) and ``series``.

    Raises:
        ConfigError: an unknown robot, condition or gait parameter, or a bad value.
        KinematicsError: the robot cannot stand at the start of the course with this
            gait (base height and stance length out of reach).
    """
    return trial_runner(
        robot,
        course_seed,
        condition,
        strides=strides,
        distance_m=distance_m,
        record=record,
        disturbance=disturbance,
        study_seed=study_seed,
        **gait_overrides,
    ).run()
