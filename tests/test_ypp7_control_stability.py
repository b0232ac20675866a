"""Eq. (3) at 1 kHz on a floating base: the discrete loop's stability, per robot.

The law scales its accelerations by ``M_ll``, the limb block of MuJoCo's mass matrix with
the base acceleration set to zero. Within one step the base is not held (the other limbs'
joints are free at the acceleration level, the rails hold only grippers), so a commanded
joint acceleration ``a`` is realised as ``A a`` with ``A ≈ (M⁻¹)_ll M_ll`` (the base
inertia's Schur complement), whose largest eigenvalue ``λ`` exceeds 1. Semi-implicit
Euler with the law's PD is stable while ``λ (K_P dt² + 2 K_D dt) < 4``: at the baseline
gains (1e4 s⁻², 600 s⁻¹, dt 1 ms), ``λ < 3.31``.

With the four grasps on (``_realised_gain``, by finite differences through
``mj_forward``) ``λ`` is 2.78 on ypp, 1.92 on rpp and 2.60 on ypp7. ypp7's first layout
put its added roll (Table I's proximal actuator, 2.93 kg) at the knee end of link 1, an
elbow roll: ``λ`` 3.88, past the limit, its limbs chattered at the Nyquist frequency
(period 2 ms) with the hip pitches saturated at ±200 N m (74.1 N m joint-torque RMS on
course 0, 2 m, against ypp's 8.37). The same axis at the hip end of link 1, a spherical
shoulder (``link_joints = [3, 4, 7]``, the FK unchanged), keeps that mass off the hip
pitches' inertia: ypp7 is now stable (8.37 N m on the same trial).

With the grippers released (no grasp constraint, the base free) ``λ`` is the Schur
complement's exactly (:mod:`microgait.control.stability`: 3.26 ypp, 2.37 rpp, 3.07 ypp7),
which is the tighter bound; the released cases hold still too.
"""

from __future__ import annotations

import functools

import mujoco
import numpy as np
import pytest

from microgait.control.computed_torque import (
    ComputedTorqueController,
    ControlGains,
    step_controlled,
)
from microgait.courses import generate_course
from microgait.execution.scene import Scene, build_scene
from microgait.planning.gait import condition_params
from microgait.robots import load_robot

pytestmark = pytest.mark.slow  # ~5 s: three scenes

ROBOTS = ["ypp", "rpp", "ypp7"]


@functools.cache
def _scene(robot: str) -> Scene:
    gait = condition_params("baseline")
    return build_scene(
        load_robot(robot),
        generate_course(0),
        gait.base_height_m,
        gait.stance_length_m,
        gait.grasp_yaw,
        gait.limb_collisions,
    )


def _gains() -> ControlGains:
    gait = condition_params("baseline")
    return ControlGains(gait.kp_per_s2, gait.kd_per_s)


def _realised_gain(scene: Scene, grasp: float = 1.0) -> np.ndarray:
    """A: the limb accelerations MuJoCo realises per unit acceleration the controller
    commands (``qdd_des`` with zero tracking error), at the start stance (four grasps, or
    with ``grasp`` 0 the grippers released), by finite differences through ``mj_forward``."""
    model, idx = scene.model, scene.index
    dof, n = idx.dof_slice, len(idx.dof_limb)
    data = scene.new_data()
    data.ctrl[idx.adhesion] = grasp
    controller = ComputedTorqueController(model, idx, scene.robot, _gains())

    def qacc(acc: np.ndarray) -> np.ndarray:
        mujoco.mj_forward(model, data)
        controller.apply(data, data.qpos[idx.qpos_slice].copy(), data.qvel[dof].copy(), acc)
        mujoco.mj_forward(model, data)
        return data.qacc[dof].copy()

    eps = 1e-3
    a0 = qacc(np.zeros(n))
    return np.column_stack([(qacc(eps * np.eye(n)[i]) - a0) / eps for i in range(n)])


@pytest.mark.parametrize("robot", ROBOTS)
def test_eq3_loop_has_no_period_two_mode(robot: str) -> None:
    scene = _scene(robot)
    gains, dt = _gains(), float(scene.model.opt.timestep)
    a = _realised_gain(scene)
    n = len(a)
    eye = np.eye(n)
    kd_a, kp_a = dt * gains.kd_per_s * a, dt * gains.kp_per_s2 * a
    # x = (q, qd), semi-implicit Euler: qd+ = qd + dt A (K_P e - K_D qd), q+ = q + dt qd+
    vel = np.hstack([-kp_a, eye - kd_a])
    pos = np.hstack([eye, np.zeros((n, n))]) + dt * vel
    z = np.linalg.eigvals(np.vstack([pos, vel]))
    lam = float(np.max(np.linalg.eigvals(a).real))
    assert np.max(np.abs(z)) < 1.0 + 1e-6, (robot, lam, np.sort(z.real)[:3])


def kicked_torque_rms(
    scene: Scene, gains: ControlGains, grasp: float = 1.0, steps: int = 400
) -> float:
    """Joint-torque RMS [N m] over the second half of ``steps`` steps holding the start
    pose (targets = the pose, grasped or with ``grasp`` 0 the grippers released) after a
    0.05 rad/s kick of LF's hip pitch."""
    model, idx = scene.model, scene.index
    data = scene.new_data()
    data.ctrl[idx.adhesion] = grasp
    controller = ComputedTorqueController(model, idx, scene.robot, gains)
    q0 = data.qpos[idx.qpos_slice].copy()
    zero = np.zeros_like(q0)
    data.qvel[idx.dof_limb[1]] = 0.05
    torque = []
    for step in range(steps):
        step_controlled(model, data, controller, q0, zero, zero)
        if step >= steps // 2:
            torque.append(data.actuator_force[idx.motor_slice].copy())
    return float(np.sqrt(np.mean(np.square(torque))))


@pytest.mark.parametrize("grasp", [1.0, 0.0], ids=["grasped", "released"])
@pytest.mark.parametrize("robot", ROBOTS)
def test_start_stance_holds_still_after_a_kick(robot: str, grasp: float) -> None:
    # a stable loop settles within 0.2 s, grasped or released; ypp7's elbow-roll layout
    # chattered at ±200 N m
    rms = kicked_torque_rms(_scene(robot), _gains(), grasp)
    assert rms < 1.0, (robot, rms)
