"""Calibrate the wrench monitor against simulated detachment (``microgait probe-monitor``).

One probe: a random course and start posture, a random subset of 2, 3 or 4 limbs holding
their anchors (the others released and lifted clear), the computed-torque controller
holding the posture, and an external wrench on the base that grows along a random
direction of the normalized wrench space ``(f, tau / L)`` to a random final size
(log-uniform) over :data:`RAMP_S`, holds it for :data:`HOLD_S` (as long as the gait's
two-contact phases), lets it fall, and watches the stance a while longer. The simulation says whether the stance held it:

* **let go**: a holding gripper moved more than :data:`SLIP_M` from where it held, lost
  touch for :data:`LOST_STEPS` steps, or the base was carried more than
  :data:`BASE_DRIFT_M` / :data:`BASE_TILT_RAD` away (the contacts did not supply the
  wrench, so the robot accelerated away);
* **held**: none of these by the end of the hold.

The monitor's verdict on the same wrench: held (quasi-statically) the contacts must
supply ``-W_ext`` (torque about the robot COM); the verdict is "inside" when the margin
of that wrench in the stance's feasible set is at least ``-threshold``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from microgait.control.computed_torque import ComputedTorqueController, ControlGains
from microgait.courses import generate_course
from microgait.errors import ConfigError
from microgait.execution.monitor import MonitorSettings, stance_wrench_set
from microgait.execution.scene import build_scene
from microgait.kinematics import limb_ik
from microgait.planning.gait import GaitParams
from microgait.robots.spec import RobotSpec
from microgait.wrench.compliant_set import (
    CompliantStanceSet,
    GripperCapacity,
    LoadSharing,
    required_capacity,
)
from microgait.wrench.gripper_set import GripperWrenchSet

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
#: Range of the final wrench size [N] (normalized space, torques over L = 1 m).
LOAD_RANGE_N = (10.0, 2000.0)


@dataclass(frozen=True)
class ProbeCase:
    """One probe's set-up and its simulated outcome.

    Attributes:
        index: probe number; course_seed: the course; holding: the limbs that grasp.
        points: (n, 3) contact points of the holding grippers (rail surface, world) [m].
        normals: (n, 3) their anchor normals. com: (3,) robot COM when the load starts [m].
        direction: (6,) unit direction of the external wrench in (f, tau / L), torque
            about the COM. load_n: final size of the external wrench [N].
        let_go: the stance did not hold the load; let_go_load_n: the size when it let go (or
            where the pulse stood then).
        why: what let go (a gripper, the base), or "".
    """

    index: int
    course_seed: int
    holding: tuple[str, ...]
    points: np.ndarray
    normals: np.ndarray
    com: np.ndarray
    direction: np.ndarray
    load_n: float
    let_go: bool
    let_go_load_n: float | None
    why: str

    @property
    def required_wrench(self) -> np.ndarray:
        """(6,) the wrench the contacts must supply at the final load (``-W_ext``),
        physical units (torque about :attr:`com` [N m], L = 1 m)."""
        return -self.load_n * self.direction


def _smoothstep(x: np.ndarray | float) -> np.ndarray | float:
    x = np.clip(x, 0.0, 1.0)
    return x * x * x * (10.0 - 15.0 * x + 6.0 * x * x)


@dataclass(frozen=True)
class ProbeSetup:
    """What one probe loads: the course, posture, holding limbs (indices) and the load."""

    course_seed: int
    base_height_m: float
    stance_length_m: float
    holding: tuple[int, ...]
    direction: np.ndarray
    load_n: float


def draw_setup(robot: RobotSpec, index: int, seed: int) -> ProbeSetup:
    """The random set-up of probe ``index`` of probe set ``seed``."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, index]))
    course_seed = int(rng.integers(0, 2**31 - 1))
    height = float(rng.uniform(0.6, 0.9))
    stance_length = float(rng.uniform(0.6, 1.2))
    n_hold = int(rng.integers(2, min(4, len(robot.limbs)) + 1))
    holding = tuple(sorted(rng.choice(len(robot.limbs), size=n_hold, replace=False).tolist()))
    direction = rng.normal(size=6)
    direction /= np.linalg.norm(direction)
    lo, hi = LOAD_RANGE_N
    load = float(math.exp(rng.uniform(math.log(lo), math.log(hi))))
    return ProbeSetup(course_seed, height, stance_length, holding, direction, load)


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
    wrench_set = stance_wrench_set(
        case.points,
        case.normals,
        np.ones(len(case.points), dtype=bool),
        case.com,
        robot,
        settings,
    )
    return float(wrench_set.fast_margin(case.required_wrench))


