"""Limbs of any layout: the spec's rules (each refusal names the field and states the
rule), the MuJoCo model of 4- to 7-joint limbs against the closed-form FK, and a custom
5-joint robot with a non-spherical wrist that plans and walks."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pytest

from microgait.errors import ConfigError
from microgait.execution.trial import TrialOptions, TrialRunner
from microgait.kinematics.limb import LimbKinematics
from microgait.planning.gait import condition_params
from microgait.robots import load_robot, robot_from_dict
from microgait.robots.builtin import ALL_BUILTIN_ROBOTS
from microgait.robots.mjcf import RobotIndex, robot_model_spec
from microgait.robots.spec import load_robot_toml

YPP5 = Path(__file__).parent / "ypp5.toml"


def _ypp() -> dict[str, Any]:
    return copy.deepcopy(load_robot("ypp").to_dict())


def _refusal(data: dict[str, Any]) -> ConfigError:
    with pytest.raises(ConfigError) as error:
        robot_from_dict(data)
    return error.value


def _every_limb(data: dict[str, Any], **changes: Any) -> dict[str, Any]:
    for limb in data["limbs"]:
        limb.update(copy.deepcopy(changes))
    return data


def test_joint_counts_outside_four_to_eight_state_the_rule() -> None:
    for count in (3, 9):
        data = _ypp()
        joints = data["limbs"][0]["joints"]
        data["limbs"][0]["joints"] = (joints * 2)[:count]
        error = _refusal(data)
        assert error.field == "limbs.0.joints"
        assert "4 to 8 joints" in error.message and f"got {count}" in error.message


def test_a_five_joint_limb_without_its_layout_is_told_the_rules() -> None:
    data = _ypp()
    data["limbs"][1]["joints"] = data["limbs"][1]["joints"][:5]
    error = _refusal(data)
    assert error.field == "limbs.1.joints"
    assert "link_joints" in error.message and "[2, 3, 6]" in error.message
    assert "5-joint limb is solved numerically for the gripper centre" in error.message
    data = _ypp()
    data["limbs"][0]["link_lengths_m"] = [0.676, 0.806, 0.1, 0.1]
    assert _refusal(data).field == "limbs.0.link_lengths_m"


@pytest.mark.parametrize(
    "link_joints, rule",
    [
        ([2, 3], "one entry per link"),
        ([3, 2, 6], "must increase strictly"),
        ([2, 3, 5], "carried by the last joint, 6"),
    ],
)
def test_link_joints_rules(link_joints: list[int], rule: str) -> None:
    error = _refusal(_every_limb(_ypp(), link_joints=link_joints))
    assert error.field == "limbs.0.link_joints" and rule in error.message


def test_coaxial_neighbours_and_rank_deficient_layouts_are_refused() -> None:
    data = _ypp()
    for limb in data["limbs"]:
        limb["joints"][1]["axis"] = "yaw"  # joints 1-2 on one line at the hip
    error = _refusal(data)
    assert error.field == "limbs.0.joints" and "joints 1 and 2 both turn about yaw" in error.message
    data = _every_limb(_ypp(), link_lengths_m=[0.676, 0.806, 0.1, 0.1], link_joints=[2, 3, 4, 5])
    for limb in data["limbs"]:
        limb["joints"] = limb["joints"][:3] + [
            dict(limb["joints"][4], axis="pitch"),
            dict(limb["joints"][4], axis="pitch"),
        ]  # every axis after the hip yaw parallel: the normal cannot leave the limb's plane
    error = _refusal(data)
    assert error.field == "limbs.0.joints" and "only 4 independent motions" in error.message


def test_posture_rules() -> None:
    error = _refusal(_every_limb(_ypp(), posture_deg=[0.0] * 5))
    assert error.field == "limbs.0.posture_deg" and "one angle per joint (6)" in error.message
    error = _refusal(_every_limb(_ypp(), posture_deg=[0.0, 0.0, 0.0, 0.0, 0.0, 0.0]))
    assert error.field == "limbs.0.posture_deg" and "outside its range" in error.message
    error = _refusal(_every_limb(_ypp(), posture_weights=[0.0] * 6))
    assert error.field == "limbs.0.posture_weights"


def test_the_papers_robots_keep_their_form() -> None:
    """New optional fields stay out of a robot's dict (its content hash) while unset."""
    for name in ("ypp", "rpp"):
        robot = load_robot(name)
        for limb in robot.to_dict()["limbs"]:
            assert not {"link_joints", "posture_deg", "posture_weights"} & set(limb)
        assert all(limb.has_closed_form_ik for limb in robot.limbs)
        assert robot_from_dict(robot.to_dict()) == robot


@pytest.mark.parametrize("name", [*ALL_BUILTIN_ROBOTS, str(YPP5)])
def test_the_mujoco_model_matches_the_closed_form_fk(name: str) -> None:
    robot = load_robot(name)
    model = robot_model_spec(robot).compile()
    index = RobotIndex.of(model, robot)
    assert len(index.qpos_limb) == robot.n_joints == len(index.motor)
    data = mujoco.MjData(model)
    kins = [LimbKinematics(limb) for limb in robot.limbs]
    rng = np.random.default_rng(4)
    for _ in range(5):
        q = np.concatenate([rng.uniform(k.lower, k.upper) for k in kins])
        data.qpos[index.qpos_limb] = q
        mujoco.mj_kinematics(model, data)
        for k, (kin, cols) in enumerate(zip(kins, robot.joint_slices())):
            p, R = kin.forward(q[cols])
            assert np.allclose(data.site_xpos[index.ee_site[k]], p, atol=1e-10)
            assert np.allclose(data.site_xmat[index.ee_site[k]].reshape(3, 3), R, atol=1e-10)
    assert float(model.body_mass.sum()) == pytest.approx(robot.total_mass_kg, abs=1e-9)


def test_a_five_joint_non_spherical_robot_plans_and_walks_two_strides() -> None:
    robot = load_robot_toml(YPP5)
    assert not robot.limbs[0].has_closed_form_ik
    runner = TrialRunner(
        robot, 0, condition_params("baseline"), "baseline", TrialOptions(max_strides=2)
    )
    result = runner.run()
    assert result.strides == 2 and result.failure_reason is None, result.failure_detail
    assert result.distance_m > 1.0
