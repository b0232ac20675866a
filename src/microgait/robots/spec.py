"""Robot specification as validated data (Table I of the paper, and any user robot).

A :class:`RobotSpec` is a frozen pydantic model: a rigid base and any number of limbs
(the paper's two built-ins are quadrupeds; nothing here assumes four limbs), each limb a
serial chain of 4 to 8 revolute joints and straight links, every limb with one gripper.
This module holds the robot as a whole and its loading from a dict or a TOML file; the
parts live next to it:

* :mod:`~microgait.robots.fields`: units, bounds and strict number types of every field;
* :mod:`~microgait.robots.parts`: :class:`BaseSpec`, :class:`JointSpec`,
  :class:`GripperSpec`;
* :mod:`~microgait.robots.limb_spec`: :class:`LimbSpec` and the limb rules;
* :mod:`~microgait.robots.config_file`: the safe reading of a config file.

Their names are re-exported here, so ``from microgait.robots.spec import LimbSpec`` keeps
working.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Annotated, Any

from pydantic import Field, ValidationError, model_validator

from microgait.errors import ConfigError
from microgait.robots.config_file import (
    MAX_CONFIG_BYTES,
    MAX_TOML_KEY_DEPTH,
    parse_toml,
    read_config_text,
    toml_key_depth,
)
from microgait.robots.fields import (
    AXIS_VECTORS,
    MAX_LENGTH_M,
    MAX_MASS_KG,
    MIN_LENGTH_M,
    MIN_MASS_KG,
    AxisName,
    FrozenModel,
    Side,
)
from microgait.robots.limb_spec import (
    CLASSIC_LINK_JOINTS,
    MAX_LIMB_JOINTS,
    MAX_LIMB_NAME_CHARS,
    MIN_LIMB_JOINTS,
    LimbSpec,
)
from microgait.robots.parts import BaseSpec, GripperSpec, JointSpec

__all__ = [
    "AXIS_VECTORS",
    "CLASSIC_LINK_JOINTS",
    "MAX_CONFIG_BYTES",
    "MAX_DESCRIPTION_CHARS",
    "MAX_LENGTH_M",
    "MAX_LIMB_JOINTS",
    "MAX_LIMB_NAME_CHARS",
    "MAX_MASS_KG",
    "MAX_ROBOT_NAME_CHARS",
    "MAX_TOML_KEY_DEPTH",
    "MIN_LENGTH_M",
    "MIN_LIMB_JOINTS",
    "MIN_MASS_KG",
    "AxisName",
    "BaseSpec",
    "GripperSpec",
    "JointSpec",
    "LimbSpec",
    "RobotSpec",
    "Side",
    "load_robot_toml",
    "parse_toml",
    "read_config_text",
    "robot_from_dict",
    "toml_key_depth",
]

#: Longest robot name [characters]: it labels results and names report files
#: (``heatmap_<robot>.png``), which must stay within a file system's 255-byte names.
MAX_ROBOT_NAME_CHARS = 64
#: Longest robot description [characters].
MAX_DESCRIPTION_CHARS = 2000


class RobotSpec(FrozenModel):
    """A multi-limbed robot: base, limbs and grippers (every limb has one gripper)."""

    name: Annotated[
        str,
        Field(
            min_length=1, max_length=MAX_ROBOT_NAME_CHARS, pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]*$"
        ),
    ]
    """Robot name (used in model names, result keys and report file names)."""
    description: Annotated[str, Field(max_length=MAX_DESCRIPTION_CHARS)] = ""
    base: BaseSpec
    gripper: GripperSpec
    limbs: Annotated[tuple[LimbSpec, ...], Field(min_length=1)]

    @model_validator(mode="after")
    def _limbs(self) -> RobotSpec:
        names = [limb.name for limb in self.limbs]
        if len(set(names)) != len(names):
            raise ValueError(f"limbs: limb names must be unique, got {names}")
        sides = {limb.side for limb in self.limbs}
        if sides != {"left", "right"}:
            raise ValueError("limbs: at least one limb on each side (left and right) is needed")
        for j, limb in enumerate(self.limbs):
            for other in self.limbs[:j]:
                gap = math.dist(limb.mount_position_m, other.mount_position_m)
                if gap < limb.link_radius_m + other.link_radius_m:
                    raise ValueError(
                        f"limbs.{j}.mount_position_m: limb {limb.name}'s hip is {gap:.3g} m from "
                        f"limb {other.name}'s, closer than their link radii together "
                        f"({limb.link_radius_m + other.link_radius_m:g} m): the links would "
                        "overlap at the hips"
                    )
        return self

    @property
    def limb_names(self) -> tuple[str, ...]:
        return tuple(limb.name for limb in self.limbs)

    @property
    def n_joints(self) -> int:
        """Joints of all limbs together (the length of a whole-body joint vector)."""
        return sum(len(limb.joints) for limb in self.limbs)

    def joint_slices(self) -> tuple[slice, ...]:
        """Per limb, its joints' columns in a whole-body joint vector (limbs in spec order)."""
        out = []
        start = 0
        for limb in self.limbs:
            out.append(slice(start, start + len(limb.joints)))
            start += len(limb.joints)
        return tuple(out)

    def joint_owner(self, column: int) -> tuple[int, int]:
        """The limb index and the 0-based joint index of a whole-body joint column."""
        for k, cols in enumerate(self.joint_slices()):
            if cols.start <= column < cols.stop:
                return k, column - cols.start
        raise IndexError(column)

    @property
    def total_mass_kg(self) -> float:
        """Base + limbs + grippers [kg]."""
        return (
            self.base.mass_kg
            + sum(limb.mass_kg for limb in self.limbs)
            + len(self.limbs) * self.gripper.mass_kg
        )

    def limb(self, name: str) -> LimbSpec:
        for limb in self.limbs:
            if limb.name == name:
                return limb
        raise KeyError(name)

    def to_dict(self) -> dict[str, Any]:
        """Plain, JSON-serialisable form (stable key order: used in content hashes).

        Optional fields left at None (``link_joints``, the posture) are left out, so a
        robot written before they existed keeps its form and its hash."""
        return self.model_dump(mode="json", exclude_none=True)


