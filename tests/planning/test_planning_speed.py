"""The planner's fast paths (issue 14) against the reference computations they replace.

Each rewritten piece is compared with the straightforward numpy / scipy form it stands for,
to rounding (the issue allows planning results to change within a stated tolerance; the
reference trials' metrics moved by < 1e-11 relative).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from microgait.kinematics.rotation import relative_rotvec
from microgait.planning.swing_transit import TransitCurve


def _scipy_relative_rotvec(R_a: np.ndarray, R_b: np.ndarray) -> np.ndarray:
    rotations = Rotation.from_matrix(np.stack([R_a, R_b]))
    return (rotations[0].inv() * rotations[1]).as_rotvec()


def test_relative_rotvec_matches_scipy_at_every_angle() -> None:
    rng = np.random.default_rng(7)
    for k in range(3000):
        R_a = Rotation.random(random_state=rng).as_matrix()
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        angle = (
            10.0 ** rng.uniform(-10.0, 0.0),  # tiny (the series branch)
            np.pi - 10.0 ** rng.uniform(-7.0, -1.0),  # near pi (a diagonal-led quaternion)
            rng.uniform(0.0, np.pi),
        )[k % 3]
        R_b = R_a @ Rotation.from_rotvec(angle * axis).as_matrix()
        np.testing.assert_allclose(
            relative_rotvec(R_a, R_b), _scipy_relative_rotvec(R_a, R_b), rtol=0, atol=5e-15
        )
    np.testing.assert_array_equal(relative_rotvec(np.eye(3), np.eye(3)), np.zeros(3))


def test_transit_length_matches_a_fresh_gauss_legendre_rule() -> None:
    R_s = Rotation.from_euler("xyz", [6.0, -9.0, 12.0], degrees=True).as_matrix()
    R_t = Rotation.from_euler("xyz", [-12.0, 7.0, 40.0], degrees=True).as_matrix()
    curve = TransitCurve(
        np.array([0.05, 0.32, 0.01]), R_s, np.array([0.62, 0.35, 0.05]), R_t, 0.05, 0.05
    )
    nodes, weights = np.polynomial.legendre.leggauss(5)
    total = 0.0
    for left in np.arange(16) / 16.0:
        u = left + (nodes + 1.0) / 32.0
        total += float(weights @ np.linalg.norm(curve.dp_du(u), axis=1)) / 32.0
    assert abs(curve.length_m() - total) <= 1e-15 * total
