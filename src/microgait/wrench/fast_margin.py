"""Cheap margin bound for stability monitors: a fixed table of support values.

For unit normalized-space directions ``d_k`` with precomputed ``h(d_k)``,

.. math::

    m_{fast}(\\mathbf{w}) = \\min_k\\; h(\\mathbf{d}_k) - \\mathbf{d}_k^\\top \\mathbf{w}
    \\;\\ge\\; m(\\mathbf{w}),

i.e. the signed margin of the outer polytope ``{x : d_k . x <= h(d_k)}``: an UPPER bound of
the exact margin (never reports less margin than there is). A negative value proves that
the wrench is outside (``d_k`` separates it). The default table of
:class:`~microgait.wrench.feasible_set.FeasibleWrenchSet` holds 4096 isotropic S^5
directions plus the configuration's structural directions (the facet normals of contact
pairs and the wrench directions each contact cannot resist); without the latter the bound is
off by 100-200 N for a four-limb stance, with them it is exact for most wrenches (the
nearest boundary is a pair facet) and off by at most about 50 N for wrenches at 60 % of the
capacity in tests on perturbed stances.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class FastMarginTable:
    """Precomputed ``h(d_k)`` of a fixed direction set for microsecond margin queries.

    Attributes:
        directions: (k, 6) unit directions in the normalized wrench space ``(f, tau / L)``.
        support: (k,) normalized support values at those directions [N].
        characteristic_length_m: L [m] that divides torques.
    """

    directions: FloatArray
    support: FloatArray
    characteristic_length_m: float
    _scaled_transpose: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        # Fold 1 / L into the torque rows so a query is one product: d_k . (f, tau / L).
        scaled = np.array(self.directions, dtype=np.float64)
        scaled[:, 3:] /= self.characteristic_length_m
        object.__setattr__(self, "_scaled_transpose", np.ascontiguousarray(scaled.T))

    def margin(self, wrench: FloatArray) -> FloatArray | float:
        """Upper bound of the signed margin [N].

        Args:
            wrench: (6,) or (t, 6) physical wrenches ``(f [N], tau [N m])``.

        Returns:
            A float for one wrench, (t,) for many.
        """
        w = np.asarray(wrench, dtype=np.float64)
        values = self.support - w @ self._scaled_transpose
        result = values.min(axis=-1)
        return float(result) if w.ndim == 1 else result
