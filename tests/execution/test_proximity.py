"""The grippers' proximity rays equal MuJoCo's own rangefinders on the same sites."""

from __future__ import annotations

import mujoco
import numpy as np

from microgait.courses import generate_course
from microgait.execution.proximity import GripperRanges
from microgait.execution.scene import build_scene
from microgait.robots import load_robot


def test_rays_equal_rangefinders_in_every_pose() -> None:
    robot = load_robot("ypp")
    scene = build_scene(robot, generate_course(11))
    # the same world with MuJoCo rangefinders on the range sites, after the robot's sensors
    spec = scene.spec.copy()
    for limb in robot.limbs:
        finder = spec.add_sensor(
            name=f"{limb.name}_finder",
            type=mujoco.mjtSensor.mjSENS_RANGEFINDER,
            objtype=mujoco.mjtObj.mjOBJ_SITE,
            objname=f"{limb.name}_range",
        )
        finder.intprm[0] = 1  # data="dist"
    with_finders = spec.compile()
    finder_adr = [
        with_finders.sensor_adr[
            mujoco.mj_name2id(with_finders, mujoco.mjtObj.mjOBJ_SENSOR, f"{l.name}_finder")
        ]
        for l in robot.limbs
    ]
    data = mujoco.MjData(with_finders)
    ranges = GripperRanges(with_finders, scene.index, robot.limb_names)
    rng = np.random.default_rng(0)
    hits = misses = 0
    for trial in range(40):
        mujoco.mj_resetDataKeyframe(with_finders, data, 0)
        scale = 0.0 if trial == 0 else (0.01 if trial % 2 else 0.3)  # near the rails, or not
        data.qpos[0:3] += rng.normal(scale=scale / 3, size=3)
        data.qpos[7:] += rng.normal(scale=scale, size=len(data.qpos) - 7)
        mujoco.mj_forward(with_finders, data)
        expected = data.sensordata[finder_adr].copy()
        got = ranges.update(data)
        np.testing.assert_array_equal(got, expected)
        hits += int((expected >= 0).sum())
        misses += int((expected < 0).sum())
    assert hits > 20 and misses > 5  # both outcomes were exercised
