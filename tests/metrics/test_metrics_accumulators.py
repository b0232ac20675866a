"""MetricAccumulator against closed forms of synthetic per-step signals."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from microgait.metrics import METRIC_NAMES, MetricAccumulator, MovingDifference
from microgait.metrics.accumulators import WB_FILTER_WINDOW_S

DT_S = 0.001
MASS_KG = 42.0
WINDOW_STEPS = round(WB_FILTER_WINDOW_S / DT_S)


def feed(
    acc: MetricAccumulator,
    com_velocity: np.ndarray,
    angular_momentum: np.ndarray | None = None,
    joint_torque: np.ndarray | None = None,
    joint_velocity: np.ndarray | None = None,
    swing: list[np.ndarray | None] | None = None,
) -> None:
    """Feed (n, 3) velocities and optional (n, 3) / (n, j) / n-list signals step by step."""
    n = len(com_velocity)
    zeros3 = np.zeros(3)
    zeros_j = np.zeros(2)
    for k in range(n):
        acc.add_step(
            com_velocity[k],
            angular_momentum[k] if angular_momentum is not None else zeros3,
            joint_torque[k] if joint_torque is not None else zeros_j,
            joint_velocity[k] if joint_velocity is not None else zeros_j,
            swing[k] if swing is not None else None,
        )


def times(n_steps: int, dt: float = DT_S) -> np.ndarray:
    return np.arange(n_steps) * dt


# -- whole-body wrench ------------------------------------------------------------------


def test_metric_names_match_result_keys():
    acc = MetricAccumulator(DT_S, MASS_KG)
    assert tuple(acc.result(None)) == METRIC_NAMES


@pytest.mark.parametrize("dt", [0.001, 0.002, 0.0005])
def test_constant_acceleration_gives_mass_times_acceleration(dt):
    a = np.array([0.3, -0.4, 1.2])  # |a| = 1.3 m/s^2
    v0 = np.array([0.05, 0.0, -0.02])
    t = times(600, dt)
    acc = MetricAccumulator(dt, MASS_KG)
    feed(acc, v0 + t[:, None] * a)
    m = acc.result(None)
    assert m["wb_force_peak"] == pytest.approx(MASS_KG * 1.3, rel=1e-9)
    assert m["wb_force_rms"] == pytest.approx(MASS_KG * 1.3, rel=1e-9)
    assert m["wb_torque_peak"] == 0.0
    # the first 0.1 s (the window filling) are excluded, not counted as zeros
    window = round(WB_FILTER_WINDOW_S / dt)
    assert acc.wb_force.n == len(t) - window
    np.testing.assert_allclose(acc.last_wb_wrench[:3], MASS_KG * a, rtol=1e-9)


def test_constant_angular_acceleration_gives_torque():
    alpha = np.array([2.0, 3.0, 6.0])  # |alpha| = 7 N m
    t = times(400)
    acc = MetricAccumulator(DT_S, MASS_KG)
    feed(acc, np.zeros((len(t), 3)), angular_momentum=t[:, None] * alpha)
    m = acc.result(None)
    assert m["wb_torque_peak"] == pytest.approx(7.0, rel=1e-9)
    assert m["wb_torque_rms"] == pytest.approx(7.0, rel=1e-9)
    assert m["wb_force_peak"] == 0.0
    # torque is not scaled by the mass
    np.testing.assert_allclose(acc.last_wb_wrench[3:], alpha, rtol=1e-9)


def test_sinusoid_gives_difference_quotient_amplitude():
    """v = A sin(wt) u: (v(t) - v(t-W))/W = (2A/W) sin(wW/2) cos(w(t - W/2)) u.

    With f = 2 Hz the samples hit the cosine's extrema (peak = amplitude), and 2000
    filtered samples are exactly four periods of 500 samples (RMS = amplitude / sqrt 2).
    """
    amplitude, freq = 0.2, 2.0
    omega = 2.0 * math.pi * freq
    u = np.array([2.0, -1.0, 2.0]) / 3.0
    window_s = WINDOW_STEPS * DT_S
    t = times(WINDOW_STEPS + 2000)
    acc = MetricAccumulator(DT_S, MASS_KG)
    feed(acc, amplitude * np.sin(omega * t)[:, None] * u)
    m = acc.result(None)
    filtered_amplitude = MASS_KG * 2.0 * amplitude * abs(math.sin(omega * window_s / 2)) / window_s
    assert m["wb_force_peak"] == pytest.approx(filtered_amplitude, rel=1e-9)
    assert m["wb_force_rms"] == pytest.approx(filtered_amplitude / math.sqrt(2.0), rel=1e-9)
    # the filter attenuates: the unfiltered derivative's amplitude is m A w
    assert filtered_amplitude < MASS_KG * amplitude * omega


def test_moving_difference_equals_moving_average_of_finite_differences():
    rng = np.random.default_rng(7)
    x = np.cumsum(rng.normal(size=(300, 4)), axis=0)
    window = 25
    diff = MovingDifference(4, window, DT_S)
    out = [diff.push(row) for row in x]
    assert all(o is None for o in out[:window])
    finite_diff = np.diff(x, axis=0) / DT_S  # derivative over each step
    for k in range(window, len(x)):
        moving_average = finite_diff[k - window : k].mean(axis=0)
        np.testing.assert_allclose(out[k], moving_average, rtol=1e-9, atol=1e-9)


def test_no_wb_samples_gives_nan():
    acc = MetricAccumulator(DT_S, MASS_KG)
    feed(acc, np.zeros((WINDOW_STEPS, 3)))  # window just full: no output yet
    m = acc.result(None)
    assert math.isnan(m["wb_force_rms"]) and math.isnan(m["wb_force_peak"])
    assert math.isnan(m["wb_torque_rms"]) and math.isnan(m["wb_torque_peak"])


# -- joint effort -----------------------------------------------------------------------


def test_constant_torque_and_speed_give_work_tau_omega_t():
    tau = np.array([2.0, -3.0, 0.5])
    omega = np.array([1.5, 2.0, -4.0])  # joint 2 does negative work: counted as |.|
    n_steps = 1500
    acc = MetricAccumulator(DT_S, MASS_KG)
    feed(
        acc,
        np.zeros((n_steps, 3)),
        joint_torque=np.tile(tau, (n_steps, 1)),
        joint_velocity=np.tile(omega, (n_steps, 1)),
    )
    m = acc.result(None)
    duration_s = n_steps * DT_S
    assert m["mechanical_work"] == pytest.approx((3.0 + 6.0 + 2.0) * duration_s, rel=1e-12)
    assert m["joint_torque_rms"] == pytest.approx(math.sqrt((4.0 + 9.0 + 0.25) / 3), rel=1e-12)
    assert m["joint_velocity_rms"] == pytest.approx(math.sqrt((2.25 + 4.0 + 16.0) / 3), rel=1e-12)


def test_sinusoidal_joints_rms_over_joints_and_steps():
    """tau_j = T_j sin(wt), omega_j = O_j cos(wt) over whole periods.

    RMS over joints and steps = sqrt(mean_j T_j^2 / 2); work = sum_j |T_j O_j| int|sin cos|
    = sum_j |T_j O_j| * D / pi for a duration D of whole periods (mean of |sin 2x|/2 = 1/pi).
    """
    amp_tau = np.array([1.0, 4.0, 8.0, 2.0])
    amp_omega = np.array([3.0, 0.5, 1.0, 2.0])
    omega = 2.0 * math.pi * 1.0  # 1 Hz, 1000 samples per period
    t = times(3000)
    acc = MetricAccumulator(DT_S, MASS_KG)
    feed(
        acc,
        np.zeros((len(t), 3)),
        joint_torque=np.sin(omega * t)[:, None] * amp_tau,
        joint_velocity=np.cos(omega * t)[:, None] * amp_omega,
    )
    m = acc.result(None)
    assert m["joint_torque_rms"] == pytest.approx(math.sqrt(np.mean(amp_tau**2) / 2), rel=1e-9)
    assert m["joint_velocity_rms"] == pytest.approx(math.sqrt(np.mean(amp_omega**2) / 2), rel=1e-9)
    expected_work = float(np.sum(np.abs(amp_tau * amp_omega))) * 3.0 / math.pi
    assert m["mechanical_work"] == pytest.approx(
        expected_work, rel=1e-4
    )  # Riemann sum of |sin 2wt|: O(dt^2) at its kinks


# -- swing wrench -----------------------------------------------------------------------


def test_swing_wrench_none_counts_as_zero():
    w1 = np.array([3.0, 4.0, 0.0, 0.0, 1.0, 0.0])  # |f| = 5, |tau| = 1
    w2 = np.array([0.0, 0.0, 12.0, 2.0, 0.0, 0.0])  # |f| = 12, |tau| = 2
    swing = [None, w1, None, w2, None, None, w1, None]
    acc = MetricAccumulator(DT_S, MASS_KG)
    feed(acc, np.zeros((len(swing), 3)), swing=swing)
    m = acc.result(None)
    assert m["swing_force_peak"] == 12.0
    assert m["swing_torque_peak"] == 2.0
    assert m["swing_force_rms"] == pytest.approx(math.sqrt((25 + 144 + 25) / 8), rel=1e-12)
    assert m["swing_torque_rms"] == pytest.approx(math.sqrt((1 + 4 + 1) / 8), rel=1e-12)


def test_swing_wrench_never_swinging_is_zero_not_nan():
    acc = MetricAccumulator(DT_S, MASS_KG)
    feed(acc, np.zeros((50, 3)))
    m = acc.result(None)
    assert m["swing_force_rms"] == 0.0 and m["swing_force_peak"] == 0.0
    assert m["swing_torque_rms"] == 0.0 and m["swing_torque_peak"] == 0.0


def test_swing_wrench_is_not_filtered():
    """A single-step spike shows in full (only the whole-body wrench is filtered)."""
    swing: list[np.ndarray | None] = [None] * 200
    swing[150] = np.array([0.0, 80.0, 0.0, 0.0, 0.0, 9.0])
    acc = MetricAccumulator(DT_S, MASS_KG)
    feed(acc, np.zeros((200, 3)), swing=swing)
    m = acc.result(None)
    assert m["swing_force_peak"] == 80.0
    assert m["swing_torque_peak"] == 9.0
    assert m["swing_force_rms"] == pytest.approx(80.0 / math.sqrt(200), rel=1e-12)


# -- contact score, traversal time ------------------------------------------------------


def test_contact_score_is_duration_weighted_mean():
    acc = MetricAccumulator(DT_S, MASS_KG)
    configs = [(0.8, 1.0), (0.2, 0.5), (0.5, 2.5), (0.9, 0.0)]  # (score, duration [s])
    for score, duration in configs:
        acc.add_configuration_score(score, duration)
    expected = (0.8 * 1.0 + 0.2 * 0.5 + 0.5 * 2.5) / 4.0
    assert acc.result(None)["contact_score"] == pytest.approx(expected, rel=1e-12)


def test_contact_score_without_configurations_is_nan():
    assert math.isnan(MetricAccumulator(DT_S, MASS_KG).result(None)["contact_score"])


def test_traversal_time_passthrough():
    acc = MetricAccumulator(DT_S, MASS_KG)
    assert acc.result(61.25)["traversal_time"] == 61.25
    assert math.isnan(acc.result(None)["traversal_time"])


def test_empty_trial_gives_nan_rms_and_zero_work():
    m = MetricAccumulator(DT_S, MASS_KG).result(None)
    assert m["mechanical_work"] == 0.0
    for key in ("joint_torque_rms", "joint_velocity_rms", "swing_force_rms", "wb_force_rms"):
        assert math.isnan(m[key]), key


def test_inputs_are_not_aliased():
    """The accumulator copies what it is given (trial.py passes views of MjData arrays)."""
    acc = MetricAccumulator(DT_S, MASS_KG)
    v = np.zeros(3)
    for k in range(WINDOW_STEPS + 10):
        v[:] = (0.01 * k, 0.0, 0.0)  # the same buffer, mutated in place as MjData does
        acc.add_step(v, np.zeros(3), np.zeros(2), np.zeros(2), None)
    assert acc.result(None)["wb_force_peak"] == pytest.approx(MASS_KG * 10.0, rel=1e-9)


# -- block path against the per-step path -----------------------------------------------


def random_signals(rng: np.random.Generator, n: int, n_joints: int = 5):
    com_velocity = np.cumsum(rng.normal(scale=0.01, size=(n, 3)), axis=0)
    angular_momentum = np.cumsum(rng.normal(scale=0.05, size=(n, 3)), axis=0)
    torque = rng.normal(scale=3.0, size=(n, n_joints))
    velocity = rng.normal(scale=0.5, size=(n, n_joints))
    swing = rng.normal(scale=20.0, size=(n, 6))
    swing[rng.random(n) < 0.4] = np.nan  # no limb in swing on these steps
    return com_velocity, angular_momentum, torque, velocity, swing


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_add_block_matches_add_step(seed):
    """Any split into blocks (shorter and longer than the window) gives add_step's result."""
    rng = np.random.default_rng(seed)
    n = 700
    v, L, tau, omega, swing = random_signals(rng, n)
    reference = MetricAccumulator(DT_S, MASS_KG)
    for k in range(n):
        row_swing = None if np.isnan(swing[k]).all() else swing[k]
        reference.add_step(v[k], L[k], tau[k], omega[k], row_swing)
    blocks = MetricAccumulator(DT_S, MASS_KG)
    cuts = np.sort(rng.choice(np.arange(1, n), size=12, replace=False))
    cuts = np.unique(np.concatenate([[0, 1, 3, 250], cuts, [n]]))  # includes a 0-row block
    for a, b in itertools.pairwise(cuts):
        blocks.add_block(v[a:b], L[a:b], tau[a:b], omega[a:b], swing[a:b])
    blocks.add_block(v[:0], L[:0], tau[:0], omega[:0], swing[:0])
    expected, got = reference.result(None), blocks.result(None)
    for key in METRIC_NAMES:
        if math.isnan(expected[key]):
            assert math.isnan(got[key]), key
        else:
            assert got[key] == pytest.approx(expected[key], rel=1e-12, abs=1e-12), key
    np.testing.assert_allclose(blocks.last_wb_wrench, reference.last_wb_wrench, rtol=1e-12)
    assert blocks.wb_force.n == reference.wb_force.n == n - WINDOW_STEPS
    assert blocks.swing_force.n == reference.swing_force.n == n


