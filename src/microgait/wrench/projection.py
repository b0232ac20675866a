"""Membership of a wrench and its distance to the feasible set (convex, certified).

Two convex solvers on :class:`~microgait.wrench.scaled.ScaledContacts`:

* :func:`inner_lp` -- an LP (HiGHS) that decomposes the wrench into cone-vertex weights
  and grasp forces drawn from a polyhedron INSCRIBED in each grasp ball, minimizing the L1
  residual. A zero residual means the wrench is certainly in ``W`` (the polyhedral set is a
  subset); otherwise the decomposition warm-starts the projection. It settles most
  interior wrenches in a few milliseconds.
* :func:`project` -- the Euclidean projection onto ``W``: minimize ``|w - sum_i J_i f_i|^2``
  over cone weights on capped simplices and grasp forces in balls (a convex QCQP), solved
  with SLSQP. The solution is repaired to be exactly feasible, so its residual is a
  certified UPPER bound of the distance; the unit residual ``d`` gives the certified LOWER
  bound ``d.w - h(d)`` (weak duality).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linprog, minimize

from microgait.wrench.directions import fibonacci_sphere
from microgait.wrench.scaled import NORM_FLOOR, ScaledContacts

FloatArray = NDArray[np.float64]

INNER_BALL_VERTICES = 32
"""Vertices of the polyhedron inscribed in each grasp ball for the LP certificate."""

EARLY_STOP_DISTANCE = 1e-8
"""Scaled distance at which the projection stops early: the wrench is inside."""

_SLSQP_OPTIONS = {"ftol": 1e-14, "maxiter": 500}
_LP_OPTIMAL = 0
_LP_ZERO_RESIDUAL = 1e-9


@dataclass(frozen=True)
class Projection:
    """Certified distance of a scaled wrench to the scaled set.

    Attributes:
        upper: distance to an exactly feasible point (>= true distance).
        lower: ``d.w - h(d)`` for the unit residual ``d`` (<= true distance).
        direction: (6,) unit residual (outward normal of the separating plane); zeros when
            the residual vanishes.
    """

    upper: float
    lower: float
    direction: FloatArray


@dataclass(frozen=True)
class InnerDecomposition:
    """Result of the inner-polyhedron LP.

    Attributes:
        contained: True when the wrench is certainly in ``W`` (zero L1 residual).
        start: cone weights and grasp forces of the best L1 decomposition, laid out as the
            variables of :func:`project` (a warm start).
    """

    contained: bool
    start: FloatArray


def inner_lp(contacts: ScaledContacts, target: FloatArray) -> InnerDecomposition:
    """Decompose a wrench with polyhedral inner grasp balls, minimizing the L1 residual.

    Feasible with zero residual means the wrench is certainly inside ``W`` (the polyhedral
    set is a subset); otherwise the decomposition warm-starts :func:`project`.

    Args:
        contacts: scaled configuration.
        target: (6,) scaled normalized wrench.
    """
    n, m = contacts.cone_wrenches.shape[:2]
    blocks = [contacts.cone_wrenches.reshape(n * m, 6).T]
    groups = [np.repeat(np.arange(n), m)]
    ball = contacts.ball_radius * fibonacci_sphere(INNER_BALL_VERTICES)  # (b, 3)
    n_ball = INNER_BALL_VERTICES if contacts.ball_radius > 0.0 else 0
    if n_ball:
        ball_wrenches = np.einsum("nij,bj->nbi", contacts.jacobians, ball)  # (n, b, 6)
        blocks.append(ball_wrenches.reshape(-1, 6).T)
        groups.append(n + np.repeat(np.arange(n), n_ball))
    group = np.concatenate(groups)
    n_weights = group.size
    slack = np.eye(6)
    equality = np.concatenate(blocks + [slack, -slack], axis=1)
    simplex = np.zeros((2 * n, equality.shape[1]))
    simplex[group, np.arange(n_weights)] = 1.0
    cost = np.concatenate([np.zeros(n_weights), np.ones(12)])
    result = linprog(
        cost,
        A_ub=simplex,
        b_ub=np.ones(2 * n),
        A_eq=equality,
        b_eq=target,
        bounds=(0.0, None),
        method="highs",
    )
    if result.status != _LP_OPTIMAL:
        return InnerDecomposition(False, np.zeros(n * m + (3 * n if n_ball else 0)))
    weights = np.asarray(result.x[:n_weights])
    start = [weights[: n * m]]
    if n_ball:
        start.append((weights[n * m :].reshape(n, n_ball) @ ball).ravel())
    residual = float(np.sum(result.x[n_weights:]))
    return InnerDecomposition(residual <= _LP_ZERO_RESIDUAL, np.concatenate(start))


def project(
    contacts: ScaledContacts, target: FloatArray, start: FloatArray | None = None
) -> Projection:
    """Euclidean projection of a scaled wrench onto the scaled set (SLSQP, certified).

    Args:
        contacts: scaled configuration.
        target: (6,) scaled normalized wrench.
        start: optional warm start (from :func:`inner_lp`).

    Returns:
        Upper and lower bounds of the distance and the unit residual direction.
    """
    n, m = contacts.cone_wrenches.shape[:2]
    radius = contacts.ball_radius
    n_cone = n * m
    cone_matrix = contacts.cone_wrenches.reshape(n_cone, 6).T  # (6, n m)
    n_ball = 3 * n if radius > 0.0 else 0
    ball_matrix = contacts.jacobians.transpose(1, 0, 2).reshape(6, 3 * n)[:, :n_ball]
    matrix = np.concatenate([cone_matrix, ball_matrix], axis=1)
    size = matrix.shape[1]

    def objective(z: FloatArray) -> tuple[float, FloatArray]:
        residual = target - matrix @ z
        return 0.5 * float(residual @ residual), -(matrix.T @ residual)

    def stop_when_inside(intermediate_result: object) -> None:
        if getattr(intermediate_result, "fun", np.inf) < 0.5 * EARLY_STOP_DISTANCE**2:
            raise StopIteration

    constraints = []
    if m:
        simplex = np.zeros((n, size))
        simplex[np.repeat(np.arange(n), m), np.arange(n_cone)] = 1.0
        constraints.append(
            {"type": "ineq", "fun": lambda z: 1.0 - simplex @ z, "jac": lambda z: -simplex}
        )
    rows = np.repeat(np.arange(n), 3)
    columns = n_cone + np.arange(n_ball)

    def ball_fun(z: FloatArray) -> FloatArray:
        b = z[n_cone:].reshape(n, 3)
        return radius**2 - np.sum(b * b, axis=1)

    def ball_jac(z: FloatArray) -> FloatArray:
        jac = np.zeros((n, size))
        jac[rows, columns] = -2.0 * z[n_cone:]
        return jac

    if n_ball:
        constraints.append({"type": "ineq", "fun": ball_fun, "jac": ball_jac})
    result = minimize(
        objective,
        np.zeros(size) if start is None else start,
        jac=True,
        method="SLSQP",
        bounds=[(0.0, None)] * n_cone + [(None, None)] * n_ball,
        constraints=constraints,
        callback=stop_when_inside,
        options=_SLSQP_OPTIONS,
    )
    z = np.array(result.x, dtype=np.float64)
    if m:
        weights = np.clip(z[:n_cone].reshape(n, m), 0.0, None)
        total = weights.sum(axis=1, keepdims=True)
        z[:n_cone] = (weights / np.maximum(total, 1.0)).ravel()
    if n_ball:
        balls = z[n_cone:].reshape(n, 3)
        norms = np.linalg.norm(balls, axis=1, keepdims=True)
        z[n_cone:] = (balls * np.minimum(1.0, radius / np.maximum(norms, NORM_FLOOR))).ravel()
    residual = target - matrix @ z
    upper = float(np.linalg.norm(residual))
    if upper == 0.0:
        return Projection(0.0, 0.0, np.zeros(6))
    unit = residual / upper
    lower = float(unit @ target - contacts.support(unit[None, :])[0])
    return Projection(upper, min(lower, upper), unit)
