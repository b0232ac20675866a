"""Planning round 9 (issue 14): each rewritten path against a plain reference of the
computation it replaced."""

from __future__ import annotations

import numpy as np
import pytest

from microgait.kinematics.ik import LimbIK
from microgait.kinematics.ik_kernels import branch_cost, wrap_two_pi
from microgait.planning.collision import SelfCollisionChecker, _sphere_bound, segment_distances
from microgait.robots import BUILTIN_ROBOTS, load_robot

TWO_PI = 2.0 * np.pi


def _bits(x: np.ndarray) -> bytes:
    return np.ascontiguousarray(x, dtype=float).tobytes()


def test_wrap_two_pi_is_pythons_float_remainder_bitwise() -> None:
    rng = np.random.default_rng(90)
    edges = [0.0, -0.0, TWO_PI, -TWO_PI, 2 * TWO_PI, -2 * TWO_PI, np.pi, -np.pi, 1e300, -1e300]
    near = [np.nextafter(e, s) for e in edges for s in (np.inf, -np.inf)]
    values = np.concatenate(
        [edges, near, rng.uniform(-30, 30, 20_000), rng.normal(0, 1e-12, 1000), [np.inf, np.nan]]
    )
    for x in values:
        got, want = wrap_two_pi(float(x)), float(x) % TWO_PI
        assert np.array(got).tobytes() == np.array(want).tobytes(), x


def test_bounded_branch_cost_decides_like_the_whole_sum() -> None:
    rng = np.random.default_rng(91)
    lo, hi = np.full(6, -2.5), np.full(6, 2.5)
    for _ in range(2000):
        branch, ref = rng.uniform(-4, 4, 6), rng.uniform(-2, 2, 6)
        whole = branch_cost(branch, ref, lo, hi)
        bound = float(rng.choice([np.inf, whole, rng.uniform(0, 20)]))
        cut = branch_cost(branch, ref, lo, hi, bound)
        assert (cut < bound) == (whole < bound)
        if cut < bound:
            assert cut == whole
        if bound == np.inf:
            assert cut == whole


def _reference_fit(branches, ref, lo, hi):
    """The joint fit as numpy: unwrap by ``np.mod`` (Python's float remainder), then
    base, base - 2 pi or base + 2 pi (the nearer on both, base - 2 pi on a tie)."""
    ref = ref[:, None, :]
    base = ref + (np.mod(branches - ref + np.pi, TWO_PI) - np.pi)
    minus, plus = base - TWO_PI, base + TWO_PI

    def inside(x):
        return (x >= lo) & (x <= hi)

    take_minus = inside(minus) & ~(inside(plus) & (np.abs(plus - ref) < np.abs(minus - ref)))
    fitted = np.where(inside(base), base, np.where(take_minus, minus, plus))
    valid = (inside(base) | inside(minus) | inside(plus)).all(axis=2)
    cost = np.zeros(branches.shape[:2])
    for j in range(branches.shape[2]):  # the joints summed in order, as the kernel does
        cost = cost + (fitted[..., j] - ref[..., j]) ** 2
    return fitted, np.where(valid, cost, np.inf)


def _reference_select(branches, reachable, ref, lo, hi):
    fitted, cost = _reference_fit(branches, ref, lo, hi)
    best = np.argmin(cost, axis=1)  # the first on a tie
    rows = np.arange(len(branches))
    q = fitted[rows, best]
    ok = reachable & np.isfinite(cost[rows, best])
    q[~ok] = np.nan
    return q, ok


