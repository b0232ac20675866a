"""The report's paired-comparison section: the method, the correction in force, and per
heatmap the significant changes with their confidence intervals."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

from microgait.study.corrections import Correction
from microgait.study.figures import METRIC_LABELS, significance_rule
from microgait.study.stats import ALPHA, PairedComparison, n_tests


def comparisons_markdown(
    comparisons: Sequence[PairedComparison],
    heatmaps: Mapping[str, Path],
    correction: Correction,
) -> list[str]:
    """The paired-comparison section: method, the correction in force, then per heatmap
    its significant changes."""
    m = n_tests(comparisons)
    untestable = len(comparisons) - m
    hits = {c: sum(x.significant(ALPHA, c) for x in comparisons) for c in Correction}
    lines = [
        "## Paired comparisons",
        "",
        (
            "Paired two-sided t-tests on the courses where both trials succeeded; % change "
            "= 100 (variant − reference) / |reference|, with its 95 % confidence interval "
            "(the t-interval of the mean paired difference divided by |reference mean|). "
            f"**{m} tests** ({len(comparisons)} comparisons, {untestable} not testable: "
            "n < 2 or zero variance; those are not counted and stay grey). All numbers, "
            "with `p`, `p_holm` and `q_bh`: `stats.csv`."
        ),
        "",
        f"**Significance: {significance_rule(correction, ALPHA, m)}.** {_correction_note(correction, m)}",
        "",
        (
            f"Significant at {ALPHA:g}: {hits[Correction.NONE]} of {m} tests uncorrected, "
            f"{hits[Correction.HOLM]} after Holm–Bonferroni, {hits[Correction.BH]} after "
            "Benjamini–Hochberg."
        ),
        "",
    ]
    for key, path in heatmaps.items():
        if key == "morphology":
            chosen = [c for c in comparisons if c.comparison == "morphology"]
        else:
            chosen = [c for c in comparisons if c.comparison == "gait" and c.robot == key]
        heading = "Morphology" if key == "morphology" else f"Robot {key}"
        lines += [f"### {heading}", "", f"![{heading}]({path.name})", ""]
        lines += _significant_table(chosen, correction)
    return lines


def _correction_note(correction: Correction, m: int) -> str:
    if correction is Correction.NONE:
        return (
            f"This is the paper's test at {ALPHA:g}, with no correction for multiple "
            f"comparisons: with {m} tests about {ALPHA * m:.0f} are expected below {ALPHA:g} "
            "even if no condition changed anything. The heatmaps grey out p > "
            f"{ALPHA:g}; `--correction holm` (family-wise error rate) or `--correction bh` "
            "(false discovery rate) mask them by the adjusted values instead."
        )
    if correction is Correction.HOLM:
        return (
            f"Holm–Bonferroni over all {m} tests of this report bounds the chance of any "
            f"false positive by {ALPHA:g}; the heatmaps grey out p_holm > {ALPHA:g}."
        )
    return (
        f"Benjamini–Hochberg over all {m} tests of this report bounds the expected share "
        f"of false positives among the significant changes by {ALPHA:g}; the heatmaps grey "
        f"out q_bh > {ALPHA:g}."
    )


def _significant_table(
    comparisons: Sequence[PairedComparison], correction: Correction
) -> list[str]:
    """One line per variant: its significant changes with their CI, largest first."""
    by_variant: dict[str, list[PairedComparison]] = {}
    for c in comparisons:
        by_variant.setdefault(c.variant, []).append(c)
    lines = [f"Significant changes ({significance_rule(correction)}), largest first:", ""]
    for variant, group in by_variant.items():
        hits = sorted(
            (c for c in group if c.significant(ALPHA, correction) and math.isfinite(c.pct_change)),
            key=lambda c: -abs(c.pct_change),
        )
        n = max((c.n for c in group), default=0)
        text = (
            ", ".join(
                f"{METRIC_LABELS.get(c.metric, c.metric)} {c.pct_change:+.1f} % "
                f"[{c.pct_ci_low:+.1f}, {c.pct_ci_high:+.1f}]"
                for c in hits
            )
            or "none"
        )
        label = variant if group[0].comparison == "gait" else f"{variant} vs {group[0].reference}"
        lines.append(f"- **{label}** (n = {n} pairs): {text}")
    return lines + [""]
