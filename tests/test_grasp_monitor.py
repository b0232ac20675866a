"""The debounced grasp monitor: 20 consecutive detached steps of a stance gripper."""

from __future__ import annotations

import numpy as np

from microgait.execution.monitor import DETACH_STEPS, GraspMonitor

RADIUS = 0.035


def blocks(detached: np.ndarray, size: int = 10):
    """(n, L) detached flags -> blocks of (touch, proximity) readings."""
    touch = np.where(detached, 0.0, 50.0)
    proximity = np.where(detached, -1.0, RADIUS)
    for lo in range(0, len(detached), size):
        yield touch[lo : lo + size], proximity[lo : lo + size]


def first_loss(detached: np.ndarray, stance: np.ndarray, size: int = 10):
    monitor = GraspMonitor(detached.shape[1], RADIUS)
    for b, (touch, proximity) in enumerate(blocks(detached, size)):
        lost = monitor.update_block(touch, proximity, stance)
        if lost is not None:
            return b, lost
    return None


def test_a_run_of_detach_steps_across_blocks_is_a_loss() -> None:
    detached = np.zeros((60, 4), dtype=bool)
    detached[15 : 15 + DETACH_STEPS, 2] = True  # steps 15..34: spans three blocks
    assert first_loss(detached, np.ones(4, dtype=bool)) == (3, 2)


def test_chatter_and_short_runs_are_not_a_loss() -> None:
    detached = np.zeros((200, 4), dtype=bool)
    detached[::2, 1] = True  # every other step
    detached[50 : 50 + DETACH_STEPS - 1, 3] = True  # one step short
    assert first_loss(detached, np.ones(4, dtype=bool)) is None


def test_a_swinging_limb_is_never_lost_and_its_count_restarts() -> None:
    detached = np.zeros((100, 4), dtype=bool)
    detached[:, 0] = True
    stance = np.array([False, True, True, True])
    assert first_loss(detached, stance) is None
    # counting restarts when the limb is back in stance: a short run after that is fine
    monitor = GraspMonitor(4, RADIUS)
    touch, proximity = next(blocks(detached[:10]))
    assert monitor.update_block(touch, proximity, stance) is None
    assert monitor.update_block(touch, proximity, np.ones(4, dtype=bool)) is None
    assert monitor.update_block(touch, proximity, np.ones(4, dtype=bool)) == 0


def test_a_close_range_reading_counts_as_held() -> None:
    monitor = GraspMonitor(1, RADIUS)
    touch = np.zeros((DETACH_STEPS + 5, 1))
    near = np.full_like(touch, RADIUS + 0.004)  # within DETACH_RANGE_M of the surface
    far = np.full_like(touch, RADIUS + 0.02)
    stance = np.ones(1, dtype=bool)
    assert monitor.update_block(touch, near, stance) is None
    assert monitor.update_block(touch, far, stance) == 0


def test_ranges_are_cast_only_for_stance_grippers_that_lost_touch() -> None:
    """With a range function, the monitor asks only where the range decides anything,
    and gives the same verdicts as with the readings of every step."""
    asked: list[int] = []
    detached = np.zeros((60, 4), dtype=bool)
    detached[20 : 20 + DETACH_STEPS, 2] = True  # whole blocks: the block-end range holds
    stance = np.array([True, True, True, False])
    with_arrays = GraspMonitor(4, RADIUS)
    with_calls = GraspMonitor(4, RADIUS)
    for touch, proximity in blocks(detached):
        expected = with_arrays.update_block(touch, proximity, stance)

        def ranges(k: int, _p: np.ndarray = proximity) -> float:
            asked.append(k)
            return float(_p[-1, k])

        assert with_calls.update_block(touch, ranges, stance) == expected
    assert set(asked) == {2}  # the one stance gripper whose touch was lost
