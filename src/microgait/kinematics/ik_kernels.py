"""The closed-form IK's compiled kernels (numba): the eight branches of a target, their
fitting into the joint limits, and the single-target solve of the 1 kHz swing feedback.

:class:`~microgait.kinematics.ik.LimbIK` calls them with its constants in one array
(:attr:`~microgait.kinematics.ik.LimbIK.constants`); the math is in its module docstring.
"""

from __future__ import annotations

import math

import numba
import numpy as np

TWO_PI = 2.0 * np.pi


@numba.njit(cache=True, nogil=True)
def wrap_two_pi(x: float) -> float:
    """``x % (2 pi)`` with Python's float semantics, bitwise, without ``fmod`` for
    ``-2 pi <= x < 4 pi`` (where the remainder is ``x``, ``x - 2 pi`` or ``x + 2 pi``,
    the first two exact by Sterbenz's lemma; ``+ 0.0`` turns ``-0.0`` into ``+0.0`` as
    Python's ``%`` does)."""
    if x >= 0.0:
        if x < TWO_PI:
            return x + 0.0
        if x < 2.0 * TWO_PI:
            return x - TWO_PI
    elif x >= -TWO_PI:
        return x + TWO_PI
    return x % TWO_PI


@numba.njit(cache=True, nogil=True)
def fit_angle(angle: float, q0: float, lo: float, hi: float) -> tuple[float, bool]:
    """One joint's angle fitted into its limits nearest to the reference ``q0``.

    The angle unwrapped to within pi of the reference (``base``) if it is inside the
    limits (it is then the nearest), else ``base - 2 pi`` or ``base + 2 pi``, whichever is
    inside and nearer (``base - 2 pi`` on a tie); ``(base + 2 pi, False)`` when it fits
    nowhere.
    """
    base = q0 + (wrap_two_pi(angle - q0 + np.pi) - np.pi)
    minus = base - TWO_PI
    plus = base + TWO_PI
    in_minus = minus >= lo and minus <= hi
    in_plus = plus >= lo and plus <= hi
    if base >= lo and base <= hi:
        return base, True
    if in_minus and not (in_plus and abs(plus - q0) < abs(minus - q0)):
        return minus, True
    return plus, in_plus


@numba.njit(cache=True, nogil=True)
def branch_cost(
    branch: np.ndarray, ref: np.ndarray, lo: np.ndarray, hi: np.ndarray, bound: float = np.inf
) -> float:
    """Squared distance [rad^2] of one branch fitted by :func:`fit_angle` to its
    reference, inf when some joint fits nowhere.

    The sum runs over the joints in order and stops once it reaches ``bound`` (then the
    result is some value ``>= bound``, not the whole sum): a partial sum of squares never
    exceeds the whole, so ``branch_cost(.., bound) < bound`` exactly when the whole sum
    is below ``bound``.
    """
    total = 0.0
    for j in range(branch.shape[0]):
        angle, inside = fit_angle(branch[j], ref[j], lo[j], hi[j])
        if not inside:
            return np.inf
        d = float(angle - ref[j])
        total += d * d
        if total >= bound:
            return total
    return total


