"""A constant force of known size in the whole-body wrench metric (closed forms).

The whole-body wrench metric is the rate of change of the robot's momentum (linear
momentum = mass x COM velocity, angular momentum about the COM; the 0.1 s moving
difference of docs/metrics.md). By Newton it equals the sum of every external wrench on
the robot: the rails' contact and adhesion forces plus W_ext. So:

* free-floating (no contacts), a constant force F at the base shows up as exactly F, and
  the torque about the COM as (x_base - c) x F; the monitor's W_motion + W_others is zero
  there when the force is known (nothing is left for contacts to supply);
* held at rest by its grasps, the robot's momentum does not change: the metric reads
  about 0 while the grasps carry -F, which is what the monitor adds as W_others when the
  disturbance is known.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from microgait.control.computed_torque import ComputedTorqueController
from microgait.courses import generate_course
from microgait.disturbances import parse_disturbances
from microgait.disturbances.application import DisturbanceRun
from microgait.execution.scene import build_scene
from microgait.metrics import MetricAccumulator
from microgait.robots import load_robot

FORCE_N = np.array([12.0, -16.0, 9.0])  # |F| = 21.93 N
CHUNK = 10  # the trial's monitoring chunk [steps]
SECONDS = 1.0


def _run(free_floating: bool, known: bool = True, seconds: float = SECONDS) -> dict:
    robot = load_robot("ypp")
    scene = build_scene(robot, generate_course(0))
    model = scene.model
    if free_floating:
        model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    data = scene.new_data()
    if free_floating:
        data.ctrl[scene.index.adhesion] = 0.0
    dist = parse_disturbances(
        {"kind": "constant", "force_n": list(FORCE_N), "disturbance_known": known}
    )
    run = DisturbanceRun(dist, model, data, study_seed=0, course_seed=0)
    run.update()
    controller = ComputedTorqueController(model, scene.index, robot)
    q_home = data.qpos[scene.index.qpos_limb].copy()
    zero = np.zeros_like(q_home)
    metrics = MetricAccumulator(model.opt.timestep, robot.total_mass_kg)
    idx = scene.index
    n = int(round(seconds / model.opt.timestep))
    rows = np.zeros((n, 6))
    for step in range(n):
        mujoco.mj_step1(model, data)
        if free_floating:
            data.ctrl[idx.motor_slice] = 0.0
        else:
            controller.apply(data, q_home, zero, zero)
        mujoco.mj_step2(model, data)
        com_vel = data.sensordata[idx.com_vel_adr : idx.com_vel_adr + 3]
        angmom = data.sensordata[idx.angmom_adr : idx.angmom_adr + 3]
        rows[step, :3] = com_vel * robot.total_mass_kg
        rows[step, 3:] = angmom
        metrics.add_step(com_vel, angmom, zero, zero, None)
        if (step + 1) % CHUNK == 0:
            run.update()
    com = data.subtree_com[idx.base_body].copy()
    return {
        "metrics": metrics.result(None),
        "last": metrics.last_wb_wrench.copy(),
        "rows": rows,
        "others": run.others(com, 0.5),
        "lever": data.xipos[idx.base_body] - com,
        "log": run.log,
    }


def test_free_floating_metric_is_the_force():
    out = _run(free_floating=True)
    size = float(np.linalg.norm(FORCE_N))
    # every 0.1 s window of the metric sees exactly F
    assert out["metrics"]["wb_force_rms"] == pytest.approx(size, rel=1e-6)
    # (the implicit integrator's damping terms move it by a few parts in a million)
    assert out["metrics"]["wb_force_peak"] == pytest.approx(size, rel=1e-5)
    np.testing.assert_allclose(out["last"][:3], FORCE_N, rtol=1e-5)
    # the torque about the COM: the force acts at the base's centre of mass
    np.testing.assert_allclose(out["last"][3:], np.cross(out["lever"], FORCE_N), atol=0.05)
    # the momentum gained is F t
    momentum = out["rows"][-1, :3] - out["rows"][0, :3]
    np.testing.assert_allclose(momentum, FORCE_N * (SECONDS - 0.001), rtol=1e-5)
    # known: W_motion + W_others = 0 (the contacts have nothing to supply)
    np.testing.assert_allclose(out["others"][:3], -FORCE_N, rtol=1e-9)
    np.testing.assert_allclose(out["last"] + out["others"], np.zeros(6), atol=0.05)
    # logged once, as applied
    assert out["log"] == [
        {
            "time_s": 0.0,
            "kind": "constant",
            "body": "base",
            "force_n": list(FORCE_N),
            "torque_nm": [0.0, 0.0, 0.0],
            "duration_s": None,
            "impulse_ns": None,
        }
    ]


def test_held_robot_metric_stays_near_zero_while_grasps_carry_the_force():
    seconds = 2.0
    out = _run(free_floating=False, seconds=seconds)
    size = float(np.linalg.norm(FORCE_N))
    # the mean momentum rate over the hold: the base swings on its stance limbs and comes
    # back to rest, so the grasps took up F (free-floating, the same mean would be F)
    w = (out["rows"][-1] - out["rows"][0]) / seconds
    assert np.linalg.norm(w[:3]) < 0.05 * size
    # what the monitor checks when the force is known: the grasps' load, -F
    np.testing.assert_allclose(out["others"][:3], -FORCE_N, rtol=1e-9)
    np.testing.assert_allclose((w + out["others"])[:3], -FORCE_N, atol=0.05 * size)


def test_unknown_force_adds_nothing():
    out = _run(free_floating=True, known=False)
    assert out["others"] is None
