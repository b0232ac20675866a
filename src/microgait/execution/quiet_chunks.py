"""Quiet monitoring chunks: the 10 ms checks the compiled loop can settle by itself.

Most 10 ms chunks of a trial change nothing: every stance gripper touches its rail, no
forbidden contact exists, and the wrench monitor's Lipschitz bound proves the margin is
no new minimum and no failure, so :func:`~microgait.execution.chunk_check.check_chunk` runs its Python only to
find that. :func:`~microgait.execution._jit_loop.chunk_is_quiet` makes the same tests in
the compiled loop, on the same buffers and MuJoCo arrays, and hands a chunk to Python
only when one of them cannot be proven; the trial's results are therefore the same to
the bit (tested against the loop that stops at every chunk). :class:`QuietChunks` holds
what that function reads: fixed tables of the scene, live views of ``mjData`` (MuJoCo's
contact list read in place through its introspected layout), and the monitors' state,
refreshed by the trial after each Python chunk.

Options the fast path cannot mirror turn it off for the trial (``disturbance``,
``record_every``, ``frame_callback``): every chunk then goes to Python as before.
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from microgait.execution import _quiet_layout as jit
from microgait.execution.collisions import OTHER_OWNER, RAIL_OWNER, CollisionWatch
from microgait.execution.grasp_monitor import GraspMonitor
from microgait.execution.mj_layout import contact_layout, data_view
from microgait.execution.monitor import WrenchMonitor
from microgait.execution.options import CHUNK_STEPS
from microgait.execution.recorder import StrideRecorder
from microgait.execution.wrench_check import WrenchCheck
from microgait.robots.mjcf import RobotIndex

if TYPE_CHECKING:
    from microgait.execution.trial import TrialRunner

#: every how many chunks a trial with a wall-time budget and no progress callback
#: stops to read the clock (a timeout fires up to this many 10 ms chunks later)
WALL_CLOCK_CHUNKS = 100


class QuietChunks:
    """What the compiled loop reads to prove a chunk quiet, for one trial.

    Args:
        model, data: the trial's world.
        index: its robot's addresses.
        recorder: the stride buffers (mass, window, sensor addresses).
        collisions: the collision watch (owner tables and allowed rails).
        stance: the gripper cycle's live stance mask.
        x_start: the base's start x [m]; traversal: the course length to walk [m].
        chunk_steps: steps per monitoring chunk; stop_every: stop at the chunks whose
            trial step count is a multiple of it (0: never).
        enabled: whether the fast path is possible at all (:attr:`fast_path`).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        index: RobotIndex,
        recorder: StrideRecorder,
        collisions: CollisionWatch,
        stance: np.ndarray,
        x_start: float,
        traversal_m: float,
        chunk_steps: int,
        stop_every: int,
        enabled: bool,
    ) -> None:
        n_limbs = len(index.touch_adr)
        size, dist_off, geom_off = contact_layout()
        arena_bytes = int(model.narena)
        arena0 = int(data_view(data, "arena", ctypes.c_size_t)[0])
        #: whether the loop may settle chunks at all (the compiled loop can)
        self.fast_path = enabled
        #: whether it does in this stride (:meth:`start_stride`)
        self.enabled = enabled
        self.flags = np.zeros(jit.N_FLAGS, dtype=np.int64)
        f = self.flags
        f[jit.F_CHUNK] = chunk_steps
        f[jit.F_STOP_EVERY] = stop_every
        f[jit.F_COLLISIONS] = int(collisions.enabled)
        f[jit.F_WINDOW] = recorder.monitor_window
        f[jit.F_COM_VEL] = index.com_vel_adr
        f[jit.F_ANGMOM] = index.angmom_adr
        f[jit.F_CONTACT_SIZE] = size
        f[jit.F_CONTACT_DIST] = dist_off
        f[jit.F_CONTACT_GEOM] = geom_off
        f[jit.F_ARENA_BYTES] = arena_bytes
        f[jit.F_RAIL] = RAIL_OWNER
        f[jit.F_OTHER] = OTHER_OWNER
        self.params = np.zeros(jit.N_PARAMS)
        p = self.params
        p[jit.P_MASS] = recorder.mass
        p[jit.P_DT] = recorder.dt
        p[jit.P_X_START] = x_start
        p[jit.P_TRAVERSAL] = traversal_m
        p[jit.P_SIM_BUDGET] = math.inf
        self.bound = np.zeros(jit.N_BOUND)
        self.key_code = np.zeros(n_limbs, dtype=np.int64)
        #: the momenta of the last steps of earlier strides (the recorder's tail)
        self.history = np.zeros((max(recorder.history_rows, 1), 6))
        self.tuple = (
            self.flags,
            self.params,
            np.ascontiguousarray(index.touch_adr, dtype=np.int64),
            stance,
            self.key_code,
            self.bound,
            np.ascontiguousarray(collisions.owner, dtype=np.int64),
            np.ascontiguousarray(collisions.rail_anchor, dtype=np.int64),
            collisions.allowed_table,
            np.ctypeslib.as_array(
                (ctypes.c_double * max(arena_bytes // 8, 1)).from_address(arena0)
            ),
            np.ctypeslib.as_array((ctypes.c_int32 * max(arena_bytes // 4, 1)).from_address(arena0)),
            data_view(data, "contact", ctypes.c_int64),
            data_view(data, "ncon", ctypes.c_int32),
            arena0,
            data.qacc,
            data.qpos,
            data.subtree_com[index.base_body],
            data_view(data, "time", ctypes.c_double),
            data.ctrl,
            np.ascontiguousarray(index.adhesion, dtype=np.int64),
            self.history,
        )
        self._owners = (model, data)  # the views' memory stays alive

    @classmethod
    def of(cls, runner: TrialRunner, compiled: bool) -> QuietChunks:
        """The tables of a trial whose loop is compiled (``compiled``) or not."""
        return cls(
            runner.model,
            runner.data,
            runner.index,
            runner.recorder,
            runner.collisions,
            runner.grippers.stance,
            runner.x_start,
            runner.options.traversal_m,
            CHUNK_STEPS,
            0,
            enabled=compiled,
        )

    def start_stride(self, runner: TrialRunner) -> None:
        """A stride begins: the recorder's momentum tail, the budgets, and whether the
        fast path is on for it, from the trial's options as they are now (a caller may set
        a frame callback or a progress report after building the trial). It is on where
        :attr:`fast_path` allows and no option needs every chunk (a disturbance, the time
        series, frames); the loop stops at the progress reports' chunks when the trial
        reports progress, every ``WALL_CLOCK_CHUNKS`` chunks when it has a wall-clock
        budget."""
        opts = runner.options
        tail = runner.recorder.history
        self.history[: len(tail)] = tail
        self.flags[jit.F_HISTORY] = len(tail)
        budget = runner.sim_budget_s
        self.params[jit.P_SIM_BUDGET] = math.inf if budget is None else budget
        self.params[jit.P_TRAVERSAL] = opts.traversal_m
        if opts.progress:
            stop_every = runner.progress_steps
        elif opts.wall_time_budget_s is not None:
            stop_every = WALL_CLOCK_CHUNKS * CHUNK_STEPS
        else:
            stop_every = 0
        self.flags[jit.F_STOP_EVERY] = stop_every
        self.enabled = (
            self.fast_path
            and runner.disturbance is None
            and not opts.record_every
            and opts.frame_callback is None
        )

    def before_run(self, base_steps: int, grasp: GraspMonitor) -> tuple:
        """The tuple for one call of the loop: the trial's step count at the stride's
        step 0, and whether a gripper carries a no-touch run into the next chunk."""
        f = self.flags
        f[jit.F_WATCH] = int(self.enabled)
        f[jit.F_BASE_STEPS] = base_steps
        f[jit.F_GRASP_CLEAR] = int(not grasp.lost_steps.any())
        return self.tuple

    def after_wrench_check(
        self, monitor: WrenchMonitor, check: WrenchCheck, limb_names: Sequence[str]
    ) -> None:
        """Copy the wrench monitor's state after a Python chunk's check."""
        monitor.bound_state(limb_names, self.bound, self.key_code)
        self.bound[jit.B_MIN] = check.min_margin
        self.bound[jit.B_THRESHOLD] = monitor.threshold
