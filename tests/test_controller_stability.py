"""The controller stability check (microgait.control.stability) on the built-ins.

Against the realised gain measured by finite differences through ``mj_forward``
(``tests/test_ypp7_control_stability.py``): with no constraint acting that gain is the
floating-base Schur complement's to 1e-4, with the grasps on it is the held grippers' to
2 %; ypp, rpp and ypp7 are stable at the baseline gains with two limbs in swing, ypp7's
former elbow-roll layout (the roll's actuator at the knee end of link 1) is not and gets
a warning naming the largest stable K_D; the free-base K_D limit is where a released
stance starts to chatter; a trial runs the check once at its start stance and keeps its
gains.
"""

from __future__ import annotations

import functools
import logging
import tomllib
from typing import Any

import mujoco
import numpy as np
import pytest
from test_ypp7_control_stability import _realised_gain, kicked_torque_rms

from microgait.control.computed_torque import ControlGains
from microgait.control.stability import (
    check_controller_stability,
    controller_stability,
    realised_gain_eigenvalues,
    stability_margin,
    stable_kd_limit,
)
from microgait.courses import generate_course
from microgait.execution.scene import Scene, build_scene
from microgait.execution.trial import TrialRunner
from microgait.planning.gait import condition_params
from microgait.robots import builtin_path, load_robot, robot_from_dict

pytestmark = pytest.mark.slow  # ~8 s: four scenes

GAIT = condition_params("baseline")
GAINS = ControlGains(GAIT.kp_per_s2, GAIT.kd_per_s)


def _elbow_roll_ypp7() -> dict[str, Any]:
    """ypp7 as first built: the roll at the knee end of link 1 (link 1 by the hip pitch)."""
    data = tomllib.loads(builtin_path("ypp7").read_text())
    data["limb_defaults"]["link_joints"] = [2, 4, 7]
    data["name"] = "ypp7_elbow_roll"
    return data


@functools.cache
def _scene(robot: str) -> Scene:
    spec = robot_from_dict(_elbow_roll_ypp7()) if robot == "ypp7_elbow_roll" else load_robot(robot)
    return build_scene(
        spec,
        generate_course(0),
        GAIT.base_height_m,
        GAIT.stance_length_m,
        GAIT.grasp_yaw,
        GAIT.limb_collisions,
    )


def _released(scene: Scene) -> mujoco.MjData:
    data = scene.new_data()
    data.ctrl[scene.index.adhesion] = 0.0
    mujoco.mj_forward(scene.model, data)
    return data


def test_the_elbow_roll_layout_differs_from_the_shoulder_only_in_link_1s_carrier() -> None:
    old = robot_from_dict(_elbow_roll_ypp7()).limbs[0]
    new = load_robot("ypp7").limbs[0]
    assert (old.link_carriers, new.link_carriers) == ((2, 4, 7), (3, 4, 7))
    assert old.joints == new.joints and old.link_lengths_m == new.link_lengths_m


@pytest.mark.parametrize("robot", ["ypp", "rpp", "ypp7", "ypp7_elbow_roll"])
def test_eigenvalues_are_the_free_base_realised_gains(robot: str) -> None:
    # no constraint acting (grasps and contacts off), the finite-difference realised gain
    # is the Schur complement's
    scene = _scene(robot)
    lam = realised_gain_eigenvalues(scene.model, scene.new_data(), scene.index.dof_limb)
    flags = scene.model.opt.disableflags
    scene.model.opt.disableflags = flags | mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    try:
        a = _realised_gain(scene, grasp=0.0)
    finally:
        scene.model.opt.disableflags = flags
    measured = np.sort(np.linalg.eigvals(a).real)
    np.testing.assert_allclose(lam, measured, rtol=1e-4, atol=1e-4)
    assert lam[0] > 1.0 - 1e-9


# lambda_max with the grasps held (the colleague's finite differences, fdfca96), and the
# stability verdict at the baseline gains, two limbs in swing (opt's swing pairs)
EXPECTED = {
    "ypp": (2.78, True),
    "rpp": (1.92, True),
    "ypp7": (2.60, True),
    "ypp7_elbow_roll": (3.88, False),
}


