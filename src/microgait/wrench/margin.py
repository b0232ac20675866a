"""Exact signed margin of a wrench with respect to the feasible wrench set (Eq. (1)).

All quantities live in the *normalized* wrench space ``(f, tau / L)``, where ``L`` is the
characteristic length of :class:`~microgait.wrench.feasible_set.FeasibleWrenchSet`, so a
margin is in newtons. For a convex body ``W`` with support function ``h``

.. math::

    m(\\mathbf{w}) = \\min_{\\lVert \\mathbf{d} \\rVert = 1}
    h(\\mathbf{d}) - \\mathbf{d}^\\top \\mathbf{w}

is the signed margin: the distance to the boundary when ``w`` is inside, minus the distance
to the set when it is outside. Decision procedure:

1. ``h(d) - d.w < 0`` for a sampled ``d``: certainly outside (separating plane);
2. else the inner-polyhedron LP of :mod:`.projection` succeeds: certainly inside;
3. else the certified projection decides (distance <= ``CONTAINMENT_TOLERANCE``).

Outside, the margin is minus the projection distance (certified interval ``gap_n``, below
2e-5 N in tests). Inside, it is the depth of :mod:`.depth` (a certified upper bound, within
0.2 N of a brute-force multistart in all tests: < 0.1 % of the 260 N grasp capacity).

A configuration whose contact wrenches span fewer than six dimensions (one or two point
contacts: no torque about the line through them) has no interior; a contained wrench then
has margin exactly 0 and every other one a negative margin.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from microgait.wrench.depth import inside_depth, objective_values
from microgait.wrench.projection import inner_lp, project
from microgait.wrench.scaled import ScaledContacts

FloatArray = NDArray[np.float64]

CONTAINMENT_TOLERANCE = 1e-5
"""Scaled distance to the set below which a wrench counts as contained (2.6 mN at 260 N);
SLSQP resolves the projection of a boundary point to about 1e-6."""


@dataclass(frozen=True)
class MarginResult:
    """Signed margin of one wrench.

    Attributes:
        margin_n: signed margin [N] in the normalized wrench space (> 0 inside).
        contains: whether the wrench lies in the feasible set.
        direction: (6,) unit normalized-space direction attaining the margin (outward normal
            at the nearest boundary point inside, of the separating plane outside).
        gap_n: width of the certified interval of an outside distance [N]; 0 inside.
    """

    margin_n: float
    contains: bool
    direction: FloatArray
    gap_n: float


def _classify(
    contacts: ScaledContacts, target: FloatArray, directions: FloatArray
) -> tuple[bool, float, FloatArray, float]:
    """(contained, scaled distance, residual direction, scaled gap); distance 0 inside."""
    separated = np.min(objective_values(contacts, target, directions)) < 0.0
    decomposition = inner_lp(contacts, target)
    if not separated and decomposition.contained:
        return True, 0.0, np.zeros(6), 0.0
    projection = project(contacts, target, decomposition.start)
    if projection.upper <= CONTAINMENT_TOLERANCE:
        return True, 0.0, projection.direction, 0.0
    return False, projection.upper, projection.direction, projection.upper - projection.lower


def contains_scaled(
    contacts: ScaledContacts, wrench_normalized: FloatArray, directions: FloatArray
) -> bool:
    """Membership of a (6,) normalized wrench [N] in the set (Eq. (1))."""
    target = np.asarray(wrench_normalized, dtype=np.float64) / contacts.scale_n
    return _classify(contacts, target, directions)[0]


def signed_margin(
    contacts: ScaledContacts, wrench_normalized: FloatArray, directions: FloatArray
) -> MarginResult:
    """Signed margin [N] of a normalized wrench; see the module docstring.

    Args:
        contacts: scaled configuration.
        wrench_normalized: (6,) wrench ``(f [N], tau / L [N])``.
        directions: (k, 6) unit S^5 samples (separation test and depth seeds).

    Returns:
        The margin, membership, attaining direction and certified outside gap.
    """
    scale = contacts.scale_n
    target = np.asarray(wrench_normalized, dtype=np.float64) / scale
    contained, distance, direction, gap = _classify(contacts, target, directions)
    if not contained:
        return MarginResult(-distance * scale, False, direction, gap * scale)
    if not contacts.full_dimensional:
        return MarginResult(0.0, True, direction, 0.0)
    depth, depth_direction = inside_depth(contacts, target, directions)
    return MarginResult(max(depth, 0.0) * scale, True, depth_direction, 0.0)
