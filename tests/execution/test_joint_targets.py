"""The compiled spline sampling of the joint targets against scipy's PPoly, to the bit."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from microgait.execution.joint_targets import stride_targets, write_blended

DT = 1e-3


def _knots(rng: np.random.Generator, n: int, duration: float) -> np.ndarray:
    inner = np.sort(rng.uniform(0.0, duration, n - 2))
    return np.unique(np.concatenate([[0.0], inner, [duration]]))


@pytest.mark.parametrize("seed", range(6))
def test_stride_targets_are_scipys_spline_to_the_bit(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n_steps = int(rng.integers(200, 4000))
    duration = (n_steps - 1) * DT * rng.uniform(0.8, 1.0)  # the last steps extrapolate
    times = _knots(rng, int(rng.integers(3, 40)), duration)
    q = rng.normal(size=(len(times), int(rng.integers(1, 9))))
    got = stride_targets(times, q, n_steps, DT)
    spline = CubicSpline(times, q, axis=0, bc_type="clamped")
    t = np.arange(n_steps) * DT
    for nu, values in enumerate(got):
        np.testing.assert_array_equal(values, spline(t, nu))


@pytest.mark.parametrize("seed", range(6))
def test_write_blended_is_the_numpy_blend_to_the_bit(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    n_steps, n_joints = 3000, 12
    s = int(rng.integers(0, 2000))
    n_rows = int(rng.integers(2, n_steps - s))
    cols = slice(6, 12) if seed % 2 else slice(0, 6)
    targets = tuple(rng.normal(size=(n_steps, n_joints)) for _ in range(3))
    expect = tuple(a.copy() for a in targets)
    g = np.unique(np.concatenate([[s * DT], rng.uniform(s * DT, (s + n_rows - 1) * DT, 8)]))
    g = np.append(g, (s + n_rows - 1) * DT)
    g = np.unique(g)
    spline = CubicSpline(
        g, rng.normal(size=(len(g), 6)), axis=0, bc_type=((1, rng.normal(size=6)), (1, np.zeros(6)))
    )
    x = np.clip((np.arange(s, n_steps) * DT - s * DT) / 0.2, 0.0, 1.0)
    weights = (1.0 - x**3, -3 * x**2, -6 * x)
    write_blended(spline, s, DT, targets, n_rows, cols, weights)
    # the reference: what feedback.rebase wrote with numpy before the kernel
    th = np.arange(s, s + n_rows) * DT
    new = [spline(th, nu) for nu in range(3)]
    offset = expect[0][s, cols] - new[0][0]
    for k in range(3):
        expect[k][s : s + n_rows, cols] = new[k] + weights[k][:n_rows, None] * offset
    for a, b in zip(targets, expect):
        np.testing.assert_array_equal(a, b)


def test_write_blended_refuses_a_spline_of_other_columns() -> None:
    spline = CubicSpline([0.0, 1.0, 2.0], np.zeros((3, 4)), axis=0)
    targets = tuple(np.zeros((10, 6)) for _ in range(3))
    w = np.ones(10)
    with pytest.raises(ValueError, match="columns"):
        write_blended(spline, 0, DT, targets, 5, slice(0, 6), (w, w, w))


def test_a_shared_fit_writes_each_limb_as_its_own_fit_would() -> None:
    """The rebase fits the limbs of one horizon together: each limb's columns of the shared
    spline give the targets its own spline gives, bit for bit."""
    rng = np.random.default_rng(7)
    n_steps, s, n_rows = 2500, 300, 1900
    g = np.unique(np.concatenate([[s * DT], rng.uniform(s * DT, (s + n_rows - 1) * DT, 30)]))
    g = np.append(g, (s + n_rows - 1) * DT)
    y, v0, v1 = rng.normal(size=(len(g), 12)), rng.normal(size=12), rng.normal(size=12)
    shared = CubicSpline(g, y, axis=0, bc_type=((1, v0), (1, v1)))
    x = np.clip((np.arange(s, n_steps) * DT - s * DT) / 0.2, 0.0, 1.0)
    weights = (1.0 - x**3, -3 * x**2, -6 * x)
    start = tuple(rng.normal(size=(n_steps, 18)) for _ in range(3))
    together, alone = (tuple(a.copy() for a in start) for _ in range(2))
    for j, cols in enumerate((slice(0, 6), slice(12, 18))):
        part = slice(6 * j, 6 * j + 6)
        write_blended(shared, s, DT, together, n_rows, cols, weights, part)
        own = CubicSpline(g, y[:, part], axis=0, bc_type=((1, v0[part]), (1, v1[part])))
        write_blended(own, s, DT, alone, n_rows, cols, weights)
    for a, b in zip(together, alone):
        np.testing.assert_array_equal(a, b)
