"""Train a stride-level gait policy with stable-baselines3 PPO (optional; not run in CI).

StrideGait's ``Dict`` action becomes a ``MultiDiscrete([25, 11])`` (swing order, overlap
0.00, 0.05, ..., 0.50) and its ``Dict`` observation one flat ``Box``, the spaces PPO's
``MlpPolicy`` takes. Each step is a whole stride (about 0.5-1 s of wall time), so train on
short traversals in parallel processes first.

pip install 'microgait[rl]' stable-baselines3
python examples/rl_train_sb3.py --timesteps 2000 --traversal-m 2 --envs 2 --out ppo_gait
"""

from __future__ import annotations

import argparse
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

import microgait.envs  # noqa: F401 - registers the environments
from microgait.envs import STRIDE_GAIT_ID

#: The overlap values of the discrete action [-].
OVERLAPS = np.linspace(0.0, 0.5, 11)


class DiscreteGait(gym.ActionWrapper):
    """StrideGait with a ``MultiDiscrete([orders + 1, len(overlaps)])`` action."""

    def __init__(self, env: gym.Env, overlaps: np.ndarray = OVERLAPS) -> None:
        super().__init__(env)
        self.overlaps = np.asarray(overlaps, dtype=np.float32)
        orders = env.action_space["swing_order"].n
        self.action_space = spaces.MultiDiscrete([orders, len(self.overlaps)])

    def action(self, action: np.ndarray) -> dict[str, Any]:
        order, overlap = (int(a) for a in np.asarray(action).reshape(-1))
        return {"swing_order": order, "overlap": self.overlaps[overlap : overlap + 1]}


def make_env(traversal_m: float) -> gym.Env:
    env = gym.make(STRIDE_GAIT_ID, traversal_m=traversal_m)
    return gym.wrappers.FlattenObservation(DiscreteGait(env))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--timesteps", type=int, default=2000)
    parser.add_argument("--traversal-m", type=float, default=2.0)
    parser.add_argument("--envs", type=int, default=2)
    parser.add_argument("--out", default="ppo_gait")
    args = parser.parse_args()
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    venv = make_vec_env(
        make_env,
        n_envs=args.envs,
        vec_env_cls=SubprocVecEnv,
        env_kwargs={"traversal_m": args.traversal_m},
    )
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, verbose=1)
    model.learn(total_timesteps=args.timesteps)
    model.save(args.out)
    print(f"saved {args.out}.zip")


if __name__ == "__main__":
    main()
