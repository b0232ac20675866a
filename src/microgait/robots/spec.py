"""Robot specification as validated data (Table I of the paper, and any user robot).

A :class:`RobotSpec` is a frozen pydantic model: a rigid base and any number of limbs
(the two built-ins are quadrupeds; nothing here assumes four limbs). Every limb is a
6-DOF serial chain whose geometry follows the paper's robots:

* joints 1 and 2 intersect at the hip (the limb mount point);
* link 1 runs hip -> knee (joint 3); joints 2 and 3 are parallel;
* link 2 runs knee -> wrist centre, where axes 4-6 intersect (a spherical wrist);
* link 3 runs wrist centre -> end-effector centre (the gripper sphere centre).

Joint axes are named in the limb frame: the base frame rotated by ``mount_yaw_deg``
about base z, with ``roll`` = x, ``pitch`` = y, ``yaw`` = z. In the zero configuration
every link points along the limb frame's -z (toward the handrails). Wrist axes are
named in the frame carried by link 2 (identical to the limb frame at zero).
"""

from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    Strict,
    ValidationError,
    field_validator,
    model_validator,
)

from microgait.errors import ConfigError

AxisName = Literal["roll", "pitch", "yaw"]
Side = Literal["left", "right"]

#: Unit vector of each axis name in its frame.
AXIS_VECTORS: dict[str, tuple[float, float, float]] = {
    "roll": (1.0, 0.0, 0.0),
    "pitch": (0.0, 1.0, 0.0),
    "yaw": (0.0, 0.0, 1.0),
}

#: Shortest length, size or radius a spec may give [m]: with MIN_MASS_KG it keeps every
#: body's inertia above MuJoCo's mjMINVAL (1e-15), below which the model does not compile.
MIN_LENGTH_M = 1.0e-3
#: Longest length, size, radius or mount offset a spec may give [m] (larger values overflow
#: the inertia and kinematics computations).
MAX_LENGTH_M = 100.0
#: Lightest mass a spec may give to a body part [kg] (MuJoCo refuses massless moving bodies).
MIN_MASS_KG = 1.0e-6
#: Heaviest mass a spec may give to one part [kg]; also bounds linear densities [kg/m].
MAX_MASS_KG = 1.0e6
#: Largest config file (robot or study TOML) read [bytes]: a study listing 100 000 course
#: seeds takes about 0.7 MB.
MAX_CONFIG_BYTES = 2 * 1024 * 1024
#: Deepest dotted key of a config file (``a.b.c = 1`` is 3 deep; microgait's are <= 3).
MAX_TOML_KEY_DEPTH = 32
#: Longest robot name [characters]: it labels results and names report files
#: (``heatmap_<robot>.png``), which must stay within a file system's 255-byte names.
MAX_ROBOT_NAME_CHARS = 64
#: Longest limb name [characters] (it names MuJoCo bodies, joints and sites).
MAX_LIMB_NAME_CHARS = 32
#: Longest robot description [characters].
MAX_DESCRIPTION_CHARS = 2000

# Numbers are strict: a bool or a string ("0.5") is a wrong type, not a number.
PositiveFloat = Annotated[float, Strict(), Field(gt=0.0, allow_inf_nan=False)]
NonNegFloat = Annotated[float, Strict(), Field(ge=0.0, allow_inf_nan=False)]
FiniteFloat = Annotated[float, Strict(), Field(allow_inf_nan=False)]
Length = Annotated[float, Strict(), Field(ge=MIN_LENGTH_M, le=MAX_LENGTH_M, allow_inf_nan=False)]
Offset = Annotated[float, Strict(), Field(ge=-MAX_LENGTH_M, le=MAX_LENGTH_M, allow_inf_nan=False)]
Mass = Annotated[float, Strict(), Field(ge=MIN_MASS_KG, le=MAX_MASS_KG, allow_inf_nan=False)]
NonNegMass = Annotated[float, Strict(), Field(ge=0.0, le=MAX_MASS_KG, allow_inf_nan=False)]
LinearDensity = Mass
Vec3 = tuple[Offset, Offset, Offset]


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class BaseSpec(_Frozen):
    """The rigid base (a box)."""

    size_m: tuple[Length, Length, Length]
    """Box extent along base x (travel), y (left) and z (away from the rails) [m]."""
    mass_kg: Mass
    """Mass of the base body alone [kg]."""


