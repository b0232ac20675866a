"""Shared fixtures."""

from __future__ import annotations

import pytest

from microgait.robots import BUILTIN_ROBOTS


@pytest.fixture(params=BUILTIN_ROBOTS)
def robot_name(request) -> str:
    return request.param