def _format_validation_error(error: ValidationError, prefix: str = "") -> ConfigError:
    first = error.errors()[0]
    loc = ".".join(str(part) for part in first["loc"])
    message = first["msg"]
    message = message.removeprefix("Value error, ")
    head, sep, rest = message.partition(": ")
    if sep and _FIELD_PATH.fullmatch(head):  # a model check naming the field it is about
        loc = ".".join(p for p in (loc, head) if p)
        message = rest
    field = ".".join(p for p in (prefix, loc) if p)
    if first["type"] == "extra_forbidden":
        message = "unknown field"
    elif first["type"] == "missing":
        message = "required field is missing"
    return ConfigError(field or prefix or "robot", message)


#: A field path at the start of a model check's message (``limbs.2.mount_position_m``).
_FIELD_PATH = re.compile(r"[a-z_]+(?:\.(?:[0-9]+|[a-z_]+))*")


def robot_from_dict(data: dict[str, Any], prefix: str = "") -> RobotSpec:
    """Validate a robot description.

    ``limb_defaults`` (optional) is merged into every entry of ``limbs`` so that
    identical limbs are written once.

    Raises:
        ConfigError: naming the first offending field.
    """
    if not isinstance(data, dict):
        raise ConfigError(prefix or "robot", "must be a table")
    data = dict(data)
    defaults = data.pop("limb_defaults", None)
    if defaults is not None:
        if not isinstance(defaults, dict):
            raise ConfigError(_join(prefix, "limb_defaults"), "must be a table")
        limbs = data.get("limbs")
        if isinstance(limbs, list):
            data["limbs"] = [
                {**defaults, **limb} if isinstance(limb, dict) else limb for limb in limbs
            ]
    try:
        return RobotSpec.model_validate(data)
    except ValidationError as error:
        raise _format_validation_error(error, prefix) from None


def load_robot_toml(path: str | Path) -> RobotSpec:
    """Load and validate a robot spec from a TOML file (safe parser: tomllib)."""
    path = Path(path)
    return robot_from_dict(parse_toml(read_config_text(path, "robot"), path, "robot"))


def _join(prefix: str, name: str) -> str:
    return f"{prefix}.{name}" if prefix else name