class JointSpec(_Frozen):
    """One revolute joint of a limb."""

    axis: AxisName
    """Axis name in the joint's frame (roll = x, pitch = y, yaw = z)."""
    mass_kg: Mass
    """Actuator mass, a solid sphere centred on the joint [kg] (> 0: some joint bodies
    carry nothing else)."""
    torque_limit_nm: PositiveFloat
    """Peak actuator torque [N m]; enforced by the MuJoCo actuator."""
    velocity_limit_rad_s: PositiveFloat
    """Peak joint speed [rad/s]; planned motions must respect it."""
    range_deg: tuple[FiniteFloat, FiniteFloat]
    """Joint position limits [deg] about the zero configuration."""
    armature_kgm2: NonNegFloat = 0.01
    """Rotor inertia reflected to the joint [kg m^2] (stabilises the light wrist links)."""
    damping_nms: NonNegFloat = 0.0
    """Viscous joint damping [N m s/rad]."""
    motor_radius_m: Length = 0.04
    """Radius of the sphere that carries the actuator mass and inertia [m]."""

    @field_validator("range_deg")
    @classmethod
    def _range_ordered(cls, value: tuple[float, float]) -> tuple[float, float]:
        if not value[0] < value[1]:
            raise ValueError("lower limit must be below the upper limit")
        if value[0] < -360.0 or value[1] > 360.0:
            raise ValueError("limits must lie within [-360, 360] deg")
        return value


class GripperSpec(_Frozen):
    """Sphere end-effector with peripheral contact points and a bounded grasp."""

    sphere_radius_m: Length
    """Radius of the end-effector sphere [m]."""
    sphere_mass_kg: Mass
    """Mass of the sphere [kg] (explicit, never MuJoCo's default density)."""
    peripheral_count: Annotated[int, Strict(), Field(ge=0, le=12)]
    """Number of small contact spheres on a ring around the contact point."""
    peripheral_radius_m: Length
    """Radius of each peripheral sphere [m]."""
    peripheral_ring_radius_m: Length
    """Distance of the peripheral spheres from the gripper axis [m]."""
    peripheral_mass_kg: NonNegMass
    """Mass of each peripheral sphere [kg]."""
    grasp_force_n: PositiveFloat
    """Maximum grasping (adhesion) force [N]."""
    friction: PositiveFloat = 1.0
    """Sliding friction coefficient of gripper-rail contacts [-]."""
    jaw_yaw_deg: Annotated[float, Strict(), Field(ge=-180.0, le=180.0, allow_inf_nan=False)] = 0.0
    """Angle of the gripper's jaw axis (the axis a grasp aligns with the rail) from the wrist
    roll axis, about the tool z-axis [deg]. The simulated gripper is symmetric under
    quarter turns, so this fixes only which flange orientation a 6D grasp asks for."""

    @property
    def mass_kg(self) -> float:
        """Total gripper mass [kg]."""
        return self.sphere_mass_kg + self.peripheral_count * self.peripheral_mass_kg

    @model_validator(mode="after")
    def _peripherals_fit(self) -> GripperSpec:
        if self.peripheral_count and self.peripheral_radius_m >= self.sphere_radius_m:
            raise ValueError("peripheral_radius_m must be smaller than sphere_radius_m")
        if (
            self.peripheral_count
            and self.peripheral_ring_radius_m + self.peripheral_radius_m > self.sphere_radius_m
        ):
            raise ValueError(  # the model places them on the sphere's contact face
                "peripheral_ring_radius_m: the peripheral spheres must lie within the gripper "
                f"sphere (ring {self.peripheral_ring_radius_m:g} m + sphere "
                f"{self.peripheral_radius_m:g} m > sphere_radius_m {self.sphere_radius_m:g} m)"
            )
        return self


