"""Paired statistics: known effects are found, absent ones are not, failures are unpaired."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats as scipy_stats

from microgait.study.stats import (
    all_comparisons,
    gait_comparisons,
    morphology_comparisons,
    paired_t_test,
    paired_values,
    percent_change,
)

N_COURSES = 30


def make_rows(
    robot: str,
    condition: str,
    values: np.ndarray,
    failed: set[int] = frozenset(),
    metric: str = "mechanical_work",
) -> list[dict]:
    rows = []
    for course, value in enumerate(values):
        ok = course not in failed
        rows.append(
            {
                "robot": robot,
                "condition": condition,
                "course_seed": course,
                "success": ok,
                "failure_reason": None if ok else "grasp_lost",
                # a failed trial's value is absurd: it must never enter a pair
                metric: float(value) if ok else 1e9,
            }
        )
    return rows


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20240607)


def test_known_effect(rng: np.random.Generator) -> None:
    base = 100.0 + 20.0 * rng.standard_normal(N_COURSES)  # courses differ a lot ...
    variant = 1.10 * base + 1.0 * rng.standard_normal(N_COURSES)  # ... the pairing removes it
    rows = make_rows("ypp", "baseline", base) + make_rows("ypp", "amble", variant)
    (c,) = gait_comparisons(rows, metrics=["mechanical_work"])
    assert (c.comparison, c.robot, c.variant, c.reference, c.n) == (
        "gait",
        "ypp",
        "amble",
        "baseline",
        N_COURSES,
    )
    assert c.p < 0.05 and c.t > 0 and c.significant()
    assert c.pct_change == pytest.approx(10.0, abs=1.0)
    assert c.pct_change == pytest.approx(100 * (variant.mean() - base.mean()) / abs(base.mean()))
    # closed form of the paired t statistic
    d = variant - base
    assert c.t == pytest.approx(d.mean() / (d.std(ddof=1) / math.sqrt(N_COURSES)))
    down = make_rows("ypp", "baseline", base) + make_rows(
        "ypp", "trot", 0.8 * base + rng.standard_normal(N_COURSES)
    )
    (c,) = gait_comparisons(down, metrics=["mechanical_work"])
    assert c.t < 0 and c.p < 0.05 and c.pct_change == pytest.approx(-20.0, abs=1.0)


def test_no_effect(rng: np.random.Generator) -> None:
    base = 100.0 + 20.0 * rng.standard_normal(N_COURSES)
    variant = base + 1.0 * rng.standard_normal(N_COURSES)
    rows = make_rows("ypp", "baseline", base) + make_rows("ypp", "speed-slow", variant)
    (c,) = gait_comparisons(rows, metrics=["mechanical_work"])
    assert c.p > 0.05 and not c.significant()
    assert abs(c.pct_change) < 1.0


def test_failed_courses_are_dropped(rng: np.random.Generator) -> None:
    base = 50.0 + rng.standard_normal(N_COURSES)
    variant = base + 5.0 + 0.1 * rng.standard_normal(N_COURSES)
    rows = make_rows("rpp", "baseline", base, failed={0, 1, 2}) + make_rows(
        "rpp", "posture-low", variant, failed={2, 3}
    )
    ref, var, courses = paired_values(
        rows, "mechanical_work", ("rpp", "baseline"), ("rpp", "posture-low")
    )
    assert courses == list(range(4, N_COURSES))
    np.testing.assert_array_equal(ref, base[4:])
    np.testing.assert_array_equal(var, variant[4:])
    (c,) = gait_comparisons(rows, metrics=["mechanical_work"])
    assert c.n == N_COURSES - 4
    assert c.baseline_mean == pytest.approx(base[4:].mean())
    expected = scipy_stats.ttest_rel(variant[4:], base[4:])
    assert (c.t, c.p) == pytest.approx((expected.statistic, expected.pvalue))


def test_missing_values_are_dropped_per_metric(rng: np.random.Generator) -> None:
    base = 10 + rng.standard_normal(6)
    rows = make_rows("ypp", "baseline", base) + make_rows(
        "ypp", "amble", base + 1 + 0.1 * rng.standard_normal(6)
    )
    rows[0]["mechanical_work"] = None
    rows[7]["mechanical_work"] = float("nan")
    (c,) = gait_comparisons(rows, metrics=["mechanical_work"])
    assert c.n == 4


def test_degenerate_cases() -> None:
    assert all(math.isnan(v) for v in paired_t_test(np.array([1.0]), np.array([2.0])))
    assert all(math.isnan(v) for v in paired_t_test(np.array([]), np.array([])))
    base = np.array([1.0, 2.0, 3.0, 4.0])
    assert all(math.isnan(v) for v in paired_t_test(base, base))  # zero variance
    assert all(math.isnan(v) for v in paired_t_test(base, base + 0.1))  # constant offset
    assert math.isnan(percent_change(0.0, 1.0)) and math.isnan(percent_change(math.nan, 1.0))
    assert percent_change(-2.0, -1.0) == pytest.approx(50.0)
    rows = make_rows("ypp", "baseline", [1.0, 2.0], failed={1}) + make_rows(
        "ypp", "amble", [3.0, 4.0]
    )
    (c,) = gait_comparisons(rows, metrics=["mechanical_work"])
    assert c.n == 1 and math.isnan(c.p) and math.isnan(c.t) and not c.significant()
    rows = make_rows("ypp", "amble", [3.0, 4.0])  # no baseline: nothing to compare
    assert gait_comparisons(rows, metrics=["mechanical_work"]) == []


def test_morphology(rng: np.random.Generator) -> None:
    base = 100.0 + 10.0 * rng.standard_normal(N_COURSES)
    rows = (
        make_rows("ypp", "baseline", base, failed={5})
        + make_rows("rpp", "baseline", 1.3 * base + rng.standard_normal(N_COURSES), failed={6})
        + make_rows("rpp", "amble", base)
    )
    (c,) = morphology_comparisons(rows, ["ypp", "rpp"], metrics=["mechanical_work"])
    assert (c.comparison, c.robot, c.variant, c.reference) == ("morphology", "rpp", "rpp", "ypp")
    assert c.n == N_COURSES - 2 and c.p < 0.05 and c.pct_change == pytest.approx(30.0, abs=2.0)
    every = all_comparisons(
        rows, ["ypp", "rpp"], ["baseline", "amble"], metrics=["mechanical_work"]
    )
    assert [(x.comparison, x.robot, x.variant) for x in every] == [
        ("gait", "rpp", "amble"),
        ("morphology", "rpp", "rpp"),
    ]
