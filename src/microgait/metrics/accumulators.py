"""Incremental metric accumulators (no per-trial signal arrays are kept).

Definitions (docs/metrics.md):

* whole-body motion-induced wrench: force = d/dt of the robot's linear momentum
  ``m v_com``, torque = d/dt of its angular momentum about the COM, each derivative
  filtered by a 0.1 s moving average. The moving average of a finite-difference
  derivative over a window W is exactly the difference quotient over W:
  ``(x(t) - x(t - W)) / W``, computed from a ring buffer;
* swing-induced wrench: the wrench transferred from the swinging limbs to the base,
  summed over the limbs in swing (forces in the base frame, torques about the base origin);
* mechanical work ``W = int sum_j |tau_j omega_j| dt``; RMS joint torque and joint velocity
  over all joints and steps;
* contact score: duration-weighted mean of the planned contact configuration scores.

Peaks and RMS are over the whole trial interval (the first 0.1 s of the whole-body
wrench, before the window is full, are excluded).
"""

from __future__ import annotations

import math

import numba
import numpy as np

#: Moving-average window of the whole-body wrench [s] (methods.tex).
WB_FILTER_WINDOW_S = 0.1

#: Metric names, in the order of the ledger columns.
METRIC_NAMES = (
    "contact_score",
    "wb_force_rms",
    "wb_force_peak",
    "wb_torque_rms",
    "wb_torque_peak",
    "swing_force_rms",
    "swing_force_peak",
    "swing_torque_rms",
    "swing_torque_peak",
    "mechanical_work",
    "joint_torque_rms",
    "joint_velocity_rms",
    "traversal_time",
)


class MovingDifference:
    """Difference quotient ``(x(t) - x(t - W)) / W`` of a vector signal, from a ring buffer.

    Args:
        dim: signal dimension.
        window_steps: W in steps; ``dt`` the step [s].
    """

    def __init__(self, dim: int, window_steps: int, dt: float) -> None:
        self.buffer = np.zeros((window_steps, dim))
        self.window_s = window_steps * dt
        self.count = 0
        self.head = 0

    def push(self, value: np.ndarray) -> np.ndarray | None:
        """Add x(t); returns the filtered derivative once the window is full."""
        n = len(self.buffer)
        out = None
        if self.count >= n:
            out = (value - self.buffer[self.head]) / self.window_s
        self.buffer[self.head] = value
        self.head = (self.head + 1) % n
        self.count += 1
        return out


_BIG = float(np.finfo(float).max)


@numba.njit(cache=True, nogil=True)
def _norm3(x0: float, x1: float, x2: float) -> float:
    """``np.linalg.norm`` of a 3-vector, its operations in its order (bitwise equal)."""
    return math.sqrt((x0 * x0 + x1 * x1) + x2 * x2)


@numba.njit(cache=True, nogil=True)
def _finite(x: float) -> float:
    """``np.nan_to_num(x, nan=0.0)``: NaN to 0, infinities to the largest floats."""
    if math.isnan(x):
        return 0.0
    if x == math.inf:
        return _BIG
    if x == -math.inf:
        return -_BIG
    return x


@numba.njit(cache=True, nogil=True)
def _magnitudes(rows: np.ndarray, nan_as_zero: bool, force: np.ndarray, torque: np.ndarray) -> None:
    """The force (columns 0-2) and torque (3-5) magnitudes of wrench ``rows`` (n, 6), as
    ``np.linalg.norm(rows[:, :3], axis=1)`` computes them (after ``np.nan_to_num`` where
    ``nan_as_zero``)."""
    for r in range(rows.shape[0]):
        w = rows[r]
        if nan_as_zero:
            a, b, c = _finite(w[0]), _finite(w[1]), _finite(w[2])
            d, e, f = _finite(w[3]), _finite(w[4]), _finite(w[5])
        else:
            a, b, c, d, e, f = w[0], w[1], w[2], w[3], w[4], w[5]
        force[r] = _norm3(a, b, c)
        torque[r] = _norm3(d, e, f)


class _MagnitudeStats:
    __slots__ = ("n", "peak", "sum_sq")
    n: int
    peak: float
    sum_sq: float

    def add_many(self, magnitudes: np.ndarray) -> None:
        if len(magnitudes):
            self.sum_sq += float(magnitudes @ magnitudes)
            self.peak = max(self.peak, float(magnitudes.max()))
            self.n += len(magnitudes)

    def __init__(self) -> None:
        self.sum_sq = 0.0
        self.peak = 0.0
        self.n = 0

    def add(self, magnitude: float) -> None:
        self.sum_sq += magnitude * magnitude
        self.peak = max(self.peak, magnitude)
        self.n += 1

    def rms(self) -> float:
        return math.sqrt(self.sum_sq / self.n) if self.n else float("nan")


