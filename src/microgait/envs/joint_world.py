"""HandrailCrawl's simulation: joint targets at the control rate, tracked at 1 kHz.

One control period (20 steps at 50 Hz) runs the trial's compiled 1 kHz loop
(:class:`microgait.execution.kernel.StepLoop`: the computed-torque law of Eq. (3) on the
period's joint targets and their derivatives) on the world of a
:class:`~microgait.execution.trial.TrialRunner` (its scene, controller, recorder, metrics
and monitors), then checks the period as the trial checks its chunks:

* grasps: a gripper *holds* from the period its adhesion command is on (>= 0.5) and it
  touches a rail, until a period whose command is off; the grasp monitor
  (:class:`~microgait.execution.monitor.GraspMonitor`) watches the holding grippers over
  every step; no gripper holding ends the episode too (``grasp_lost``);
* collisions (:class:`~microgait.execution.collisions.CollisionWatch`): a limb may touch
  the rails of the anchors nearest its gripper (``ALLOWED_ANCHORS``) and the one it holds;
* Eq. (1) (:class:`~microgait.execution.wrench_check.WrenchCheck`): the whole-body wrench
  averaged over ``monitor_window_s`` against the set of the touching grippers;
* divergence: MuJoCo's bad-state counters at every step.
"""

from __future__ import annotations

import numpy as np

from microgait.envs import fast
from microgait.execution import kernel
from microgait.execution.trial import TrialRunner
from microgait.execution.wrench_check import WrenchCheck
from microgait.outcome import FailureReason
from microgait.planning.stride import LimbContact

#: Adhesion command at or above which a gripper grasps [-] (the actuator takes 0..1).
ADHESION_ON = 0.5
#: Anchors (nearest to its gripper) whose rails a limb may touch, besides the one it holds.
ALLOWED_ANCHORS = 2
#: Control periods the recorder keeps before it adds them to the metrics.
RECORD_PERIODS = 50


