"""Gymnasium environments of microgait's robots and courses (the ``rl`` extra).

Importing this package registers two environments (docs/rl.md has their spaces, reward
terms and termination table):

* ``microgait/StrideGait-v0`` (:class:`~microgait.envs.stride_gait.StrideGaitEnv`): one
  step is one stride; the agent chooses the stride's swing order and overlap (and, by
  option, its stride length and base speed) and the planner and the 1 kHz executor run
  the whole stride;
* ``microgait/HandrailCrawl-v0`` (:class:`~microgait.envs.handrail_crawl.HandrailCrawlEnv`):
  one step is one 50 Hz control period; the agent gives joint position targets (or
  residuals on the planner's targets) and one adhesion command per gripper, tracked at
  1 kHz by the computed-torque law.

The core of microgait never imports this package (nor gymnasium).
"""

from __future__ import annotations

try:
    import gymnasium
except ImportError as error:  # pragma: no cover - the rl extra is missing
    raise ImportError("microgait.envs needs gymnasium: pip install 'microgait[rl]'") from error

from microgait.envs.handrail_crawl import HandrailCrawlEnv
from microgait.envs.reward import RewardWeights
from microgait.envs.stride_gait import OPT_ORDER, StrideGaitEnv, expert_action

__all__ = [
    "HANDRAIL_CRAWL_ID",
    "OPT_ORDER",
    "STRIDE_GAIT_ID",
    "HandrailCrawlEnv",
    "RewardWeights",
    "StrideGaitEnv",
    "expert_action",
]

#: The registered ids (namespace ``microgait``).
STRIDE_GAIT_ID = "microgait/StrideGait-v0"
HANDRAIL_CRAWL_ID = "microgait/HandrailCrawl-v0"


def _register() -> None:
    """Register both environments once per process (importing again is harmless)."""
    for env_id, entry in (
        (STRIDE_GAIT_ID, "microgait.envs.stride_gait:StrideGaitEnv"),
        (HANDRAIL_CRAWL_ID, "microgait.envs.handrail_crawl:HandrailCrawlEnv"),
    ):
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=entry)


_register()
