"""Per-stride signal buffers: one row per 1 kHz step, post-processed in blocks.

The control loop copies ``sensordata``, the motor torques, the limb joint velocities and
positions, and the free-swing flags into preallocated arrays; everything derived from them
(whole-body and swing-induced wrenches, work, RMS values) is computed vectorized when a
chunk is checked or the stride ends. Nothing per step allocates, and memory is bounded by
the longest stride.
"""

from __future__ import annotations

import mujoco
import numba
import numpy as np

from microgait.kinematics.dls_kernels import rodrigues_into
from microgait.metrics import MetricAccumulator
from microgait.metrics.accumulators import WB_FILTER_WINDOW_S
from microgait.robots.mjcf import RobotIndex
from microgait.robots.spec import AXIS_VECTORS, RobotSpec


@numba.njit(cache=True, nogil=True)
def _swing_wrench_rows(
    free: np.ndarray,
    touch: np.ndarray,
    q: np.ndarray,
    sens: np.ndarray,
    first_joint: np.ndarray,
    mounts: np.ndarray,
    axis1: np.ndarray,
    hips: np.ndarray,
    force_adr: np.ndarray,
    torque_adr: np.ndarray,
    out: np.ndarray,
) -> None:
    """Per row, the summed wrench of the limbs in free swing (free and not touching) on
    the base (base frame, torque about the base origin) into ``out`` (n, 6); NaN rows
    where none is. A limb's hip frame in the base frame is its mount rotation times the
    rotation of its first joint (the sensor site sits on that joint's body)."""
    n_limbs = free.shape[1]
    R1, R, f = np.empty((3, 3)), np.empty((3, 3)), np.empty(3)
    for r in range(free.shape[0]):
        swinging = False
        for k in range(n_limbs):
            if not (free[r, k] and touch[r, k] <= 0.0):
                continue
            if not swinging:
                out[r, :] = 0.0
                swinging = True
            rodrigues_into(axis1[k], q[r, first_joint[k]], R1)
            M = mounts[k]
            for a in range(3):
                for b in range(3):
                    R[a, b] = M[a, 0] * R1[0, b] + M[a, 1] * R1[1, b] + M[a, 2] * R1[2, b]
            fa, ta = force_adr[k], torque_adr[k]
            for a in range(3):
                f[a] = R[a, 0] * sens[r, fa] + R[a, 1] * sens[r, fa + 1] + R[a, 2] * sens[r, fa + 2]
                t = R[a, 0] * sens[r, ta] + R[a, 1] * sens[r, ta + 1] + R[a, 2] * sens[r, ta + 2]
                out[r, 3 + a] += t
                out[r, a] += f[a]
            h = hips[k]
            out[r, 3] += h[1] * f[2] - h[2] * f[1]
            out[r, 4] += h[2] * f[0] - h[0] * f[2]
            out[r, 5] += h[0] * f[1] - h[1] * f[0]
        if not swinging:
            out[r, :] = np.nan


