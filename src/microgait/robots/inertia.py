"""Mass properties of the primitive parts a limb is made of (closed form)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike


@dataclass(frozen=True)
class MassPart:
    """A rigid part: mass [kg], centre of mass (3,) [m], inertia about its COM (3, 3)."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray


def solid_sphere(mass: float, radius: float, centre: ArrayLike) -> MassPart:
    """Uniform solid sphere: I = 2/5 m r^2."""
    return MassPart(mass, np.asarray(centre, float), np.eye(3) * 0.4 * mass * radius**2)


def rod(mass: float, start: ArrayLike, end: ArrayLike, radius: float = 0.0) -> MassPart:
    """Uniform cylinder from ``start`` to ``end`` (radius 0: a thin rod, I = m L^2 / 12)."""
    start, end = np.asarray(start, float), np.asarray(end, float)
    axis = end - start
    length = float(np.linalg.norm(axis))
    u = axis / length
    i_axial = 0.5 * mass * radius**2
    i_trans = mass * (3.0 * radius**2 + length**2) / 12.0
    inertia = i_trans * np.eye(3) + (i_axial - i_trans) * np.outer(u, u)
    return MassPart(mass, 0.5 * (start + end), inertia)


def combine(parts: list[MassPart]) -> MassPart:
    """Total mass, COM and inertia about that COM (parallel-axis theorem)."""
    mass = sum(p.mass for p in parts)
    com: np.ndarray = sum((p.mass * p.com for p in parts), np.zeros(3)) / mass
    inertia = np.zeros((3, 3))
    for p in parts:
        r = p.com - com
        inertia += p.inertia + p.mass * (r @ r * np.eye(3) - np.outer(r, r))
    return MassPart(mass, com, inertia)


def box(mass: float, size: ArrayLike) -> MassPart:
    """Uniform box with full extents ``size`` (3,) centred at the origin."""
    x, y, z = (float(v) for v in np.asarray(size, dtype=float))
    return MassPart(
        mass, np.zeros(3), np.diag([y * y + z * z, x * x + z * z, x * x + y * y]) * mass / 12.0
    )
