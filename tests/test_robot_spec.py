"""The compiled MuJoCo model matches the spec and Table I of the paper."""

from __future__ import annotations

import math
import tomllib

import mujoco
import numpy as np
import pydantic
import pytest

from microgait.errors import ConfigError
from microgait.kinematics.limb import LimbKinematics
from microgait.robots import BUILTIN_ROBOTS, builtin_path, load_robot, robot_from_dict
from microgait.robots.mjcf import RobotIndex, robot_model_spec


def _model(name: str) -> mujoco.MjModel:
    return robot_model_spec(load_robot(name)).compile()


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
def test_table_one_masses(name: str) -> None:
    robot = load_robot(name)
    model = _model(name)
    base = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "base")
    assert model.body_mass[base] == pytest.approx(200.0, abs=1e-9)
    total = float(model.body_mass.sum())
    assert 247.6 <= total <= 248.1
    assert total == pytest.approx(robot.total_mass_kg, abs=1e-9)
    for limb in robot.limbs:
        # joint masses 2.93 (1-3) and 0.48 (4-6), links at 1 kg/m: 11.912 kg per limb
        body_ids = [
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"{limb.name}_link{i}")
            for i in range(1, 7)
        ]
        limb_mass = float(model.body_mass[body_ids].sum())
        assert limb_mass == pytest.approx(3 * 2.93 + 3 * 0.48 + 0.676 + 0.806 + 0.200, abs=1e-9)
        gripper = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"{limb.name}_gripper")
        assert 0.0 < model.body_mass[gripper] <= 0.1


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
def test_link_lengths_axes_and_limits(name: str) -> None:
    robot = load_robot(name)
    model = _model(name)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    expected_axes = {"ypp": ["yaw", "pitch", "pitch"], "rpp": ["roll", "pitch", "pitch"]}[name]
    unit = {"roll": 0, "pitch": 1, "yaw": 2}
    for limb in robot.limbs:
        assert [j.axis for j in limb.joints] == expected_axes + ["yaw", "pitch", "roll"]

        def pos(body):
            return data.xpos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)]

        hip, knee, wrist = (
            pos(f"{limb.name}_link2"),
            pos(f"{limb.name}_link3"),
            pos(f"{limb.name}_link4"),
        )
        ee = pos(f"{limb.name}_gripper")
        assert np.linalg.norm(knee - hip) == pytest.approx(0.676, abs=1e-12)
        assert np.linalg.norm(wrist - knee) == pytest.approx(0.806, abs=1e-12)
        assert np.linalg.norm(ee - wrist) == pytest.approx(0.200, abs=1e-12)
        limb_frame = limb.rotation_limb_to_base()
        for i, joint in enumerate(limb.joints, start=1):
            jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{limb.name}_j{i}")
            # at the zero configuration every joint frame is the limb frame
            assert np.allclose(data.xaxis[jid], limb_frame[:, unit[joint.axis]], atol=1e-12)
            assert np.allclose(model.jnt_range[jid], np.radians(joint.range_deg))
        # joints 1-2 intersect at the hip; axes 4-6 intersect at the wrist centre
        anchors = [
            data.xanchor[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{limb.name}_j{i}")]
            for i in range(1, 7)
        ]
        assert np.allclose(anchors[0], anchors[1]) and np.allclose(anchors[3], anchors[5])


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
def test_actuators_limits_and_grasp_capacity(name: str) -> None:
    robot = load_robot(name)
    model = _model(name)
    index = RobotIndex.of(model, robot)
    assert model.nu == 4 * 6 + 4
    # motors in joint order: actuator k drives the k-th limb joint
    assert np.array_equal(
        model.actuator_trnid[index.motor, 0],
        [
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{l.name}_j{i}")
            for l in robot.limbs
            for i in range(1, 7)
        ],
    )
    limits = np.tile([200.0, 200.0, 200.0, 19.94, 19.94, 19.94], 4)
    assert np.allclose(model.actuator_ctrlrange[index.motor], np.column_stack([-limits, limits]))
    assert np.allclose(model.actuator_forcerange[index.motor], np.column_stack([-limits, limits]))
    velocity = [j.velocity_limit_rad_s for l in robot.limbs for j in l.joints]
    assert (
        velocity
        == [19.4] * 3
        + [24.18] * 3
        + [19.4] * 3
        + [24.18] * 3
        + [19.4] * 3
        + [24.18] * 3
        + [19.4] * 3
        + [24.18] * 3
    )
    assert np.allclose(model.actuator_gainprm[index.adhesion, 0], 260.0)
    assert robot.gripper.grasp_force_n == 260.0
    assert model.opt.gravity.tolist() == [0.0, 0.0, 0.0]
    assert model.opt.timestep == pytest.approx(0.001)
    assert model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_AUTORESET


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
def test_closed_form_fk_matches_mujoco(name: str) -> None:
    robot = load_robot(name)
    model = _model(name)
    index = RobotIndex.of(model, robot)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(7)
    for _ in range(5):
        q = np.concatenate(
            [rng.uniform(LimbKinematics(l).lower, LimbKinematics(l).upper) for l in robot.limbs]
        )
        data.qpos[index.qpos_limb] = q
        mujoco.mj_kinematics(model, data)
        for k, limb in enumerate(robot.limbs):
            p, R = LimbKinematics(limb).forward(q[6 * k : 6 * k + 6])
            assert np.allclose(data.site_xpos[index.ee_site[k]], p, atol=1e-10)
            assert np.allclose(data.site_xmat[index.ee_site[k]].reshape(3, 3), R, atol=1e-10)


def test_spec_does_not_assume_four_limbs() -> None:
    data = tomllib.loads(builtin_path("ypp").read_text())
    template = data["limbs"][0]
    data["limbs"] = [
        {**template, "name": f"L{i}", "side": "left", "mount_position_m": [x, 0.3, -0.0625]}
        for i, x in enumerate((0.35, 0.0, -0.35))
    ] + [
        {
            **template,
            "name": f"R{i}",
            "side": "right",
            "mount_yaw_deg": -90.0,
            "mount_position_m": [x, -0.3, -0.0625],
        }
        for i, x in enumerate((0.35, 0.0, -0.35))
    ]
    hexapod = robot_from_dict(data)
    model = robot_model_spec(hexapod).compile()
    assert model.nu == 6 * 6 + 6 and model.nv == 6 + 36


@pytest.mark.parametrize(
    "mutate, field",
    [
        (
            lambda d: d["limb_defaults"].update(link_lengths_m=[0.0, 0.806, 0.2]),
            "limbs.0.link_lengths_m.0",
        ),
        (lambda d: d["base"].update(mass_kg=-1.0), "base.mass_kg"),
        (lambda d: d["gripper"].update(grasp_force_n=float("nan")), "gripper.grasp_force_n"),
        (lambda d: d["limbs"][1].update(side="up"), "limbs.1.side"),
        (lambda d: d["base"].update(colour="red"), "base.colour"),
        (lambda d: d.pop("gripper"), "gripper"),
    ],
)
def test_invalid_specs_name_the_field(mutate, field: str) -> None:
    data = tomllib.loads(builtin_path("ypp").read_text())
    mutate(data)
    with pytest.raises(ConfigError) as error:
        robot_from_dict(data)
    assert error.value.field == field


def test_unknown_robot_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match="unknown robot"):
        load_robot("octopus")


def test_spec_is_frozen() -> None:
    robot = load_robot("ypp")
    with pytest.raises(pydantic.ValidationError, match="frozen"):
        robot.base.mass_kg = 1.0  # type: ignore[misc]
    assert math.isclose(robot.limbs[0].reach_m, 0.676 + 0.806)