def evaluate(
    cases: list[ProbeCase], margins: list[float] | np.ndarray, threshold_n: float
) -> dict[str, Any]:
    """Agreement of the verdicts (inside iff margin >= -threshold) with the simulation."""
    let_go = np.array([c.let_go for c in cases])
    inside = np.asarray(margins) >= -threshold_n
    n = len(cases)
    grasps = np.array([len(c.holding) for c in cases])
    by = {}
    for g in sorted(set(grasps.tolist())):
        sel = grasps == g
        by[str(g)] = {
            "n": int(sel.sum()),
            "let_go": int(let_go[sel].sum()),
            "agreement": float(np.mean(inside[sel] == ~let_go[sel])),
            "false_safe": int((inside[sel] & let_go[sel]).sum()),
            "false_unsafe": int((~inside[sel] & ~let_go[sel]).sum()),
        }
    return {
        "n": n,
        "agreement": float(np.mean(inside == ~let_go)) if n else float("nan"),
        "false_safe_rate": float(np.mean(inside & let_go)) if n else float("nan"),
        "false_unsafe_rate": float(np.mean(~inside & ~let_go)) if n else float("nan"),
        "threshold_n": float(threshold_n),
        "let_go": int(let_go.sum()),
        "by_grasps": by,
    }


#: Calibration grid of the ``gripper`` model: effective patch moment [N m] and derating [-].
PATCH_GRID_NM = (0.0, 10.0, 20.0, 40.0, 60.0, 80.0, 120.0, 160.0, 240.0)
DERATING_GRID = tuple(round(0.1 * k, 1) for k in range(1, 11))
#: Calibration grid of the ``compliant`` model: the limbs' rotational over tangential
#: stiffness [m^2] and normal over tangential stiffness [-] (the computed-torque limbs
#: measure about 0.05 m^2 and 7-25 at their grippers, less in series with the soft
#: contact: docs/wrench.md), and a gripper's effective friction [-], tipping moment [N m]
#: and torsion arm [m] (one gripper alone on a free carrier: 0.22 in shear at its centre,
#: 4 N m, 9 N m of torsion at 260 N = 0.036 m).
MOMENT_STIFFNESS_GRID_M2 = (0.01, 0.02, 0.05, 0.1)
NORMAL_STIFFNESS_GRID = (2.0, 5.0, 10.0, 20.0)
FRICTION_GRID = tuple(round(0.05 * k, 2) for k in range(4, 21))
TIPPING_GRID_NM = (5.0, 10.0, 15.0, 20.0, 30.0, 40.0, 50.0, 60.0, 80.0, 100.0, 150.0)
TORSION_ARM_GRID_M = (0.02, 0.03, 0.04, 0.05, 0.06, 0.08, 0.1)
#: Largest false-safe rate a calibration may accept (overall and for each stance size).
MAX_FALSE_SAFE = 0.02
#: How much worse a false "safe" verdict (a detachment the monitor missed) counts than a
#: false alarm in the calibration's cost (the targets: <= 2 % against <= 5 %).
FALSE_SAFE_WEIGHT = 3.0
#: The compliant model's calibration maximizes agreement (a missed detachment costs as
#: much as a false alarm) with at most half the target's false safes (overall and for each
#: stance size), a margin for probe sets it was not fitted on: leave-one-set-out over the
#: fitting sets chose this over the gripper model's 3x weight (docs/wrench.md).
COMPLIANT_MAX_FALSE_SAFE = 0.01
COMPLIANT_FALSE_SAFE_WEIGHT = 1.0


def calibrate(
    cases: list[ProbeCase], robot: RobotSpec, contact_model: str = "compliant"
) -> MonitorSettings:
    """:func:`calibrate_many` of one robot's probes."""
    return calibrate_many([(robot, cases)], contact_model)


def calibrate_many(
    runs: list[tuple[RobotSpec, list[ProbeCase]]], contact_model: str = "compliant"
) -> MonitorSettings:
    """Fit the monitor's ``compliant`` (:func:`calibrate_compliant`) or ``gripper``
    (:func:`calibrate_gripper`) model to probe outcomes.

    Raises:
        ConfigError: a model with nothing to fit (``point``) or an unknown one.
        ValueError: no candidate meets the false-safe limit.
    """
    if contact_model == "compliant":
        return calibrate_compliant(runs)
    if contact_model == "gripper":
        return calibrate_gripper(runs)
    raise ConfigError(
        "contact_model", f"only compliant and gripper are calibrated, not {contact_model!r}"
    )


