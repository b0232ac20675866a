"""Eq. (3) at 1 kHz on a floating base: the discrete loop's stability, per robot.

The law scales its accelerations by ``M_ll``, the limb block of MuJoCo's mass matrix with
the base acceleration set to zero. Within one step the base is not held (the other limbs'
joints are free at the acceleration level, the rails hold only grippers), so a commanded
joint acceleration ``a`` is realised as ``A a`` with ``A ≈ (M⁻¹)_ll M_ll`` (the base
inertia's Schur complement), whose largest eigenvalue ``λ`` exceeds 1: about 2.8 on ypp,
1.9 on rpp and 3.9 on ypp7 (its elbow-roll actuator, 2.93 kg at each knee, raises the
limbs' inertia about the hip-pitch axes against the base's 6.3 kg m² about its x axis).
Semi-implicit Euler with the law's PD is stable while ``λ (K_P dt² + 2 K_D dt) < 4``:
at the baseline gains (1e4 s⁻², 600 s⁻¹, dt 1 ms), ``λ < 3.31``. ypp7 is past it: its
limbs chatter at the Nyquist frequency (period 2 ms) and the hip pitch saturates at
±200 N m, which is the order-of-magnitude effort of its trials.

The ypp7 cases are strict expected failures: they document the limitation and fail (as
XPASS) once the law is changed so that ypp7 is stable, so the marker goes with the fix.
Measured: with the floating-base joint inertia ``M_ll - M_lb M_bb⁻¹ M_bl`` in place of
``M_ll`` all six cases pass (and ypp7's 2 m trial on course 0 drops from 74.1 to 11.5 N m
joint-torque RMS), but that changes ypp's and rpp's trials, so it is a decision about the
method, not made here.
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

YPP7_UNSTABLE = pytest.mark.xfail(
    strict=True,
    reason="ypp7: lambda_max of the floating-base gain is 3.9 > 3.31, Eq. (3) with the "
    "base-fixed limb inertia is unstable at 1 kHz and the baseline K_D (see module doc)",
)
pytestmark = pytest.mark.slow  # ~5 s: three scenes

ROBOTS = ["ypp", "rpp", pytest.param("ypp7", marks=YPP7_UNSTABLE)]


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


def _realised_gain(scene: Scene) -> np.ndarray:
    """A: the limb accelerations MuJoCo realises per unit acceleration the controller
    commands (``qdd_des`` with zero tracking error), at the start stance (four grasps), by
    finite differences through ``mj_forward``."""
    model, idx = scene.model, scene.index
    dof, n = idx.dof_slice, len(idx.dof_limb)
    data = scene.new_data()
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


@pytest.mark.parametrize("robot", ROBOTS)
def test_start_stance_holds_still_after_a_kick(robot: str) -> None:
    # hold the start pose (grasped, targets = the pose) after a 0.05 rad/s kick of LF's
    # hip pitch: a stable loop settles within 0.2 s; ypp7's chatters at ±200 N m
    scene = _scene(robot)
    model, idx = scene.model, scene.index
    data = scene.new_data()
    controller = ComputedTorqueController(model, idx, scene.robot, _gains())
    q0 = data.qpos[idx.qpos_slice].copy()
    zero = np.zeros_like(q0)
    data.qvel[idx.dof_limb[1]] = 0.05
    torque = []
    for step in range(400):
        step_controlled(model, data, controller, q0, zero, zero)
        if step >= 200:
            torque.append(data.actuator_force[idx.motor_slice].copy())
    rms = float(np.sqrt(np.mean(np.square(torque))))
    assert rms < 1.0, (robot, rms)