class StrideRecorder:
    """Buffers of one stride and the momentum history the 0.1 s filter needs."""

    def __init__(
        self,
        model: mujoco.MjModel,
        index: RobotIndex,
        robot: RobotSpec,
        monitor_window_s: float = WB_FILTER_WINDOW_S,
    ) -> None:
        self.index = index
        self.mass = robot.total_mass_kg
        self.dt = float(model.opt.timestep)
        self.window = int(round(WB_FILTER_WINDOW_S / self.dt))
        #: the wrench monitor's averaging window [steps]
        self.monitor_window = max(1, int(round(monitor_window_s / self.dt)))
        self._keep = max(self.window, self.monitor_window)
        self.n_sens = model.nsensordata
        self.n_limbs = len(robot.limbs)
        self.n_joints = robot.n_joints
        #: per limb, the column of its first joint
        self.first_joint = [cols.start for cols in robot.joint_slices()]
        self.hips = np.array([l.mount_position_m for l in robot.limbs])
        self.mounts = np.array([l.rotation_limb_to_base() for l in robot.limbs])
        self.axis1 = np.array([AXIS_VECTORS[l.joints[0].axis] for l in robot.limbs], dtype=float)
        self._first_joint = np.array(self.first_joint, dtype=np.int64)
        self._force_adr = np.array(index.hip_force_adr, dtype=np.int64)
        self._torque_adr = np.array(index.hip_torque_adr, dtype=np.int64)
        self._history = np.zeros((0, 6))  # momenta of the last steps of earlier strides
        self.capacity = 0
        #: steps of this stride handed to the trial's step count / to the monitors
        self.written = 0
        self.checked = 0

    def start_stride(self, n_steps: int) -> None:
        if n_steps > self.capacity:
            self.capacity = n_steps
            self.sens = np.zeros((n_steps, self.n_sens))
            self.tau = np.zeros((n_steps, self.n_joints))
            self.qvel = np.zeros((n_steps, self.n_joints))
            self.q = np.zeros((n_steps, self.n_joints))
            self.free = np.zeros((n_steps, self.n_limbs), dtype=bool)
        self.written = 0
        self.checked = 0

    def advance(self, done: int) -> int:
        """Mark the stride's first ``done`` steps as recorded; returns how many are new."""
        new = done - self.written
        self.written = done
        return new

    def take_unchecked(self, done: int) -> int:
        """The first step the monitors have not seen yet; steps up to ``done`` count as
        seen from now on."""
        lo = self.checked
        self.checked = done
        return lo

    @property
    def history_rows(self) -> int:
        """The most momentum rows kept from earlier strides."""
        return self._keep

    @property
    def history(self) -> np.ndarray:
        """(n, 6) momenta of the last steps of earlier strides, oldest first (read only)."""
        view = self._history.view()
        view.flags.writeable = False
        return view

    def mark_checked(self, upto: int) -> None:
        """Steps up to ``upto`` count as seen by the monitors (the compiled loop proved
        their chunks quiet); an earlier mark changes nothing."""
        self.checked = max(self.checked, upto)

    # -- views -------------------------------------------------------------------------
    def touch(self, lo: int, hi: int) -> np.ndarray:
        return self.sens[lo:hi, self.index.touch_adr]

    def momenta(self, lo: int, hi: int) -> np.ndarray:
        """(n, 6) linear momentum [kg m/s] and angular momentum about the COM."""
        i, j = self.index.com_vel_adr, self.index.angmom_adr
        out = np.empty((hi - lo, 6))
        out[:, :3] = self.sens[lo:hi, i : i + 3] * self.mass
        out[:, 3:] = self.sens[lo:hi, j : j + 3]
        return out

    def filtered_wrench(self, s: int, window: int | None = None) -> np.ndarray | None:
        """Whole-body motion-induced wrench at step s of this stride (world; torque about
        the COM): the moving average of the momentum derivative over ``window`` steps
        (default the metric's 0.1 s), or None while fewer have been simulated."""
        window = self.window if window is None else window
        now = self.momenta(s, s + 1)[0]
        back = s - window
        if back >= 0:
            then = self.momenta(back, back + 1)[0]
        elif len(self._history) >= -back:
            then = self._history[back]
        else:
            return None
        return (now - then) / (window * self.dt)

    def swing_wrench(self, lo: int, hi: int) -> np.ndarray:
        """(n, 6) wrench from the limbs in free swing to the base (base frame, torque about
        the base origin), NaN rows where no limb swings freely."""
        out = np.empty((hi - lo, 6))
        _swing_wrench_rows(
            self.free[lo:hi],
            self.touch(lo, hi),
            self.q[lo:hi],
            self.sens[lo:hi],
            self._first_joint,
            self.mounts,
            self.axis1,
            self.hips,
            self._force_adr,
            self._torque_adr,
            out,
        )
        return out

    def flush(self, metrics: MetricAccumulator) -> None:
        """Add the stride's recorded steps to the metrics and keep the momentum tail."""
        n = self.written
        if n == 0:
            return
        i, j = self.index.com_vel_adr, self.index.angmom_adr
        metrics.add_block(
            self.sens[:n, i : i + 3],
            self.sens[:n, j : j + 3],
            self.tau[:n],
            self.qvel[:n],
            self.swing_wrench(0, n),
        )
        tail = self.momenta(max(0, n - self._keep), n)
        self._history = np.vstack([self._history, tail])[-self._keep :]
        self.written = 0
