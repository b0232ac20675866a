"""Paired statistics of the study ("Evaluation Scenarios").

Each variant is compared with its reference on the courses where *both* trials succeeded
(paired observations on identical courses), metric by metric, with a paired t-test:

* gait variants: every non-baseline condition vs the baseline, per robot;
* morphology: every other robot's baseline vs the reference robot's baseline
  (the paper's "rpp vs ypp").

The percentage change is ``100 (mean_variant - mean_reference) / |mean_reference|``; its
95 % confidence interval is the t-interval of the mean paired difference scaled the same
way (:func:`pct_change_ci`). Over all comparisons of a report, :func:`with_adjusted_p`
adds the Holm–Bonferroni and Benjamini–Hochberg adjusted p-values (``corrections``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np
from scipy import stats as scipy_stats

from microgait.study.config import BASELINE
from microgait.study.corrections import Correction, benjamini_hochberg, holm
from microgait.study.results import METRIC_NAMES

#: Significance level of the paired t-test.
ALPHA = 0.05
#: Confidence level of the interval of the percentage change.
CONFIDENCE = 0.95
#: Differences whose spread is below this fraction of the means' magnitude count as
#: zero variance (the t statistic is then undefined).
_ZERO_VARIANCE_RTOL = 1e-12

Row = Mapping[str, Any]


@dataclass(frozen=True)
class PairedComparison:
    """One metric of one variant against its reference on the paired courses."""

    comparison: str
    """``"gait"`` (condition vs baseline) or ``"morphology"`` (robot vs reference robot)."""
    robot: str
    """Robot of the variant trials."""
    variant: str
    """Condition name (gait) or robot name (morphology)."""
    reference: str
    """``"baseline"`` (gait) or the reference robot (morphology)."""
    metric: str
    n: int
    """Paired courses (both trials succeeded and both values are finite)."""
    baseline_mean: float
    variant_mean: float
    pct_change: float
    t: float
    p: float
    """Two-sided p of the paired t-test, uncorrected (NaN: not testable)."""
    pct_ci_low: float = math.nan
    """Lower end of the 95 % confidence interval of ``pct_change`` [%] (:func:`pct_change_ci`)."""
    pct_ci_high: float = math.nan
    """Upper end of that interval [%]."""
    p_holm: float = math.nan
    """``p`` adjusted by Holm–Bonferroni over every test of the report."""
    q_bh: float = math.nan
    """Benjamini–Hochberg q-value of ``p`` over every test of the report."""

    def p_value(self, correction: Correction | str = Correction.NONE) -> float:
        """The p-value that decides significance under ``correction``."""
        return float(getattr(self, Correction(correction).column))

    def significant(
        self, alpha: float = ALPHA, correction: Correction | str = Correction.NONE
    ) -> bool:
        """The (corrected) p-value is <= alpha (False when the test is undefined)."""
        p = self.p_value(correction)
        return math.isfinite(p) and p <= alpha

    def to_dict(self) -> dict[str, Any]:
        """Every field by name (the ``stats.csv`` row)."""
        return asdict(self)


def paired_t_test(reference: np.ndarray, variant: np.ndarray) -> tuple[float, float]:
    """(t, p) of a two-sided paired t-test; (NaN, NaN) when n < 2 or the differences have
    zero variance (the statistic is undefined)."""
    reference = np.asarray(reference, dtype=float)
    variant = np.asarray(variant, dtype=float)
    if reference.shape != variant.shape or reference.ndim != 1:
        raise ValueError("paired samples must be 1-D arrays of equal length")
    if _untestable(reference, variant):
        return math.nan, math.nan
    result = scipy_stats.ttest_rel(variant, reference)
    return float(result.statistic), float(result.pvalue)


def pct_change_ci(
    reference: np.ndarray, variant: np.ndarray, confidence: float = CONFIDENCE
) -> tuple[float, float]:
    r"""Confidence interval of the percentage change [%]: the t-interval of the mean paired
    difference divided by the reference mean's magnitude,

    .. math::
        100\,\frac{\bar d \pm t_{1-(1-c)/2,\,n-1}\, s_d / \sqrt{n}}{|\bar b|},
        \qquad d_i = v_i - b_i .

    The reference mean is treated as known (its own sampling error is not propagated), so
    the interval is exact for the mean difference relative to the observed reference level
    and excludes 0 exactly when the paired t-test gives p < 1 - c.

    Args:
        reference: (n,) reference values.
        variant: (n,) paired variant values.
        confidence: the confidence level c.

    Returns:
        (low, high); (NaN, NaN) where the t-test is undefined (n < 2, zero variance) or the
        reference mean is zero.
    """
    reference = np.asarray(reference, dtype=float)
    variant = np.asarray(variant, dtype=float)
    if _untestable(reference, variant):
        return math.nan, math.nan
    ref_mean = float(np.mean(reference))
    if ref_mean == 0 or not math.isfinite(ref_mean):
        return math.nan, math.nan
    diff = variant - reference
    n = diff.size
    half = (
        float(scipy_stats.t.ppf(0.5 + confidence / 2, n - 1))
        * float(np.std(diff, ddof=1))
        / math.sqrt(n)
    )
    scale = 100.0 / abs(ref_mean)
    mean_diff = float(np.mean(diff))
    return (mean_diff - half) * scale, (mean_diff + half) * scale


def with_adjusted_p(comparisons: Sequence[PairedComparison]) -> list[PairedComparison]:
    """The comparisons with ``p_holm`` and ``q_bh`` over all of them as one family.

    Untestable comparisons (NaN p) are not counted as tests and keep NaN.
    """
    p = np.array([c.p for c in comparisons], dtype=float)
    p_holm, q_bh = holm(p), benjamini_hochberg(p)
    return [
        replace(c, p_holm=float(h), q_bh=float(q)) for c, h, q in zip(comparisons, p_holm, q_bh)
    ]


def n_tests(comparisons: Iterable[PairedComparison]) -> int:
    """How many comparisons are tests (a finite p): the ``m`` of the corrections."""
    return sum(math.isfinite(c.p) for c in comparisons)


def _untestable(reference: np.ndarray, variant: np.ndarray) -> bool:
    """n < 2, or the differences have zero variance relative to the values' magnitude."""
    if reference.size < 2:
        return True
    diff = variant - reference
    scale = max(float(np.max(np.abs(reference))), float(np.max(np.abs(variant))), 1e-300)
    return float(np.std(diff)) <= _ZERO_VARIANCE_RTOL * scale


