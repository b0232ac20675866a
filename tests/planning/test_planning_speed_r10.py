"""Planning round 10: the conditionings' Jacobian kernel and the scorer's batched rows.

* ``_task_jacobians`` multiplies each joint's rotation into a scratch matrix instead of
  ``R @ axis_rotation_compiled(...)`` (an array per joint): compared with a copy of the
  round-9 kernel within 2e-15 (numba's ``@`` calls BLAS, whose sums may be fused; the
  entries are metres and unit axes), the inverse condition numbers within 1e-10 relative.
* The scorer hands ``score_configurations`` its pool rows as :class:`ContactSubsets` and
  its U_s / U_b as :class:`DirectionGroups` (stacked rows, no per-configuration arrays):
  the pool, the subsets and every configuration's direction rows are those of a copy of the
  round-9 bookkeeping, bitwise, and so are the scores.
"""

from __future__ import annotations

import numba
import numpy as np
import pytest

from microgait.execution.trial import TrialRunner
from microgait.kinematics.limb import LimbKinematics, _compiled_jacobians, conditionings
from microgait.kinematics.rotation import axis_rotation_compiled
from microgait.planning.coordination import build_schedule
from microgait.planning.gait import condition_params
from microgait.planning.stride import StridePlanner
from microgait.robots import load_robot
from microgait.wrench import FeasibleWrenchSet, fibonacci_sphere, score_configurations
from microgait.wrench.directions import unit_row_groups
from microgait.wrench.score import ContactSubsets, DirectionGroups, DisturbanceDirections

JACOBIAN_ATOL = 2e-15
CONDITIONING_RTOL = 1e-10


@numba.njit(cache=False)
def _reference_jacobians(q, axes_local, mount, hip, carried, scale, task):  # type: ignore[no-untyped-def]
    """The round-9 ``_task_jacobians``: ``R = R @ axis_rotation_compiled(axis, q)``."""
    n, nj = q.shape
    tilt = task and nj < 6
    if not task:
        scale = 1.0
    out = np.empty((n, 5 if tilt else 6, nj))
    axes = np.empty((nj, 3))
    origins = np.empty((nj, 3))
    point = np.empty(3)
    for r in range(n):
        R = mount.copy()
        point[:] = hip
        for i in range(nj):
            for m in range(3):
                axes[i, m] = (
                    R[m, 0] * axes_local[i, 0]
                    + R[m, 1] * axes_local[i, 1]
                    + R[m, 2] * axes_local[i, 2]
                )
                origins[i, m] = point[m]
            R = R @ axis_rotation_compiled(axes_local[i], q[r, i])
            if not np.isnan(carried[i]):
                for m in range(3):
                    point[m] = point[m] + R[m, 2] * -carried[i]
        for i in range(nj):
            d0, d1, d2 = (
                point[0] - origins[i, 0],
                point[1] - origins[i, 1],
                point[2] - origins[i, 2],
            )
            a0, a1, a2 = axes[i, 0], axes[i, 1], axes[i, 2]
            out[r, 0, i] = a1 * d2 - a2 * d1
            out[r, 1, i] = a2 * d0 - a0 * d2
            out[r, 2, i] = a0 * d1 - a1 * d0
            w0, w1, w2 = a0 * scale, a1 * scale, a2 * scale
            if tilt:
                for c in range(2):
                    out[r, 3 + c, i] = R[0, c] * w0 + R[1, c] * w1 + R[2, c] * w2
            else:
                out[r, 3, i], out[r, 4, i], out[r, 5, i] = w0, w1, w2
    return out