class JointLevelWorld:
    """The joint-level step on one trial's world.

    Args:
        runner: a fresh trial (its world at the start stance; its own stride loop unused).
        steps_per_period: simulation steps per control period.

    Attributes:
        holding: (n_limbs,) bool, the grippers holding now.
        contacts: per limb, its grasp (the anchor it holds or held last, at the gripper
            pose measured when it grasped).
        nearest, nearest_index: per limb, the ``ALLOWED_ANCHORS`` anchors nearest its
            gripper (nearest first), and their indices in ``course.anchors``.
        work_j: mechanical work so far [J] (the ``mechanical_work`` metric, summed per
            period).
    """

    def __init__(self, runner: TrialRunner, steps_per_period: int) -> None:
        self.runner = runner
        self.model, self.data, self.index = runner.model, runner.data, runner.index
        self.dt = runner.dt
        self.n = int(steps_per_period)
        self.names = list(runner.limb_names)
        idx, data = self.index, self.data
        # the trial's own loop (compiled where it loads, else its Python reference)
        self.loop = runner.loop
        self.block = RECORD_PERIODS * self.n
        self.rec = runner.recorder
        adhesion = np.asarray(idx.adhesion)
        contiguous = len(adhesion) and (np.diff(adhesion) == 1).all()
        self._adhesion = slice(adhesion[0], adhesion[-1] + 1) if contiguous else adhesion
        self.ranges = runner.ranges  # the proximity rays, cast on demand
        self.rec.start_stride(self.block)
        self.offset = 0
        n_joints = len(idx.qpos_limb)
        self.q_des = np.zeros((self.block, n_joints))
        self.qd_des = np.zeros((self.block, n_joints))
        self.qdd_des = np.zeros((self.block, n_joints))
        self.holding = np.ones(len(self.names), dtype=bool)
        self.contacts: dict[str, LimbContact] = dict(runner.stance.contacts)
        self.course = runner.course
        self._anchor_xyz = np.array([a.position for a in self.course.anchors])
        self.work_j = 0.0
        self._bad = [data.warning[w] for w in kernel.BAD_STATE_WARNINGS]
        self.nearest: list[tuple] = []
        self.nearest_index = np.zeros((len(self.names), ALLOWED_ANCHORS), dtype=np.int64)
        self._nearest_fn = fast.functions()[0]
        self._nearest_buffer = np.zeros((len(self.names), ALLOWED_ANCHORS), dtype=np.int64)
        self._allowed_key: tuple[bytes, list[int]] | None = None
        self._update_allowed()

    # -- one period --------------------------------------------------------------------
    def targets(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(n, n_joints) the next period's joint targets [rad] and their first two
        derivatives, one row per step: views to fill before :meth:`period`."""
        if self.offset + self.n > self.block:
            self.flush()
        rows = slice(self.offset, self.offset + self.n)
        return self.q_des[rows], self.qd_des[rows], self.qdd_des[rows]

    def period(self, adhesion: np.ndarray) -> tuple[FailureReason, str] | None:
        """Run one control period on the rows :meth:`targets` gave; returns the failure
        that ends the episode, or None.

        Args:
            adhesion: (n_limbs,) adhesion commands in [0, 1] for the whole period.
        """
        data, rec = self.data, self.rec
        lo, hi = self.offset, self.offset + self.n
        data.ctrl[self._adhesion] = adhesion
        self.holding &= adhesion >= ADHESION_ON  # a command off releases the grasp
        rec.free[lo:hi] = ~self.holding
        reached = self._run(lo, hi)
        self.runner.steps += rec.advance(reached)  # the trial result's sim_steps
        self.offset = reached
        tau, qvel = rec.tau[lo:reached], rec.qvel[lo:reached]
        self.work_j += float(np.abs(tau * qvel).sum()) * self.dt
        if reached < hi or not np.isfinite(data.qacc).all():
            return (
                FailureReason.DIVERGED,
                f"non-finite or huge state or control at t={data.time:.3f} s",
            )
        return self._check(lo, hi, adhesion)

    def _run(self, lo: int, hi: int) -> int:
        """Steps ``lo .. hi-1`` of the record block; the step whose state went bad, or hi."""
        rec = self.rec
        return self.loop.run(
            lo, hi, self.q_des, self.qd_des, self.qdd_des, rec.sens, rec.tau, rec.qvel, rec.q
        )

    def _check(self, lo: int, hi: int, adhesion: np.ndarray) -> tuple[FailureReason, str] | None:
        """The monitors of the period's steps ``lo .. hi-1``."""
        data, idx, rec, runner = self.data, self.index, self.rec, self.runner
        lost = runner.grasp_monitor.update_block(rec.touch(lo, hi), self._range, self.holding)
        if lost is not None:
            return (
                FailureReason.GRASP_LOST,
                f"limb {self.names[lost]} detached at t={data.time:.3f} s",
            )
        touching = data.sensordata[idx.touch_adr] > 0.0
        self._update_allowed()
        engaged = adhesion >= ADHESION_ON
        grasping = engaged & touching & ~self.holding
        if grasping.any():
            for k in np.flatnonzero(grasping):
                self._grasp(int(k))
        if not self.holding.any():
            return FailureReason.GRASP_LOST, f"no limb is holding at t={data.time:.3f} s"
        watch = runner.collisions
        if watch.enabled:
            collision = watch.check(data)
            if collision is not None:
                return FailureReason(collision.reason), collision.detail
        wrench = rec.filtered_wrench(hi - 1, rec.monitor_window)
        if wrench is not None:
            key = WrenchCheck.stance_key(self.names, self.holding, touching, adhesion > 0.0)
            check = runner.wrench_check
            residual = check.check(
                key,
                lambda key: check.stance_contacts(
                    key,
                    self.holding,
                    self.contacts,
                    data.site_xpos[idx.ee_site],
                    self.nearest,
                ),
                data.subtree_com[idx.base_body],
                wrench,
                exact=False,
            )
            if residual is not None:
                return (
                    FailureReason.WRENCH_INFEASIBLE,
                    f"wrench residual {residual:.1f} N at t={data.time:.3f} s",
                )
        return None

    # -- proximity, grasps and allowed rails -------------------------------------------
    def _range(self, k: int) -> float:
        """Gripper ``k``'s range now [m], for the grasp monitor (execution/proximity.py)."""
        return self.ranges.cast(self.data, k)

    def update_ranges(self) -> None:
        """Every gripper's range, cast now, in its sensordata slot (for the observation)."""
        cast, data = self.ranges.cast, self.data
        data.sensordata[self.index.range_adr] = [cast(data, k) for k in range(len(self.names))]

    def _update_allowed(self) -> None:
        """Per limb, the anchors nearest its gripper; it may touch their rails (and its
        held anchor's)."""
        nearest = self._nearest_buffer
        self._nearest_fn(self.data.site_xpos[self.index.ee_site], self._anchor_xyz, nearest)
        key = (nearest.tobytes(), [self.contacts[name].anchor.id for name in self.names])
        if key == self._allowed_key:
            return
        self._allowed_key = key
        self.nearest_index = nearest.copy()
        anchors = self.course.anchors
        self.nearest = [tuple(anchors[i] for i in row) for row in self.nearest_index]
        watch = self.runner.collisions
        for k, held in enumerate(key[1]):
            watch.allow(k, {a.id for a in self.nearest[k]} | {held})

    def _grasp(self, k: int) -> None:
        """Limb k grasps the anchor nearest its gripper, at its measured pose."""
        site = self.index.ee_site[k]
        self.contacts[self.names[k]] = LimbContact(
            self.nearest[k][0],
            self.data.site_xpos[site].copy(),
            self.data.site_xmat[site].reshape(3, 3).copy(),
        )
        self.holding[k] = True

    def flush(self) -> None:
        """Add the recorded periods to the trial's metrics and start a new record block."""
        self.rec.flush(self.runner.metrics)
        self.rec.start_stride(self.block)
        self.offset = 0
