"""Wrench analysis: contact model, feasible wrench set (Eq. (1)) and contact score (Eq. (2)).

Typical use (contact positions in the base frame, torques about the base origin)::

    from microgait.wrench import ContactModel, FeasibleWrenchSet, score_configurations

    wrench_set = FeasibleWrenchSet(positions, normals, ContactModel())
    wrench_set.contains(wrench)          # Eq. (1), exact
    wrench_set.margin(wrench)            # signed distance [N] in (f, tau / L)
    wrench_set.fast_margin(wrench)       # microsecond upper bound for monitors
    score_configurations(pool_positions, pool_normals, subsets)   # Eq. (2), many at once
"""

from microgait.wrench.contact import ContactModel
from microgait.wrench.directions import fibonacci_sphere, wrench_directions
from microgait.wrench.fast_margin import FastMarginTable
from microgait.wrench.feasible_set import FeasibleWrenchSet
from microgait.wrench.margin import MarginResult
from microgait.wrench.polytope import ProjectionPolytope, WrenchPolytopes
from microgait.wrench.score import (
    DisturbanceDirections,
    Score,
    ScoreParams,
    contact_configuration_score,
    score_configurations,
)
from microgait.wrench.stance_file import analyse_stance, format_stance_report, load_stance_file

__all__ = [
    "ContactModel",
    "DisturbanceDirections",
    "FastMarginTable",
    "FeasibleWrenchSet",
    "MarginResult",
    "ProjectionPolytope",
    "Score",
    "ScoreParams",
    "WrenchPolytopes",
    "analyse_stance",
    "contact_configuration_score",
    "fibonacci_sphere",
    "format_stance_report",
    "load_stance_file",
    "score_configurations",
    "wrench_directions",
]
