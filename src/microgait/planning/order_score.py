"""Swing-order selection by the contact configuration score (the ``opt`` policy).

Each swing order yields a sequence of contact configurations over the stride (one per
interval between swing events). A configuration is scored with Eq. (2) in the base frame
at the planned base pose at the middle of its interval, with

* U_s = the directions of the swing-induced wrench of the limbs swinging in it: the
  reaction ``-m a`` of the planned end-effector acceleration and its moment about the
  base origin, sampled along each planned swing;
* U_b = the directions of the planned base-motion-induced wrench: the base acceleration
  (both signs: it speeds up and slows down) and the angular acceleration axis.

The order's score is the duration-weighted mean over the stride; ``opt`` is the order
with the best score (ties broken by the fixed enumeration order).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from microgait.planning.coordination import SwingSchedule, build_schedule
from microgait.planning.gait import GaitParams
from microgait.planning.swing import SwingPlan, plan_swing
from microgait.robots.spec import RobotSpec
from microgait.wrench import ContactModel, DisturbanceDirections, ScoreParams, score_configurations

#: Samples per swing used to collect its swing-induced wrench directions.
SWING_DIRECTION_SAMPLES = 12


class OrderScorer:
    """Scores swing orders of a stride for one robot and gait."""

    def __init__(self, robot: RobotSpec, gait: GaitParams) -> None:
        self.robot = robot
        self.gait = gait
        self.names = robot.limb_names
        self.radius = robot.gripper.sphere_radius_m
        self.model = ContactModel(
            friction_coefficient=robot.gripper.friction, grasp_force_n=robot.gripper.grasp_force_n
        )
        self._swing_cache: dict[int, tuple] = {}
        self.params = ScoreParams(
            w_a=gait.score_w_a,
            w_s=gait.score_w_s,
            w_b=gait.score_w_b,
            dx_m=gait.score_dx_m,
            dtheta_rad=gait.score_dtheta_rad,
        )

    # -- disturbance directions --------------------------------------------------------
    def _swing_directions(self, swing: SwingPlan, base_p: np.ndarray, base_R: np.ndarray):
        """Swing-induced force and torque directions of one swing, in the base frame."""
        key = id(swing)
        cached = self._swing_cache.get(key)
        if cached is None or cached[0] is not swing:
            t0, t1 = swing.stage_times[1], swing.stage_times[4]
            t = np.linspace(t0, t1, SWING_DIRECTION_SAMPLES + 2)[1:-1]
            samples = swing.sample(t)
            # the reaction of the limb's acceleration on the body (the direction set does
            # not depend on the swing's duration: time scaling only scales accelerations)
            cached = (swing, samples.positions, -samples.accelerations)
            self._swing_cache[key] = cached
        _, positions, force = cached
        torque = np.cross(positions - base_p, force)
        return force @ base_R, torque @ base_R  # rows expressed in the base frame

    def _base_directions(self, base) -> DisturbanceDirections:
        R_mid = base.sample(np.array([0.5 * base.duration_s])).rotations[0]
        d = (base.p1 - base.p0) @ R_mid
        axis = base.rotvec_world @ R_mid
        force = np.array([d, -d]) if np.linalg.norm(d) > 1e-9 else None
        torque = np.array([axis, -axis]) if np.linalg.norm(axis) > 1e-6 else None
        return DisturbanceDirections(force=force, torque=torque)

    # -- configurations ----------------------------------------------------------------
    def _configuration_rows(self, schedule: SwingSchedule, stance, targets, base, swings):
        """Pool rows, subsets and U_s of every configuration interval of one schedule."""
        intervals = schedule.configurations()
        mids = np.array([0.5 * (a + b) for a, b, _, _ in intervals])
        samples = base.sample(mids)
        positions, normals, subsets, swing_dirs, spans = [], [], [], [], []
        for i, (t0, t1, swinging, done) in enumerate(intervals):
            p_b, R_b = samples.positions[i], samples.rotations[i]
            subset = []
            for name in self.names:
                if name in swinging:
                    continue
                anchor = targets[name] if name in done else stance.contacts[name].anchor
                subset.append(len(positions))
                positions.append((anchor.position - p_b) @ R_b)
                normals.append(anchor.normal @ R_b)
            if not subset:
                continue
            forces, torques = [], []
            for name in swinging:
                f, tq = self._swing_directions(swings[name], p_b, R_b)
                forces.append(f)
                torques.append(tq)
            swing_dirs.append(
                DisturbanceDirections(np.concatenate(forces), np.concatenate(torques))
                if forces
                else None
            )
            subsets.append(subset)
            spans.append((t0, t1))
        return positions, normals, subsets, swing_dirs, spans

    def _score_many(self, jobs):
        """Score the configurations of many schedules (one pool of contacts per schedule:
        a configuration's support only involves its own few contacts)."""
        per_job: list[list[tuple[float, float, float]]] = []
        for schedule, stance, targets, base, swings in jobs:
            positions, normals, subsets, swing_dirs, spans = self._configuration_rows(
                schedule, stance, targets, base, swings
            )
            scores = score_configurations(
                np.array(positions), np.array(normals), subsets, model=self.model,
                params=self.params, swing=swing_dirs, base=self._base_directions(base),
            )
            per_job.append([(t0, t1, sc.total) for (t0, t1), sc in zip(spans, scores)])
        return per_job

    @staticmethod
    def _weighted(configs: list[tuple[float, float, float]]) -> float:
        total = sum(t1 - t0 for t0, t1, _ in configs)
        return sum((t1 - t0) * s for t0, t1, s in configs) / total if total > 0 else float("nan")

    def stride_score(self, schedule, stance, targets, base, swings):
        """Duration-weighted score of one planned stride and its configurations."""
        configs = self._score_many([(schedule, stance, targets, base, swings)])[0]
        return self._weighted(configs), configs

    def scores(
        self,
        orders: Sequence[tuple[str, ...]],
        stance,
        targets,
        target_poses,
        lengths: dict[str, float],
        lifts: dict[str, float],
        base_for: Callable[[float], object],
        base_duration_s: float,
    ) -> list[float]:
        """Duration-weighted contact configuration score of every order."""
        self._swing_cache.clear()
        gait = self.gait
        nominal_swings = {}
        for name in self.names:
            c = stance.contacts[name]
            p_t, R_t = target_poses[name]
            duration = gait.release_time_s + gait.grasp_time_s + lengths[name]
            nominal_swings[name] = plan_swing(
                c.position, c.rotation, p_t, R_t,
                clearance_m=gait.swing_clearance_m, lift_m=lifts[name],
                preload_m=gait.approach_preload_m, release_time_s=gait.release_time_s,
                grasp_time_s=gait.grasp_time_s, swing_duration_s=duration,
            )
        jobs = []
        for order in orders:
            schedule = build_schedule(order, lengths, gait, base_duration_s)
            jobs.append((schedule, stance, targets, base_for(schedule.stride_duration_s), nominal_swings))
        return [self._weighted(c) for c in self._score_many(jobs)]

    def rank(self, orders: Sequence[tuple[str, ...]], *args) -> list[tuple[str, ...]]:
        """Orders sorted by decreasing score (stable: ties keep the enumeration order)."""
        scores = self.scores(orders, *args)
        ranked = sorted(range(len(orders)), key=lambda i: -scores[i])
        return [orders[i] for i in ranked]
