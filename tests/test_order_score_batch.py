"""The batched order scorer against a per-configuration reference of Eq. (2).

``OrderScorer.scores`` scores every distinct configuration of the 24 swing orders in one
batched call; the reference below scores each order's configurations one at a time with
the public :class:`~microgait.wrench.FeasibleWrenchSet` support functions, following the
definitions of :mod:`microgait.planning.order_score` (U_s sampled along the nominal swings,
U_b from the base motion, duration-weighted mean).
"""

from __future__ import annotations

import numpy as np
import pytest

from microgait.errors import ConfigError
from microgait.execution.trial import TrialRunner
from microgait.planning.coordination import build_schedule
from microgait.planning.gait import condition_params
from microgait.planning.order_score import SWING_DIRECTION_SAMPLES, OrderScorer
from microgait.planning.stride import LimbContact, StanceState, StridePlanner
from microgait.planning.swing import plan_swing
from microgait.robots import load_robot
from microgait.wrench import FeasibleWrenchSet, fibonacci_sphere, score_configurations

SEEDS = range(6)
STANCES_PER_SEED = 2
RTOL = 1e-9


def _next_stance(plan, stance: StanceState) -> StanceState:
    """The planned end of a stride as the next stance (every gripper on its target)."""
    contacts = {}
    for name, anchor in plan.targets.items():
        swing = plan.swings[name]
        end = swing.sample(np.array([swing.swing_duration_s]))
        contacts[name] = LimbContact(anchor, end.positions[0], end.rotations[0])
    return StanceState(plan.base.p1.copy(), plan.base.R1.copy(), contacts, plan.q[-1].copy())


def _cases(robot_name: str) -> list[tuple[OrderScorer, tuple, object, StanceState]]:
    """(scorer, scores arguments, plan, stance) of a few strides on several courses."""
    robot = load_robot(robot_name)
    cases = []
    for seed in SEEDS:
        runner = TrialRunner(robot, seed, condition_params("baseline"), "baseline")
        planner = StridePlanner(robot, runner.course, runner.gait)
        scorer = planner.scorer
        captured: list[tuple] = []

        def capture(*args, _scores=scorer.scores, _captured=captured):
            _captured.append(args)
            return _scores(*args)

        scorer.scores = capture
        stance = runner._initial_stance()
        for _ in range(STANCES_PER_SEED):
            captured.clear()
            plan = planner.plan(stance)
            cases.extend((scorer, args, plan, stance) for args in captured)
            stance = _next_stance(plan, stance)
        del scorer.scores
    return cases


@pytest.fixture(scope="module", params=["ypp", "rpp"])
def cases(request) -> list[tuple[OrderScorer, tuple, object, StanceState]]:
    return _cases(request.param)


def _eq2(scorer: OrderScorer, positions, normals, swing_rows, base_rows) -> float:
    """Eq. (2) of one configuration from the support functions of its wrench set."""
    params = scorer.params
    wrench_set = FeasibleWrenchSet(positions, normals, scorer.model)
    u_a = fibonacci_sphere(params.n_directions)
    default = (wrench_set.force_support(u_a).min(), wrench_set.torque_support(u_a).min())

    def subscore(rows) -> float:
        out = 0.0
        for side, support, scale in (
            (0, wrench_set.force_support, params.dx_m),
            (1, wrench_set.torque_support, params.dtheta_rad),
        ):
            directions = rows[side] if rows is not None else np.zeros((0, 3))
            norms = np.linalg.norm(directions, axis=1)
            directions = directions[norms > 0.0] / norms[norms > 0.0, None]
            out += scale * (support(directions).min() if len(directions) else default[side])
        return out

    s_a = default[0] * params.dx_m + default[1] * params.dtheta_rad
    return params.w_a * s_a + params.w_s * subscore(swing_rows) + params.w_b * subscore(base_rows)


def _reference_configurations(scorer: OrderScorer, schedule, stance, targets, base, swings):
    """(t0, t1, score) of every configuration of one stride, one configuration at a time."""
    R_mid = base.sample(np.array([0.5 * base.duration_s])).rotations[0]
    d, axis = (base.p1 - base.p0) @ R_mid, base.rotvec_world @ R_mid
    base_rows = (
        np.array([d, -d]) if np.linalg.norm(d) > 1e-9 else np.zeros((0, 3)),
        np.array([axis, -axis]) if np.linalg.norm(axis) > 1e-6 else np.zeros((0, 3)),
    )
    out = []
    for t0, t1, swinging, done in schedule.configurations():
        pose = base.sample(np.array([0.5 * (t0 + t1)]))
        p_b, R_b = pose.positions[0], pose.rotations[0]
        anchors = [
            targets[name] if name in done else stance.contacts[name].anchor
            for name in scorer.names
            if name not in swinging
        ]
        if not anchors:
            continue
        forces, torques = [], []
        for name in swinging:
            swing = swings[name]
            t = np.linspace(
                swing.stage_times[1], swing.stage_times[4], SWING_DIRECTION_SAMPLES + 2
            )[1:-1]
            samples = swing.sample(t)
            forces.append(-samples.accelerations @ R_b)
            torques.append(np.cross(samples.positions - p_b, -samples.accelerations) @ R_b)
        swing_rows = (np.concatenate(forces), np.concatenate(torques)) if forces else None
        positions = np.array([(a.position - p_b) @ R_b for a in anchors])
        normals = np.array([a.normal @ R_b for a in anchors])
        out.append((t0, t1, _eq2(scorer, positions, normals, swing_rows, base_rows)))
    return out


