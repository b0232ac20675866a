"""The reward of both environments: forward progress minus weighted penalties.

Per step, from the trial's running totals (differences since the previous step)::

    r = w_progress * dx - w_work * dW - w_margin * d(deficit) - w_time * dt - w_failure * [failed]

* ``dx`` [m]: the base's advance along the course (x) over the step;
* ``dW`` [J]: the mechanical work of the joints over the step (``sum |tau * qd| dt``, the
  ``mechanical_work`` metric);
* ``deficit`` [N]: ``max(0, margin_reference_n - m)`` of the smallest wrench margin ``m``
  seen so far (the Eq. (1) residual margin, ``min_wrench_margin_n``); its increase over
  the step, so the episode's penalty sums to the final deficit once;
* ``dt`` [s]: the simulated time of the step;
* ``[failed]``: 1 on the step a failure ends the episode.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

#: The reward terms, in the order ``RewardTracker.terms`` lists them.
TERMS = ("progress", "work", "margin_deficit", "time", "failure")


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the reward terms (see the module docstring); the defaults make one
    metre of progress worth 1 and put each penalty of a baseline traversal (about
    100 J, 9 s per metre) near a tenth of that.

    Attributes:
        progress_per_m: reward per metre of base advance [1/m].
        work_per_j: penalty per joule of mechanical work [1/J].
        margin_deficit_per_n: penalty per newton of margin deficit [1/N].
        time_per_s: penalty per second of simulated time [1/s].
        failure: penalty on the step a failure ends the episode [-].
        margin_reference_n: the wrench margin below which the deficit counts [N].
    """

    progress_per_m: float = 1.0
    work_per_j: float = 1.0e-3
    margin_deficit_per_n: float = 1.0e-2
    time_per_s: float = 1.0e-2
    failure: float = 1.0
    margin_reference_n: float = 20.0

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


def margin_deficit(min_margin_n: float, reference_n: float) -> float:
    """``max(0, reference - margin)`` [N]; no margin yet (inf) has no deficit."""
    if math.isnan(min_margin_n):
        return 0.0
    return max(0.0, reference_n - min_margin_n)


class RewardTracker:
    """The reward of each step from the trial's running totals.

    Args:
        weights: the terms' weights.
    """

    def __init__(self, weights: RewardWeights) -> None:
        self.weights = weights
        self._last = (0.0, 0.0, 0.0, 0.0)
        self.terms: dict[str, float] = dict.fromkeys(TERMS, 0.0)

    def reset(self, distance_m: float, work_j: float, min_margin_n: float, time_s: float) -> None:
        """Start an episode from these totals."""
        w = self.weights
        self._last = (
            distance_m,
            work_j,
            margin_deficit(min_margin_n, w.margin_reference_n),
            time_s,
        )
        self.terms = dict.fromkeys(TERMS, 0.0)

    def step(
        self, distance_m: float, work_j: float, min_margin_n: float, time_s: float, failed: bool
    ) -> float:
        """The reward since the last call (``terms`` holds its weighted terms)."""
        w = self.weights
        deficit = margin_deficit(min_margin_n, w.margin_reference_n)
        x0, work0, deficit0, t0 = self._last
        self._last = (distance_m, work_j, deficit, time_s)
        self.terms = {
            "progress": w.progress_per_m * (distance_m - x0),
            "work": -w.work_per_j * (work_j - work0),
            "margin_deficit": -w.margin_deficit_per_n * (deficit - deficit0),
            "time": -w.time_per_s * (time_s - t0),
            "failure": -w.failure if failed else 0.0,
        }
        return float(sum(self.terms.values()))
