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
from typing import NamedTuple

import mujoco
import numpy as np

from microgait.constants import DEFAULT_KD_PER_S, DEFAULT_KP_PER_S2
from microgait.robots.mjcf import RobotIndex
from microgait.robots.spec import RobotSpec


@dataclass(frozen=True)
class ControlGains:
    """Inertia-scaled PD gains of the computed-torque law."""

    kp_per_s2: float = DEFAULT_KP_PER_S2
    kd_per_s: float = DEFAULT_KD_PER_S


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
        self._zero = np.zeros(len(index.dof_limb))
        self._data: mujoco.MjData | None = None
        self._views: LawViews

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
        tau = self._compute(data, q_des, qd_des, qdd_des, out=np.empty(len(self.torque_limit)))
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
        """Compute the torques and write them to the motors' ``ctrl``.

        The hot path of the Python 1 kHz loop: views of ``data`` cached per MjData. The
        motors' ctrlrange (ctrllimited, ± the torque limit) saturates the torque inside
        MuJoCo, so ``ctrl`` holds the unsaturated law and ``actuator_force`` the applied
        torque. Returns the ``ctrl`` view of the motors.
        """
        return self._compute(data, q_des, qd_des, qdd_des, out=self.views(data).ctrl)

    def views(self, data: mujoco.MjData) -> LawViews:
        """The arrays the law reads and writes for ``data`` (cached; MjData buffers never
        move). The compiled loop (:mod:`microgait.execution.kernel`) runs the same law on
        the same views."""
        if data is not self._data:
            idx = self.index
            dof = idx.dof_slice
            self._data = data
            self._views = LawViews(
                q=data.qpos[idx.qpos_slice],
                qd=data.qvel[dof],
                bias=data.qfrc_bias[dof],
                ctrl=data.ctrl[idx.motor_slice],
                acc=self._acc,
                tau=self._tau,
                acc_limb=self._acc[dof],
                tau_limb=self._tau[dof],
            )
        return self._views

    def _compute(
        self,
        data: mujoco.MjData,
        q_des: np.ndarray,
        qd_des: np.ndarray,
        qdd_des: np.ndarray | None,
        out: np.ndarray,
    ) -> np.ndarray:
        """Unsaturated torques of the law, written to ``out``."""
        v = self.views(data)
        if qdd_des is None:
            qdd_des = self._zero
        commanded_acceleration(
            q_des,
            v.q,
            qd_des,
            v.qd,
            qdd_des,
            self.gains.kp_per_s2,
            self.gains.kd_per_s,
            v.acc_limb,
        )
        mujoco.mj_mulM(self.model, data, v.tau, v.acc)
        joint_torque(v.tau_limb, v.bias, out)
        return out


class LawViews(NamedTuple):
    """The arrays of Eq. (3) for one MjData: views of its state, its bias forces and the
    motors' controls, and the controller's acceleration and torque buffers (length nv;
    ``*_limb`` are their limb-joint views)."""

    q: np.ndarray
    qd: np.ndarray
    bias: np.ndarray
    ctrl: np.ndarray
    acc: np.ndarray
    tau: np.ndarray
    acc_limb: np.ndarray
    tau_limb: np.ndarray


def commanded_acceleration(
    q_cmd: np.ndarray,
    q: np.ndarray,
    qd_des: np.ndarray,
    qd: np.ndarray,
    qdd_des: np.ndarray,
    kp: float,
    kd: float,
    out: np.ndarray,
) -> None:
    """The acceleration of Eq. (3), ``q̈_des + K_P e + K_D ė``, written to ``out``.

    The one definition of the law's feedback: the Python loop calls it as it is, the
    compiled loop calls it compiled by numba (the same IEEE operations in the same order,
    so both give the same bits).
    """
    out[:] = (q_cmd - q) * kp + (qd_des - qd) * kd + qdd_des


def joint_torque(m_acc: np.ndarray, bias: np.ndarray, out: np.ndarray) -> None:
    """Eq. (3)'s torque from ``M(q) q̈`` (MuJoCo's ``mj_mulM``) and ``C(q, q̇) q̇``."""
    out[:] = m_acc + bias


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