def _weighted(configs) -> float:
    durations = np.array([t1 - t0 for t0, t1, _ in configs])
    return float(durations @ np.array([s for _, _, s in configs]) / durations.sum())


def _reference_scores(
    scorer, orders, stance, targets, target_poses, lengths, lifts, base_for, base_duration_s
) -> list[float]:
    """Score of every order, each planned and scored on its own."""
    gait = scorer.gait
    swings = {}
    for name in scorer.names:
        contact = stance.contacts[name]
        p_t, R_t = target_poses[name]
        swings[name] = plan_swing(
            contact.position,
            contact.rotation,
            p_t,
            R_t,
            clearance_m=gait.swing_clearance_m,
            lift_m=lifts[name],
            preload_m=gait.approach_preload_m,
            release_time_s=gait.release_time_s,
            grasp_time_s=gait.grasp_time_s,
            swing_duration_s=gait.release_time_s + gait.grasp_time_s + lengths[name],
        )
    scores = []
    for order in orders:
        schedule = build_schedule(order, lengths, gait, base_duration_s)
        base = base_for(schedule.stride_duration_s)
        scores.append(
            _weighted(_reference_configurations(scorer, schedule, stance, targets, base, swings))
        )
    return scores


def test_batched_scores_match_the_reference_and_pick_the_same_order(cases) -> None:
    for scorer, args, _, _ in cases:
        batched = np.array(scorer.scores(*args))
        reference = np.array(_reference_scores(scorer, *args))
        assert batched.shape == (24,)
        np.testing.assert_allclose(batched, reference, rtol=RTOL, atol=0.0)
        assert int(np.argmax(batched)) == int(np.argmax(reference))
        assert scorer.rank(*args)[0] == args[0][int(np.argmax(reference))]


def test_stride_score_matches_the_reference(cases) -> None:
    for scorer, _args, plan, stance in cases:
        stride = (plan.schedule, stance, plan.targets, plan.base, plan.swings)
        score, configs = scorer.stride_score(*stride)
        reference = _reference_configurations(scorer, *stride)
        assert [c[:2] for c in configs] == [c[:2] for c in reference]
        np.testing.assert_allclose(
            [c[2] for c in configs], [c[2] for c in reference], rtol=RTOL, atol=0.0
        )
        assert score == pytest.approx(_weighted(reference), rel=RTOL)
        assert plan.score == pytest.approx(score, rel=RTOL)


def test_an_order_scores_the_same_alone_and_in_the_batch(cases) -> None:
    scorer, args, _, _ = cases[0]
    orders, rest = args[0], args[1:]
    batched = scorer.scores(orders, *rest)
    for i in (0, 7, 23):
        assert scorer.scores([orders[i]], *rest)[0] == pytest.approx(batched[i], rel=1e-12)


def test_a_subset_ignores_the_rest_of_the_pool() -> None:
    rng = np.random.default_rng(3)
    positions = rng.normal(size=(9, 3))
    normals = rng.normal(size=(9, 3))
    subsets = [[0, 1, 2], [3, 4], [5, 6, 7, 8], [2, 0, 5]]
    together = score_configurations(positions, normals, subsets)
    for subset, score in zip(subsets, together):
        alone = score_configurations(positions[subset], normals[subset], [range(len(subset))])
        assert score.total == pytest.approx(alone[0].total, rel=1e-12)
        assert score.a == pytest.approx(alone[0].a, rel=1e-12)


@pytest.mark.parametrize(
    ("subsets", "field", "message"),
    [
        ([[0, 9], [0.5]], "subsets.0", "integers"),
        ([[0.5], [0, 0]], "subsets.0", "integers"),
        ([[1, 2], [3, 3], []], "subsets.1", "repeat"),
        ([[1, 2], [], [3, 3]], "subsets.1", "at least one"),
        ([[1, 2], [True]], "subsets.1", "integers"),
        ([[4, -1]], "subsets.0", "integers"),
    ],
)
def test_the_first_offending_subset_is_reported(subsets, field: str, message: str) -> None:
    positions = np.eye(3)[[0, 1, 2, 0, 1]] + np.arange(5)[:, None]
    with pytest.raises(ConfigError) as info:
        score_configurations(positions, np.ones((5, 3)), subsets)
    assert info.value.field == field
    assert message in str(info.value)
