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

Errors: every invalid input (an unknown robot, condition or gait parameter, a bad value)
raises :class:`~microgait.errors.ConfigError` naming the field; a trial that fails is a
result (``result.success`` is False, ``result.failure_reason`` says why), not an error.
"""

from __future__ import annotations

import difflib
from pathlib import Path
from typing import TYPE_CHECKING, Any

from microgait.constants import TRAVERSAL_M
from microgait.errors import ConfigError

if TYPE_CHECKING:
    from microgait.courses.anchors import Course
    from microgait.disturbances import Disturbances
    from microgait.execution.result import TrialResult
    from microgait.execution.scene import Scene
    from microgait.execution.trial import TrialRunner
    from microgait.planning.gait import GaitParams
    from microgait.planning.stride import StanceState, StridePlan
    from microgait.robots.spec import RobotSpec
    from microgait.study.config import StudyDefinition
    from microgait.study.runner import StudySummary

__all__ = [
    "RECORD_EVERY_STEPS",
    "analyse_stance",
    "build_scene",
    "conditions",
    "gait_params",
    "load_robot",
    "plan_stride",
    "run_study",
    "run_trial",
    "runner_for",
    "trial_runner",
]

#: Simulation steps between two samples of a recorded series (10 steps of 1 ms: 100 Hz).
RECORD_EVERY_STEPS = 10


def load_robot(robot: str | Path | RobotSpec) -> RobotSpec:
    """A robot spec from a built-in name, a TOML file, or a spec (returned as it is).

    Args:
        robot: ``"ypp"`` or ``"rpp"`` (Table I of the paper), the path of a robot TOML
            file (a copy of ``microgait.robots.builtin_path("ypp")`` to edit), or a
            :class:`~microgait.robots.spec.RobotSpec`.

    Raises:
        ConfigError: unknown name, missing file or invalid spec (the field is named).
    """
    from microgait.robots import load_robot as load
    from microgait.robots.spec import RobotSpec

    if isinstance(robot, RobotSpec):
        return robot
    if isinstance(robot, Path):
        robot = str(robot)
    if not isinstance(robot, str):
        raise ConfigError("robot", f"must be a name, a TOML path or a RobotSpec, got {robot!r:.60}")
    return load(robot)


def conditions(n_limbs: int | None = None) -> dict[str, dict[str, Any]]:
    """Gait conditions: name -> the gait parameters it changes from the baseline.

    ``baseline`` changes nothing; each other condition changes one thing (methods.tex):
    ``{"baseline": {}, "amble": {"swing_order": "amble"}, ...}``. A fresh copy each call.

    Args:
        n_limbs: None for the paper's eight (a quadruped study's conditions); a limb
            count for every named condition that applies to such a robot (a hexapod has
            ``tripod``, ``ripple`` and ``wave`` and no ``amble`` or ``trot``).
    """
    from microgait.planning.gait import CONDITIONS, conditions_for

    if n_limbs is not None:
        return conditions_for(n_limbs)
    return {name: dict(changes) for name, changes in CONDITIONS.items()}


def gait_params(condition: str = "baseline", **gait_overrides: Any) -> GaitParams:
    """The gait parameters of a condition with some fields changed.

    Args:
        condition: a name of :func:`conditions`.
        **gait_overrides: :class:`~microgait.planning.gait.GaitParams` fields, e.g.
            ``stride_length_m=0.4`` (typed values: numbers, ``"opt"``, booleans).

    Raises:
        ConfigError: an unknown condition, an unknown field (``gait.<key>``, listing the
            valid ones) or an invalid value (``gait.<field>``).
    """
    from microgait.planning.gait import condition_params

    check_gait_keys(gait_overrides, "gait")
    return condition_params(condition, gait_overrides)


def check_gait_keys(keys: Any, prefix: str) -> None:
    """Raise a ConfigError ``<prefix> <key>`` for the first key that is no GaitParams field,
    with the closest field names and the full list of valid ones."""
    from microgait.planning.gait import GaitParams

    fields = list(GaitParams.model_fields)
    for key in keys:
        if key not in fields:
            close = difflib.get_close_matches(str(key), fields, n=1)
            hint = f"did you mean {close[0]}? " if close else ""
            separator = "." if prefix == "gait" else " "
            raise ConfigError(
                f"{prefix}{separator}{key}",
                f"unknown gait parameter ({hint}valid keys: {', '.join(fields)})",
            )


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


def disturbances(value: Disturbances | str | Path | dict | list | None) -> Disturbances | None:
    """Disturbances from a disturbance TOML file, a ``[disturbance]`` table as a dict, a
    list of them, or :class:`~microgait.disturbances.Disturbances` (None: none).

    Raises:
        ConfigError: naming the file or the field.
    """
    from microgait.disturbances import load_disturbances, parse_disturbances

    if value is None:
        return None
    if isinstance(value, (str, Path)):
        return load_disturbances(value) or None
    return parse_disturbances(value) or None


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
        study_seed=_study_seed(study_seed),
    )
    return TrialRunner(load_robot(robot), course_seed, gait, condition, options)


def _study_seed(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise ConfigError("study_seed", f"must be a non-negative integer, got {value!r}")
    return value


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


def plan_stride(
    robot: str | Path | RobotSpec,
    course_seed: int,
    stance: StanceState | None = None,
    condition: str = "baseline",
    **gait_overrides: Any,
) -> StridePlan:
    """One stride's plan through the three planning layers and the plan modification module.

    Args:
        robot: ``"ypp"``, ``"rpp"``, a robot TOML path or a ``RobotSpec``.
        course_seed: the course the stance stands on.
        stance: where the stride starts. None: the trial's start stance on this course.
            A later stance is ``runner.stance`` of a :func:`trial_runner` after some
            ``runner.stride()`` calls (its grasps as measured in the simulation); or
            build a :class:`~microgait.planning.stride.StanceState` yourself: base
            position (3,) [m] and rotation (3, 3) in the world, per limb a
            :class:`~microgait.planning.stride.LimbContact` (anchor of the course,
            gripper position and rotation), and the joint targets (6 per limb) [rad].
        condition: a gait condition (:func:`conditions`).
        **gait_overrides: gait parameters to change.

    Returns:
        The :class:`~microgait.planning.stride.StridePlan`: ``schedule`` (swing order,
        windows), ``base`` (trajectory), ``swings`` (per limb, five stages), ``targets``
        (anchors), ``times`` and ``q`` (joint targets at the planning rate) and
        ``modifications``.

    Raises:
        PlanningFailure: no feasible stride (``reason`` and ``detail`` say why).
        ConfigError: bad robot, condition or gait parameter.
    """
    runner = trial_runner(robot, course_seed, condition, record=False, **gait_overrides)
    return runner.planner.plan(runner.stance if stance is None else stance)


def build_scene(
    robot: str | Path | RobotSpec,
    course: int | Course,
    condition: str = "baseline",
    **gait_overrides: Any,
) -> Scene:
    """The MuJoCo world of a trial: the robot grasping the start of the course.

    Args:
        robot: ``"ypp"``, ``"rpp"``, a robot TOML path or a ``RobotSpec``.
        course: a course seed or a :class:`~microgait.courses.anchors.Course`.
        condition, gait_overrides: the gait (its base height, stance length, grasp yaw
            and limb collisions shape the start stance).

    Returns:
        A :class:`~microgait.execution.scene.Scene`: ``model`` (``mujoco.MjModel``),
        ``spec`` (``mujoco.MjSpec``; ``spec.to_xml()`` is the MJCF), ``index`` (the
        robot's ids and addresses in the model) and ``new_data()`` (an ``MjData`` at the
        start stance, grippers on).
    """
    from microgait.courses import Course, generate_course
    from microgait.execution.scene import build_scene as build

    gait = gait_params(condition, **gait_overrides)
    world = course if isinstance(course, Course) else generate_course(course)
    return build(
        load_robot(robot),
        world,
        gait.base_height_m,
        gait.stance_length_m,
        gait.grasp_yaw,
        gait.limb_collisions,
    )


def analyse_stance(stance: dict[str, Any] | str | Path) -> dict[str, Any]:
    """Analyse a stance by hand, as ``microgait wrench --input FILE`` does.

    Args:
        stance: a stance description (a dict, or the path of its JSON file): its
            ``contacts`` (position and normal of each), optional ``friction``,
            ``push_force``, ``grasp_force``, ``directions``, ``wrench`` and ``weights``
            (schema: :mod:`microgait.wrench.stance_file`).

    Returns:
        ``n_contacts``, the support functions of the feasible wrench set
        (``force_support`` [N], ``torque_support`` [N m] along ``directions``), the
        contact configuration score of Eq. (2) (``score``: total, a, s, b [J]) and, when a
        ``wrench`` is given, ``contains`` (Eq. (1)) and ``margin`` [N].

    Raises:
        ConfigError: an invalid field, named.
    """
    from microgait.wrench import analyse_stance as analyse
    from microgait.wrench import load_stance_file

    if isinstance(stance, (str, Path)):
        stance = load_stance_file(stance)
    return analyse(stance)


def run_study(
    study: str | Path | StudyDefinition,
    out_dir: str | Path,
    *,
    robots: str | list[str] | None = None,
    conditions: str | list[str] | None = None,
    courses: str | None = None,
    workers: int | None = None,
    progress: bool = True,
    correction: str = "none",
    force: bool = False,
) -> StudySummary:
    """Run a design study (resumable) and write its report, as ``microgait study`` does.

    Args:
        study: ``"quick"`` (2 courses, both robots, all conditions, 2 m), ``"paper"``
            (100 courses x 2 robots x 8 conditions, 10 m), a study TOML path, or a
            :class:`~microgait.study.config.StudyDefinition`.
        out_dir: the study folder: ``trials.sqlite`` (the ledger), ``trials.csv``,
            ``trials.parquet`` (with pyarrow, the ``[data]`` extra), ``report.md``, ...
            Run again into the same folder, only missing trials run.
        robots: only these robots (``"ypp,rpp"`` or a list).
        conditions: only these conditions (``"baseline,amble"`` or a list).
        courses: course seeds as a half-open range ``"A:B"``.
        workers: worker processes (default: all cores).
        progress: a progress bar on a terminal, a line now and then in a log.
        correction: the report's multiple-comparison correction: ``none``, ``holm``, ``bh``.
        force: write into a non-empty folder that is not a study.

    Returns:
        A :class:`~microgait.study.runner.StudySummary` (counts, failures by reason,
        report files). Read the trials with ``pandas.read_parquet(out_dir / "trials.parquet")``
        or ``pandas.read_csv(out_dir / "trials.csv")``.
    """
    from microgait.study.config import apply_overrides, default_study, load_study, quick_study
    from microgait.study.runner import run_study as run

    if isinstance(study, str) and study in ("quick", "paper"):
        definition = quick_study() if study == "quick" else default_study()
        config_path = None
    elif isinstance(study, (str, Path)):
        definition, config_path = load_study(study), Path(study)
    else:
        definition, config_path = study, None
    definition = apply_overrides(
        definition, robots=robots, conditions=conditions, courses=courses, workers=workers
    )
    return run(
        definition,
        out_dir,
        workers=workers,
        progress=progress,
        correction=correction,
        force=force,
        config_path=config_path,
    )