class MetricAccumulator:
    """Accumulates one trial's metrics step by step.

    Args:
        dt: control step [s].
        total_mass_kg: robot mass [kg] (linear momentum = mass * COM velocity).
    """

    def __init__(self, dt: float, total_mass_kg: float) -> None:
        self.dt = dt
        self.mass = total_mass_kg
        window = int(round(WB_FILTER_WINDOW_S / dt))
        self.momentum = MovingDifference(6, window, dt)
        self.wb_force = _MagnitudeStats()
        self.wb_torque = _MagnitudeStats()
        self.swing_force = _MagnitudeStats()
        self.swing_torque = _MagnitudeStats()
        self.work = 0.0
        self.torque_sq = 0.0
        self.velocity_sq = 0.0
        self.joint_samples = 0
        self.score_weighted = 0.0
        self.score_time = 0.0
        self.last_wb_wrench = np.zeros(6)
        self._momenta = np.zeros(6)
        self._power: np.ndarray | None = None

    def add_step(
        self,
        com_velocity: np.ndarray,
        angular_momentum_com: np.ndarray,
        joint_torque: np.ndarray,
        joint_velocity: np.ndarray,
        swing_wrench: np.ndarray | None,
    ) -> None:
        """One control step's signals.

        Args:
            com_velocity: (3,) robot COM velocity [m/s].
            angular_momentum_com: (3,) angular momentum about the COM [kg m^2/s].
            joint_torque: (n,) actuator torques [N m]; joint_velocity: (n,) [rad/s].
            swing_wrench: (6,) summed swing-induced wrench [N, N m], or None when no
                limb is in swing (counts as zero).
        """
        self._momenta[:3] = com_velocity
        self._momenta[:3] *= self.mass
        self._momenta[3:] = angular_momentum_com
        wrench = self.momentum.push(self._momenta)
        if wrench is not None:
            self.last_wb_wrench = wrench
            self.wb_force.add(math.sqrt(wrench[0] ** 2 + wrench[1] ** 2 + wrench[2] ** 2))
            self.wb_torque.add(math.sqrt(wrench[3] ** 2 + wrench[4] ** 2 + wrench[5] ** 2))
        if swing_wrench is None:
            self.swing_force.add(0.0)
            self.swing_torque.add(0.0)
        else:
            self.swing_force.add(float(np.linalg.norm(swing_wrench[:3])))
            self.swing_torque.add(float(np.linalg.norm(swing_wrench[3:])))
        power = np.abs(joint_torque * joint_velocity).sum()
        self.work += float(power) * self.dt
        self.torque_sq += float(joint_torque @ joint_torque)
        self.velocity_sq += float(joint_velocity @ joint_velocity)
        self.joint_samples += len(joint_torque)

    def add_block(
        self,
        com_velocity: np.ndarray,
        angular_momentum_com: np.ndarray,
        joint_torque: np.ndarray,
        joint_velocity: np.ndarray,
        swing_wrench: np.ndarray,
    ) -> None:
        """Many consecutive steps at once (same result as :meth:`add_step` per row).

        Args:
            com_velocity: (n, 3); angular_momentum_com: (n, 3); joint_torque and
                joint_velocity: (n, J); swing_wrench: (n, 6) with NaN rows where no limb
                is in swing (counted as zero).
        """
        n = len(com_velocity)
        if n == 0:
            return
        momenta = np.empty((n, 6))
        momenta[:, :3] = com_velocity * self.mass
        momenta[:, 3:] = angular_momentum_com
        md = self.momentum
        W = len(md.buffer)
        # oldest-first history of the ring buffer, then the new rows
        history = np.roll(md.buffer, -md.head, axis=0)[max(0, W - md.count) :]
        series = np.vstack([history, momenta])
        k = len(history)  # rows of history before the block
        first = max(W, k)  # first index (in series) with a full window behind it
        if first < len(series):
            wrench = (series[first:] - series[first - W : len(series) - W]) / md.window_s
            self.last_wb_wrench = wrench[-1].copy()
            force, torque = np.empty(len(wrench)), np.empty(len(wrench))
            _magnitudes(wrench, False, force, torque)
            self.wb_force.add_many(force)
            self.wb_torque.add_many(torque)
        for row in momenta[-W:]:
            md.buffer[md.head] = row
            md.head = (md.head + 1) % W
        md.count += n
        force, torque = np.empty(n), np.empty(n)
        _magnitudes(np.ascontiguousarray(swing_wrench, dtype=float), True, force, torque)
        self.swing_force.add_many(force)
        self.swing_torque.add_many(torque)
        power = np.multiply(joint_torque, joint_velocity, out=self._scratch(joint_torque.shape))
        self.work += float(np.abs(power, out=power).sum()) * self.dt
        self.torque_sq += float(np.einsum("ij,ij->", joint_torque, joint_torque))
        self.velocity_sq += float(np.einsum("ij,ij->", joint_velocity, joint_velocity))
        self.joint_samples += joint_torque.size

    def _scratch(self, shape: tuple[int, ...]) -> np.ndarray:
        """A reused (n, J) work array for the block's joint power (a fresh megabyte-sized
        temporary per stride costs more in page faults than the arithmetic)."""
        if self._power is None or self._power.shape[1:] != shape[1:] or len(self._power) < shape[0]:
            self._power = np.empty(shape)
        return self._power[: shape[0]]

    def add_configuration_score(self, score: float, duration_s: float) -> None:
        """A contact configuration that was in effect for ``duration_s``."""
        self.score_weighted += score * duration_s
        self.score_time += duration_s

    def result(self, traversal_time_s: float | None) -> dict[str, float | None]:
        """The per-trial metrics (names as in :data:`METRIC_NAMES`)."""
        nan = float("nan")
        js = self.joint_samples
        return {
            "contact_score": self.score_weighted / self.score_time if self.score_time else nan,
            "wb_force_rms": self.wb_force.rms(),
            "wb_force_peak": self.wb_force.peak if self.wb_force.n else nan,
            "wb_torque_rms": self.wb_torque.rms(),
            "wb_torque_peak": self.wb_torque.peak if self.wb_torque.n else nan,
            "swing_force_rms": self.swing_force.rms(),
            "swing_force_peak": self.swing_force.peak if self.swing_force.n else nan,
            "swing_torque_rms": self.swing_torque.rms(),
            "swing_torque_peak": self.swing_torque.peak if self.swing_torque.n else nan,
            "mechanical_work": self.work,
            "joint_torque_rms": math.sqrt(self.torque_sq / js) if js else nan,
            "joint_velocity_rms": math.sqrt(self.velocity_sq / js) if js else nan,
            "traversal_time": traversal_time_s if traversal_time_s is not None else nan,
        }