def test_add_block_then_add_step_continue_the_same_window():
    rng = np.random.default_rng(5)
    v, L, tau, omega, swing = random_signals(rng, 300)
    mixed = MetricAccumulator(DT_S, MASS_KG)
    mixed.add_block(v[:150], L[:150], tau[:150], omega[:150], swing[:150])
    reference = MetricAccumulator(DT_S, MASS_KG)
    for k in range(300):
        row_swing = None if np.isnan(swing[k]).all() else swing[k]
        reference.add_step(v[k], L[k], tau[k], omega[k], row_swing)
        if k >= 150:
            mixed.add_step(v[k], L[k], tau[k], omega[k], row_swing)
    for key in ("wb_force_rms", "wb_force_peak", "wb_torque_rms", "swing_force_rms"):
        assert mixed.result(None)[key] == pytest.approx(reference.result(None)[key], rel=1e-12)


def test_compiled_magnitudes_are_numpys_norms_to_the_bit():
    from microgait.metrics.accumulators import _magnitudes

    rng = np.random.default_rng(5)
    rows = rng.normal(size=(3000, 6)) * 10 ** rng.uniform(-6, 6, size=(3000, 1))
    rows[::9] = np.nan  # no limb in swing
    rows[4, 1], rows[5, 4] = np.inf, -np.inf
    force, torque = np.empty(len(rows)), np.empty(len(rows))
    _magnitudes(rows, True, force, torque)
    clean = np.nan_to_num(rows, nan=0.0)
    with np.errstate(over="ignore"):
        assert np.array_equal(force, np.linalg.norm(clean[:, :3], axis=1))
        assert np.array_equal(torque, np.linalg.norm(clean[:, 3:], axis=1))
    finite = rows[np.isfinite(rows).all(axis=1)]
    force, torque = np.empty(len(finite)), np.empty(len(finite))
    _magnitudes(finite, False, force, torque)
    assert np.array_equal(force, np.linalg.norm(finite[:, :3], axis=1))
    assert np.array_equal(torque, np.linalg.norm(finite[:, 3:], axis=1))
