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

All orders of a stride are scored in one batched call of
:func:`~microgait.wrench.score_configurations`: the configurations the orders share are
scored once, and the pool holds every distinct configuration's contacts in its own base
frame.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from microgait.planning.coordination import build_schedule
from microgait.planning.gait import GaitParams
from microgait.planning.swing import SwingPlan, plan_swing
from microgait.robots.spec import RobotSpec
from microgait.wrench import ContactModel, DisturbanceDirections, ScoreParams, score_configurations
from microgait.wrench.directions import unit_row_groups, unit_rows_kept
from microgait.wrench.score import ContactSubsets, DirectionGroups

if TYPE_CHECKING:
    from microgait.courses.anchors import Anchor
    from microgait.planning.base_trajectory import BaseTrajectory
    from microgait.planning.coordination import SwingSchedule
    from microgait.planning.stride import StanceState

#: One schedule to score: its swing schedule, the stance it starts from, the targets, the
#: base trajectory and the swings.
ScoreJob = tuple[
    "SwingSchedule", "StanceState", dict[str, "Anchor"], "BaseTrajectory", dict[str, SwingPlan]
]
#: A contact configuration in a stride: (t0 [s], t1 [s], score [J]).
Configuration = tuple[float, float, float]

#: Samples per swing used to collect its swing-induced wrench directions.
SWING_DIRECTION_SAMPLES = 12
#: No direction rows (a side that falls back to U_a).
_NONE = np.zeros((0, 3))
_NONE.setflags(write=False)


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
        self.params = ScoreParams(
            w_a=gait.score_w_a,
            w_s=gait.score_w_s,
            w_b=gait.score_w_b,
            dx_m=gait.score_dx_m,
            dtheta_rad=gait.score_dtheta_rad,
        )

    # -- disturbance directions --------------------------------------------------------
    @staticmethod
    def _swing_samples(swing: SwingPlan) -> tuple[np.ndarray, np.ndarray]:
        """Positions and swing-induced forces (world frame) sampled along one swing.

        The force is the reaction ``-m a`` of the limb's acceleration on the body, up to
        the mass; the direction set does not depend on the swing's duration (time scaling
        only scales accelerations).
        """
        t0, t1 = swing.stage_times[1], swing.stage_times[4]
        t = np.linspace(t0, t1, SWING_DIRECTION_SAMPLES + 2)[1:-1]
        samples = swing.sample(t)
        return samples.positions, -samples.accelerations

    @staticmethod
    def _base_directions(R_mid: np.ndarray, base: BaseTrajectory) -> DisturbanceDirections:
        """U_b of a stride in the base frame ``R_mid`` at its middle."""
        d = (base.p1 - base.p0) @ R_mid
        axis = base.rotvec_world @ R_mid
        # The rows are finite planner values: normalized in one pass, as the validating
        # constructor would (an absent side is an empty set there too).
        force = [d, -d] if np.linalg.norm(d) > 1e-9 else []
        torque = [axis, -axis] if np.linalg.norm(axis) > 1e-6 else []
        rows = np.array([*force, *torque]).reshape(-1, 3)
        return DisturbanceDirections.of_unit_rows(*unit_row_groups(rows, (len(force), len(torque))))

    # -- configurations ----------------------------------------------------------------
    def _unique_configurations(
        self, jobs: Sequence[ScoreJob]
    ) -> tuple[list[tuple[Any, ...]], list[list[tuple[Any, ...]]]]:
        """The distinct configurations of many schedules and where each schedule uses them.

        A configuration is identified by its job's stance, targets, base trajectory and
        swings and by its interval and contact state; orders that share a prefix of their
        swings (with an identical base trajectory) share those configurations. Intervals
        with every limb in the air have no contacts and are left out (as in the weighted
        mean).

        Returns:
            the configurations as ``(job index, t0, t1, swinging, done)`` and, per job, its
            intervals as ``(t0, t1, configuration index)``.
        """
        index: dict[tuple, int] = {}
        unique: list[tuple] = []
        per_job: list[list[tuple]] = []
        for j, (schedule, stance, targets, base, swings) in enumerate(jobs):
            context = (id(stance), id(targets), id(base), id(swings))
            intervals = []
            for t0, t1, swinging, done in schedule.configurations():
                if len(swinging) == len(self.names):
                    continue
                key = (*context, t0, t1, swinging, done)
                if key not in index:
                    index[key] = len(unique)
                    unique.append((j, t0, t1, swinging, done))
                intervals.append((t0, t1, index[key]))
            per_job.append(intervals)
        return unique, per_job

    def _base_frames(
        self, jobs: Sequence[ScoreJob], unique: list[tuple[Any, ...]]
    ) -> tuple[np.ndarray, np.ndarray, DirectionGroups]:
        """Base poses at the configurations' interval middles and each job's U_b.

        Each distinct base trajectory is sampled once, at all of its configurations'
        middles and at its own middle (the frame of its U_b).

        Returns:
            (U, 3) positions, (U, 3, 3) rotations and every configuration's U_b.
        """
        positions = np.empty((len(unique), 3))
        rotations = np.empty((len(unique), 3, 3))
        base_dirs: list[DisturbanceDirections] = [DisturbanceDirections.of_unit_rows(_NONE, _NONE)]
        base_dirs *= len(unique)
        by_base: dict[int, list[int]] = {}
        for c, (j, *_) in enumerate(unique):
            by_base.setdefault(id(jobs[j][3]), []).append(c)
        for configs in by_base.values():
            base = jobs[unique[configs[0]][0]][3]
            mids = [0.5 * (unique[c][1] + unique[c][2]) for c in configs]
            samples = base.sample(np.array([*mids, 0.5 * base.duration_s]))
            positions[configs] = samples.positions[:-1]
            rotations[configs] = samples.rotations[:-1]
            directions = self._base_directions(samples.rotations[-1], base)
            for c in configs:
                base_dirs[c] = directions
        return positions, rotations, DirectionGroups.of(base_dirs)

    def _contact_rows(
        self,
        jobs: Sequence[ScoreJob],
        unique: list[tuple[Any, ...]],
        base_p: np.ndarray,
        base_R: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, ContactSubsets]:
        """Pool of every configuration's contacts, each in its configuration's base frame.

        Each (stance, targets) context has a table of its limbs' held and target anchors
        (``2 n`` rows); a configuration's contacts are the rows of its limbs not swinging
        (the target's where the limb re-grasped), in limb order.

        Returns:
            (N, 3) positions, (N, 3) normals and every configuration's pool rows.
        """
        names = self.names
        first_row: dict[tuple[int, int], int] = {}  # (id(stance), id(targets)) -> table row
        table: list[tuple[np.ndarray, np.ndarray]] = []  # (position, normal)
        local: dict[tuple[frozenset[str], frozenset[str]], list[int]] = {}
        rows: list[int] = []
        sizes: list[int] = []
        for j, _, _, swinging, done in unique:
            _, stance, targets, _, _ = jobs[j]
            key = (id(stance), id(targets))
            first = first_row.get(key)
            if first is None:
                first = first_row[key] = len(table)
                held = [stance.contacts[name].anchor for name in names]
                for anchor in [*held, *(targets[name] for name in names)]:
                    table.append((anchor.position, anchor.normal))
            state = (swinging, done)
            offsets = local.get(state)
            if offsets is None:
                offsets = local[state] = [
                    k + (len(names) if name in done else 0)
                    for k, name in enumerate(names)
                    if name not in swinging
                ]
            rows.extend([first + k for k in offsets])
            sizes.append(len(offsets))
        index = np.array(rows, dtype=np.intp)
        counts = np.array(sizes, dtype=np.intp)
        owner = np.repeat(np.arange(len(unique)), counts)
        R = base_R[owner]
        points = np.array([p for p, _ in table])[index]
        normals = np.array([n for _, n in table])[index]
        positions = np.einsum("ni,nij->nj", points - base_p[owner], R)
        subsets = ContactSubsets.of_sorted(np.arange(len(index), dtype=np.intp), counts)
        return positions, np.einsum("ni,nij->nj", normals, R), subsets

    def _swing_rows(
        self,
        jobs: Sequence[ScoreJob],
        unique: list[tuple[Any, ...]],
        base_p: np.ndarray,
        base_R: np.ndarray,
    ) -> DirectionGroups:
        """U_s of every configuration, in its base frame (no rows where no limb swings).

        The rows are the sampled forces of the limbs swinging in it and their moments
        about its base origin; all (configuration, swinging limb) pairs are rotated at once.
        """
        index: dict[int, int] = {}  # id(swing) -> its row in the sampled swings
        sampled: list[tuple[np.ndarray, np.ndarray]] = []
        pairs: list[int] = []
        owner: list[int] = []
        for c, (j, _, _, swinging, _) in enumerate(unique):
            swings = jobs[j][4]
            for name in swinging:
                swing = swings[name]
                k = index.get(id(swing))
                if k is None:
                    k = index[id(swing)] = len(sampled)
                    sampled.append(self._swing_samples(swing))
                pairs.append(k)
                owner.append(c)
        if not owner:
            none = np.zeros(len(unique), dtype=np.intp)
            return DirectionGroups.of_unit_rows(_NONE, none, _NONE, none)
        R = base_R[owner]  # (J, 3, 3), one per (configuration, swinging limb)
        force = np.array([f for _, f in sampled])[pairs]
        points = np.array([p for p, _ in sampled])[pairs]
        torque = np.cross(points - base_p[owner][:, None, :], force)
        force_b = np.einsum("jki,jil->jkl", force, R).reshape(-1, 3)
        torque_b = np.einsum("jki,jil->jkl", torque, R).reshape(-1, 3)
        row_owner = np.repeat(np.array(owner, dtype=np.intp), force.shape[1])
        sides = []
        for rows in (force_b, torque_b):
            unit, keep = unit_rows_kept(rows)
            sides.append((unit[keep], np.bincount(row_owner[keep], minlength=len(unique))))
        return DirectionGroups.of_unit_rows(*sides[0], *sides[1])

    def _score_many(self, jobs: Sequence[ScoreJob]) -> list[list[Configuration]]:
        """Score the configurations of many schedules in one batched call.

        Distinct configurations are scored once; the pool holds each one's contacts in its
        own base frame (its subset only involves its own rows, see
        :func:`~microgait.wrench.score_configurations`).
        """
        unique, per_job = self._unique_configurations(jobs)
        if not unique:
            return [[] for _ in jobs]
        base_p, base_R, base_dirs = self._base_frames(jobs, unique)
        positions, normals, subsets = self._contact_rows(jobs, unique, base_p, base_R)
        scores = score_configurations(
            positions,
            normals,
            subsets,
            model=self.model,
            params=self.params,
            swing=self._swing_rows(jobs, unique, base_p, base_R),
            base=base_dirs,
        )
        return [[(t0, t1, scores[c].total) for t0, t1, c in intervals] for intervals in per_job]

    @staticmethod
    def _weighted(configs: list[tuple[float, float, float]]) -> float:
        total = sum(t1 - t0 for t0, t1, _ in configs)
        return sum((t1 - t0) * s for t0, t1, s in configs) / total if total > 0 else float("nan")

    def stride_score(
        self,
        schedule: SwingSchedule,
        stance: StanceState,
        targets: dict[str, Anchor],
        base: BaseTrajectory,
        swings: dict[str, SwingPlan],
    ) -> tuple[float, list[Configuration]]:
        """Duration-weighted score of one planned stride and its configurations."""
        configs = self._score_many([(schedule, stance, targets, base, swings)])[0]
        return self._weighted(configs), configs

    def scores(
        self,
        orders: Sequence[tuple[str, ...]],
        stance: StanceState,
        targets: dict[str, Anchor],
        target_poses: dict[str, tuple[np.ndarray, np.ndarray]],
        lengths: dict[str, float],
        lifts: dict[str, float],
        base_for: Callable[[float], BaseTrajectory],
        base_duration_s: float,
    ) -> list[float]:
        """Duration-weighted contact configuration score of every order.

        The swings are planned once with their nominal durations (U_s does not depend on
        the timing) and each distinct stride duration gets one base trajectory, so orders
        share the configurations they have in common.
        """
        gait = self.gait
        nominal_swings = {}
        for name in self.names:
            c = stance.contacts[name]
            p_t, R_t = target_poses[name]
            duration = gait.release_time_s + gait.grasp_time_s + lengths[name]
            nominal_swings[name] = plan_swing(
                c.position,
                c.rotation,
                p_t,
                R_t,
                clearance_m=gait.swing_clearance_m,
                lift_m=lifts[name],
                preload_m=gait.approach_preload_m,
                release_time_s=gait.release_time_s,
                grasp_time_s=gait.grasp_time_s,
                swing_duration_s=duration,
            )
        bases: dict[float, BaseTrajectory] = {}
        jobs: list[ScoreJob] = []
        for order in orders:
            schedule = build_schedule(order, lengths, gait, base_duration_s)
            duration = schedule.stride_duration_s
            if duration not in bases:
                bases[duration] = base_for(duration)
            jobs.append((schedule, stance, targets, bases[duration], nominal_swings))
        return [self._weighted(c) for c in self._score_many(jobs)]

    def rank(self, orders: Sequence[tuple[str, ...]], *args: Any) -> list[tuple[str, ...]]:
        """Orders sorted by decreasing score (stable: ties keep the enumeration order)."""
        scores = self.scores(orders, *args)
        ranked = sorted(range(len(orders)), key=lambda i: -scores[i])
        return [orders[i] for i in ranked]
