"""Depth of an interior wrench: ``min_{|d| = 1} h(d) - d.w`` (a non-convex problem).

Three stages, all on :class:`~microgait.wrench.scaled.ScaledContacts`:

1. evaluate ``h(d) - d.w`` on a fixed S^5 set (4096 directions by default);
2. batched normalized subgradient descent on the sphere from the best ``DESCENT_SEEDS``
   samples (60 steps of geometrically shrinking angle, all seeds in one numpy array);
3. SLSQP polish of the ``POLISH_COUNT`` best mutually separated descent results on the exact
   epigraph formulation: variables ``d`` and ``s_i >= max(0, max_j c_ij . d)``, objective
   ``sum_i s_i + R sum_i |J_i^T d| - d.w``, constraint ``|d|^2 = 1``.

The samples include the configuration's structural directions (contact-pair facet normals,
see :func:`~microgait.wrench.directions.structural_directions`), where the minimum usually
is. Every candidate is evaluated exactly at a unit direction, so the result is a certified
upper bound of the depth; stage 2 makes the polish start in the global basin. On about 400
random 3-4-contact configurations and wrenches the result was never more than 0.2 N above a
40-random-start SLSQP reference (typically < 1e-3 N), against the 2.6 N requirement.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize

from microgait.wrench.scaled import NORM_FLOOR, ScaledContacts

FloatArray = NDArray[np.float64]

DESCENT_SEEDS = 64
"""Best samples that start the batched descent."""

DESCENT_ANGLES = 0.2 * 0.93 ** np.arange(60)
"""Angular steps [rad] of the batched descent: 0.2 rad shrinking to 0.0027 rad."""

POLISH_COUNT = 3
"""SLSQP polishes of the best separated descent results."""

POLISH_SEPARATION = 0.2
"""Minimum chord distance between two polish seeds on S^5 (about 11 degrees)."""

_SLSQP_OPTIONS = {"ftol": 1e-10, "maxiter": 300}


def objective_values(
    contacts: ScaledContacts, target: FloatArray, directions: FloatArray
) -> FloatArray:
    """``h(d) - d.w`` at (k, 6) directions -> (k,) (scaled units)."""
    return contacts.support(directions) - directions @ target


def descend(
    contacts: ScaledContacts, target: FloatArray, seeds: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Batched normalized subgradient descent of ``h(d) - d.w`` on the sphere.

    Args:
        contacts: scaled configuration.
        target: (6,) scaled normalized wrench.
        seeds: (k, 6) unit start directions.

    Returns:
        (k, 6) best unit directions found per seed and (k,) their values.
    """
    directions = np.array(seeds, dtype=np.float64)
    value, point = contacts.support_and_point(directions)
    value = value - directions @ target
    best_directions, best_values = directions.copy(), value.copy()
    for angle in DESCENT_ANGLES:
        gradient = point - target
        tangent = gradient - np.sum(gradient * directions, axis=1, keepdims=True) * directions
        length = np.linalg.norm(tangent, axis=1, keepdims=True)
        step = np.divide(tangent, length, out=np.zeros_like(tangent), where=length > 0.0)
        directions = np.cos(angle) * directions - np.sin(angle) * step
        directions /= np.linalg.norm(directions, axis=1, keepdims=True)
        value, point = contacts.support_and_point(directions)
        value = value - directions @ target
        better = value < best_values
        best_values = np.where(better, value, best_values)
        best_directions[better] = directions[better]
    return best_directions, best_values


def polish(contacts: ScaledContacts, target: FloatArray, seed: FloatArray) -> FloatArray:
    """Local SLSQP minimization on the sphere from one (6,) unit seed; returns a unit d."""
    n, m = contacts.cone_wrenches.shape[:2]
    radius = contacts.ball_radius
    jacobians = contacts.jacobians
    n_s = n if m else 0
    cone = contacts.cone_wrenches.reshape(n * m, 6)

    def objective(y: FloatArray) -> tuple[float, FloatArray]:
        d = y[:6]
        per_contact = np.einsum("nij,i->nj", jacobians, d)
        norms = np.linalg.norm(per_contact, axis=1)
        unit = per_contact / np.maximum(norms, NORM_FLOOR)[:, None]
        grad = np.empty_like(y)
        grad[:6] = radius * np.einsum("nij,nj->i", jacobians, unit) - target
        grad[6:] = 1.0
        return float(radius * norms.sum() + y[6:].sum() - d @ target), grad

    def sphere_jac(y: FloatArray) -> FloatArray:
        jac = np.zeros((1, y.size))
        jac[0, :6] = 2.0 * y[:6]
        return jac

    constraints = [
        {"type": "eq", "fun": lambda y: np.array([y[:6] @ y[:6] - 1.0]), "jac": sphere_jac}
    ]
    start = [seed]
    if n_s:
        linear = np.zeros((n * m, 6 + n_s))
        linear[:, :6] = -cone
        linear[np.arange(n * m), 6 + np.repeat(np.arange(n), m)] = 1.0
        constraints.append({"type": "ineq", "fun": lambda y: linear @ y, "jac": lambda y: linear})
        start.append(np.maximum((cone @ seed).reshape(n, m).max(axis=1), 0.0))
    result = minimize(
        objective,
        np.concatenate(start),
        jac=True,
        method="SLSQP",
        bounds=[(None, None)] * 6 + [(0.0, None)] * n_s,
        constraints=constraints,
        options=_SLSQP_OPTIONS,
    )
    d = np.asarray(result.x[:6], dtype=np.float64)
    norm = float(np.linalg.norm(d))
    return d / norm if norm > 0.0 and np.all(np.isfinite(d)) else np.asarray(seed)


def separated_best(values: FloatArray, directions: FloatArray, count: int) -> list[int]:
    """Indices of the lowest values whose directions are mutually POLISH_SEPARATION apart."""
    chosen: list[int] = []
    for index in np.argsort(values):
        gaps = [np.linalg.norm(directions[index] - directions[j]) for j in chosen]
        if all(gap >= POLISH_SEPARATION for gap in gaps):
            chosen.append(int(index))
            if len(chosen) == count:
                break
    return chosen


def inside_depth(
    contacts: ScaledContacts, target: FloatArray, directions: FloatArray
) -> tuple[float, FloatArray]:
    """Minimum of ``h(d) - d.w`` over the unit sphere (scaled units), see the module doc.

    Args:
        contacts: scaled configuration.
        target: (6,) scaled normalized wrench.
        directions: (k, 6) unit S^5 samples.

    Returns:
        The minimum found (an upper bound of the true minimum) and its unit direction.
    """
    values = objective_values(contacts, target, directions)
    seeds = directions[np.argsort(values)[:DESCENT_SEEDS]]
    descended, descended_values = descend(contacts, target, seeds)
    best = int(np.argmin(descended_values))
    best_value, best_direction = float(descended_values[best]), descended[best]
    for index in separated_best(descended_values, descended, POLISH_COUNT):
        candidate = polish(contacts, target, descended[index])
        value = float(objective_values(contacts, target, candidate[None, :])[0])
        if value < best_value:
            best_value, best_direction = value, candidate
    return best_value, best_direction