def percent_change(reference_mean: float, variant_mean: float) -> float:
    """``100 (variant - reference) / |reference|``; NaN for a zero or undefined reference."""
    if not (math.isfinite(reference_mean) and math.isfinite(variant_mean)) or reference_mean == 0:
        return math.nan
    return 100.0 * (variant_mean - reference_mean) / abs(reference_mean)


def paired_values(
    rows: Iterable[Row],
    metric: str,
    reference: tuple[str, str],
    variant: tuple[str, str],
) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """Values of ``metric`` for (robot, condition) ``reference`` and ``variant`` on the
    courses where both trials succeeded and both values are finite, sorted by course.

    Returns:
        (reference values (n,), variant values (n,), course seeds (n,))
    """
    by_course: dict[tuple[str, str], dict[int, float]] = {reference: {}, variant: {}}
    for row in rows:
        group = (row["robot"], row["condition"])
        if group in by_course and row["success"]:
            value = _metric_value(row, metric)
            if value is not None:
                by_course[group][int(row["course_seed"])] = value
    courses = sorted(set(by_course[reference]) & set(by_course[variant]))
    ref = np.array([by_course[reference][c] for c in courses], dtype=float)
    var = np.array([by_course[variant][c] for c in courses], dtype=float)
    return ref, var, courses


def compare(
    rows: Sequence[Row],
    comparison: str,
    reference: tuple[str, str],
    variant: tuple[str, str],
    metrics: Sequence[str] = METRIC_NAMES,
) -> list[PairedComparison]:
    """Paired comparisons of ``variant`` vs ``reference`` (each a (robot, condition)), per metric."""
    out = []
    for metric in metrics:
        ref, var, _ = paired_values(rows, metric, reference, variant)
        ref_mean = float(np.mean(ref)) if ref.size else math.nan
        var_mean = float(np.mean(var)) if var.size else math.nan
        t, p = paired_t_test(ref, var)
        low, high = pct_change_ci(ref, var)
        out.append(
            PairedComparison(
                comparison=comparison,
                robot=variant[0],
                variant=variant[1] if comparison == "gait" else variant[0],
                reference=reference[1] if comparison == "gait" else reference[0],
                metric=metric,
                n=int(ref.size),
                baseline_mean=ref_mean,
                variant_mean=var_mean,
                pct_change=percent_change(ref_mean, var_mean),
                t=t,
                p=p,
                pct_ci_low=low,
                pct_ci_high=high,
            )
        )
    return out


def gait_comparisons(
    rows: Sequence[Row],
    robots: Sequence[str] | None = None,
    conditions: Sequence[str] | None = None,
    metrics: Sequence[str] = METRIC_NAMES,
    baseline: str = BASELINE,
) -> list[PairedComparison]:
    """Every (robot, non-baseline condition, metric) against the robot's baseline.

    ``robots`` and ``conditions`` fix the order (default: order of first appearance).
    Nothing is returned for a robot without baseline trials.
    """
    robots = list(robots) if robots is not None else _ordered(rows, "robot")
    conditions = list(conditions) if conditions is not None else _ordered(rows, "condition")
    present = {(row["robot"], row["condition"]) for row in rows}
    out: list[PairedComparison] = []
    for robot in robots:
        if (robot, baseline) not in present:
            continue
        for condition in conditions:
            if condition != baseline and (robot, condition) in present:
                out += compare(rows, "gait", (robot, baseline), (robot, condition), metrics)
    return out


def morphology_comparisons(
    rows: Sequence[Row],
    robots: Sequence[str] | None = None,
    metrics: Sequence[str] = METRIC_NAMES,
    condition: str = BASELINE,
) -> list[PairedComparison]:
    """Every other robot's ``condition`` trials against the first robot's (the reference)."""
    robots = list(robots) if robots is not None else _ordered(rows, "robot")
    present = {(row["robot"], row["condition"]) for row in rows}
    robots = [r for r in robots if (r, condition) in present]
    out: list[PairedComparison] = []
    for robot in robots[1:]:
        out += compare(rows, "morphology", (robots[0], condition), (robot, condition), metrics)
    return out


def all_comparisons(
    rows: Sequence[Row],
    robots: Sequence[str] | None = None,
    conditions: Sequence[str] | None = None,
    metrics: Sequence[str] = METRIC_NAMES,
) -> list[PairedComparison]:
    """Gait comparisons of every robot, then the morphology comparisons."""
    return gait_comparisons(rows, robots, conditions, metrics) + morphology_comparisons(
        rows, robots, metrics
    )


def _metric_value(row: Row, metric: str) -> float | None:
    value = row.get(metric)
    if value is None and isinstance(row.get("metrics"), Mapping):
        value = row["metrics"].get(metric)
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def _ordered(rows: Iterable[Row], column: str) -> list[str]:
    return list(dict.fromkeys(row[column] for row in rows))
