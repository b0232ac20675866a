"""The zero-g world holds still, grasps hold 240 N and let go by 290 N, control tracks."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from scene_cache import cached_scene

from microgait.control.computed_torque import ComputedTorqueController, step_controlled
from microgait.execution.grasp_probe import pull_test
from microgait.kinematics.ik import LimbIK
from microgait.robots import BUILTIN_ROBOTS, load_robot
from microgait.robots.mjcf import robot_model_spec


def _warnings(data: mujoco.MjData) -> int:
    return int(sum(w.number for w in data.warning))


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
@pytest.mark.parametrize("seed", [0, 4, 11, 42])
def test_holds_still_for_one_second(name: str, seed: int) -> None:
    scene = cached_scene(name, seed)
    model, data, index = scene.model, scene.new_data(), scene.index
    assert data.ncon == 5 * 4  # sphere + 4 peripheral contacts per gripper
    controller = ComputedTorqueController(model, index, scene.robot)
    q0 = data.qpos[index.qpos_limb].copy()
    zero = np.zeros_like(q0)
    base0 = data.qpos[:3].copy()
    ee0 = data.site_xpos[index.ee_site].copy()
    for _ in range(1000):
        step_controlled(model, data, controller, q0, zero)
    assert _warnings(data) == 0
    assert np.linalg.norm(data.qpos[:3] - base0) < 1e-3
    assert np.linalg.norm(data.site_xpos[index.ee_site] - ee0, axis=1).max() < 2e-3
    # no gripper sinks into its rail by more than 2 mm
    assert min(data.contact[i].dist for i in range(data.ncon)) > -2e-3 - 5e-4


#: The tolerance on the measured grasp capacity: within 2 % of the spec's grasp force
#: (the rate of the ramp moves it by less: 262.9 N at 20 N/s, 261.1 N at 5 N/s).
CAPACITY_TOLERANCE = 0.02


def test_grasp_holds_below_and_lets_go_at_its_capacity() -> None:
    robot = load_robot("ypp")
    capacity = robot.gripper.grasp_force_n  # 260 N (Table I)
    held = pull_test(robot, start_force_n=100.0, end_force_n=240.0, rate_n_per_s=40.0, hold_s=1.0)
    assert held.release_force_n is None
    assert held.hold_creep_m < 1e-3
    released = pull_test(robot, start_force_n=200.0, end_force_n=290.0, rate_n_per_s=20.0)
    assert released.release_force_n is not None
    assert released.release_force_n == pytest.approx(capacity, rel=CAPACITY_TOLERANCE)
    slow = pull_test(robot, start_force_n=250.0, end_force_n=270.0, rate_n_per_s=5.0)
    assert slow.release_force_n == pytest.approx(capacity, rel=CAPACITY_TOLERANCE)


def test_half_grasp_command_halves_the_capacity() -> None:
    robot = load_robot("ypp")
    released = pull_test(
        robot, start_force_n=80.0, end_force_n=200.0, rate_n_per_s=20.0, grasp_ctrl=0.5
    )
    assert released.release_force_n is not None
    assert 115.0 < released.release_force_n < 145.0


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
def test_three_limbs_hold_while_the_fourth_tracks(name: str) -> None:
    scene = cached_scene(name, 2)
    model, data, index, robot = scene.model, scene.new_data(), scene.index, scene.robot
    controller = ComputedTorqueController(model, index, robot)
    swing = 0
    limb = robot.limbs[swing]
    data.ctrl[index.adhesion[swing]] = 0.0
    ik = LimbIK(limb)
    q_start = data.qpos[index.qpos_limb].copy()
    base_pos = data.qpos[:3].copy()
    R_base = data.xmat[index.base_body].reshape(3, 3).copy()
    p0, R0 = ik.kin.forward(q_start[:6])
    normal_base = R0[:, 2]
    # lift the gripper 10 cm along its normal and bring it back: smooth (1 - cos) profile
    T = 2.0
    t = np.arange(0, T + 1e-9, model.opt.timestep)
    s = 0.5 * (1.0 - np.cos(2.0 * np.pi * t / T))
    q_path = np.empty((len(t), 6))
    q_ref = q_start[:6]
    for k, sk in enumerate(s):
        result = ik.solve(p0 + normal_base * (0.10 * sk), R0, q_ref=q_ref)
        assert result.ok
        q_path[k] = q_ref = result.q
    dt = model.opt.timestep
    qd = np.gradient(q_path, dt, axis=0)
    qdd = np.gradient(qd, dt, axis=0)
    errors = []
    q_des = q_start.copy()
    qd_des = np.zeros_like(q_start)
    qdd_des = np.zeros_like(q_start)
    for k in range(len(t)):
        q_des[:6], qd_des[:6], qdd_des[:6] = q_path[k], qd[k], qdd[k]
        step_controlled(model, data, controller, q_des, qd_des, qdd_des)
        errors.append(data.qpos[index.qpos_limb[:6]] - q_path[k])
    rms = float(np.sqrt(np.mean(np.square(errors))))
    assert _warnings(data) == 0
    assert rms < 1e-3
    assert np.linalg.norm(data.qpos[:3] - base_pos) < 5e-3
    assert np.allclose(data.xmat[index.base_body].reshape(3, 3), R_base, atol=5e-3)


def test_handrails_are_world_geoms_at_their_anchors() -> None:
    scene = cached_scene("ypp", 3)
    model, data = scene.model, scene.new_data()
    half = np.array(scene.course.rail_half_size_m)
    for anchor in scene.course.anchors:
        geom = model.geom(f"rail_{anchor.pair}_{anchor.side}")
        assert geom.bodyid[0] == 0  # the world body: no body per rail
        np.testing.assert_allclose(geom.size, half)
        np.testing.assert_allclose(
            data.geom_xmat[geom.id].reshape(3, 3), anchor.rotation, atol=1e-12
        )
        # the anchor is the centre of the rail's top face
        top = data.geom_xpos[geom.id] + anchor.normal * half[2]
        np.testing.assert_allclose(top, anchor.position, atol=1e-12)
        np.testing.assert_allclose(
            data.site_xpos[model.site(f"anchor_{anchor.id}").id], anchor.position, atol=1e-12
        )
    # the course adds no bodies: the world has exactly the robot model's bodies
    assert model.nbody == robot_model_spec(scene.robot).compile().nbody
