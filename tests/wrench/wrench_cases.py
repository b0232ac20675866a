"""Shared configurations and helpers of the wrench tests (seeded, small)."""

from __future__ import annotations

import numpy as np

from microgait.wrench import ContactModel, FeasibleWrenchSet

GRASP_N = 260.0
"""Grasp capacity of the paper's gripper [N] (Table I)."""

ACCURACY_N = 0.01 * GRASP_N
"""Required margin accuracy: 1 % of the grasp capacity [N]."""

STANCE_POSITIONS_M = np.array(
    [[0.45, 0.9, -0.8], [-0.45, 0.9, -0.8], [0.45, -0.9, -0.8], [-0.45, -0.9, -0.8]]
)
"""Baseline four-limb stance in the base frame [m]."""

UP = np.array([0.0, 0.0, 1.0])


def random_unit(rng: np.random.Generator, count: int, dim: int) -> np.ndarray:
    """(count, dim) random unit vectors."""
    vectors = rng.normal(size=(count, dim))
    return vectors / np.linalg.norm(vectors, axis=1, keepdims=True)


def random_configuration(
    rng: np.random.Generator, n_contacts: int, push_force_n: float = 260.0
) -> FeasibleWrenchSet:
    """A perturbed stance (first n limbs) with tilted normals and a random friction."""
    positions = STANCE_POSITIONS_M[:n_contacts] + rng.normal(scale=0.1, size=(n_contacts, 3))
    normals = UP + rng.normal(scale=0.3, size=(n_contacts, 3))
    model = ContactModel(
        friction_coefficient=float(rng.uniform(0.2, 1.2)), max_push_force_n=push_force_n
    )
    return FeasibleWrenchSet(positions, normals, model)
