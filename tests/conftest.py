"""Shared fixtures: built-in robots and scenes are cached per session (they are immutable)."""

from __future__ import annotations

import functools

import pytest

from microgait.courses import generate_course
from microgait.execution.scene import build_scene
from microgait.robots import BUILTIN_ROBOTS, load_robot


@functools.lru_cache(maxsize=None)
def cached_scene(robot: str, seed: int, base_height: float = 0.8):
    return build_scene(load_robot(robot), generate_course(seed), base_height)


@pytest.fixture(params=BUILTIN_ROBOTS)
def robot_name(request) -> str:
    return request.param
