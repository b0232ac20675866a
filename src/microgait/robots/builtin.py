"""The built-in robots, shipped as TOML files next to this module.

:data:`BUILTIN_ROBOTS` are the paper's two quadrupeds (Table I; the default robots of a
study and of the tests that check Table I). :data:`MORPHOLOGY_ROBOTS` are the other
morphologies built from Table I's links and joints (docs/robots.md): ``hex6``, a hexapod,
and ``ypp7``, ypp with a 7-DOF limb. :func:`load_robot` takes any of them by name.
"""

from __future__ import annotations

from functools import cache
from importlib import resources
from pathlib import Path

from microgait.errors import ConfigError
from microgait.robots.spec import RobotSpec, load_robot_toml, robot_from_dict

#: Names of the paper's robots (quadruped #1 and #2).
BUILTIN_ROBOTS = ("ypp", "rpp")
#: Names of the other built-in morphologies (Table I's links and joints).
MORPHOLOGY_ROBOTS = ("hex6", "ypp7")
#: Every built-in robot's name.
ALL_BUILTIN_ROBOTS = BUILTIN_ROBOTS + MORPHOLOGY_ROBOTS


def builtin_path(name: str) -> Path:
    """Path of a built-in robot's TOML file (copy it to make your own robot)."""
    return Path(str(resources.files("microgait.robots") / "builtin" / f"{name}.toml"))


@cache
def _builtin(name: str) -> RobotSpec:
    return load_robot_toml(builtin_path(name))


def load_robot(name_or_path: str) -> RobotSpec:
    """A built-in robot by name (``ypp``, ``rpp``, ``ypp7``, ...) or a robot spec TOML file.

    Raises:
        ConfigError: unknown name, missing file or invalid spec.
    """
    if name_or_path in ALL_BUILTIN_ROBOTS:
        return _builtin(name_or_path)
    if name_or_path.endswith(".toml"):
        return load_robot_toml(name_or_path)
    raise ConfigError(
        "robot",
        f"unknown robot {name_or_path!r} (built-ins: {', '.join(ALL_BUILTIN_ROBOTS)}, or a "
        ".toml file)",
    )


__all__ = [
    "ALL_BUILTIN_ROBOTS",
    "BUILTIN_ROBOTS",
    "MORPHOLOGY_ROBOTS",
    "builtin_path",
    "load_robot",
    "robot_from_dict",
]