class LimbSpec(_Frozen):
    """A 6-DOF limb: three proximal joints, three links, a spherical wrist."""

    name: Annotated[
        str, Field(min_length=1, max_length=MAX_LIMB_NAME_CHARS, pattern=r"^[A-Za-z][A-Za-z0-9_]*$")
    ]
    """Limb name (e.g. LF, RF, LH, RH)."""
    side: Side
    """Which handrail of a pair the limb grasps (left = larger y)."""
    mount_position_m: Vec3
    """Hip point (intersection of axes 1 and 2) in the base frame [m]."""
    mount_yaw_deg: FiniteFloat = 0.0
    """Rotation of the limb frame about base z [deg]."""
    link_lengths_m: tuple[Length, Length, Length]
    """Link 1 (hip -> knee), link 2 (knee -> wrist), link 3 (wrist -> end-effector) [m]."""
    link_density_kg_m: LinearDensity
    """Linear density of the links, modelled as thin uniform rods [kg/m]."""
    link_radius_m: Length = 0.03
    """Visual/collision radius of the link capsules [m]."""
    joints: tuple[JointSpec, JointSpec, JointSpec, JointSpec, JointSpec, JointSpec]
    """Joints 1-6 in chain order."""

    @model_validator(mode="after")
    def _geometry(self) -> LimbSpec:
        axes = [j.axis for j in self.joints]
        if axes[1] != axes[2]:
            raise ValueError("joints: joints 2 and 3 must be parallel (same axis name)")
        if axes[0] == axes[1]:
            raise ValueError("joints: joint 1 must be perpendicular to joint 2")
        if len(set(axes[3:])) != 3:
            raise ValueError("joints: wrist axes 4-6 must be three distinct (orthogonal) axes")
        if axes[1] == "yaw":
            raise ValueError("joints: joints 2-3 must not be about the link axis (yaw)")
        return self

    @property
    def mass_kg(self) -> float:
        """Limb mass without the gripper [kg]."""
        return sum(j.mass_kg for j in self.joints) + self.link_density_kg_m * sum(
            self.link_lengths_m
        )

    @property
    def reach_m(self) -> float:
        """Hip-to-wrist-centre reach when stretched [m]."""
        return self.link_lengths_m[0] + self.link_lengths_m[1]

    def rotation_limb_to_base(self) -> np.ndarray:
        """(3, 3) rotation of the limb frame in the base frame."""
        c, s = (
            math.cos(math.radians(self.mount_yaw_deg)),
            math.sin(math.radians(self.mount_yaw_deg)),
        )
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class RobotSpec(_Frozen):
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
        """Plain, JSON-serialisable form (stable key order: used in content hashes)."""
        return self.model_dump(mode="json")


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


def read_config_text(path: Path, field: str) -> str:
    """A user's config file as text; every failure is a ConfigError naming ``field``.

    At most MAX_CONFIG_BYTES are read, so an endless file (``/dev/zero``) ends too.
    """
    try:
        with open(path, "rb") as handle:
            raw = handle.read(MAX_CONFIG_BYTES + 1)
        if len(raw) > MAX_CONFIG_BYTES:
            raise ConfigError(
                field, f"{path} is larger than {MAX_CONFIG_BYTES // 2**20} MiB (not a config file?)"
            )
        return raw.decode("utf-8")
    except FileNotFoundError:
        raise ConfigError(field, f"file not found: {path}") from None
    except (OSError, UnicodeDecodeError, ValueError) as error:  # ValueError: a NUL in the path
        raise ConfigError(field, f"cannot read {path}: {error}") from None


def parse_toml(text: str, path: Path, field: str) -> dict[str, Any]:
    """Parse TOML text with the safe parser; every failure is a ConfigError naming ``field``.

    Besides malformed TOML this covers integers beyond Python's digit limit (ValueError)
    and arrays nested too deeply for the recursive parser (RecursionError). Dotted keys
    deeper than MAX_TOML_KEY_DEPTH are refused before parsing: tomllib's time and memory
    grow with the square of a key's depth (50 000 levels: 53 s and 9.9 GB).
    """
    depth = toml_key_depth(text)
    if depth > MAX_TOML_KEY_DEPTH:
        raise ConfigError(
            field,
            f"malformed TOML in {path}: a key {depth} levels deep (at most {MAX_TOML_KEY_DEPTH})",
        )
    try:
        return tomllib.loads(text)
    except ValueError as error:  # tomllib.TOMLDecodeError is a ValueError
        raise ConfigError(field, f"malformed TOML in {path}: {error}") from None
    except RecursionError:
        raise ConfigError(field, f"malformed TOML in {path}: nested too deeply") from None


#: One part of a TOML key: bare, a basic string or a literal string.
_KEY_PART = r"""(?:[A-Za-z0-9_-]+|"(?:[^"\\\n]|\\.)*"|'[^'\n]*')"""
_KEY_CHAIN = re.compile(rf"{_KEY_PART}(?:[ \t]*\.[ \t]*{_KEY_PART})*")
_QUOTED = re.compile(r""""(?:[^"\\\n]|\\.)*"|'[^'\n]*'""")


def toml_key_depth(text: str) -> int:
    """An upper bound of the depth of the deepest dotted key in ``text`` (linear time).

    Counts the dots between key parts of every chain ``a.b."c".d``; a value such as
    ``1.5`` counts as a chain of two, so the bound is loose but never too small.
    """
    deepest = 0
    for match in _KEY_CHAIN.finditer(text):
        chain = match.group()
        if "." in chain:
            deepest = max(deepest, _QUOTED.sub("q", chain).count(".") + 1)
    return deepest


def _join(prefix: str, name: str) -> str:
    return f"{prefix}.{name}" if prefix else name
