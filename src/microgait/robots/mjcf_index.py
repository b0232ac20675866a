"""Addresses of the robot's parts in a compiled MuJoCo model (:class:`RobotIndex`).

The control loop, the monitors and the recorder read qpos, dofs, actuators and sensors
through these arrays and slices instead of looking names up.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import mujoco
import numpy as np

from microgait.errors import ModelBuildError
from microgait.robots.mjcf_conventions import adhesion_name, gripper_body_name, joint_name
from microgait.robots.spec import RobotSpec


@dataclass(frozen=True)
class RobotIndex:
    """Addresses of the robot's parts in a compiled model (limbs in spec order).

    Attributes:
        qpos_limb: (n_joints,) qpos addresses of the limb joints (limbs in spec order).
        dof_limb: (n_joints,) dof addresses of the limb joints.
        motor: (n_joints,) actuator ids of the joint motors.
        adhesion: (n_limbs,) actuator ids of the grippers' adhesion.
        gripper_body: (n_limbs,) gripper body ids.
        ee_site: (n_limbs,) end-effector site ids.
        touch_adr / range_adr: (n_limbs,) sensordata addresses.
        hip_force_adr / hip_torque_adr: (n_limbs,) sensordata addresses of the hip
            force/torque sensors (the wrench the base exerts on link 1, in the hip site frame).
        hip_site: (n_limbs,) hip force/torque site ids. limb_body: (n_limbs,) link-1 body ids.
        com_vel_adr / angmom_adr: sensordata addresses of the robot's COM velocity and
            angular momentum about its COM.
        qpos_slice / dof_slice / motor_slice: the same limb addresses as contiguous slices
            (views instead of copies in the control loop).
        base_body: base body id. n_limbs: number of limbs.
    """

    qpos_limb: np.ndarray
    dof_limb: np.ndarray
    motor: np.ndarray
    adhesion: np.ndarray
    gripper_body: np.ndarray
    ee_site: np.ndarray
    touch_adr: np.ndarray
    range_adr: np.ndarray
    hip_force_adr: np.ndarray
    hip_torque_adr: np.ndarray
    hip_site: np.ndarray
    limb_body: np.ndarray
    com_vel_adr: int
    angmom_adr: int
    qpos_slice: slice
    dof_slice: slice
    motor_slice: slice
    base_body: int
    n_limbs: int

    @classmethod
    def of(cls, model: mujoco.MjModel, robot: RobotSpec) -> RobotIndex:
        def jid(name: str) -> int:
            return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)

        joints = [
            jid(joint_name(l.name, i)) for l in robot.limbs for i in range(1, len(l.joints) + 1)
        ]
        motor = [
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, joint_name(l.name, i) + "_motor")
            for l in robot.limbs
            for i in range(1, len(l.joints) + 1)
        ]

        def ids(objtype: mujoco.mjtObj, names: Iterable[str]) -> np.ndarray:
            return np.array([mujoco.mj_name2id(model, objtype, n) for n in names], dtype=int)

        names = robot.limb_names
        sensor = mujoco.mjtObj.mjOBJ_SENSOR
        return cls(
            qpos_limb=model.jnt_qposadr[joints].copy(),
            dof_limb=model.jnt_dofadr[joints].copy(),
            motor=np.array(motor, dtype=int),
            adhesion=ids(mujoco.mjtObj.mjOBJ_ACTUATOR, [adhesion_name(n) for n in names]),
            gripper_body=ids(mujoco.mjtObj.mjOBJ_BODY, [gripper_body_name(n) for n in names]),
            ee_site=ids(mujoco.mjtObj.mjOBJ_SITE, [f"{n}_ee" for n in names]),
            touch_adr=model.sensor_adr[ids(sensor, [f"{n}_touch" for n in names])].copy(),
            range_adr=model.sensor_adr[ids(sensor, [f"{n}_range" for n in names])].copy(),
            hip_force_adr=model.sensor_adr[ids(sensor, [f"{n}_hip_force" for n in names])].copy(),
            hip_torque_adr=model.sensor_adr[ids(sensor, [f"{n}_hip_torque" for n in names])].copy(),
            hip_site=ids(mujoco.mjtObj.mjOBJ_SITE, [f"{n}_hip_ft" for n in names]),
            limb_body=ids(mujoco.mjtObj.mjOBJ_BODY, [f"{n}_link1" for n in names]),
            com_vel_adr=int(model.sensor_adr[ids(sensor, ["robot_com_vel"])[0]]),
            angmom_adr=int(model.sensor_adr[ids(sensor, ["robot_angmom"])[0]]),
            qpos_slice=_as_slice(model.jnt_qposadr[joints]),
            dof_slice=_as_slice(model.jnt_dofadr[joints]),
            motor_slice=_as_slice(np.array(motor)),
            base_body=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "base"),
            n_limbs=len(names),
        )


def _as_slice(addresses: np.ndarray) -> slice:
    """The contiguous run ``addresses`` as a slice (the builder lays limbs out in order)."""
    start = int(addresses[0])
    if not np.array_equal(addresses, np.arange(start, start + len(addresses))):
        raise ModelBuildError("limb joints, dofs and motors must be contiguous in the model")
    return slice(start, start + len(addresses))