def _reference_continuous(branches, reachable, q_start, passes, lo, hi):
    """Every pass over every row (round 8's selection, no skipped rows)."""
    n = len(branches)
    q, ok = _reference_select(branches, reachable, np.tile(q_start, (n, 1)), lo, hi)
    for _ in range(passes):
        ref = np.vstack([q_start, np.where(np.isfinite(q[:-1]), q[:-1], q_start)])
        q, ok = _reference_select(branches, reachable, ref, lo, hi)
    return q, ok


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
@pytest.mark.parametrize("passes", [0, 1, 2, 4])
def test_branch_selection_equals_the_every_row_reference_bitwise(name: str, passes: int) -> None:
    """Paths that stay on one branch (rows skipped after the first pass), jump between
    branches and leave the limits or the reach (rows recomputed), bitwise."""
    rng = np.random.default_rng(92 + passes)
    limb = next(limb for limb in load_robot(name).limbs if len(limb.joints) == 6)
    ik = LimbIK(limb)
    kin = ik.kin
    lo, hi = kin.lower - 1e-9, kin.upper + 1e-9
    for trial in range(6):
        smooth = 0.5 + 0.6 * np.sin(np.linspace(0, rng.uniform(1, 8), 150))[:, None]
        q_path = kin.lower + (kin.upper - kin.lower) * smooth * rng.uniform(0.8, 1.2, 6)
        if trial % 2:
            q_path[rng.integers(0, 150, 10)] = rng.uniform(kin.lower, kin.upper, (10, 6))
        P, R = (np.array(v) for v in zip(*(kin.forward(x) for x in q_path)))
        P[rng.integers(0, 150, 3)] *= 5.0  # out of reach
        q_start = rng.uniform(kin.lower, kin.upper)
        got = ik.solve_continuous(P, R, q_start, passes)
        branches, reachable = ik._branches(P, R)
        want = _reference_continuous(branches, reachable, q_start, passes, lo, hi)
        assert _bits(got[0]) == _bits(want[0])
        assert np.array_equal(got[1], want[1])
        assert got[1].any() and not got[1].all()
        one = [ik.solve_one(P[i], R[i], q_path[i - 1]) for i in range(1, 150, 7)]
        for i, q in zip(range(1, 150, 7), one):
            row = _reference_select(
                branches[i : i + 1], reachable[i : i + 1], q_path[i - 1 : i], lo, hi
            )
            assert (q is None) == (not row[1][0])
            if q is not None:
                assert _bits(q) == _bits(row[0][0])


def _axis_rotations(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle)[:, None, None], np.sin(angle)[:, None, None]
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return c * np.eye(3) + s * K + (1 - c) * np.outer(axis, axis)


def _reference_branches(ik: LimbIK, P: np.ndarray, R: np.ndarray):
    """The eight closed-form branches as numpy, per row (the kernel's formulas with the
    matrices as ``@``): (n, 8, 6) angles and (n,) reachable."""
    k = ik.constants
    L1, L2, L3, hip, Rm = k[0], k[1], k[2], k[3:6], k[6:15].reshape(3, 3)
    a1, a2, a1xa2, plane_u, eps = k[15:18], k[18:21], k[21:24], k[24:27], k[39]
    i, j, kk = ik._wrist_idx
    p = (P - hip) @ Rm
    Rl = np.einsum("ji,njk->nik", Rm, R)
    w = p + L3 * Rl[:, :, 2]
    A, B, a1w = w @ a2, w @ a1xa2, w @ a1
    out, reachable = [], np.ones(len(P), dtype=bool)
    for q1 in (np.arctan2(-A, B), np.arctan2(A, -B)):
        c, s = np.cos(q1)[:, None], np.sin(q1)[:, None]
        w1 = w * c - np.cross(a1, w) * s + a1w[:, None] * (1 - c) * a1
        X, Z = w1 @ plane_u, w1[:, 2]
        c3 = (X * X + Z * Z - L1 * L1 - L2 * L2) / (2 * L1 * L2)
        reachable &= np.abs(c3) <= 1.0
        c3 = np.clip(c3, -1.0, 1.0)
        phi = np.arctan2(-X, -Z)
        for q3 in (np.arccos(c3), -np.arccos(c3)):
            q2 = phi - np.arctan2(L2 * np.sin(q3), L1 + L2 * np.cos(q3))
            R3 = _axis_rotations(a1, q1) @ _axis_rotations(a2, q2 + q3)
            M = np.transpose(R3, (0, 2, 1)) @ Rl
            wa = np.arctan2(-eps * M[:, j, kk], M[:, kk, kk])
            wb = np.arcsin(np.clip(eps * M[:, i, kk], -1.0, 1.0))
            wc = np.arctan2(-eps * M[:, i, j], M[:, i, i])
            out.append(np.stack([q1, q2, q3, wa, wb, wc], axis=1))
            out.append(np.stack([q1, q2, q3, wa + np.pi, np.pi - wb, wc + np.pi], axis=1))
    return np.stack(out, axis=1), reachable


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
def test_branches_equal_the_numpy_reference(name: str) -> None:
    """The allocation-free branches against numpy's, to 1e-11 rad (``@`` and numpy's
    trigonometry may round differently from the kernel's sums); reach exactly."""
    rng = np.random.default_rng(93)
    for limb in load_robot(name).limbs:
        if len(limb.joints) != 6:
            continue
        ik = LimbIK(limb)
        kin = ik.kin
        q = rng.uniform(kin.lower, kin.upper, (300, 6))
        P, R = (np.array(v) for v in zip(*(kin.forward(x) for x in q)))
        P[::7] *= 3.0  # out of reach: the planar cosine clipped
        got, got_reach = ik._branches(P, R)
        want, want_reach = _reference_branches(ik, P, R)
        assert np.array_equal(got_reach, want_reach) and not got_reach.all()
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-11)


