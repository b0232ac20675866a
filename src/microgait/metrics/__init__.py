"""Per-step signals of a trial accumulated into the paper's per-trial metrics."""

from microgait.metrics.accumulators import METRIC_NAMES, MetricAccumulator, MovingDifference

__all__ = ["METRIC_NAMES", "MetricAccumulator", "MovingDifference"]
