"""Simulated detachment of a loaded stance (``microgait probe-monitor``): the probes.

One probe: a random course and start posture, a random subset of 2 to all of the limbs
holding their anchors (the others released and lifted clear), the computed-torque
controller holding the posture, and an external wrench on the base that grows along a
random direction of the normalized wrench space ``(f, tau / L)`` to a random final size
(log-uniform) over :data:`RAMP_S`, holds it for :data:`HOLD_S` (as long as the gait's
two-contact phases), lets it fall, and watches the stance a while longer. The simulation
says whether the stance held it:

* **let go**: a holding gripper moved more than :data:`SLIP_M` from where it held, lost
  touch for :data:`LOST_STEPS` steps, or the base was carried more than
  :data:`BASE_DRIFT_M` / :data:`BASE_TILT_RAD` away (the contacts did not supply the
  wrench, so the robot accelerated away);
* **held**: none of these by the end of the hold.

The monitor's verdict on the same wrench: held (quasi-statically) the contacts must
supply ``-W_ext`` (torque about the robot COM); the verdict is "inside" when the margin
of that wrench in the stance's feasible set is at least ``-threshold``. Scoring the
verdicts and fitting the monitor to them: :mod:`microgait.execution.monitor_calibration`
(its names are re-exported here).

Any robot: the limbs and their joint counts come from the spec (joint slices, each limb's
IK); a stance of more than four grasps uses the monitor's 4+ settings.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from microgait.control.computed_torque import ComputedTorqueController, ControlGains
from microgait.courses import generate_course
from microgait.execution.monitor import MonitorSettings
from microgait.execution.monitor_calibration import (
    COMPLIANT_FALSE_SAFE_WEIGHT,
    COMPLIANT_MAX_FALSE_SAFE,
    DERATING_GRID,
    FALSE_SAFE_WEIGHT,
    FRICTION_GRID,
    MAX_FALSE_SAFE,
    MOMENT_STIFFNESS_GRID_M2,
    NORMAL_STIFFNESS_GRID,
    PATCH_GRID_NM,
    TIPPING_GRID_NM,
    TORSION_ARM_GRID_M,
    calibrate,
    calibrate_compliant,
    calibrate_gripper,
    calibrate_many,
    calibration_plot,
    evaluate,
)
from microgait.execution.probe_setup import LOAD_RANGE_N, ProbeCase, ProbeSetup, draw_setup
from microgait.execution.scene import build_scene
from microgait.kinematics import limb_ik
from microgait.planning.gait import GaitParams
from microgait.robots.spec import RobotSpec

__all__ = [
    "BASE_DRIFT_M",
    "BASE_TILT_RAD",
    "COMPLIANT_FALSE_SAFE_WEIGHT",
    "COMPLIANT_MAX_FALSE_SAFE",
    "DERATING_GRID",
    "FALSE_SAFE_WEIGHT",
    "FRICTION_GRID",
    "HOLD_S",
    "LOAD_RANGE_N",
    "LOST_STEPS",
    "MAX_FALSE_SAFE",
    "MOMENT_STIFFNESS_GRID_M2",
    "NORMAL_STIFFNESS_GRID",
    "PATCH_GRID_NM",
    "RAMP_S",
    "RETRACT_M",
    "SLIP_M",
    "TIPPING_GRID_NM",
    "TORSION_ARM_GRID_M",
    "MonitorSettings",
    "ProbeCase",
    "ProbeSetup",
    "calibrate",
    "calibrate_compliant",
    "calibrate_gripper",
    "calibrate_many",
    "calibration_plot",
    "draw_setup",
    "evaluate",
    "probe_margin",
    "run_probe",
    "run_probes",
]

#: Movement of a holding gripper from its grasp that counts as let go [m].
SLIP_M = 0.01
#: Consecutive steps without touch that count as let go.
LOST_STEPS = 20
#: Base displacement / rotation from its loaded start that counts as let go [m], [rad]:
#: the stance limbs are compliant (about 1e4 N/m in all, 18 mm at 240 N measured), so
#: only a base carried this far has been lost (a mechanism, e.g. two grasps turning
#: about the line through their contacts), not merely deflected.
BASE_DRIFT_M = 0.25
BASE_TILT_RAD = math.radians(15.0)
#: Lift of a released gripper along its anchor normal before the load [m].
RETRACT_M = 0.08
#: Durations [s]: release and lift, settle; the load pulse's rise, hold and fall, and the
#: watch after it. The pulse lasts as long as the gait's short-support phases (a two-
#: contact overlap of the baseline lasts 0.2-0.5 s): the monitor judges the motion wrench
#: at that timescale, and a stance that cannot hold a wrench for good may still carry it
#: that long (the robot's inertia). ``hold_s`` of :func:`run_probe` probes other scales.
RETRACT_S, SETTLE_S = 0.4, 0.4
RAMP_S, HOLD_S, WATCH_S = 0.25, 0.5, 0.5


def _smoothstep(x: np.ndarray | float) -> np.ndarray | float:
    x = np.clip(x, 0.0, 1.0)
    return x * x * x * (10.0 - 15.0 * x + 6.0 * x * x)


def run_probe(
    robot: RobotSpec,
    index: int,
    seed: int,
    gait: GaitParams | None = None,
    hold_s: float = HOLD_S,
    setup: ProbeSetup | None = None,
) -> ProbeCase:
    """Simulate probe ``index`` of the probe set ``seed`` (deterministic), or ``setup``.

    The external wrench rises over :data:`RAMP_S`, holds for ``hold_s``, falls over
    :data:`RAMP_S` and the stance is watched for :data:`WATCH_S` more.
    """
    gait = gait or GaitParams()
    setup = setup or draw_setup(robot, index, seed)
    course_seed, holding = setup.course_seed, setup.holding
    height, stance_length = setup.base_height_m, setup.stance_length_m
    direction, load = np.asarray(setup.direction, dtype=float), setup.load_n
    course = generate_course(course_seed)
    scene = build_scene(robot, course, height, stance_length, gait.grasp_yaw, gait.limb_collisions)
    model, idx = scene.model, scene.index
    data = scene.new_data()
    controller = ComputedTorqueController(
        model, idx, robot, ControlGains(gait.kp_per_s2, gait.kd_per_s)
    )
    names = robot.limb_names
    q0 = data.qpos[idx.qpos_slice].copy()
    q1 = q0.copy()
    base_R = data.xmat[idx.base_body].reshape(3, 3).copy()
    base_p = data.xpos[idx.base_body].copy()
    for k, limb in enumerate(robot.limbs):
        if k in holding:
            continue
        data.ctrl[idx.adhesion[k]] = 0.0
        site = idx.ee_site[k]
        normal = scene.start_anchors[limb.name].normal
        target = data.site_xpos[site] + RETRACT_M * normal
        rot = data.site_xmat[site].reshape(3, 3)
        cols = robot.joint_slices()[k]
        q = limb_ik(limb).solve_one(base_R.T @ (target - base_p), base_R.T @ rot, q0[cols])
        if q is not None:
            q1[cols] = q
    dt = float(model.opt.timestep)
    zeros = np.zeros_like(q0)
    n_retract = int(round(RETRACT_S / dt))
    for s in range(n_retract + int(round(SETTLE_S / dt))):
        x = min(1.0, s / n_retract)
        w = _smoothstep(x)
        wd = 30 * x**2 * (1 - x) ** 2 / RETRACT_S if x < 1.0 else 0.0
        mujoco.mj_step1(model, data)
        controller.apply(data, q0 + w * (q1 - q0), wd * (q1 - q0), zeros)
        mujoco.mj_step2(model, data)

    grip_pos = np.array([data.site_xpos[idx.ee_site[k]] for k in holding])
    normals = np.array([scene.start_anchors[names[k]].normal for k in holding])
    # contact points as the trial's monitor takes them: gripper centre less its radius
    points = grip_pos - robot.gripper.sphere_radius_m * normals
    com = data.subtree_com[idx.base_body].copy()
    base_p0 = data.xpos[idx.base_body].copy()
    base_R0 = data.xmat[idx.base_body].reshape(3, 3).copy()
    touch_adr = idx.touch_adr[list(holding)]
    lost = np.zeros(len(holding), dtype=int)
    n_ramp, n_hold = int(round(RAMP_S / dt)), int(round(hold_s / dt))
    n_total = 2 * n_ramp + n_hold + int(round(WATCH_S / dt))
    force_dir, torque_dir = direction[:3], direction[3:]  # torque [N m] per N (L = 1 m)
    let_go_load: float | None = None
    why = ""
    for s in range(n_total):
        rise = min(1.0, s / n_ramp)
        fall = min(1.0, max(0.0, (s - n_ramp - n_hold) / n_ramp))
        size = load * float(_smoothstep(rise) - _smoothstep(fall))
        # the wrench about the robot COM, applied at the base's COM
        f = size * force_dir
        arm = data.xipos[idx.base_body] - com
        data.xfrc_applied[idx.base_body, :3] = f
        data.xfrc_applied[idx.base_body, 3:] = size * torque_dir - np.cross(arm, f)
        mujoco.mj_step1(model, data)
        controller.apply(data, q1, zeros, zeros)
        mujoco.mj_step2(model, data)
        if data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number:
            let_go_load, why = size, "diverged"
            break
        slip = np.linalg.norm(
            np.array([data.site_xpos[idx.ee_site[k]] for k in holding]) - grip_pos, axis=1
        )
        no_touch = data.sensordata[touch_adr] <= 0.0
        lost = np.where(no_touch, lost + 1, 0)
        drift = float(np.linalg.norm(data.xpos[idx.base_body] - base_p0))
        tilt_cos = (np.trace(base_R0.T @ data.xmat[idx.base_body].reshape(3, 3)) - 1.0) / 2.0
        tilt = math.acos(max(-1.0, min(1.0, tilt_cos)))
        if slip.max() > SLIP_M or lost.max() >= LOST_STEPS:
            k = holding[int(np.argmax(np.maximum(slip / SLIP_M, lost / LOST_STEPS)))]
            let_go_load, why = size, f"gripper {names[k]}"
            break
        if drift > BASE_DRIFT_M or tilt > BASE_TILT_RAD:
            let_go_load, why = size, "base carried away"
            break
    return ProbeCase(
        index=index,
        course_seed=course_seed,
        holding=tuple(names[k] for k in holding),
        points=points,
        normals=normals,
        com=com,
        direction=direction,
        load_n=load,
        let_go=let_go_load is not None,
        let_go_load_n=let_go_load,
        why=why,
    )


def probe_margin(case: ProbeCase, settings: MonitorSettings, robot: RobotSpec) -> float:
    """The monitor's margin [N] of the wrench the probe's contacts must supply."""
    return float(case.wrench_set(robot, settings).fast_margin(case.required_wrench))


def run_probes(
    robot: RobotSpec,
    n: int,
    seed: int,
    workers: int = 1,
    gait: GaitParams | None = None,
    hold_s: float = HOLD_S,
) -> list[ProbeCase]:
    """Probes ``0..n-1`` of probe set ``seed`` (in ``workers`` processes)."""
    if workers <= 1:
        return [run_probe(robot, i, seed, gait, hold_s) for i in range(n)]
    import concurrent.futures as cf
    import multiprocessing as mp
    import os

    from microgait._process import die_with_driver  # workers end with the driver

    with cf.ProcessPoolExecutor(
        workers,
        mp_context=mp.get_context("spawn"),
        initializer=die_with_driver,
        initargs=(os.getpid(),),
    ) as pool:
        return list(
            pool.map(run_probe, [robot] * n, range(n), [seed] * n, [gait] * n, [hold_s] * n)
        )
