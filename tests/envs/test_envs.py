"""The Gymnasium environments (issue 17): registration, the API checker, the expert that
reproduces the baseline trial, determinism, random episodes, vector environments, the
reward's arithmetic, rendering and the speed figures."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium", reason="needs the rl extra")

from gymnasium.utils.env_checker import check_env  # noqa: E402

from microgait.envs import (  # noqa: E402
    HANDRAIL_CRAWL_ID,
    OPT_ORDER,
    STRIDE_GAIT_ID,
    HandrailCrawlEnv,
    StrideGaitEnv,
    expert_action,
)
from microgait.envs.reward import RewardTracker, RewardWeights  # noqa: E402
from microgait.envs.stride_gait import Decision  # noqa: E402
from microgait.execution.trial import TrialOptions, run_trial  # noqa: E402
from microgait.outcome import FailureReason  # noqa: E402
from microgait.planning.coordination import all_orders, canonical_order  # noqa: E402
from microgait.planning.gait import condition_params  # noqa: E402

#: A short traversal: two to three strides (as ``microgait bench`` uses).
SHORT_M = 1.2
#: Every reason an episode may end with (``error`` is a bug, never expected).
REASONS = {r.value for r in FailureReason} - {"error", "worker_lost"}


def _same_obs(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(
        a[k].dtype == b[k].dtype and a[k].tobytes() == b[k].tobytes() for k in a
    )


def _comparable(result) -> dict:
    """A trial result without what may differ between two identical runs (wall time)."""
    out = result.to_dict()
    out.pop("wall_time_s")
    return out


# -- registration and the core's independence --------------------------------------------
def test_both_environments_are_registered_on_import() -> None:
    for env_id in (STRIDE_GAIT_ID, HANDRAIL_CRAWL_ID):
        assert env_id in gym.registry
    env = gym.make(HANDRAIL_CRAWL_ID, max_steps=3)
    assert isinstance(env.unwrapped, HandrailCrawlEnv)
    env.close()


def test_the_core_does_not_import_gymnasium() -> None:
    code = (
        "import sys, microgait, microgait.cli, microgait.execution.trial, microgait.study;"
        "print('gymnasium' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


# -- StrideGait --------------------------------------------------------------------------
def test_stride_gait_passes_the_checker() -> None:
    check_env(StrideGaitEnv(traversal_m=SHORT_M, max_strides=3), skip_render_check=True)


def test_expert_actions_reproduce_the_baseline_trial_exactly() -> None:
    """The expert's action at every step gives the baseline trial's result, float for float."""
    env = StrideGaitEnv(traversal_m=SHORT_M)
    env.reset(seed=3)
    done, rewards = False, []
    while not done:
        _, reward, terminated, truncated, info = env.step(expert_action(env))
        rewards.append(reward)
        done = terminated or truncated
    trial = run_trial(
        env.robot, 3, condition_params("baseline"), "baseline", TrialOptions(traversal_m=SHORT_M)
    )
    assert trial.success and info["outcome"] == "traversed" and truncated and not terminated
    assert _comparable(env.result()) == _comparable(trial)
    assert info["episode_result"]["metrics"] == trial.to_dict()["metrics"]
    assert info["swing_order"] in range(OPT_ORDER)  # the order opt chose, as an index
    # the rewards add up to the weighted totals of the trial
    w = RewardWeights()
    expected = (
        w.progress_per_m * trial.distance_m
        - w.work_per_j * trial.metrics["mechanical_work"]
        - w.time_per_s * trial.traversal_time_s
        - w.margin_deficit_per_n * max(0.0, w.margin_reference_n - trial.min_wrench_margin_n)
    )
    assert sum(rewards) == pytest.approx(expected, rel=1e-9, abs=1e-9)


def test_a_fixed_order_action_is_that_orders_condition() -> None:
    """swing_order = the index of amble's order runs the amble condition's stride."""
    env = StrideGaitEnv(traversal_m=0.5)
    env.reset(seed=0)
    amble = all_orders(env.robot.limb_names).index(canonical_order(env.robot, "amble"))
    _, _, _, truncated, info = env.step(
        {"swing_order": amble, "overlap": np.array([0.3], np.float32)}
    )
    trial = run_trial(
        env.robot, 0, condition_params("amble"), "amble", TrialOptions(traversal_m=0.5)
    )
    assert truncated and info["swing_order"] == amble
    assert env.result().metrics == trial.metrics


def test_decisions_are_rounded_to_the_grid_and_clipped() -> None:
    env = StrideGaitEnv(decide_stride_length=True, decide_base_speed=True)
    decision = env.decode(
        {
            "swing_order": np.int64(OPT_ORDER),
            "overlap": np.array([0.3], np.float32),
            "stride_length_m": np.array([0.6], np.float32),
            "max_base_speed_m_s": np.array([0.1], np.float32),
        }
    )
    assert decision == Decision(OPT_ORDER, 0.3, 0.6, 0.1)  # the baseline's doubles exactly
    decision = env.decode(
        {
            "swing_order": 3,
            "overlap": np.array([0.97]),
            "stride_length_m": np.array([0.123]),
            "max_base_speed_m_s": np.array([0.1337]),
        }
    )
    assert decision == Decision(3, 0.5, 0.3, 0.135)
    assert env.action_space["swing_order"].n == OPT_ORDER + 1 == 25


def test_reset_picks_the_course_from_the_seed_or_the_option() -> None:
    env = StrideGaitEnv()
    obs_a, info_a = env.reset(seed=7)
    obs_b, info_b = env.reset(options={"course_seed": 7})
    assert info_a["course_seed"] == info_b["course_seed"] == 7 and _same_obs(obs_a, obs_b)
    _, info_c = env.reset(seed=8)
    assert info_c["course_seed"] == 8
    _, info_d = env.reset()  # drawn from the generator the last seed set
    env2 = StrideGaitEnv()
    env2.reset(seed=8)
    assert env2.reset()[1]["course_seed"] == info_d["course_seed"]


@pytest.mark.slow
def test_stride_gait_is_bitwise_deterministic_per_seed() -> None:
    runs = []
    for _ in range(2):
        env = StrideGaitEnv(traversal_m=SHORT_M, decide_stride_length=True, decide_base_speed=True)
        env.action_space.seed(11)
        obs, _ = env.reset(seed=4)
        trace = [obs]
        for _ in range(2):
            obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
            trace += [obs, np.array([reward])]
            if terminated or truncated:
                break
        runs.append(trace)
    assert len(runs[0]) == len(runs[1])
    for a, b in zip(*runs):
        assert _same_obs(a, b) if isinstance(a, dict) else a.tobytes() == b.tobytes()


@pytest.mark.slow
def test_random_stride_decisions_end_with_a_recorded_reason() -> None:
    env = StrideGaitEnv(traversal_m=SHORT_M, max_strides=4)
    env.action_space.seed(2)
    for seed in (0, 2):
        env.reset(seed=seed)
        while True:
            _, _, terminated, truncated, info = env.step(env.action_space.sample())
            if terminated or truncated:
                break
        if terminated:
            assert info["failure_reason"] in REASONS and info["failure_detail"]
        else:
            assert info["outcome"] in ("traversed", "budget") and info["failure_reason"] is None


# -- HandrailCrawl -----------------------------------------------------------------------
@pytest.mark.parametrize("mode", ["absolute", "residual"])
def test_handrail_crawl_passes_the_checker(mode: str) -> None:
    check_env(HandrailCrawlEnv(action_mode=mode), skip_render_check=True)


@pytest.mark.parametrize("mode", ["absolute", "residual"])
def test_random_joint_actions_end_with_a_recorded_reason(mode: str) -> None:
    env = HandrailCrawlEnv(action_mode=mode, max_steps=400)
    env.action_space.seed(5)
    for seed in (0, 1, 2):
        env.reset(seed=seed)
        while True:
            _, _, terminated, truncated, info = env.step(env.action_space.sample())
            if terminated or truncated:
                break
        assert terminated and info["failure_reason"] in REASONS and info["failure_detail"]
        assert info["episode_result"]["failure_reason"] == info["failure_reason"]
        assert info["episode_result"]["sim_steps"] == 20 * info["steps"]


def test_handrail_crawl_is_bitwise_deterministic_per_seed() -> None:
    """Two environments, and one of them again after a reset on another course."""
    first, second = (
        HandrailCrawlEnv(action_mode="residual"),
        HandrailCrawlEnv(action_mode="residual"),
    )
    runs = []
    for env in (first, second, first):
        obs, _ = env.reset(seed=2)
        rng = np.random.default_rng(0)
        trace = [obs]
        for _ in range(60):
            action = 0.02 * rng.standard_normal(env.action_space.shape).astype(np.float32)
            obs, reward, terminated, truncated, _ = env.step(action)
            trace += [obs, np.array([reward])]
            if terminated or truncated:
                break
        runs.append(trace)
        env.reset(seed=3)
    for run in runs[1:]:
        assert len(run) == len(runs[0])
        for a, b in zip(runs[0], run):
            assert _same_obs(a, b) if isinstance(a, dict) else a.tobytes() == b.tobytes()


def test_holding_still_holds_and_the_zero_residual_walks_the_plan() -> None:
    env = HandrailCrawlEnv(action_mode="absolute")
    obs, _ = env.reset(seed=1)
    hold = np.concatenate([obs["joint_position"], np.ones(4)]).astype(np.float32)
    for _ in range(50):  # 1 s
        obs, _, terminated, truncated, info = env.step(hold)
    assert not (terminated or truncated) and obs["holding"].all()
    assert abs(info["distance_m"]) < 1e-3 and info["reward_terms"]["progress"] < 1e-4
    env = HandrailCrawlEnv(action_mode="residual")
    obs, _ = env.reset(seed=1)
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    for _ in range(350):  # 7 s: more than the first stride
        obs, _, terminated, truncated, info = env.step(zero)
    assert not (terminated or truncated)
    assert info["distance_m"] > 0.4 and env.strides >= 1  # it walked the plan's first stride
    # the joints track the plan's targets (the reference the observation shows)
    assert np.abs(obs["joint_position"] - obs["reference"][:24]).max() < 0.05


def test_render_gives_the_video_frame() -> None:
    env = HandrailCrawlEnv(render_mode="rgb_array")
    env.reset(seed=0)
    try:
        frame = env.render()
    except Exception as error:  # noqa: BLE001 - no GL back end on this machine
        pytest.skip(f"no headless rendering here: {error}")
    assert frame.shape == (480, 640, 3) and frame.dtype == np.uint8 and frame.max() > 0
    env.close()


# -- both --------------------------------------------------------------------------------
@pytest.mark.slow
def test_async_vector_env_with_two_workers() -> None:
    venv = gym.vector.AsyncVectorEnv(
        [lambda: gym.make(HANDRAIL_CRAWL_ID, max_steps=30) for _ in range(2)]
    )
    obs, info = venv.reset(seed=5)
    assert obs["joint_position"].shape == (2, 24) and list(info["course_seed"]) == [5, 6]
    venv.action_space.seed(1)
    actions = [venv.action_space.sample() for _ in range(10)]
    ended, first = [], None
    for action in actions:
        step_obs, _, terminated, truncated, info = venv.step(action)
        first = step_obs if first is None else first
        ended += [r for r, done in zip(info["failure_reason"], terminated) if done]
    venv.close()
    assert ended and set(ended) <= REASONS
    # worker 0 (another process) and this process give the same bits
    env = gym.make(HANDRAIL_CRAWL_ID, max_steps=30)
    here, _ = env.reset(seed=5)
    assert all(here[k].tobytes() == obs[k][0].tobytes() for k in here)
    here, *_ = env.step(actions[0][0])
    assert all(here[k].tobytes() == first[k][0].tobytes() for k in here)
    venv = gym.vector.AsyncVectorEnv(
        [lambda: gym.make(STRIDE_GAIT_ID, traversal_m=SHORT_M) for _ in range(2)]
    )
    venv.reset(seed=5)
    action = {"swing_order": np.array([OPT_ORDER] * 2), "overlap": np.full((2, 1), 0.3, np.float32)}
    _, reward, terminated, truncated, info = venv.step(action)
    venv.close()
    assert not (terminated.any() or truncated.any()) and (reward > 0).all()
    assert list(info["strides"]) == [1, 1]


def test_reward_terms_have_their_weights_and_signs() -> None:
    w = RewardWeights(
        progress_per_m=2.0,
        work_per_j=0.1,
        margin_deficit_per_n=0.5,
        time_per_s=1.0,
        failure=3.0,
        margin_reference_n=10.0,
    )
    tracker = RewardTracker(w)
    tracker.reset(0.0, 0.0, float("inf"), 0.0)
    reward = tracker.step(0.5, 20.0, 4.0, 2.0, failed=False)  # deficit 6 N
    assert tracker.terms == {
        "progress": 1.0,
        "work": -2.0,
        "margin_deficit": -3.0,
        "time": -2.0,
        "failure": 0.0,
    }
    assert reward == -6.0
    tracker.step(0.5, 20.0, 2.0, 2.0, failed=True)  # the deficit grows by 2 N; a failure
    assert tracker.terms["margin_deficit"] == -1.0 and tracker.terms["failure"] == -3.0


def test_env_steps_per_s_reports_both_environments() -> None:
    from microgait.envs.bench import env_steps_per_s

    figures = env_steps_per_s(periods=20, repeats=1)
    for key in (
        "stride_gait_steps_per_s",
        "handrail_crawl_steps_per_s",
        "handrail_crawl_cold_steps_per_s",
        "bare_step_us",
        "crawl_sim_step_us",
        "handrail_crawl_overhead_ratio",
    ):
        assert figures[key] > 0.0


def test_compiled_observation_matches_the_plain_one_and_the_numpy_poses() -> None:
    """The fast path (numba) against the reference path (the same functions uncompiled),
    and the gripper and anchor poses against the numpy pose features StrideGait uses."""
    from microgait.envs import fast
    from microgait.envs.observe import anchor_poses_in_base

    env = HandrailCrawlEnv(action_mode="residual")
    env.reset(seed=1)
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    for _ in range(100):  # mid-swing: a gripper off its rail
        env.step(zero)
    world, runner = env.world, env.runner
    data, idx = runner.data, runner.index
    centres = data.site_xpos[idx.ee_site]
    compiled, plain = np.zeros((4, 2), np.int64), np.zeros((4, 2), np.int64)
    fast.functions()[0](centres, env._anchor_xyz, compiled)
    fast.nearest_anchors(centres, env._anchor_xyz, plain)
    d2 = ((centres[:, None] - env._anchor_xyz[None]) ** 2).sum(axis=2)
    assert (compiled == plain).all() and (compiled == np.argsort(d2, axis=1)[:, :2]).all()
    fill = env._fill
    try:
        env._fill = fast.fill_observation
        plain_obs = env._observation()
    finally:
        env._fill = fill
    assert _same_obs(env._observation(), plain_obs)
    base_p, base_R = data.xpos[idx.base_body], data.xmat[idx.base_body].reshape(3, 3)
    anchors = [a for row in world.nearest for a in row]
    expected = anchor_poses_in_base(anchors, base_p, base_R).reshape(4, 2, 9)
    np.testing.assert_allclose(plain_obs["anchors"], expected, atol=1e-6)
    assert plain_obs["holding"].tolist() != [1, 1, 1, 1]  # a limb swings


def test_the_training_examples_action_wrapper_gives_stride_gait_actions() -> None:
    """examples/rl_train_sb3.py (not run in CI) maps MultiDiscrete to StrideGait's Dict."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).parents[2] / "examples" / "rl_train_sb3.py"
    spec = importlib.util.spec_from_file_location("rl_train_sb3", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    env = module.DiscreteGait(StrideGaitEnv())
    assert env.action_space.nvec.tolist() == [25, 11]
    action = env.action(np.array([OPT_ORDER, 6]))
    assert env.unwrapped.action_space.contains(action)
    assert env.unwrapped.decode(action) == env.unwrapped.decode(env.unwrapped.expert_action())
