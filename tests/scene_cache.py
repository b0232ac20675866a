"""Compiled scenes shared by tests (immutable, so cached per session)."""

from __future__ import annotations

import functools

from microgait.courses import generate_course
from microgait.execution.scene import build_scene
from microgait.robots import load_robot


@functools.cache
def cached_scene(robot: str, seed: int, base_height: float = 0.8):
    return build_scene(load_robot(robot), generate_course(seed), base_height)
