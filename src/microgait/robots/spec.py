"""Robot specification as validated data (Table I of the paper, and any user robot).

A :class:`RobotSpec` is a frozen pydantic model: a rigid base and any number of limbs
(the paper's two built-ins are quadrupeds; nothing here assumes four limbs). Every limb
is a serial chain of 4 to 8 revolute joints and straight links (docs/robots.md):

* the joints come in chain order; joint 1 sits at the hip (the limb mount point);
* each link is carried by one joint (``link_joints``) and runs from that joint to the
  next one, or, for the last link, to the end-effector centre (the gripper sphere
  centre); joints with no link between them share a point;
* the paper's layout (six joints, three links carried by joints 2, 3 and 6: hip, knee,
  spherical wrist) is the default and has a closed-form IK
  (:attr:`LimbSpec.has_closed_form_ik`); every other layout is solved numerically.

Joint axes are named in the limb frame: the base frame rotated by ``mount_yaw_deg``
about base z, with ``roll`` = x, ``pitch`` = y, ``yaw`` = z. In the zero configuration
every link points along the limb frame's -z (toward the handrails), so ``yaw`` is the
axis along a link. Each joint's axis is fixed in the frame carried by the joints before
it (identical to the limb frame at zero).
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
#: Fewest joints of a limb: three place the gripper centre and at least one more is
#: needed to tilt the gripper toward the contact normal.
MIN_LIMB_JOINTS = 4
#: Most joints of a limb: the numerical IK (and its tests) covers up to two redundant ones.
MAX_LIMB_JOINTS = 8
#: The paper's limb layout: links 1-3 carried by joints 2 (hip -> knee), 3 (knee -> wrist
#: centre) and 6 (wrist centre -> end-effector).
CLASSIC_LINK_JOINTS = (2, 3, 6)
#: Configurations (seeded, inside the joint ranges) at which a limb's axis layout must
#: give the gripper its full set of independent motions (see LimbSpec).
_RANK_PROBES = 4
_RANK_TOLERANCE = 1e-6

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


LinkJoint = Annotated[int, Strict(), Field(ge=1, le=MAX_LIMB_JOINTS)]

#: What the IK solves a limb of each joint count for (quoted in the refusals).
_TASKS = {
    4: "A 4-joint limb is solved numerically for the gripper centre, tilting the gripper "
    "toward the contact normal as far as its fourth joint allows.",
    5: "A 5-joint limb is solved numerically for the gripper centre and the tilt onto the "
    "contact normal (its turn about the normal is left free).",
    6: "A 6-joint limb is solved for the full 6D grasp pose (in closed form for the paper's "
    "geometry, numerically otherwise).",
} | {
    n: f"A {n}-joint limb is solved numerically for the full 6D grasp pose, its "
    f"{n - 6} redundant joint{'s' if n > 7 else ''} resolved toward posture_deg."
    for n in range(7, MAX_LIMB_JOINTS + 1)
}


class LimbSpec(_Frozen):
    """A serial limb of 4 to 8 revolute joints and straight links, ending in the gripper.

    The rules (each refusal names its field and the rule):

    * 4 to 8 joints (``joints``): fewer cannot place the gripper and tilt it onto the
      contact normal; a limb of 6 or more is solved for the full 6D grasp pose, one of 5
      for the gripper centre and the normal (the gripper's turn about the normal is
      left free), one of 4 for the centre, tilting toward the normal as far as it can;
    * ``link_joints``: which joint carries each link, strictly increasing, the last link
      carried by the last joint (the gripper sits at its end); it may be left out only
      for the paper's layout of 6 joints and 3 links (default ``[2, 3, 6]``);
    * no two neighbouring joints may turn about one line (the same axis at one point,
      or two ``yaw`` joints along the link between them): one of them would add nothing;
    * the axes must give the gripper as many independent motions as the limb's task
      needs (6 for 6+ joints, 5 for 5, 4 for 4) in the joint ranges (checked by the
      Jacobian's rank at seeded configurations).
    """

    name: Annotated[
        str, Field(min_length=1, max_length=MAX_LIMB_NAME_CHARS, pattern=r"^[A-Za-z][A-Za-z0-9_]*$")
    ]
    """Limb name (e.g. LF, RF, LH, RH)."""
    side: Side
    """Which handrail of a pair the limb grasps (left = larger y)."""
    mount_position_m: Vec3
    """Hip point (joint 1) in the base frame [m]."""
    mount_yaw_deg: FiniteFloat = 0.0
    """Rotation of the limb frame about base z [deg]."""
    link_lengths_m: Annotated[tuple[Length, ...], Field(min_length=1, max_length=MAX_LIMB_JOINTS)]
    """Lengths of the links in chain order [m] (the paper's limb: link 1 hip -> knee,
    link 2 knee -> wrist centre, link 3 wrist centre -> end-effector centre)."""
    link_joints: tuple[LinkJoint, ...] | None = None
    """The joint (1-based) that carries each link; None: the paper's layout [2, 3, 6]."""
    link_density_kg_m: LinearDensity
    """Linear density of the links, modelled as thin uniform rods [kg/m]."""
    link_radius_m: Length = 0.03
    """Visual/collision radius of the link capsules [m]."""
    joints: tuple[JointSpec, ...]
    """Joints in chain order (4 to 8)."""
    posture_deg: tuple[FiniteFloat, ...] | None = None
    """Preferred joint angles of a redundant limb (7+ joints) [deg]: the numerical IK
    moves toward them in its null space. None: the centre of every joint's range."""
    posture_weights: tuple[NonNegFloat, ...] | None = None
    """Weight of each joint in that posture task [-] (0: no preference; at least one
    > 0). None: the inverse square of each joint's range width, scaled to a largest
    weight of 1 (joint-limit avoidance: every joint pulled toward its range centre in
    proportion to how narrow the range is)."""

    @model_validator(mode="after")
    def _geometry(self) -> LimbSpec:
        n, k = len(self.joints), len(self.link_lengths_m)
        if not MIN_LIMB_JOINTS <= n <= MAX_LIMB_JOINTS:
            raise ValueError(
                f"joints: a limb has {MIN_LIMB_JOINTS} to {MAX_LIMB_JOINTS} joints, got {n} "
                f"(at least {MIN_LIMB_JOINTS}: three place the gripper centre and one more "
                "tilts it toward the contact normal; at most "
                f"{MAX_LIMB_JOINTS}: the numerical IK covers up to two redundant joints)"
            )
        if self.link_joints is None:
            if (n, k) != (6, len(CLASSIC_LINK_JOINTS)):
                what = "joints" if n != 6 else "link_lengths_m"
                raise ValueError(
                    f"{what}: a limb of {n} joints and {k} links must say which joint carries "
                    f"each link in link_joints ({k} joint numbers, increasing, the last one "
                    f"{n}); only the paper's layout, 6 joints and 3 links, has a default "
                    f"({list(CLASSIC_LINK_JOINTS)}: hip, knee, spherical wrist). {_TASKS[n]}"
                )
        else:
            carriers = self.link_joints
            if len(carriers) != k:
                raise ValueError(
                    f"link_joints: one entry per link: {k} links (link_lengths_m), "
                    f"{len(carriers)} entries"
                )
            if any(b <= a for a, b in zip(carriers, carriers[1:])):
                raise ValueError(
                    f"link_joints: must increase strictly (links in chain order), got {list(carriers)}"
                )
            if carriers[-1] != n:
                raise ValueError(
                    f"link_joints: the last link (to the gripper) must be carried by the last "
                    f"joint, {n}, got {carriers[-1]}"
                )
        carried = set(self.link_carriers)
        for i in range(1, n):
            a, b = self.joints[i - 1].axis, self.joints[i].axis
            if a == b and (i not in carried or a == "yaw"):
                where = "along the link between them" if i in carried else "at the same point"
                raise ValueError(
                    f"joints: joints {i} and {i + 1} both turn about {a} {where}: they share "
                    "one axis line, so one of them adds nothing (the limb would be singular "
                    "everywhere)"
                )
        if self.posture_deg is not None:
            if len(self.posture_deg) != n:
                raise ValueError(
                    f"posture_deg: one angle per joint ({n}), got {len(self.posture_deg)}"
                )
            for i, (angle, joint) in enumerate(zip(self.posture_deg, self.joints), start=1):
                lo, hi = joint.range_deg
                if not lo <= angle <= hi:
                    raise ValueError(
                        f"posture_deg: joint {i}'s preferred angle {angle:g} deg lies outside "
                        f"its range [{lo:g}, {hi:g}] deg"
                    )
        if self.posture_weights is not None:
            if len(self.posture_weights) != n:
                raise ValueError(
                    f"posture_weights: one weight per joint ({n}), got {len(self.posture_weights)}"
                )
            if not any(w > 0.0 for w in self.posture_weights):
                raise ValueError("posture_weights: at least one weight must be > 0")
        self._check_rank()
        return self

    def _check_rank(self) -> None:
        """Refuse an axis layout that never gives the gripper its task's motions."""
        from microgait.kinematics.limb import LimbKinematics, task_jacobian

        kin = LimbKinematics(self)
        need = kin.task_rank
        rng = np.random.default_rng(0)
        best = 0
        for _ in range(_RANK_PROBES):
            q = rng.uniform(kin.lower, kin.upper)
            s = np.linalg.svd(task_jacobian(kin, q), compute_uv=False)
            best = max(best, int(np.sum(s > _RANK_TOLERANCE * s[0])))
            if best >= need:
                return
        axes = ", ".join(j.axis for j in self.joints)
        raise ValueError(
            f"joints: the axes [{axes}] with links carried by joints {list(self.link_carriers)} "
            f"give the gripper only {best} independent motions anywhere in the joint ranges; "
            f"a {len(self.joints)}-joint limb needs {need} (3 to place the gripper centre, 2 "
            "to tilt it onto the contact normal, 1 to turn it about the normal)"
        )

    @property
    def link_carriers(self) -> tuple[int, ...]:
        """The joint (1-based) carrying each link (``link_joints`` or its default)."""
        return self.link_joints if self.link_joints is not None else CLASSIC_LINK_JOINTS

    @property
    def has_closed_form_ik(self) -> bool:
        """The paper's geometry, solved in closed form (Pieper): six joints, links carried
        by joints 2, 3 and 6, joint 1 perpendicular to the parallel joints 2-3 (neither
        about the link axis), and three distinct axes meeting at the wrist centre."""
        axes = [j.axis for j in self.joints]
        return (
            len(axes) == 6
            and self.link_carriers == CLASSIC_LINK_JOINTS
            and axes[1] == axes[2]
            and axes[0] != axes[1]
            and len(set(axes[3:])) == 3
            and axes[1] != "yaw"
        )

    @property
    def mass_kg(self) -> float:
        """Limb mass without the gripper [kg]."""
        return sum(j.mass_kg for j in self.joints) + self.link_density_kg_m * sum(
            self.link_lengths_m
        )

    @property
    def reach_m(self) -> float:
        """Hip-to-wrist reach when stretched: every link but the last [m]."""
        return sum(self.link_lengths_m[:-1])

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
