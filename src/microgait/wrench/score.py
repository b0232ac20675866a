"""Contact configuration score, Eq. (2) of the paper.

.. math::

    s = w_a s_a + w_s s_s + w_b s_b, \\qquad
    s_* = \\Big[\\min_{\\mathbf{u} \\in \\mathcal{U}_{*,f}} h_f(\\mathbf{u})\\Big] \\Delta x
        + \\Big[\\min_{\\mathbf{u} \\in \\mathcal{U}_{*,\\tau}} h_\\tau(\\mathbf{u})\\Big]
          \\Delta\\theta

with ``h_f(u) = max_{f in W_f} f.u`` and ``h_tau(u) = max_{tau in W_tau} tau.u`` the support
functions of the force and torque projections of the feasible wrench set (torque about the
base frame origin by default), so each subscore is a virtual work [J]. ``U_a`` is a
Fibonacci sphere (``n_directions`` directions) for force and torque alike; ``U_s`` / ``U_b``
are the directions of the swing- / base-motion-induced force and torque of the planned
motion. A subscore whose direction set is absent or has only zero rows falls back to ``U_a``.

Many configurations are scored at once: support functions of Minkowski sums add, so each
subset's support is the sum of its contacts' supports. The default set's per-contact values
are computed once for the whole pool; a subset's own directions (U_s, U_b) are evaluated
on its own contacts only, so a large pool of small, disjoint subsets (e.g. the
configurations of many swing orders, each in its own base frame) costs no more than its
subsets.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from microgait.errors import ConfigError
from microgait.wrench.contact import ContactModel, subset_min_support
from microgait.wrench.directions import DEFAULT_SCORE_DIRECTIONS, fibonacci_sphere, unit_rows
from microgait.wrench.feasible_set import FeasibleWrenchSet

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

DEFAULT_WEIGHT = 1.0 / 3.0
"""w_a = w_s = w_b: no disturbance source is preferred a priori."""

DEFAULT_DX_M = 0.01
"""Virtual linear displacement Delta x [m]."""

DEFAULT_DTHETA_RAD = 0.01
"""Virtual rotation Delta theta [rad]; with Delta x = 0.01 m, 1 N m weighs as 1 N at 1 m."""


def _nonnegative(field: str, value: float) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(field, f"must be a number, got {type(value).__name__}")
    if not math.isfinite(value) or value < 0.0:
        raise ConfigError(field, f"must be finite and >= 0, got {value}")


@dataclass(frozen=True)
class ScoreParams:
    """Parameters of Eq. (2).

    Attributes:
        w_a: weight of the arbitrary-disturbance subscore [-], >= 0.
        w_s: weight of the swing-induced subscore [-], >= 0.
        w_b: weight of the base-motion-induced subscore [-], >= 0.
        dx_m: virtual linear displacement Delta x [m], >= 0.
        dtheta_rad: virtual angular displacement Delta theta [rad], >= 0.
        n_directions: size of the Fibonacci set U_a, >= 1.
    """

    w_a: float = DEFAULT_WEIGHT
    w_s: float = DEFAULT_WEIGHT
    w_b: float = DEFAULT_WEIGHT
    dx_m: float = DEFAULT_DX_M
    dtheta_rad: float = DEFAULT_DTHETA_RAD
    n_directions: int = DEFAULT_SCORE_DIRECTIONS

    def __post_init__(self) -> None:
        for field in ("w_a", "w_s", "w_b", "dx_m", "dtheta_rad"):
            _nonnegative(field, getattr(self, field))
        if self.w_a + self.w_s + self.w_b <= 0.0:
            raise ConfigError("w_a", "at least one of w_a, w_s, w_b must be > 0")
        if isinstance(self.n_directions, bool) or not isinstance(self.n_directions, int):
            raise ConfigError("n_directions", "must be an integer")
        if self.n_directions < 1:
            raise ConfigError("n_directions", f"must be >= 1, got {self.n_directions}")


@dataclass(frozen=True, eq=False)
class DisturbanceDirections:
    """Force and torque disturbance directions of one subscore (U_s or U_b).

    Rows are normalized; zero-norm rows are dropped. An empty or absent side falls back to
    the default set U_a.

    Attributes:
        force: (m, 3) force directions [-] or None.
        torque: (m', 3) torque directions [-] or None.
    """

    force: FloatArray | None = None
    torque: FloatArray | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "force", unit_rows(self.force, "force"))
        object.__setattr__(self, "torque", unit_rows(self.torque, "torque"))

    @classmethod
    def of_unit_rows(cls, force: FloatArray, torque: FloatArray) -> DisturbanceDirections:
        """The set of rows that are unit already (:func:`~microgait.wrench.directions.unit_row_groups`
        of the planner's own directions), without validating them again."""
        out = object.__new__(cls)
        object.__setattr__(out, "force", force)
        object.__setattr__(out, "torque", torque)
        return out


@dataclass(frozen=True, eq=False)
class DirectionGroups:
    """U_s or U_b of many configurations at once: each configuration's unit rows, stacked.

    Configuration ``s`` owns the ``force_counts[s]`` force rows after those of the
    configurations before it (likewise the torque rows); a count of 0 falls back to U_a.
    Built by :meth:`of` from one :class:`DisturbanceDirections` per configuration, or by
    :meth:`of_unit_rows` from rows that are unit already (the planner's own directions).

    Attributes:
        force: (K, 3) unit force directions [-].
        force_counts: (S,) force rows per configuration.
        torque: (K', 3) unit torque directions [-].
        torque_counts: (S,) torque rows per configuration.
    """

    force: FloatArray
    force_counts: IntArray
    torque: FloatArray
    torque_counts: IntArray

    @classmethod
    def of(cls, items: Sequence[DisturbanceDirections]) -> DirectionGroups:
        """The rows of ``items`` (one per configuration), stacked in order."""
        sides = []
        for side in ("force", "torque"):
            rows = [getattr(item, side) for item in items]
            rows = [np.zeros((0, 3)) if r is None else r for r in rows]
            counts = np.array([r.shape[0] for r in rows], dtype=np.intp)
            sides.append((np.concatenate(rows) if rows else np.zeros((0, 3)), counts))
        return cls.of_unit_rows(*sides[0], *sides[1])

    @classmethod
    def of_unit_rows(
        cls,
        force: FloatArray,
        force_counts: IntArray,
        torque: FloatArray,
        torque_counts: IntArray,
    ) -> DirectionGroups:
        """Groups of rows that are unit already, without validating them."""
        out = object.__new__(cls)
        for name, value in (
            ("force", force),
            ("force_counts", force_counts),
            ("torque", torque),
            ("torque_counts", torque_counts),
        ):
            object.__setattr__(out, name, value)
        return out

    @property
    def n_configurations(self) -> int:
        return int(self.force_counts.shape[0])


@dataclass(frozen=True)
class Score:
    """Eq. (2) of one contact configuration.

    Attributes:
        total: weighted score s [J].
        a: subscore for arbitrary disturbances s_a [J].
        s: subscore for swing-induced disturbances s_s [J].
        b: subscore for base-motion-induced disturbances s_b [J].
    """

    total: float
    a: float
    s: float
    b: float


Directions = DisturbanceDirections | Sequence[DisturbanceDirections | None] | DirectionGroups | None


def _per_subset(directions: Directions, count: int, field: str) -> DirectionGroups:
    if isinstance(directions, DirectionGroups):
        groups = directions
    elif directions is None or isinstance(directions, DisturbanceDirections):
        shared = directions if directions is not None else DisturbanceDirections()
        groups = DirectionGroups.of([shared] * count)
    else:
        empty = DisturbanceDirections()
        groups = DirectionGroups.of([item if item is not None else empty for item in directions])
    if groups.n_configurations != count:
        raise ConfigError(
            field, f"needs one entry per configuration ({count}), got {groups.n_configurations}"
        )
    return groups


@dataclass(frozen=True, eq=False)
class ContactSubsets:
    """The contacts of every subset, flattened (sorted within each subset).

    Attributes:
        contacts: (L,) pool indices, subset after subset.
        starts: (S,) position of each subset's first contact in ``contacts``.
        sizes: (S,) contacts per subset.
    """

    contacts: IntArray
    starts: IntArray
    sizes: IntArray

    @classmethod
    def of(cls, subsets: Sequence[Sequence[int]], n_contacts: int) -> ContactSubsets:
        """Validate ``subsets`` against a pool of ``n_contacts`` contacts.

        Raises:
            ConfigError: an empty subset, an index that is not an integer in the pool, or a
                repeated contact (reported for the first offending subset).
        """
        rows = [np.asarray(list(subset)).ravel() for subset in subsets]
        sizes = np.array([indices.size for indices in rows], dtype=np.intp)
        empty = sizes == 0
        integer = np.array([indices.dtype.kind in "iu" for indices in rows], dtype=bool)
        checked = np.flatnonzero(integer & ~empty)
        owner = np.repeat(checked, sizes[checked])
        flat = np.concatenate([rows[i] for i in checked]) if checked.size else owner
        order = np.lexsort((flat, owner))  # contacts sorted within each subset
        flat, owner = flat[order], owner[order]
        outside = ~integer & ~empty
        outside[owner[(flat < 0) | (flat >= n_contacts)]] = True
        repeated = np.zeros(len(rows), dtype=bool)
        repeated[owner[1:][(flat[1:] == flat[:-1]) & (owner[1:] == owner[:-1])]] = True
        bad = np.flatnonzero(empty | outside | repeated)
        if bad.size:
            row = int(bad[0])
            if empty[row]:
                raise ConfigError(f"subsets.{row}", "must hold at least one contact")
            if outside[row]:
                raise ConfigError(
                    f"subsets.{row}", f"indices must be integers in [0, {n_contacts})"
                )
            raise ConfigError(f"subsets.{row}", "must not repeat a contact")
        return cls(flat.astype(np.intp), np.cumsum(sizes) - sizes, sizes)

    @classmethod
    def of_sorted(cls, contacts: IntArray, sizes: IntArray) -> ContactSubsets:
        """Subsets that are valid by construction (the planner's own: non-empty, each
        sorted, distinct indices in the pool), without validating them again.

        Args:
            contacts: (L,) pool indices, subset after subset, increasing within each.
            sizes: (S,) contacts per subset (each >= 1).
        """
        return cls(contacts, np.cumsum(sizes) - sizes, sizes)


def _min_support(
    members: ContactSubsets,
    directions: FloatArray,
    first: IntArray,
    count: IntArray,
    pool: FeasibleWrenchSet,
    torque: bool,
) -> FloatArray:
    """Per subset ``min_u sum_{i in subset} h_i(u)`` over its rows of ``directions``.

    Only the supports of a subset's own contacts in its own directions are evaluated, so
    the cost grows with the subset sizes, not with the pool.

    Args:
        members: the subsets' contacts.
        directions: (K, 3) unit directions; subset s uses ``[first[s], first[s] + count[s])``.
        first, count: (S,) each subset's direction rows.
        pool: the pool's contacts.
        torque: the torque support about the pool's reference (else the force support).
    """
    return subset_min_support(
        directions,
        first,
        count,
        members.contacts,
        members.starts,
        members.sizes,
        pool.vertices,
        pool.model.grasp_force_n,
        pool.offsets if torque else None,
    )


def _custom_min_support(
    members: ContactSubsets,
    directions: FloatArray,
    counts: IntArray,
    pool: FeasibleWrenchSet,
    torque: bool,
    default_min: FloatArray,
) -> FloatArray:
    """:func:`_min_support` over each subset's own rows of ``directions`` (``counts[s]``
    of them, subset after subset), or ``default_min`` where it has none (m_s = 0)."""
    result = default_min.copy()
    rows = np.flatnonzero(counts)
    if rows.size == 0:
        return result
    first = (np.cumsum(counts) - counts)[rows]
    subset = ContactSubsets(members.contacts, members.starts[rows], members.sizes[rows])
    result[rows] = _min_support(subset, directions, first, counts[rows], pool, torque)
    return result


def score_configurations(
    positions: FloatArray,
    normals: FloatArray,
    subsets: Sequence[Sequence[int]] | ContactSubsets,
    *,
    model: ContactModel | None = None,
    params: ScoreParams | None = None,
    reference: FloatArray | None = None,
    swing: Directions = None,
    base: Directions = None,
    arbitrary: DisturbanceDirections | None = None,
    tangents: FloatArray | None = None,
) -> list[Score]:
    """Eq. (2) for many contact configurations drawn from one pool of contacts.

    Args:
        positions: (N, 3) pool of contact points in the base frame [m].
        normals: (N, 3) their normals (anchor toward robot).
        subsets: per configuration, the indices of its contacts in the pool (validated),
            or :class:`ContactSubsets` built by its ``of_sorted`` (trusted).
        model: contact model (default :class:`ContactModel`).
        params: score parameters (default :class:`ScoreParams`).
        reference: (3,) torque reference point [m]; default the base frame origin.
        swing: U_s, shared (one :class:`DisturbanceDirections`), one entry per subset, or
            one :class:`DirectionGroups` of every subset.
        base: U_b, likewise.
        arbitrary: U_a override; each empty side defaults to the Fibonacci set of
            ``params.n_directions`` directions. U_s and U_b fall back to U_a.
        tangents: optional (N, 3) friction polygon orientation hints.

    Returns:
        One :class:`Score` per subset, in order.
    """
    params = params if params is not None else ScoreParams()
    pool = FeasibleWrenchSet(positions, normals, model, reference, tangents=tangents)
    members = (
        subsets
        if isinstance(subsets, ContactSubsets)
        else ContactSubsets.of(subsets, pool.n_contacts)
    )
    u_a = fibonacci_sphere(params.n_directions)
    u_a_force, u_a_torque = u_a, u_a
    if arbitrary is not None:
        if arbitrary.force is not None and arbitrary.force.shape[0]:
            u_a_force = arbitrary.force
        if arbitrary.torque is not None and arbitrary.torque.shape[0]:
            u_a_torque = arbitrary.torque
    n_subsets = len(members.sizes)
    first = np.zeros(n_subsets, dtype=np.intp)
    default_force = _min_support(
        members, u_a_force, first, np.full(n_subsets, len(u_a_force)), pool, False
    )
    default_torque = _min_support(
        members, u_a_torque, first, np.full(n_subsets, len(u_a_torque)), pool, True
    )
    subscores = {"a": default_force * params.dx_m + default_torque * params.dtheta_rad}
    for name, directions in (("s", swing), ("b", base)):
        groups = _per_subset(directions, n_subsets, name)
        force_min = _custom_min_support(
            members, groups.force, groups.force_counts, pool, False, default_force
        )
        torque_min = _custom_min_support(
            members, groups.torque, groups.torque_counts, pool, True, default_torque
        )
        subscores[name] = force_min * params.dx_m + torque_min * params.dtheta_rad
    total = params.w_a * subscores["a"] + params.w_s * subscores["s"] + params.w_b * subscores["b"]
    return [
        Score(
            float(total[row]),
            float(subscores["a"][row]),
            float(subscores["s"][row]),
            float(subscores["b"][row]),
        )
        for row in range(n_subsets)
    ]


def contact_configuration_score(
    wrench_set: FeasibleWrenchSet,
    params: ScoreParams | None = None,
    swing: DisturbanceDirections | None = None,
    base: DisturbanceDirections | None = None,
    arbitrary: DisturbanceDirections | None = None,
) -> Score:
    """Eq. (2) of one configuration given as a :class:`FeasibleWrenchSet`.

    Args:
        wrench_set: the configuration (its reference point is the torque reference).
        params: score parameters.
        swing: U_s (None: fall back to U_a).
        base: U_b (None: fall back to U_a).
        arbitrary: U_a override (None: Fibonacci set of ``params.n_directions``).
    """
    return score_configurations(
        wrench_set.positions,
        wrench_set.normals,
        [range(wrench_set.n_contacts)],
        model=wrench_set.model,
        params=params,
        reference=wrench_set.reference,
        swing=swing,
        base=base,
        arbitrary=arbitrary,
        tangents=wrench_set.tangents,
    )[0]
