"""Look without running a trial: one stride's plan, a trial's start scene, a stance.

:func:`plan_stride` plans one stride through the three planning layers and the plan
modification module; :func:`build_scene` builds the MuJoCo world of a trial's start;
:func:`analyse_stance` analyses a stance's feasible wrench set by hand (Eq. (1), (2)).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from microgait.api_inputs import gait_params, load_robot
from microgait.api_trial import trial_runner

if TYPE_CHECKING:
    from microgait.courses.anchors import Course
    from microgait.execution.scene import Scene
    from microgait.planning.stride import StanceState, StridePlan
    from microgait.robots.spec import RobotSpec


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
        condition: a gait condition (:func:`~microgait.api_inputs.conditions`); the gait's
            base height, stance length, grasp yaw and limb collisions shape the start
            stance.
        **gait_overrides: gait parameters to change.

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
