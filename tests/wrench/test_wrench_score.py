"""Contact configuration score, Eq. (2): hand-computed case, fallbacks, batch, invariance."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from wrench_cases import STANCE_POSITIONS_M, UP, random_unit

from microgait.errors import ConfigError
from microgait.wrench import (
    ContactModel,
    DisturbanceDirections,
    FeasibleWrenchSet,
    ScoreParams,
    contact_configuration_score,
    fibonacci_sphere,
    score_configurations,
)

BALL_ONLY = ContactModel(max_push_force_n=0.0)
# Contacts at (1, 0, 0), (-1, 0, 0), (0, 3, 0): ball-only force support is 3 x 260 = 780 N in
# every direction; torque support 260 sum_i |u x p_i| is 780 (e_x), 520 (e_y), 1300 (e_z).
HAND_POSITIONS = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 3.0, 0.0]])
HAND_NORMALS = np.tile(UP, (3, 1))
AXES = np.eye(3)


def _hand_set() -> FeasibleWrenchSet:
    return FeasibleWrenchSet(HAND_POSITIONS, HAND_NORMALS, BALL_ONLY)


def test_eq2_by_hand() -> None:
    params = ScoreParams(w_a=0.5, w_s=0.3, w_b=0.2, dx_m=0.01, dtheta_rad=0.02)
    score = contact_configuration_score(
        _hand_set(),
        params,
        swing=DisturbanceDirections(force=[[0, 0, 1.0]], torque=[[0, 0, 2.0]]),
        base=DisturbanceDirections(force=[[1.0, 0, 0], [0, 0, 0]], torque=None),
        arbitrary=DisturbanceDirections(force=AXES, torque=AXES),
    )
    s_a = 780 * 0.01 + 520 * 0.02  # min over e_x, e_y, e_z of the torque support: 520 N m
    s_s = 780 * 0.01 + 1300 * 0.02
    s_b = 780 * 0.01 + 520 * 0.02  # torque side absent: falls back to U_a
    assert score.a == pytest.approx(s_a)
    assert score.s == pytest.approx(s_s)
    assert score.b == pytest.approx(s_b)
    assert score.total == pytest.approx(0.5 * s_a + 0.3 * s_s + 0.2 * s_b)


def test_friction_cone_support_by_hand() -> None:
    # Normals +z: the polygon starts at t1 = e_x. Square cone (mu = 1, 100 N push).
    model = ContactModel(friction_coefficient=1.0, cone_facets=4, max_push_force_n=100.0)
    wrench_set = FeasibleWrenchSet(HAND_POSITIONS, HAND_NORMALS, model)
    diagonal = np.array([[np.sqrt(0.5), np.sqrt(0.5), 0.0]])
    expected = [3 * (100 + 260), 3 * (100 + 260), 3 * 260, 3 * (100 * np.sqrt(0.5) + 260)]
    values = wrench_set.force_support(np.vstack([[0, 0, 1.0], [1.0, 0, 0], [0, 0, -1.0], diagonal]))
    np.testing.assert_allclose(values, expected)


@pytest.mark.parametrize(("dx", "dtheta"), [(0.0, 0.02), (0.01, 0.0), (0.0, 0.0)])
def test_zero_virtual_displacements(dx: float, dtheta: float) -> None:
    params = ScoreParams(w_a=1.0, w_s=0.0, w_b=0.0, dx_m=dx, dtheta_rad=dtheta)
    score = contact_configuration_score(
        _hand_set(), params, arbitrary=DisturbanceDirections(AXES, AXES)
    )
    assert score.a == pytest.approx(780 * dx + 520 * dtheta)
    assert score.total == pytest.approx(score.a)


def test_weights_scale_the_subscores() -> None:
    swing = DisturbanceDirections(force=[[0, 0, 1.0]], torque=[[0, 0, 1.0]])
    one = contact_configuration_score(_hand_set(), ScoreParams(1.0, 0.0, 0.0), swing=swing)
    two = contact_configuration_score(_hand_set(), ScoreParams(0.0, 2.0, 0.0), swing=swing)
    assert one.total == pytest.approx(one.a)
    assert two.total == pytest.approx(2.0 * two.s)
    assert two.s > two.a  # +z torque is the strongest direction of this stance


def test_absent_or_zero_direction_sets_fall_back_to_default() -> None:
    default = contact_configuration_score(_hand_set())
    zero_rows = DisturbanceDirections(force=np.zeros((2, 3)), torque=np.zeros((0, 3)))
    fallback = contact_configuration_score(_hand_set(), swing=zero_rows, base=None)
    assert default.s == pytest.approx(default.a)
    assert default.b == pytest.approx(default.a)
    assert fallback.s == pytest.approx(default.a)
    # The default U_a is the 200-direction Fibonacci set.
    wrench_set = _hand_set()
    u = fibonacci_sphere(200)
    expected = 0.01 * wrench_set.force_support(u).min() + 0.01 * wrench_set.torque_support(u).min()
    assert default.a == pytest.approx(expected)


def test_batch_equals_one_by_one(rng: np.random.Generator) -> None:
    positions = np.concatenate([STANCE_POSITIONS_M, STANCE_POSITIONS_M + [0.6, 0, 0]])
    normals = UP + rng.normal(scale=0.2, size=(8, 3))
    model = ContactModel(friction_coefficient=0.8)
    subsets = [[0, 1, 2, 3], [1, 2, 3], [4, 1, 2], [4, 5, 6, 7], [5, 7]]
    swings = [None] + [
        DisturbanceDirections(random_unit(rng, 3, 3), random_unit(rng, 2, 3)) for _ in range(4)
    ]
    base = DisturbanceDirections(force=[[1.0, 0, 0], [-1.0, 0, 0]])
    batch = score_configurations(positions, normals, subsets, model=model, swing=swings, base=base)
    for subset, swing, score in zip(subsets, swings, batch, strict=True):
        single = contact_configuration_score(
            FeasibleWrenchSet(positions[subset], normals[subset], model), swing=swing, base=base
        )
        assert score.total == pytest.approx(single.total, rel=1e-12)
        assert (score.a, score.s, score.b) == pytest.approx((single.a, single.s, single.b))


def test_adding_a_contact_never_decreases_the_score(rng: np.random.Generator) -> None:
    positions = STANCE_POSITIONS_M + rng.normal(scale=0.1, size=(4, 3))
    normals = UP + rng.normal(scale=0.3, size=(4, 3))
    swing = DisturbanceDirections(random_unit(rng, 5, 3), random_unit(rng, 5, 3))
    subsets = [list(c) for k in (1, 2, 3, 4) for c in itertools.combinations(range(4), k)]
    scores = score_configurations(positions, normals, subsets, swing=swing)
    by_subset = {tuple(s): score for s, score in zip(subsets, scores, strict=True)}
    for subset, score in by_subset.items():
        for extra in set(range(4)) - set(subset):
            bigger = by_subset[tuple(sorted((*subset, extra)))]
            for name in ("total", "a", "s", "b"):
                assert getattr(bigger, name) >= getattr(score, name)


def _moved(rotation: np.ndarray, shift: np.ndarray, positions, normals, tangents):
    return positions @ rotation.T + shift, normals @ rotation.T, tangents @ rotation.T


def test_score_is_invariant_under_a_rigid_motion(rng: np.random.Generator) -> None:
    """Exact with co-rotated direction sets; with the fixed isotropic set U_a only within the
    sampling bound L * gamma (the support's Lipschitz constant times the set's covering
    radius), since the minimizing direction moves relative to the samples."""
    positions = STANCE_POSITIONS_M[:3] + rng.normal(scale=0.1, size=(3, 3))
    normals = UP + rng.normal(scale=0.3, size=(3, 3))
    tangents = np.cross(normals, rng.normal(size=(3, 3)))
    reference = rng.normal(scale=0.2, size=3)
    rotation = Rotation.random(random_state=11).as_matrix()
    shift = np.array([1.0, 2.0, -0.5])
    moved = _moved(rotation, shift, positions, normals, tangents)
    moved_reference = reference @ rotation.T + shift
    u_a, u_s = fibonacci_sphere(60), random_unit(rng, 4, 3)
    sets = {"arbitrary": DisturbanceDirections(u_a, u_a), "swing": DisturbanceDirections(u_s, u_s)}
    rotated = {
        "arbitrary": DisturbanceDirections(u_a @ rotation.T, u_a @ rotation.T),
        "swing": DisturbanceDirections(u_s @ rotation.T, u_s @ rotation.T),
    }

    def score(config, ref, directions=None):
        kwargs = {} if directions is None else directions
        return score_configurations(
            config[0], config[1], [[0, 1, 2]], reference=ref, tangents=config[2], **kwargs
        )[0]

    original = score((positions, normals, tangents), reference, sets)
    exact = score(moved, moved_reference, rotated)
    assert exact.total == pytest.approx(original.total, rel=1e-10)

    default = score((positions, normals, tangents), reference)
    default_moved = score(moved, moved_reference)
    wrench_set = FeasibleWrenchSet(positions, normals, reference=reference, tangents=tangents)
    dense = random_unit(rng, 20000, 3)
    u = fibonacci_sphere(200)
    covering = np.arccos(np.clip((dense @ u.T).max(axis=1), -1, 1)).max()
    lipschitz = 0.01 * wrench_set.force_support(dense).max() + 0.01 * (
        wrench_set.torque_support(dense).max()
    )
    assert abs(default_moved.a - default.a) <= lipschitz * covering
    assert default_moved.a != pytest.approx(default.a, rel=1e-9)  # not exactly invariant


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"w_a": -1.0}, "w_a"),
        ({"w_s": float("nan")}, "w_s"),
        ({"w_a": 0.0, "w_s": 0.0, "w_b": 0.0}, "w_a"),
        ({"dx_m": -0.01}, "dx_m"),
        ({"dtheta_rad": float("inf")}, "dtheta_rad"),
        ({"n_directions": 0}, "n_directions"),
        ({"n_directions": 10.5}, "n_directions"),
    ],
)
def test_score_params_validation(kwargs: dict, field: str) -> None:
    with pytest.raises(ConfigError) as info:
        ScoreParams(**kwargs)
    assert info.value.field == field


@pytest.mark.parametrize(
    ("subsets", "swing", "field"),
    [
        ([[0, 5]], None, "subsets.0"),
        ([[0, 1], []], None, "subsets.1"),
        ([[1, 1]], None, "subsets.0"),
        ([[0], [1]], [None], "s"),
    ],
)
def test_score_configurations_validation(subsets, swing, field: str) -> None:
    with pytest.raises(ConfigError) as info:
        score_configurations(HAND_POSITIONS, HAND_NORMALS, subsets, swing=swing)
    assert info.value.field == field


def test_disturbance_directions_validation() -> None:
    with pytest.raises(ConfigError) as info:
        DisturbanceDirections(force=[[1.0, 0.0]])
    assert info.value.field == "force"
    with pytest.raises(ConfigError) as info:
        DisturbanceDirections(torque=[[np.nan, 0.0, 1.0]])
    assert info.value.field == "torque"