@pytest.mark.parametrize("robot", sorted(EXPECTED))
def test_held_grippers_are_the_grasps(robot: str) -> None:
    # every gripper held as a point: the finite-difference gain through MuJoCo's soft
    # grasps within 2 %
    scene = _scene(robot)
    idx = scene.index
    lam = realised_gain_eigenvalues(scene.model, scene.new_data(), idx.dof_limb, idx.gripper_body)
    held = float(np.max(np.linalg.eigvals(_realised_gain(scene)).real))
    assert held == pytest.approx(EXPECTED[robot][0], abs=0.01)
    assert lam[-1] == pytest.approx(held, rel=0.02)


@pytest.mark.parametrize("robot", sorted(EXPECTED))
def test_margin_says_which_robots_are_stable(robot: str) -> None:
    grasped, stable = EXPECTED[robot]
    scene = _scene(robot)
    idx = scene.index
    data = scene.new_data()
    check = controller_stability(scene.model, data, idx.dof_limb, idx.gripper_body, GAINS)
    free = controller_stability(
        scene.model, data, idx.dof_limb, idx.gripper_body, GAINS, free_limbs=idx.n_limbs
    )
    # the more limbs let go, the larger lambda: all held < two in swing < the free base
    assert grasped < check.lambda_max < free.lambda_max
    assert check.free_limbs == 2
    assert check.stable is stable
    assert (check.margin > 1.0) is stable
    assert (GAINS.kd_per_s < check.kd_limit_per_s) is stable
    assert stability_margin(check.lambda_max, GAINS.kp_per_s2, check.kd_limit_per_s, 1e-3) == (
        pytest.approx(1.0)
    )


@pytest.mark.parametrize("robot", ["ypp", "rpp"])
def test_the_kd_limit_is_where_the_released_stance_starts_to_chatter(robot: str) -> None:
    # LF's hip pitch kicked, grippers released, 0.6 s held: 3 % below the limit the
    # stance settles, 3 % above it the period-2 mode grows
    scene = _scene(robot)
    idx = scene.index
    limit = controller_stability(
        scene.model, _released(scene), idx.dof_limb, idx.gripper_body, GAINS, idx.n_limbs
    ).kd_limit_per_s
    low, high = (
        kicked_torque_rms(scene, ControlGains(GAINS.kp_per_s2, kd), grasp=0.0, steps=800)
        for kd in (0.97 * limit, 1.03 * limit)
    )
    assert low < 0.01 and high > 1.0, (robot, limit, low, high)


def test_warning_names_robot_lambda_margin_and_kd(caplog: pytest.LogCaptureFixture) -> None:
    scene = _scene("ypp7_elbow_roll")
    data = scene.new_data()
    with caplog.at_level(logging.WARNING, logger="microgait"):
        check = check_controller_stability(
            scene.model,
            data,
            scene.index.dof_limb,
            scene.index.gripper_body,
            GAINS,
            "ypp7_elbow_roll",
        )
    assert not check.stable
    (record,) = [r for r in caplog.records if r.name == "microgait"]
    text = record.getMessage()
    for part in (
        "ypp7_elbow_roll",
        f"{check.lambda_max:.3g}",
        f"{check.margin:.3g}",
        f"{check.kd_limit_per_s:.4g}",
    ):
        assert part in text, (part, text)


def test_stable_robot_logs_nothing(caplog: pytest.LogCaptureFixture) -> None:
    scene = _scene("ypp")
    with caplog.at_level(logging.WARNING, logger="microgait"):
        check_controller_stability(
            scene.model,
            scene.new_data(),
            scene.index.dof_limb,
            scene.index.gripper_body,
            GAINS,
            "ypp",
        )
    assert not [r for r in caplog.records if r.name == "microgait"]


def test_a_trial_checks_once_and_keeps_its_gains(caplog: pytest.LogCaptureFixture) -> None:
    robot = robot_from_dict(_elbow_roll_ypp7())
    with caplog.at_level(logging.WARNING, logger="microgait"):
        runner = TrialRunner(robot, 0, GAIT, "baseline", scene=_scene("ypp7_elbow_roll"))
    assert not runner.controller_stability.stable
    assert runner.controller.gains == GAINS
    assert len([r for r in caplog.records if "stability limit" in r.getMessage()]) == 1


def test_formulas() -> None:
    assert stability_margin(3.31, 1e4, 600.0, 1e-3) == pytest.approx(4.0 / (3.31 * 1.21))
    assert stable_kd_limit(4.0 / 1.21, 1e4, 1e-3) == pytest.approx(600.0)
    assert stability_margin(2.0, 0.0, 0.0, 1e-3) == float("inf")
