"""Multiple-comparison corrections and the CI of the % change, against hand computations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from microgait.study.corrections import Correction, benjamini_hochberg, holm
from microgait.study.stats import (
    PairedComparison,
    n_tests,
    paired_t_test,
    pct_change_ci,
    with_adjusted_p,
)

#: Four p-values and one untestable comparison (NaN), in no particular order.
P = np.array([0.01, math.nan, 0.04, 0.03, 0.005])
# Holm by hand, m = 4 (the NaN is no test): sorted 0.005, 0.01, 0.03, 0.04 scaled by
# 4, 3, 2, 1 -> 0.02, 0.03, 0.06, 0.04; running maximum -> 0.02, 0.03, 0.06, 0.06.
HOLM = np.array([0.03, math.nan, 0.06, 0.06, 0.02])
# BH by hand: p_(i) m / i -> 0.02, 0.02, 0.04, 0.04; running minimum from the top -> same.
BH = np.array([0.02, math.nan, 0.04, 0.04, 0.02])


def test_holm_by_hand() -> None:
    np.testing.assert_allclose(holm(P), HOLM, rtol=1e-12)
    # capped at 1 and monotone: 2 * 0.5 = 1.0, then max(1.0, 0.6)
    np.testing.assert_allclose(holm(np.array([0.6, 0.5])), [1.0, 1.0])
    # a single test is its own adjusted value; nothing testable stays NaN
    np.testing.assert_allclose(holm(np.array([math.nan, 0.2])), [math.nan, 0.2])
    assert np.isnan(holm(np.array([math.nan, math.nan]))).all()


def test_benjamini_hochberg_by_hand() -> None:
    np.testing.assert_allclose(benjamini_hochberg(P), BH, rtol=1e-12)
    # 0.5 * 2 / 1 = 1.0 but the larger p's 0.6 * 2 / 2 = 0.6 caps it (step-up)
    np.testing.assert_allclose(benjamini_hochberg(np.array([0.5, 0.6])), [0.6, 0.6])
    assert np.isnan(benjamini_hochberg(np.array([math.nan]))).all()


def test_orderings_of_the_corrections(rng: np.random.Generator) -> None:
    p = rng.uniform(0.0, 0.2, 40)
    p[::7] = math.nan
    finite = np.isfinite(p)
    h, q = holm(p), benjamini_hochberg(p)
    assert (np.isnan(h) == ~finite).all() and (np.isnan(q) == ~finite).all()
    m = finite.sum()
    # p <= q_BH <= p_Holm <= min(1, m p) (Bonferroni)
    assert (p[finite] <= q[finite] + 1e-15).all()
    assert (q[finite] <= h[finite] + 1e-15).all()
    assert (h[finite] <= np.minimum(1.0, m * p[finite]) + 1e-15).all()


def comparison(p: float) -> PairedComparison:
    return PairedComparison("gait", "ypp", "amble", "baseline", "mechanical_work",
                            10, 1.0, 1.1, 10.0, 2.0, p)  # fmt: skip


def test_adjusted_over_the_whole_family() -> None:
    family = with_adjusted_p([comparison(p) for p in P])
    assert n_tests(family) == 4
    np.testing.assert_allclose([c.p_holm for c in family], HOLM, rtol=1e-12)
    np.testing.assert_allclose([c.q_bh for c in family], BH, rtol=1e-12)
    significant = {
        c: [x.significant(0.05, c) for x in family] for c in Correction
    }  # p = 0.04 and 0.03 pass uncorrected and BH, not Holm
    assert significant[Correction.NONE] == [True, False, True, True, True]
    assert significant[Correction.HOLM] == [True, False, False, False, True]
    assert significant[Correction.BH] == [True, False, True, True, True]
    assert family[2].p_value("holm") == pytest.approx(0.06)


def test_ci_by_hand() -> None:
    reference = np.array([10.0, 9.0, 11.0])  # mean 10
    variant = reference + np.array([1.0, 2.0, 3.0])  # d: mean 2, sd 1, n 3
    # t_{0.975, 2} in closed form: the t(2) CDF is 1/2 + t / (2 sqrt(2 + t^2))
    t_975 = math.sqrt(2 * 0.95**2 / (1 - 0.95**2))
    half = t_975 * 1.0 / math.sqrt(3)  # t s / sqrt(n)
    low, high = pct_change_ci(reference, variant)
    assert (low, high) == pytest.approx((10 * (2 - half), 10 * (2 + half)), rel=1e-12)
    # the reference's magnitude scales it: a negative reference mean flips no sign
    low_neg, high_neg = pct_change_ci(-reference, -reference + np.array([1.0, 2.0, 3.0]))
    assert (low_neg, high_neg) == pytest.approx((low, high), rel=1e-12)
    assert all(math.isnan(v) for v in pct_change_ci(np.array([1.0]), np.array([2.0])))
    base = np.array([1.0, 2.0, 3.0])
    assert all(math.isnan(v) for v in pct_change_ci(base, base + 0.1))  # zero variance
    zero = np.array([-1.0, 0.0, 1.0])
    assert all(math.isnan(v) for v in pct_change_ci(zero, zero + [0.1, 0.3, 0.2]))


def test_ci_coverage() -> None:
    """With a fixed reference (so its mean is known) the interval covers the true change in
    95 % of repetitions; a normal (z) interval would cover ~88 % at n = 5."""
    rng = np.random.default_rng(7)
    reference = np.array([80.0, 95.0, 100.0, 105.0, 120.0])  # mean 100
    true_pct, repeats = 4.0, 4000
    covered = 0
    for _ in range(repeats):
        variant = reference + 4.0 + 3.0 * rng.standard_normal(reference.size)
        low, high = pct_change_ci(reference, variant)
        covered += low <= true_pct <= high
    share = covered / repeats
    assert abs(share - 0.95) < 4 * math.sqrt(0.95 * 0.05 / repeats), share


def test_ci_excludes_zero_exactly_when_p_below_005(rng: np.random.Generator) -> None:
    for _ in range(300):
        n = int(rng.integers(2, 12))
        reference = 50.0 + 10.0 * rng.standard_normal(n)
        variant = reference + rng.normal(0.5, 1.0) + rng.standard_normal(n)
        _, p = paired_t_test(reference, variant)
        low, high = pct_change_ci(reference, variant)
        assert (p < 0.05) == (low > 0 or high < 0), (p, low, high)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20240611)
