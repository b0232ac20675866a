"""Computed-torque joint control of the limbs (the paper's Eq. (3), no gravity term).

.. math:: \\tau = M(q)\\,(\\ddot q_{des} + K_P e + K_D \\dot e) + C(q, \\dot q)\\,\\dot q

``M`` and ``C q̇`` are MuJoCo's own mass matrix and bias forces, fresh for the current
state: call :meth:`ComputedTorqueController.apply` between ``mj_step1`` and
``mj_step2``. The gains are scaled by the inertia (they multiply accelerations), which
keeps the light wrist joints stable at stiff gains. Torques saturate at the spec's
limits (the actuators' ctrlrange enforces the same).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from microgait.robots.mjcf import RobotIndex
from microgait.robots.spec import RobotSpec

#: Default proportional gain [1/s^2] (inertia-scaled): stiff enough that the closed chain
#: of four anchored limbs and the base tracks the plan (see docs/decisions.md).
DEFAULT_KP = 1.0e4
#: Default derivative gain [1/s]: over-damped for a limb alone, it damps the ~2 Hz mode of
#: the heavy base on its stance limbs (200 left it oscillating +-10 mm; 1000 chatters).
DEFAULT_KD = 600.0


@dataclass(frozen=True)
class ControlGains:
    """Inertia-scaled PD gains of the computed-torque law."""

    kp_per_s2: float = DEFAULT_KP
    kd_per_s: float = DEFAULT_KD


class ComputedTorqueController:
    """Limb-joint computed-torque controller on one MuJoCo model.

    Args:
        model: the compiled world.
        index: addresses of the robot's joints and motors.
        robot: the robot spec (torque limits).
        gains: PD gains.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        index: RobotIndex,
        robot: RobotSpec,
        gains: ControlGains = ControlGains(),
    ) -> None:
        self.model = model
        self.index = index
        self.gains = gains
        self.torque_limit = np.array([j.torque_limit_nm for l in robot.limbs for j in l.joints])
        self._acc = np.zeros(model.nv)
        self._tau = np.zeros(model.nv)
        self.last_torque = np.zeros(len(index.dof_limb))

    def torques(
        self,
        data: mujoco.MjData,
        q_des: np.ndarray,
        qd_des: np.ndarray,
        qdd_des: np.ndarray | None = None,
    ) -> np.ndarray:
        """Saturated joint torques (n_limbs*6,) [N m] for the state in ``data``.

        ``data`` must hold fresh dynamics (after ``mj_step1`` or ``mj_forward``).
        """
        idx = self.index
        e = q_des - data.qpos[idx.qpos_limb]
        ed = qd_des - data.qvel[idx.dof_limb]
        acc = self.gains.kp_per_s2 * e + self.gains.kd_per_s * ed
        if qdd_des is not None:
            acc += qdd_des
        self._acc[:] = 0.0
        self._acc[idx.dof_limb] = acc
        mujoco.mj_mulM(self.model, data, self._tau, self._acc)
        tau = self._tau[idx.dof_limb] + data.qfrc_bias[idx.dof_limb]
        np.clip(tau, -self.torque_limit, self.torque_limit, out=tau)
        self.last_torque = tau
        return tau

    def apply(
        self,
        data: mujoco.MjData,
        q_des: np.ndarray,
        qd_des: np.ndarray,
        qdd_des: np.ndarray | None = None,
    ) -> np.ndarray:
        """Compute the torques and write them to the motors' ``ctrl``."""
        tau = self.torques(data, q_des, qd_des, qdd_des)
        data.ctrl[self.index.motor] = tau
        return tau


def step_controlled(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    controller: ComputedTorqueController,
    q_des: np.ndarray,
    qd_des: np.ndarray,
    qdd_des: np.ndarray | None = None,
) -> None:
    """One 1 kHz step: fresh dynamics, computed torque, integrate."""
    mujoco.mj_step1(model, data)
    controller.apply(data, q_des, qd_des, qdd_des)
    mujoco.mj_step2(model, data)
