"""Random against expert stride decisions on 5 courses (StrideGait-v0, docs/rl.md).

The expert takes the baseline's decisions (the opt swing order by Eq. (2), 30 % overlap),
so its episodes are the baseline trials; the random policy draws a swing order and an
overlap per stride. Prints each episode's outcome, distance, mechanical work and return.

python examples/rl_random_vs_expert.py                  # 10 m: a few minutes
python examples/rl_random_vs_expert.py --traversal-m 2  # a quick look
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import Any

import gymnasium as gym

import microgait.envs  # noqa: F401 - registers the environments
from microgait.envs import STRIDE_GAIT_ID, expert_action


def episode(env: gym.Env, seed: int, policy: Callable[[gym.Env], Any]) -> dict[str, Any]:
    """One episode on course ``seed``; its final info and return."""
    env.reset(seed=seed)
    total = 0.0
    while True:
        _, reward, terminated, truncated, info = env.step(policy(env))
        total += float(reward)
        if terminated or truncated:
            return {**info, "return": total}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--robot", default="ypp")
    parser.add_argument("--courses", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    parser.add_argument("--traversal-m", type=float, default=10.0)
    parser.add_argument("--seed", type=int, default=0, help="seed of the random policy")
    args = parser.parse_args()
    env = gym.make(STRIDE_GAIT_ID, robot=args.robot, traversal_m=args.traversal_m)
    env.action_space.seed(args.seed)
    policies = {"expert": expert_action, "random": lambda e: e.action_space.sample()}
    print(
        f"{'policy':8} {'course':>6} {'outcome':10} {'reason':18} {'distance':>9} "
        f"{'work':>9} {'return':>8}"
    )
    summary: dict[str, list[dict[str, Any]]] = {name: [] for name in policies}
    for name, policy in policies.items():
        for seed in args.courses:
            info = episode(env, seed, policy)
            summary[name].append(info)
            print(
                f"{name:8} {seed:6d} {info['outcome']:10} {info['failure_reason'] or '-':18} "
                f"{info['distance_m']:7.2f} m {info['mechanical_work_j']:7.1f} J "
                f"{info['return']:8.3f}"
            )
    for name, infos in summary.items():
        wins = sum(i["outcome"] == "traversed" for i in infos)
        work = sum(i["mechanical_work_j"] for i in infos) / len(infos)
        print(f"{name}: success {wins}/{len(infos)}, mean work {work:.1f} J")
    env.close()


if __name__ == "__main__":
    main()