@numba.njit(cache=True, nogil=True)
def fit_branches(
    branches: np.ndarray, ref: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Every branch fitted into the joint limits nearest to its row's reference
    (:func:`fit_angle` per joint, :func:`branch_cost`).

    Args:
        branches: (n, b, j) angles [rad]; ref: (n, j) references [rad]; lo, hi: (j,)
            limits with their tolerance [rad].

    Returns:
        fitted (n, b, j) [rad] and cost (n, b) [rad^2].
    """
    n, nb, nj = branches.shape
    fitted = np.empty((n, nb, nj))
    cost = np.empty((n, nb))
    for r in range(n):
        for b in range(nb):
            for j in range(nj):
                fitted[r, b, j] = fit_angle(branches[r, b, j], ref[r, j], lo[j], hi[j])[0]
            cost[r, b] = branch_cost(branches[r, b], ref[r], lo, hi)
    return fitted, cost


@numba.njit(cache=True, nogil=True)
def select_row(
    branches: np.ndarray, ref: np.ndarray, lo: np.ndarray, hi: np.ndarray, out: np.ndarray
) -> bool:
    """The branch (b, j) of least :func:`branch_cost` (the first on a tie), fitted into
    ``out`` (j,); False (``out`` NaN) when none fits."""
    best = -1
    best_cost = np.inf
    for b in range(branches.shape[0]):
        cost = branch_cost(branches[b], ref, lo, hi, best_cost)
        if cost < best_cost:
            best, best_cost = b, cost
    if best < 0:
        out[:] = np.nan
        return False
    for j in range(branches.shape[1]):
        out[j] = fit_angle(branches[best, j], ref[j], lo[j], hi[j])[0]
    return True


@numba.njit(cache=True, nogil=True)
def select_branches(
    branches: np.ndarray,
    reachable: np.ndarray,
    first_ref: np.ndarray,
    q_start: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    passes: int,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`select_row` of many targets along a path: q (n, j) (NaN where not ok), ok (n,).

    The first pass takes ``first_ref`` (n, j) as the references; each of ``passes``
    further passes takes the previous pass's solution at the preceding sample, per joint
    (``q_start`` for the first sample and where that solution is not finite). A target
    is ok when it is ``reachable`` and some branch fits. A pass skips the rows whose
    preceding sample's solution did not change (to the bit) in the pass before: their
    reference, and so their solution, is the same as then.
    """
    n, nj = branches.shape[0], branches.shape[2]
    q = np.empty((n, nj))
    ok = np.empty(n, dtype=np.bool_)
    for r in range(n):
        ok[r] = select_row(branches[r], first_ref[r], lo, hi, q[r]) and reachable[r]
        if not ok[r]:
            q[r, :] = np.nan
    ref = np.empty(nj)
    before = np.empty(nj)
    # changed[r]: row r's solution moved in the last pass. A row whose predecessor did
    # not move has the same reference as in the last pass, hence the same solution.
    changed = np.ones(n, dtype=np.bool_)
    for p in range(passes):
        for r in range(n - 1, -1, -1):  # backwards: q[r - 1] still holds the last pass
            if p > 0 and not (r > 0 and changed[r - 1]):
                changed[r] = False
                continue
            for j in range(nj):
                ref[j] = q[r - 1, j] if r > 0 and np.isfinite(q[r - 1, j]) else q_start[j]
                before[j] = q[r, j]
            was_ok = ok[r]
            ok[r] = select_row(branches[r], ref, lo, hi, q[r]) and reachable[r]
            if not ok[r]:
                q[r, :] = np.nan
            changed[r] = was_ok != ok[r] or (ok[r] and not _same_bits(q[r], before))
    return q, ok


@numba.njit(cache=True, nogil=True)
def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two finite vectors are equal to the bit (the sign of a zero included)."""
    for j in range(a.shape[0]):
        if a[j] != b[j] or math.copysign(1.0, a[j]) != math.copysign(1.0, b[j]):
            return False
    return True


@numba.njit(cache=True, nogil=True)
def rotation_about(axis: np.ndarray, angle: float, out: np.ndarray) -> None:
    """:func:`~microgait.kinematics.rotation.axis_rotation_lists` into ``out`` (3, 3),
    compiled (the same operations in the same order)."""
    c, s = math.cos(angle), math.sin(angle)
    x, y, z = axis[0], axis[1], axis[2]
    t = 1.0 - c
    out[0, 0], out[0, 1], out[0, 2] = c + t * x * x, t * x * y - s * z, t * x * z + s * y
    out[1, 0], out[1, 1], out[1, 2] = t * x * y + s * z, c + t * y * y, t * y * z - s * x
    out[2, 0], out[2, 1], out[2, 2] = t * x * z - s * y, t * y * z + s * x, c + t * z * z


#: Scratch 3x3 matrices of :func:`branch_row` (the limb-frame target, R1, R2, R1 R2, the
#: wrist's rotation): one buffer per call of the caller, not five allocations per target.
_BRANCH_SCRATCH = 5


@numba.njit(cache=True, nogil=True)
def branch_row(
    position: np.ndarray,
    rotation: np.ndarray,
    k: np.ndarray,
    wrist: np.ndarray,
    out: np.ndarray,
    scratch: np.ndarray,
) -> bool:
    """The eight closed-form branches of one target into ``out`` (8, 6), in the order
    q1 (two), q3 (elbow up, down), wrist (two); returns whether the wrist centre is in
    reach for both q1 (out of reach the planar cosine is clipped, as a limit). ``k`` is
    :attr:`~microgait.kinematics.ik.LimbIK.constants`; ``scratch`` is
    (``_BRANCH_SCRATCH``, 3, 3) work space, overwritten."""
    L1, L2, L3 = k[0], k[1], k[2]
    Rm = k[6:15].reshape(3, 3)
    a1, a2, a1xa2, plane_u = k[15:18], k[18:21], k[21:24], k[24:27]
    eps = k[39]
    Rl, R1, R2, R3, M = scratch[0], scratch[1], scratch[2], scratch[3], scratch[4]
    P0, P1, P2 = position[0] - k[3], position[1] - k[4], position[2] - k[5]
    for j in range(3):
        for col in range(3):
            Rl[j, col] = (
                Rm[0, j] * rotation[0, col]
                + Rm[1, j] * rotation[1, col]
                + Rm[2, j] * rotation[2, col]
            )
    w0 = (P0 * Rm[0, 0] + P1 * Rm[1, 0] + P2 * Rm[2, 0]) + L3 * Rl[0, 2]
    w1 = (P0 * Rm[0, 1] + P1 * Rm[1, 1] + P2 * Rm[2, 1]) + L3 * Rl[1, 2]
    w2 = (P0 * Rm[0, 2] + P1 * Rm[1, 2] + P2 * Rm[2, 2]) + L3 * Rl[2, 2]
    A = w0 * a2[0] + w1 * a2[1] + w2 * a2[2]
    B = w0 * a1xa2[0] + w1 * a1xa2[1] + w2 * a1xa2[2]
    a1w = w0 * a1[0] + w1 * a1[1] + w2 * a1[2]
    cross0 = a1[1] * w2 - a1[2] * w1
    cross1 = a1[2] * w0 - a1[0] * w2
    cross2 = a1[0] * w1 - a1[1] * w0
    i, j, kk = wrist[0], wrist[1], wrist[2]
    reachable = True
    n = 0
    for q1 in (math.atan2(-A, B), math.atan2(A, -B)):
        c, s = math.cos(q1), math.sin(q1)
        X = (
            (w0 * c - cross0 * s + a1w * (1.0 - c) * a1[0]) * plane_u[0]
            + (w1 * c - cross1 * s + a1w * (1.0 - c) * a1[1]) * plane_u[1]
            + (w2 * c - cross2 * s + a1w * (1.0 - c) * a1[2]) * plane_u[2]
        )
        Z = w2 * c - cross2 * s + a1w * (1.0 - c) * a1[2]
        c3 = (X * X + Z * Z - L1 * L1 - L2 * L2) / (2.0 * L1 * L2)
        if abs(c3) > 1.0:
            reachable = False
            c3 = min(1.0, max(-1.0, c3))
        phi = math.atan2(-X, -Z)
        rotation_about(a1, q1, R1)
        elbow = math.acos(c3)
        for q3 in (elbow, -elbow):
            q2 = phi - math.atan2(L2 * math.sin(q3), L1 + L2 * math.cos(q3))
            rotation_about(a2, q2 + q3, R2)
            for r in range(3):
                for cc in range(3):
                    R3[r, cc] = R1[r, 0] * R2[0, cc] + R1[r, 1] * R2[1, cc] + R1[r, 2] * R2[2, cc]
            for r in range(3):
                for cc in range(3):
                    M[r, cc] = R3[0, r] * Rl[0, cc] + R3[1, r] * Rl[1, cc] + R3[2, r] * Rl[2, cc]
            wa = math.atan2(-eps * M[j, kk], M[kk, kk])
            wb = math.asin(min(1.0, max(-1.0, eps * M[i, kk])))
            wc = math.atan2(-eps * M[i, j], M[i, i])
            out[n, 0], out[n, 1], out[n, 2] = q1, q2, q3
            out[n, 3], out[n, 4], out[n, 5] = wa, wb, wc
            out[n + 1, 0], out[n + 1, 1], out[n + 1, 2] = q1, q2, q3
            out[n + 1, 3] = wa + math.pi
            out[n + 1, 4] = math.pi - wb
            out[n + 1, 5] = wc + math.pi
            n += 2
    return reachable


@numba.njit(cache=True, nogil=True)
def branches_many(
    positions: np.ndarray, rotations: np.ndarray, k: np.ndarray, wrist: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`branch_row` of many targets: (n, 8, 6) angles and (n,) reachable."""
    n = positions.shape[0]
    out = np.empty((n, 8, 6))
    reachable = np.empty(n, dtype=np.bool_)
    scratch = np.empty((_BRANCH_SCRATCH, 3, 3))
    for r in range(n):
        reachable[r] = branch_row(positions[r], rotations[r], k, wrist, out[r], scratch)
    return out, reachable


@numba.njit(cache=True, nogil=True)
def solve_one_target(
    position: np.ndarray,
    rotation: np.ndarray,
    q_ref: np.ndarray,
    k: np.ndarray,
    wrist: np.ndarray,
) -> tuple[bool, np.ndarray]:
    """:meth:`~microgait.kinematics.ik.LimbIK.solve_many` for one target, compiled (the 1 kHz loop's swing
    feedback calls it for single targets): the branches of :func:`branch_row`, each
    fitted into the limits, the first of least cost wins (:func:`select_row`);
    ``(False, q)`` when the wrist centre is out of reach or no branch fits."""
    branches = np.empty((8, 6))
    q = np.empty(6)
    if not branch_row(position, rotation, k, wrist, branches, np.empty((_BRANCH_SCRATCH, 3, 3))):
        return False, branches[0]
    if not select_row(branches, q_ref, k[27:33], k[33:39], q):
        return False, branches[0]
    return True, q
