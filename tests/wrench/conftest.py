"""Fixtures of the wrench tests."""

from __future__ import annotations

import numpy as np
import pytest
from wrench_cases import STANCE_POSITIONS_M, UP

from microgait.wrench import ContactModel, FeasibleWrenchSet


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20240611)


@pytest.fixture
def stance() -> FeasibleWrenchSet:
    """The four-limb baseline stance with the default contact model."""
    return FeasibleWrenchSet(STANCE_POSITIONS_M, np.tile(UP, (4, 1)))


@pytest.fixture
def ball_only_stance() -> FeasibleWrenchSet:
    """The baseline stance with the friction cone disabled (grasp ball only)."""
    model = ContactModel(max_push_force_n=0.0)
    return FeasibleWrenchSet(STANCE_POSITIONS_M, np.tile(UP, (4, 1)), model)
