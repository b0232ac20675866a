"""microgait: grasp-based dynamic locomotion of multi-limbed robots in microgravity.

The package mirrors the planning architecture of the method (Fig. 2 of the paper):
robot spec -> course -> wrench analysis -> plan -> execution -> metrics -> study.

The public API (:mod:`microgait.api`, docs/api.md)::

    import microgait

    result = microgait.run_trial("ypp", course_seed=0, strides=2)
    result.outcome, result.metrics, result.units, result.series["time"]

Names are imported on first use, so ``import microgait`` loads neither MuJoCo nor the
planner.
"""

# First: choose MuJoCo's headless OpenGL back end before anything imports mujoco, and
# numba's cache directory (keyed by the sources) before anything imports numba.
from microgait import (
    _gl,  # noqa: F401
    _numba_cache,  # noqa: F401
)

# isort: split
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

#: Public name -> the module that defines it (imported on first use).
_EXPORTS: dict[str, str] = {
    "run_trial": "microgait.api",
    "trial_runner": "microgait.api",
    "load_robot": "microgait.api",
    "plan_stride": "microgait.api",
    "build_scene": "microgait.api",
    "analyse_stance": "microgait.api",
    "run_study": "microgait.api",
    "conditions": "microgait.api",
    "gait_params": "microgait.api",
    "generate_course": "microgait.courses.handrails",
    "GaitParams": "microgait.planning.gait",
    "TrialResult": "microgait.execution.result",
    "TrialSeries": "microgait.execution.series",
    "RobotSpec": "microgait.robots.spec",
    "StridePlan": "microgait.planning.stride",
    "StanceState": "microgait.planning.stride",
    "ConfigError": "microgait.errors",
    "MicrogaitError": "microgait.errors",
}

__all__ = [
    "ConfigError",
    "GaitParams",
    "MicrogaitError",
    "RobotSpec",
    "StanceState",
    "StridePlan",
    "TrialResult",
    "TrialSeries",
    "__version__",
    "analyse_stance",
    "build_scene",
    "conditions",
    "gait_params",
    "generate_course",
    "load_robot",
    "plan_stride",
    "run_study",
    "run_trial",
    "trial_runner",
]

if TYPE_CHECKING:
    from microgait.api import (
        analyse_stance,
        build_scene,
        conditions,
        gait_params,
        load_robot,
        plan_stride,
        run_study,
        run_trial,
        trial_runner,
    )
    from microgait.courses.handrails import generate_course
    from microgait.errors import ConfigError, MicrogaitError
    from microgait.execution.result import TrialResult
    from microgait.execution.series import TrialSeries
    from microgait.planning.gait import GaitParams
    from microgait.planning.stride import StanceState, StridePlan
    from microgait.robots.spec import RobotSpec


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'microgait' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})