def _stance_angles(robot, rng: np.random.Generator, n: int, scale: float) -> np.ndarray:
    """(n, n_limbs, 6) random configurations around the home posture (a smooth walk
    with some jumps), close enough at ``scale`` ~ 1 for limbs to touch."""
    home = np.array([LimbIK(limb).solve(*_home_pose(limb)).q for limb in robot.limbs])
    walk = np.cumsum(rng.normal(scale=0.05 * scale, size=(n, *home.shape)), axis=0)
    walk[rng.integers(0, n, n // 10)] += rng.normal(scale=scale, size=(n // 10, *home.shape))
    return home + walk


def _home_pose(limb):
    hip = np.array(limb.mount_position_m)
    contact = np.array([0.45 * np.sign(hip[0]), 0.9 * np.sign(hip[1]), -0.765])
    x = contact - hip
    x[2] = 0.0
    x /= np.linalg.norm(x)
    return contact, np.column_stack([x, np.cross([0.0, 0.0, 1.0], x), [0.0, 0.0, 1.0]])


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
@pytest.mark.parametrize("scale", [0.2, 1.0, 3.0])
def test_pruned_check_equals_the_every_pair_minimum_bitwise(name: str, scale: float) -> None:
    """The report of the pruned pass against the argmin of every clearance (row-major,
    first on a tie): the least clearance, its sample and pair, and every sample's
    minimum, bitwise; the motions collide and do not."""
    robot = load_robot(name)
    checker = SelfCollisionChecker(robot)
    rng = np.random.default_rng(94)
    q = _stance_angles(robot, rng, 200, scale)
    full = checker.clearances(q)
    report = checker.check(q)
    flat = int(np.argmin(full))
    sample, pair = divmod(flat, full.shape[1])
    assert report.min_clearance_m == full[sample, pair]
    assert (report.worst_sample, report.worst_pair) == (sample, checker.pair_names[pair])
    assert _bits(report.sample_clearance_m) == _bits(full.min(axis=1))
    for i in range(0, 200, 13):  # single samples: no hint from a previous sample
        one = checker.check(q[i])
        assert one.min_clearance_m == full[i].min()
        assert one.worst_pair == checker.pair_names[int(np.argmin(full[i]))]


def test_sphere_bound_is_below_the_segment_distance() -> None:
    rng = np.random.default_rng(95)
    x = rng.normal(size=(4000, 4, 3)) * rng.uniform(0.01, 1.0, (4000, 1, 1))
    x[::5, 1] = x[::5, 0]  # zero-length segments (balls)
    x[1::2, 2:] += rng.normal(scale=2.0, size=(2000, 1, 3))  # half of them apart
    exact = segment_distances(x[:, 0], x[:, 1], x[:, 2], x[:, 3])
    bound = np.array([_sphere_bound(row, 0, 1, 2, 3) for row in x])
    assert np.all(bound <= exact + 1e-15)
    assert np.mean(bound > 0.5 * exact) > 0.3  # not vacuous
