"""The swing-induced wrench of the trial recorder against its definition in MuJoCo frames.

Definition (docs/metrics.md): for the limbs in free swing, the hip force/torque sensor
readings (site frame, torque about the site) rotated by the site's world orientation, the
torque moved to the base origin, the sum expressed in the base frame. The recorder computes
the same from the limb's first joint angle alone (no MjData at post-processing time); on
random states of every built-in robot both must agree.
"""

from __future__ import annotations

import functools

import mujoco
import numpy as np
import pytest

from microgait.courses import generate_course
from microgait.execution.recorder import StrideRecorder
from microgait.execution.scene import build_scene
from microgait.robots import BUILTIN_ROBOTS, load_robot


@functools.cache
def scene_of(robot_name: str):
    robot = load_robot(robot_name)
    return robot, build_scene(robot, generate_course(0), 0.8)


def random_state(model, index, data, rng: np.random.Generator) -> None:
    """A tilted base, perturbed limbs, random velocities and motor torques; then mj_forward."""
    data.qpos[index.qpos_limb] += rng.normal(scale=0.3, size=len(index.qpos_limb))
    quat = rng.normal(size=4)
    data.qpos[3:7] = quat / np.linalg.norm(quat)
    data.qvel[:] = rng.normal(scale=0.5, size=model.nv)
    data.ctrl[index.motor] = rng.normal(scale=5.0, size=len(index.motor))
    mujoco.mj_forward(model, data)


def swing_wrench_from_frames(data, index, limbs) -> np.ndarray:
    """(6,) the definition, from MuJoCo's site and base frames."""
    base = index.base_body
    base_R = data.xmat[base].reshape(3, 3)
    base_p = data.xpos[base]
    force, torque = np.zeros(3), np.zeros(3)
    for k in limbs:
        R_site = data.site_xmat[index.hip_site[k]].reshape(3, 3)
        f = R_site @ data.sensordata[index.hip_force_adr[k] : index.hip_force_adr[k] + 3]
        t = R_site @ data.sensordata[index.hip_torque_adr[k] : index.hip_torque_adr[k] + 3]
        r = data.site_xpos[index.hip_site[k]] - base_p
        force += f
        torque += t + np.cross(r, f)
    return np.concatenate([base_R.T @ force, base_R.T @ torque])


@pytest.mark.parametrize("robot_name", BUILTIN_ROBOTS)
def test_recorder_swing_wrench_matches_the_definition(robot_name):
    robot, scene = scene_of(robot_name)
    model, index = scene.model, scene.index
    rng = np.random.default_rng(11)
    n_limbs = index.n_limbs
    # rows: each limb alone, all limbs together, a random subset, none
    free_sets = [[k] for k in range(n_limbs)] + [list(range(n_limbs)), [0, n_limbs - 1], []]
    recorder = StrideRecorder(model, index, robot)
    recorder.start_stride(len(free_sets))
    expected = []
    for row, free in enumerate(free_sets):
        data = scene.new_data()
        random_state(model, index, data, rng)
        assert (data.sensordata[index.touch_adr] <= 0.0).all()  # no gripper on a rail
        recorder.sens[row] = data.sensordata
        recorder.q[row] = data.qpos[index.qpos_limb]
        recorder.free[row] = False
        recorder.free[row, free] = True
        expected.append(swing_wrench_from_frames(data, index, free) if free else None)
    got = recorder.swing_wrench(0, len(free_sets))
    for row, want in enumerate(expected):
        if want is None:
            assert np.isnan(got[row]).all()  # no limb swinging: counted as zero downstream
        else:
            assert np.abs(want).max() > 1.0  # the limbs really load their hips
            np.testing.assert_allclose(got[row], want, rtol=1e-9, atol=1e-9)


def test_touching_limb_is_not_in_free_swing():
    robot, scene = scene_of(BUILTIN_ROBOTS[0])
    model, index = scene.model, scene.index
    data = scene.new_data()
    random_state(model, index, data, np.random.default_rng(3))
    recorder = StrideRecorder(model, index, robot)
    recorder.start_stride(1)
    sens = data.sensordata.copy()
    sens[index.touch_adr[0]] = 5.0  # limb 0's gripper reports contact
    recorder.sens[0] = sens
    recorder.q[0] = data.qpos[index.qpos_limb]
    recorder.free[0] = False
    recorder.free[0, [0, 1]] = True
    got = recorder.swing_wrench(0, 1)[0]
    np.testing.assert_allclose(
        got, swing_wrench_from_frames(data, index, [1]), rtol=1e-9, atol=1e-9
    )
