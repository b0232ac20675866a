"""Robot models: validated specs, the built-in robots (the paper's quadrupeds and the
other morphologies), MJCF generation (their kinematics: :mod:`microgait.kinematics`)."""

from microgait.robots.builtin import (
    ALL_BUILTIN_ROBOTS,
    BUILTIN_ROBOTS,
    MORPHOLOGY_ROBOTS,
    builtin_path,
    load_robot,
)
from microgait.robots.spec import (
    BaseSpec,
    GripperSpec,
    JointSpec,
    LimbSpec,
    RobotSpec,
    load_robot_toml,
    robot_from_dict,
)

__all__ = [
    "ALL_BUILTIN_ROBOTS",
    "BUILTIN_ROBOTS",
    "MORPHOLOGY_ROBOTS",
    "BaseSpec",
    "GripperSpec",
    "JointSpec",
    "LimbSpec",
    "RobotSpec",
    "builtin_path",
    "load_robot",
    "load_robot_toml",
    "robot_from_dict",
]
