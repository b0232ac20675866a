"""The robots of Table I, shipped as TOML files next to this module."""

from __future__ import annotations

from functools import cache
from importlib import resources
from pathlib import Path

from microgait.errors import ConfigError
from microgait.robots.spec import RobotSpec, load_robot_toml, robot_from_dict

#: Names of the built-in robots (quadruped #1 and #2 of the paper).
BUILTIN_ROBOTS = ("ypp", "rpp")


def builtin_path(name: str) -> Path:
    """Path of a built-in robot's TOML file (copy it to make your own robot)."""
    return Path(str(resources.files("microgait.robots") / "builtin" / f"{name}.toml"))


@cache
def _builtin(name: str) -> RobotSpec:
    return load_robot_toml(builtin_path(name))


def load_robot(name_or_path: str) -> RobotSpec:
    """A built-in robot by name (``ypp``, ``rpp``) or a robot spec TOML file.

    Raises:
        ConfigError: unknown name, missing file or invalid spec.
    """
    if name_or_path in BUILTIN_ROBOTS:
        return _builtin(name_or_path)
    if name_or_path.endswith(".toml"):
        return load_robot_toml(name_or_path)
    raise ConfigError(
        "robot",
        f"unknown robot {name_or_path!r} (built-ins: {', '.join(BUILTIN_ROBOTS)}, or a .toml file)",
    )


__all__ = ["BUILTIN_ROBOTS", "builtin_path", "load_robot", "robot_from_dict"]