@pytest.mark.parametrize("robot_name", ["ypp", "rpp"])
def test_task_jacobians_match_the_round_9_kernel(robot_name: str) -> None:
    rng = np.random.default_rng(10)
    for limb in load_robot(robot_name).limbs:
        kin = LimbKinematics(limb)
        q = np.vstack([rng.uniform(-4.0, 4.0, (300, kin.n_joints)), np.zeros((1, kin.n_joints))])
        for task in (True, False):
            reference = _reference_jacobians(
                q, kin.axes_local, kin.rotation_mount, kin.hip, kin.carried,
                float(kin.lengths.sum()), task,
            )  # fmt: skip
            np.testing.assert_allclose(
                _compiled_jacobians(kin, q, task), reference, rtol=0.0, atol=JACOBIAN_ATOL
            )
        s = np.linalg.svd(
            _reference_jacobians(
                q, kin.axes_local, kin.rotation_mount, kin.hip, kin.carried,
                float(kin.lengths.sum()), True,
            ),
            compute_uv=False,
        )  # fmt: skip
        np.testing.assert_allclose(
            conditionings(kin, q), s[:, -1] / s[:, 0], rtol=CONDITIONING_RTOL, atol=0.0
        )


# -- the scorer's rows ---------------------------------------------------------------------
def _reference_contact_rows(scorer, jobs, unique, base_p, base_R):  # type: ignore[no-untyped-def]
    """The round-9 ``OrderScorer._contact_rows``: pool rows and per-configuration lists."""
    points, normals, owner, subsets = [], [], [], []
    for c, (j, _, _, swinging, done) in enumerate(unique):
        _, stance, targets, _, _ = jobs[j]
        subset = []
        for name in scorer.names:
            if name in swinging:
                continue
            anchor = targets[name] if name in done else stance.contacts[name].anchor
            subset.append(len(points))
            points.append(anchor.position)
            normals.append(anchor.normal)
            owner.append(c)
        subsets.append(subset)
    R = base_R[owner]
    positions = np.einsum("ni,nij->nj", np.array(points) - base_p[owner], R)
    return positions, np.einsum("ni,nij->nj", np.array(normals), R), subsets


def _reference_swing_rows(scorer, jobs, unique, base_p, base_R):  # type: ignore[no-untyped-def]
    """The round-9 ``OrderScorer._swing_rows``: one DisturbanceDirections (or None) each."""
    points, forces, owner, counts = [], [], [], []
    for c, (j, _, _, swinging, _) in enumerate(unique):
        for name in swinging:
            point, force = scorer._swing_samples(jobs[j][4][name])
            points.append(point)
            forces.append(force)
            owner.append(c)
        counts.append(len(swinging))
    R = base_R[owner]
    force = np.array(forces)
    torque = np.cross(np.array(points) - base_p[owner][:, None, :], force)
    force_b = np.einsum("jki,jil->jkl", force, R).reshape(-1, 3)
    torque_b = np.einsum("jki,jil->jkl", torque, R).reshape(-1, 3)
    sizes = [count * force.shape[1] for count in counts if count]
    unit = iter(zip(unit_row_groups(force_b, sizes), unit_row_groups(torque_b, sizes)))
    return [DisturbanceDirections.of_unit_rows(*next(unit)) if n else None for n in counts]


@pytest.fixture(scope="module", params=["ypp", "rpp"])
def scored(request):  # type: ignore[no-untyped-def]
    """(scorer, jobs) of the 24 orders of a robot's first stride, as ``scores`` builds them."""
    robot = load_robot(request.param)
    runner = TrialRunner(robot, 3, condition_params("baseline"), "baseline")
    planner = StridePlanner(robot, runner.course, runner.gait)
    scorer = planner.scorer
    captured: list = []
    score_many = scorer._score_many

    def capture(jobs):  # type: ignore[no-untyped-def]
        captured.append(list(jobs))
        return score_many(jobs)

    scorer._score_many = capture  # type: ignore[method-assign]
    planner.plan(runner._initial_stance())
    del scorer._score_many
    jobs = max(captured, key=len)
    assert len(jobs) == 24 and build_schedule is not None
    return scorer, jobs


