"""Planning round 5 (issue 14): each compiled path against the numpy computation it replaced."""

from __future__ import annotations

import numpy as np
import pytest

from microgait.kinematics.ik import LimbIK
from microgait.kinematics.limb import LimbKinematics, conditionings, jacobians, task_jacobian
from microgait.robots import BUILTIN_ROBOTS, load_robot


def _numpy_select(ik: LimbIK, branches, reachable, q_ref):
    """The branch selection as it was: fit every branch, argmin, fancy indexing."""
    n = len(branches)
    fitted, cost = ik._fit_cost(branches, q_ref)
    best = np.argmin(cost, axis=1)
    rows = np.arange(n)
    q = fitted[rows, best]
    ok = reachable & np.isfinite(cost[rows, best])
    q[~ok] = np.nan
    return q, ok


def _numpy_continuous(ik: LimbIK, branches, reachable, q_start, passes):
    q, ok = _numpy_select(ik, branches, reachable, q_start)
    for _ in range(passes):
        ref = np.vstack([q_start, np.where(np.isfinite(q[:-1]), q[:-1], q_start)])
        q, ok = _numpy_select(ik, branches, reachable, ref)
    return q, ok


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
@pytest.mark.parametrize("passes", [0, 1, 3])
def test_compiled_selection_equals_the_numpy_selection_bitwise(name: str, passes: int) -> None:
    rng = np.random.default_rng(11)
    limb = next(limb for limb in load_robot(name).limbs if len(limb.joints) == 6)
    ik = LimbIK(limb)
    kin = ik.kin
    # a path of nearby targets, partly outside the limits, and some far out of reach
    q_path = kin.lower + (kin.upper - kin.lower) * (0.5 + 0.6 * np.sin(np.linspace(0, 6, 200)))[
        :, None
    ] * rng.uniform(0.8, 1.2, size=6)
    P, R = (np.array(v) for v in zip(*(kin.forward(x) for x in q_path)))
    P[::37] *= 5.0
    q_start = rng.uniform(kin.lower, kin.upper)
    got = ik.solve_continuous(P, R, q_start, passes)
    branches, reachable = ik._branches(P, R)
    want = _numpy_continuous(ik, branches, reachable, q_start, passes)
    assert np.array_equal(got[0], want[0], equal_nan=True)
    assert np.array_equal(got[1], want[1])
    assert got[1].any() and not got[1].all()  # both cases occur
    many = ik.solve_many(P, R, q_path[::-1])
    want_many = _numpy_select(ik, branches, reachable, q_path[::-1])
    assert np.array_equal(many[0], want_many[0], equal_nan=True)
    one = [ik.solve_one(P[i], R[i], q_start) for i in range(0, 200, 9)]
    for i, q in zip(range(0, 200, 9), one):
        row = _numpy_select(ik, branches[i : i + 1], reachable[i : i + 1], q_start)
        assert (q is None) == (not row[1][0])
        if q is not None:
            assert np.array_equal(q, row[0][0])


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
def test_compiled_jacobians_and_conditionings_equal_the_per_configuration_reference(
    name: str,
) -> None:
    """Every limb layout (6, 7 and fewer joints where a robot has them), to 1e-12."""
    rng = np.random.default_rng(12)
    for limb in load_robot(name).limbs:
        kin = LimbKinematics(limb)
        q = rng.uniform(kin.lower, kin.upper, size=(30, kin.n_joints))
        J = jacobians(kin, q)
        for i in range(len(q)):
            np.testing.assert_allclose(J[i], kin.jacobian(q[i]), rtol=0, atol=1e-13)
        want = [
            (lambda s: s[-1] / s[0])(np.linalg.svd(task_jacobian(kin, x), compute_uv=False))
            for x in q
        ]
        np.testing.assert_allclose(conditionings(kin, q), want, rtol=1e-12, atol=0)


def test_compiled_rotation_checks_equal_the_numpy_checks() -> None:
    """The validation's deviation and determinant against numpy's, and every error case."""
    from scipy.spatial.transform import Rotation

    from microgait.errors import ConfigError
    from microgait.planning._validation import _rotation_checks, as_rotation

    for R in Rotation.random(50, random_state=3).as_matrix():
        noisy = R + np.random.default_rng(4).normal(scale=1e-7, size=(3, 3))
        finite, deviation, det = _rotation_checks(noisy)
        assert finite
        want = np.max(np.abs(noisy.T @ noisy - np.eye(3)))
        assert deviation == pytest.approx(want, rel=1e-6, abs=1e-15)
        assert det == pytest.approx(np.linalg.det(noisy), rel=1e-12)
        assert np.array_equal(as_rotation(R, "R"), R)
    for bad, message in (
        (np.full((3, 3), np.nan), "finite"),
        (2.0 * np.eye(3), "orthonormal"),
        (np.diag([1.0, 1.0, -1.0]), "proper"),
        (np.eye(2), "shape"),
    ):
        with pytest.raises(ConfigError, match=message):
            as_rotation(bad, "R")
