"""Multiple-comparison corrections of the study's p-values.

A report runs many paired t-tests (every robot × condition × metric, and the morphology
comparison): at p ≤ 0.05 about one test in twenty is "significant" when nothing changed.
Two corrections are offered, each over the whole family of tests of a report:

* Holm–Bonferroni (:func:`holm`): controls the family-wise error rate (the chance of any
  false positive) and is uniformly more powerful than plain Bonferroni.
* Benjamini–Hochberg (:func:`benjamini_hochberg`): controls the false discovery rate (the
  expected share of false positives among the tests called significant).

Untestable comparisons (NaN p) are not tests: they are left out of the count ``m`` and
their adjusted value stays NaN.

numpy and scipy are imported on first use: the CLI reads :data:`CORRECTION_CHOICES`
without loading them.
"""

from __future__ import annotations

import enum
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np


class Correction(enum.StrEnum):
    """Which p-value decides significance in the report and masks its heatmaps."""

    NONE = "none"
    """The paper's uncorrected paired t-test (column ``p``)."""
    HOLM = "holm"
    """Holm–Bonferroni adjusted p (column ``p_holm``)."""
    BH = "bh"
    """Benjamini–Hochberg q-value (column ``q_bh``)."""

    @property
    def column(self) -> str:
        """The ``stats.csv`` column that holds this correction's p-values."""
        return _COLUMNS[self]

    @property
    def label(self) -> str:
        """Human-readable name of the correction, for captions and the report."""
        return _LABELS[self]


_COLUMNS = {Correction.NONE: "p", Correction.HOLM: "p_holm", Correction.BH: "q_bh"}
_LABELS = {
    Correction.NONE: "uncorrected",
    Correction.HOLM: "Holm–Bonferroni",
    Correction.BH: "Benjamini–Hochberg",
}

#: The ``--correction`` choices, in the order the CLI shows them.
CORRECTION_CHOICES: tuple[str, ...] = tuple(c.value for c in Correction)


def holm(p: np.ndarray) -> np.ndarray:
    r"""Holm–Bonferroni adjusted p-values.

    With the ``m`` finite p-values sorted ascending, :math:`p_{(1)} \le \dots \le p_{(m)}`,

    .. math::
        \tilde p_{(i)} = \max_{j \le i} \min\bigl(1, (m - j + 1)\, p_{(j)}\bigr),

    so that rejecting every test with :math:`\tilde p \le \alpha` is Holm's step-down
    procedure at family-wise level :math:`\alpha`.

    Args:
        p: (k,) p-values; NaN entries are not counted in ``m`` and stay NaN.

    Returns:
        (k,) adjusted p-values, in the input order.
    """
    import numpy as np

    p = np.asarray(p, dtype=float)
    out = np.full(p.shape, np.nan)
    finite = np.flatnonzero(np.isfinite(p))
    m = finite.size
    if m == 0:
        return out
    order = finite[np.argsort(p[finite], kind="stable")]
    scaled = (m - np.arange(m)) * p[order]
    out[order] = np.minimum(1.0, np.maximum.accumulate(scaled))
    return out


def benjamini_hochberg(p: np.ndarray) -> np.ndarray:
    r"""Benjamini–Hochberg adjusted p-values (q-values), by ``scipy.stats.false_discovery_control``.

    .. math::
        q_{(i)} = \min_{j \ge i} \min\bigl(1, \tfrac{m}{j}\, p_{(j)}\bigr)

    over the ``m`` finite p-values sorted ascending.

    Args:
        p: (k,) p-values; NaN entries are not counted in ``m`` and stay NaN.

    Returns:
        (k,) q-values, in the input order.
    """
    import numpy as np
    from scipy import stats as scipy_stats

    p = np.asarray(p, dtype=float)
    out = np.full(p.shape, np.nan)
    finite = np.isfinite(p)
    if finite.any():
        out[finite] = scipy_stats.false_discovery_control(p[finite], method="bh")
    return out
