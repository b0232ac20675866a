"""The API's inputs: a robot, a gait condition with its parameters, disturbances, a seed.

Each function reads one input from what a user writes (a name, a file, a dict) and checks
it, raising :class:`~microgait.errors.ConfigError` that names the field. The trial, plan,
scene and study functions of :mod:`microgait.api` take their inputs through these.
"""

from __future__ import annotations

import difflib
from pathlib import Path
from typing import TYPE_CHECKING, Any

from microgait.errors import ConfigError

if TYPE_CHECKING:
    from microgait.disturbances import Disturbances
    from microgait.planning.gait import GaitParams
    from microgait.robots.spec import RobotSpec


def load_robot(robot: str | Path | RobotSpec) -> RobotSpec:
    """A robot spec from a built-in name, a TOML file, or a spec (returned as it is).

    Args:
        robot: ``"ypp"`` or ``"rpp"`` (Table I of the paper), the path of a robot TOML
            file (a copy of ``microgait.robots.builtin_path("ypp")`` to edit), or a
            :class:`~microgait.robots.spec.RobotSpec`.

    Raises:
        ConfigError: unknown name, missing file or invalid spec (the field is named).
    """
    from microgait.robots import load_robot as load
    from microgait.robots.spec import RobotSpec

    if isinstance(robot, RobotSpec):
        return robot
    if isinstance(robot, Path):
        robot = str(robot)
    if not isinstance(robot, str):
        raise ConfigError("robot", f"must be a name, a TOML path or a RobotSpec, got {robot!r:.60}")
    return load(robot)


def conditions(n_limbs: int | None = None) -> dict[str, dict[str, Any]]:
    """Gait conditions: name -> the gait parameters it changes from the baseline.

    ``baseline`` changes nothing; each other condition changes one thing (methods.tex):
    ``{"baseline": {}, "amble": {"swing_order": "amble"}, ...}``. A fresh copy each call.

    Args:
        n_limbs: None for the paper's eight (a quadruped study's conditions); a limb
            count for every named condition that applies to such a robot (a hexapod has
            ``tripod``, ``ripple`` and ``wave`` and no ``amble`` or ``trot``).
    """
    from microgait.planning.gait import CONDITIONS, conditions_for

    if n_limbs is not None:
        return conditions_for(n_limbs)
    return {name: dict(changes) for name, changes in CONDITIONS.items()}


def gait_params(condition: str = "baseline", **gait_overrides: Any) -> GaitParams:
    """The gait parameters of a condition with some fields changed.

    Args:
        condition: a name of :func:`conditions`.
        **gait_overrides: :class:`~microgait.planning.gait.GaitParams` fields, e.g.
            ``stride_length_m=0.4`` (typed values: numbers, ``"opt"``, booleans).

    Raises:
        ConfigError: an unknown condition, an unknown field (``gait.<key>``, listing the
            valid ones) or an invalid value (``gait.<field>``).
    """
    from microgait.planning.gait import condition_params

    check_gait_keys(gait_overrides, "gait")
    return condition_params(condition, gait_overrides)


def check_gait_keys(keys: Any, prefix: str) -> None:
    """Raise a ConfigError ``<prefix> <key>`` for the first key that is no GaitParams field,
    with the closest field names and the full list of valid ones."""
    from microgait.planning.gait import GaitParams

    fields = list(GaitParams.model_fields)
    for key in keys:
        if key not in fields:
            close = difflib.get_close_matches(str(key), fields, n=1)
            hint = f"did you mean {close[0]}? " if close else ""
            separator = "." if prefix == "gait" else " "
            raise ConfigError(
                f"{prefix}{separator}{key}",
                f"unknown gait parameter ({hint}valid keys: {', '.join(fields)})",
            )


def disturbances(value: Disturbances | str | Path | dict | list | None) -> Disturbances | None:
    """Disturbances from a disturbance TOML file, a ``[disturbance]`` table as a dict, a
    list of them, or :class:`~microgait.disturbances.Disturbances` (None: none).

    Raises:
        ConfigError: naming the file or the field.
    """
    from microgait.disturbances import load_disturbances, parse_disturbances

    if value is None:
        return None
    if isinstance(value, (str, Path)):
        return load_disturbances(value) or None
    return parse_disturbances(value) or None


def check_study_seed(value: Any) -> int:
    """``value`` as a study seed.

    Raises:
        ConfigError: not a non-negative integer (naming ``study_seed``).
    """
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise ConfigError("study_seed", f"must be a non-negative integer, got {value!r}")
    return value
