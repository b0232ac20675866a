"""hex6 at the baseline gains is within Eq. (3)'s discrete stability limit.

Eq. (3)'s fastest mode at 1 kHz on hex6 is its six hip pitches swinging against the base's
roll (about x, the travel axis). With the quadrupeds' 0.60 m base width (I_xx = 6.26 kg m²)
``λ_max`` of the realised gain was 3.36-3.89 at the start stance of courses 0-19 (limit
3.31, margin 0.85-0.99); the 0.80 m base of ``hex6.toml`` (I_xx = 10.9 kg m², mounts on
its side edges at y = ±0.40 m, Table I's 200 kg kept) brings it to 2.52-2.82, margin
1.17-1.31. The check is :mod:`microgait.control.stability`'s, with the opt gait's swing
pairs released as a trial runs it.
"""

from __future__ import annotations

import tomllib

import pytest

from microgait.control.computed_torque import ControlGains
from microgait.control.stability import ControllerStability, controller_stability
from microgait.courses import generate_course
from microgait.execution.scene import build_scene
from microgait.planning.coordination import overlap_group_size
from microgait.planning.gait import condition_params
from microgait.robots import builtin_path, load_robot, robot_from_dict
from microgait.robots.spec import RobotSpec

GAIT = condition_params("baseline")
GAINS = ControlGains(GAIT.kp_per_s2, GAIT.kd_per_s)


def _narrow_hex6() -> RobotSpec:
    """hex6 before its base was widened: 0.60 m wide, mounts at y = ±0.30 m."""
    data = tomllib.loads(builtin_path("hex6").read_text())
    data["base"]["size_m"][1] = 0.60
    for limb in data["limbs"]:
        limb["mount_position_m"][1] = 0.30 if limb["side"] == "left" else -0.30
    data["name"] = "hex6_narrow"
    return robot_from_dict(data)


def _start_stance_stability(robot: RobotSpec, course: int) -> ControllerStability:
    scene = build_scene(
        robot,
        generate_course(course),
        GAIT.base_height_m,
        GAIT.stance_length_m,
        GAIT.grasp_yaw,
        GAIT.limb_collisions,
    )
    idx = scene.index
    return controller_stability(
        scene.model,
        scene.new_data(),
        idx.dof_limb,
        idx.gripper_body,
        GAINS,
        overlap_group_size(GAIT.swing_order),
    )


def test_the_base_keeps_table_i_mass_and_depth_and_its_mounts_sit_on_its_side_edges() -> None:
    robot = load_robot("hex6")
    assert robot.base.mass_kg == 200.0
    assert tuple(robot.base.size_m) == (1.30, 0.80, 0.125)
    for limb in robot.limbs:
        assert abs(limb.mount_position_m[1]) == pytest.approx(robot.base.size_m[1] / 2)
        assert limb.mount_position_m[2] == pytest.approx(-robot.base.size_m[2] / 2)


@pytest.mark.parametrize("course", [0, 1, 2, 7])
def test_hex6_is_stable_at_the_baseline_gains(course: int) -> None:
    check = _start_stance_stability(load_robot("hex6"), course)
    assert check.free_limbs == 2
    assert check.stable
    assert check.margin > 1.1, check
    assert check.lambda_max < 3.0, check
    assert GAINS.kd_per_s < check.kd_limit_per_s


def test_the_narrow_base_was_past_the_limit() -> None:
    # course 1: lambda_max 3.62, margin 0.91 at 0.60 m
    check = _start_stance_stability(_narrow_hex6(), 1)
    assert not check.stable
    assert check.lambda_max == pytest.approx(3.62, abs=0.01)