def _group_rows(groups: DirectionGroups, side: str, c: int) -> np.ndarray:
    counts = getattr(groups, f"{side}_counts")
    first = int(np.sum(counts[:c]))
    return getattr(groups, side)[first : first + counts[c]]


def test_scorer_rows_are_the_round_9_rows_bitwise(scored) -> None:  # type: ignore[no-untyped-def]
    scorer, jobs = scored
    unique, _ = scorer._unique_configurations(jobs)
    base_p, base_R, base_groups = scorer._base_frames(jobs, unique)
    positions, normals, subsets = scorer._contact_rows(jobs, unique, base_p, base_R)
    ref_positions, ref_normals, ref_subsets = _reference_contact_rows(
        scorer, jobs, unique, base_p, base_R
    )
    np.testing.assert_array_equal(positions, ref_positions)
    np.testing.assert_array_equal(normals, ref_normals)
    validated = ContactSubsets.of(ref_subsets, len(ref_positions))
    for field in ("contacts", "starts", "sizes"):
        np.testing.assert_array_equal(getattr(subsets, field), getattr(validated, field))
    swing = scorer._swing_rows(jobs, unique, base_p, base_R)
    reference = _reference_swing_rows(scorer, jobs, unique, base_p, base_R)
    assert swing.n_configurations == len(unique) == base_groups.n_configurations
    assert sum(r is not None for r in reference) > 0
    for c, item in enumerate(reference):
        for side in ("force", "torque"):
            rows = _group_rows(swing, side, c)
            expected = np.zeros((0, 3)) if item is None else getattr(item, side)
            np.testing.assert_array_equal(rows, expected)


def test_grouped_scores_equal_the_per_configuration_lists_bitwise(scored) -> None:  # type: ignore[no-untyped-def]
    scorer, jobs = scored
    unique, _ = scorer._unique_configurations(jobs)
    base_p, base_R, base_groups = scorer._base_frames(jobs, unique)
    positions, normals, subsets = scorer._contact_rows(jobs, unique, base_p, base_R)
    swing = scorer._swing_rows(jobs, unique, base_p, base_R)
    kwargs = {"model": scorer.model, "params": scorer.params}
    grouped = score_configurations(
        positions, normals, subsets, swing=swing, base=base_groups, **kwargs
    )

    def lists(groups: DirectionGroups) -> list[DisturbanceDirections]:
        return [
            DisturbanceDirections.of_unit_rows(
                _group_rows(groups, "force", c), _group_rows(groups, "torque", c)
            )
            for c in range(groups.n_configurations)
        ]

    ranges = [
        list(range(start, start + size)) for start, size in zip(subsets.starts, subsets.sizes)
    ]
    listed = score_configurations(
        positions, normals, ranges, swing=lists(swing), base=lists(base_groups), **kwargs
    )
    assert grouped == listed
    # and against the support functions of each configuration's wrench set (numpy)
    u_a = fibonacci_sphere(scorer.params.n_directions)
    params = scorer.params
    for c in (0, len(unique) // 2, len(unique) - 1):
        rows = ranges[c]
        wrench_set = FeasibleWrenchSet(positions[rows], normals[rows], scorer.model)
        default = (wrench_set.force_support(u_a).min(), wrench_set.torque_support(u_a).min())

        def sub(groups: DirectionGroups, c: int = c, ws=wrench_set, default=default) -> float:  # type: ignore[no-untyped-def]
            out = 0.0
            for k, (side, support, scale) in enumerate(
                (
                    ("force", ws.force_support, params.dx_m),
                    ("torque", ws.torque_support, params.dtheta_rad),
                )
            ):
                d = _group_rows(groups, side, c)
                out += scale * (support(d).min() if len(d) else default[k])
            return out

        s_a = default[0] * params.dx_m + default[1] * params.dtheta_rad
        total = params.w_a * s_a + params.w_s * sub(swing) + params.w_b * sub(base_groups)
        assert grouped[c].total == pytest.approx(total, rel=1e-12)
