"""How a trial runs: its budgets, optional outputs and the loop's fixed rates.

:class:`TrialOptions` is what a caller sets per trial (the gait itself is
:class:`~microgait.planning.gait.GaitParams`).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco

from microgait.constants import TRAVERSAL_M

if TYPE_CHECKING:
    from microgait.disturbances import Disturbances

#: Steps per monitoring chunk: monitors, callbacks and budgets run once per chunk.
CHUNK_STEPS = 10
#: The default simulated-time budget, as a multiple of the trial's planned need.
SIM_BUDGET_FACTOR = 4.0


def install_mujoco_warning_hook() -> None:
    """Send MuJoCo's warnings to Python logging (not to stdout or MUJOCO_LOG.TXT in the
    working directory); the trial detects bad states through ``data.warning`` itself.
    Installed when a :class:`TrialRunner` is created (the hook is process-wide)."""
    mujoco.set_mju_user_warning(_mujoco_warning)


def _mujoco_warning(message: str) -> None:
    logging.getLogger("microgait.mujoco").debug("MuJoCo: %s", message.strip())


@dataclass
class TrialOptions:
    """Budgets and optional outputs of a trial.

    Attributes:
        wall_time_budget_s: wall-clock budget [s] (None: unlimited); past it -> timeout.
        sim_time_budget_s: simulated-time budget [s]; past it -> timeout. None: set after
            the first stride is planned to SIM_BUDGET_FACTOR (4) times the trial's planned
            need (the first stride's duration times the strides the traversal needs at
            its advance, or times ``max_strides``).
        max_strides: stop after this many strides (None: until the traversal is done);
            such a run ends as ``completed_strides``, not as a traversal.
        traversal_m: distance the base must advance for success [m].
        progress: called with (distance_m, stride, sim_time_s) about 10 times per second.
        frame_callback: called with (model, data) at ``frame_rate_hz`` (video, viewer).
        record_every: keep a time series every N steps (0: none); see
            :mod:`microgait.execution.series`.
        ctrl_log: a list that receives a copy of ``data.ctrl`` after every step (for the
            replay benchmark; None: nothing is logged).
        compiled_loop: run the 1 kHz loop compiled (numba) where it loads; False: the
            Python loop.
        disturbance: the disturbances W_others to apply (docs/disturbances.md; None:
            none, and the trial is bitwise the undisturbed one).
        study_seed: with the course seed, the root of the disturbances' random streams.
    """

    wall_time_budget_s: float | None = None
    sim_time_budget_s: float | None = None
    max_strides: int | None = None
    traversal_m: float = TRAVERSAL_M
    progress: Callable[[float, int, float], None] | None = None
    frame_callback: Callable[[mujoco.MjModel, mujoco.MjData], None] | None = None
    frame_rate_hz: float = 30.0
    record_every: int = 0
    ctrl_log: list | None = None
    compiled_loop: bool = True
    disturbance: Disturbances | None = None
    study_seed: int = 0