def _misclassified(inside: np.ndarray, let_go: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """False alarms and missed detachments of verdicts (..., n) against outcomes (n,)."""
    return (~inside & ~let_go).sum(axis=-1), (inside & let_go).sum(axis=-1)


def calibrate_compliant(
    runs: list[tuple[RobotSpec, list[ProbeCase]]],
    max_false_safe: float = COMPLIANT_MAX_FALSE_SAFE,
    false_safe_weight: float = COMPLIANT_FALSE_SAFE_WEIGHT,
) -> MonitorSettings:
    """Fit the compliant model: one gripper capacity and one load sharing for every stance.

    For each load sharing of :data:`MOMENT_STIFFNESS_GRID_M2` x :data:`NORMAL_STIFFNESS_GRID`
    the probes' loads are shared out once; a probe is "inside" for a capacity iff every
    gripper holds its share (:func:`~microgait.wrench.compliant_set.required_capacity`:
    the pull within the robot's grasp force, friction, tipping and torsion at least what
    the share needs), so the whole capacity grid (:data:`FRICTION_GRID` x
    :data:`TIPPING_GRID_NM` x :data:`TORSION_ARM_GRID_M`) is decided at once. It minimizes
    false alarms + :data:`FALSE_SAFE_WEIGHT` x missed detachments, with at most
    :data:`MAX_FALSE_SAFE` false safes overall and for each stance size; ties go to the
    larger capacities (the least conservative set the data allow), then to the first
    sharing of the grids. The threshold stays at the set's boundary (0 N).

    Raises:
        ValueError: no candidate meets the false-safe limit.
    """
    cases = [(robot, c) for robot, robot_cases in runs for c in robot_cases]
    let_go = np.array([c.let_go for _, c in cases], dtype=bool)
    sizes = np.array([MonitorSettings.column(len(c.holding)) for _, c in cases])
    groups = [sizes == k for k in np.unique(sizes)]
    mu = np.array(FRICTION_GRID)[:, None, None, None]
    tip = np.array(TIPPING_GRID_NM)[None, :, None, None]
    tor = np.array(TORSION_ARM_GRID_M)[None, None, :, None]
    best: tuple | None = None
    for l2 in MOMENT_STIFFNESS_GRID_M2:
        for kappa in NORMAL_STIFFNESS_GRID:
            sharing = LoadSharing(l2, kappa)
            need = np.array([_required(robot, c, sharing) for robot, c in cases]).T  # (4, n)
            inside = (need[0] <= 1.0) & (need[1] <= mu) & (need[2] <= tip) & (need[3] <= tor)
            alarms, missed = _misclassified(inside, let_go)
            allowed = missed <= max_false_safe * len(cases)
            for group in groups:
                group_missed = _misclassified(inside[..., group], let_go[group])[1]
                allowed &= group_missed <= max_false_safe * group.sum()
            cost = np.where(allowed, alarms + false_safe_weight * missed, np.inf)
            if not np.isfinite(cost.min()):
                continue
            for i, j, k in zip(*np.nonzero(cost == cost.min()), strict=True):
                key = (-cost[i, j, k], FRICTION_GRID[i], TIPPING_GRID_NM[j], TORSION_ARM_GRID_M[k])
                if best is None or key > best[0]:
                    best = (key, l2, kappa)
    if best is None:
        raise ValueError("no compliant calibration meets the false-safe limit")
    (_, friction, tipping, torsion), l2, kappa = best
    return MonitorSettings(
        "compliant",
        threshold_n=0.0,
        friction=friction,
        tipping_moment_nm=tipping,
        torsion_arm_m=torsion,
        moment_stiffness_m2=l2,
        normal_stiffness_ratio=kappa,
    )


def _required(robot: RobotSpec, case: ProbeCase, sharing: LoadSharing) -> np.ndarray:
    """(4,) what a probe's stance needs to hold its load under ``sharing``: the largest
    pull over the grasp force, friction, tipping and torsion any of its grippers needs."""
    grasp = robot.gripper.grasp_force_n
    # the capacity does not change the shares: any valid one will do
    stance = CompliantStanceSet(
        case.points,
        case.normals,
        GripperCapacity(grasp, 0.0, 0.0, 0.0),
        sharing,
        reference=case.com,
    )
    return required_capacity(stance.gripper_loads(case.required_wrench), grasp).max(axis=0)


def calibrate_gripper(runs: list[tuple[RobotSpec, list[ProbeCase]]]) -> MonitorSettings:
    """Fit the gripper model to probe outcomes, separately for 2, 3 and 4 grasps.

    For each stance size, over :data:`PATCH_GRID_NM` x :data:`DERATING_GRID` squared
    (patch moment, force derating, torque derating), it minimizes the misclassification
    cost (false alarms + :data:`FALSE_SAFE_WEIGHT` x missed detachments) subject to a
    false-safe rate of at most :data:`MAX_FALSE_SAFE`; ties go to the larger deratings
    (the least conservative set the data allow), then the smaller moment. A verdict is
    exact membership: ``w`` lies in ``A W`` iff ``A^-1 w`` lies in ``W``. The threshold
    stays at the set's boundary (0 N). Sizes without probes keep (0, 1, 1).

    Raises:
        ValueError: a stance size for which no combination meets the false-safe limit.
    """
    rows: dict[int, list[tuple]] = {}
    for robot, robot_cases in runs:
        for c in robot_cases:
            ws = stance_wrench_set(
                c.points,
                c.normals,
                np.ones(len(c.points), dtype=bool),
                c.com,
                robot,
                MonitorSettings("gripper"),
            )
            assert isinstance(ws, GripperWrenchSet)
            t = ws._default_table
            w = c.required_wrench.copy()
            w[3:] /= t.characteristic_length_m
            moment = np.linalg.norm(t.directions[:, 3:], axis=1) * len(c.points)
            rows.setdefault(MonitorSettings.column(len(c.holding)), []).append(
                (
                    t.support,
                    moment / t.characteristic_length_m,
                    t.directions[:, :3] @ w[:3],
                    t.directions[:, 3:] @ w[3:],
                    c.let_go,
                )
            )
    moments, forces, torques = [0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [1.0, 1.0, 1.0]
    for k, group in rows.items():
        let_go = np.array([r[4] for r in group])
        best: tuple | None = None
        for m_patch in PATCH_GRID_NM:
            for kf in DERATING_GRID:
                for kt in DERATING_GRID:
                    inside = np.array(
                        [
                            np.min(h + m_patch * tn - pf / kf - pt / kt) >= 0.0
                            for h, tn, pf, pt, _ in group
                        ]
                    )
                    false_safe = float(np.mean(inside & let_go))
                    if false_safe > MAX_FALSE_SAFE:
                        continue
                    cost = int((~inside & ~let_go).sum()) + FALSE_SAFE_WEIGHT * int(
                        (inside & let_go).sum()
                    )
                    key = (-cost, kf + kt, -m_patch)
                    if best is None or key > best[0]:
                        best = (key, m_patch, kf, kt)
        if best is None:
            raise ValueError(f"no calibration meets the false-safe limit for {k + 2} grasps")
        _, moments[k], forces[k], torques[k] = best
    return MonitorSettings("gripper", tuple(moments), tuple(forces), tuple(torques), 0.0)  # type: ignore[arg-type]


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


def calibration_plot(
    cases: list[ProbeCase], margins: list[float] | np.ndarray, threshold_n: float, path: str
) -> None:
    """Margin of every probe against its outcome, by number of grasps."""
    margins = np.asarray(margins, dtype=float)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    grasps = np.array([len(c.holding) for c in cases])
    let_go = np.array([c.let_go for c in cases])
    loads = np.array([c.load_n for c in cases])
    for g, marker in ((2, "o"), (3, "s"), (4, "^")):
        for outcome, colour in ((False, "tab:blue"), (True, "tab:red")):
            sel = (grasps == g) & (let_go == outcome)
            if sel.any():
                ax.scatter(
                    loads[sel],
                    margins[sel],
                    marker=marker,
                    c=colour,
                    s=18,
                    label=f"{g} grasps, {'let go' if outcome else 'held'}",
                )
    ax.axhline(-threshold_n, color="k", lw=1, ls="--", label="monitor threshold")
    ax.set_xscale("log")
    ax.set_yscale("symlog", linthresh=50.0)
    ax.set_xlabel("external wrench on the base |W| [N] (torque / 1 m)")
    ax.set_ylabel("monitor margin [N]")
    ax.set_title("Wrench monitor vs simulated detachment (above the line: 'inside')")
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
