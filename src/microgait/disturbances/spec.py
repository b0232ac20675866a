"""Disturbance specs (W_others of Eq. (1)): what a ``[disturbance]`` table may say.

A trial or a study condition carries one ``[disturbance]`` table, or several as an array
of tables (``[[disturbance]]``), each of one ``kind``::

    [disturbance]
    kind = "constant"            # payload | impulse | constant | noise
    force_n = [0.0, 20.0, 0.0]   # world frame
    torque_nm = [0.0, 0.0, 0.0]

The kinds and their keys (units in the names):

* ``payload``: a rigid mass welded to the base (``mass_kg``, ``offset_m`` in the base
  frame, principal ``inertia_kg_m2`` about its own centre); ``payload_known`` puts it in
  the robot model the monitor estimates momentum with.
* ``impulse``: impacts at Poisson times (``rate_hz``, from ``start_s``), each of
  ``duration_s``, of a magnitude drawn from ``magnitude_distribution`` (``fixed``,
  ``uniform``, ``normal``, ``exponential``; ``magnitude_n`` and ``magnitude_spread_n``)
  in a ``direction`` (``sphere``, ``horizontal``, ``vertical``, ``fixed`` with
  ``direction``-al ``direction_vector``), at the centre of mass of ``body``.
* ``constant``: a world-frame ``force_n`` and ``torque_nm`` on ``body`` from ``start_s``
  (tether drag, a plume).
* ``noise``: Gaussian error of the base-pose estimate the swing feedback and the rebase
  use (``position_std_m`` per axis, ``rotation_std_rad`` per axis of a rotation vector),
  drawn anew at every use.

``disturbance_known = true`` lets the wrench monitor add the disturbance's estimated
wrench to the motion wrench (docs/disturbances.md says what "estimated" is).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, Strict, ValidationError, model_validator

from microgait.errors import ConfigError

#: Kinds of disturbance.
KINDS = ("payload", "impulse", "constant", "noise")
#: Largest force or impulse magnitude a spec may ask for [N] (a typo guard: the grasps
#: hold 260 N each).
MAX_FORCE_N = 1.0e5
#: Largest torque [N m].
MAX_TORQUE_NM = 1.0e5
#: Heaviest payload [kg].
MAX_PAYLOAD_KG = 1.0e4
#: Largest payload offset from the base origin [m].
MAX_OFFSET_M = 10.0
#: Highest impulse rate [1/s] (one per 10 ms monitoring chunk).
MAX_RATE_HZ = 100.0
#: Longest impulse [s].
MAX_DURATION_S = 10.0
#: Largest pose-noise standard deviations [m], [rad].
MAX_POSITION_STD_M = 1.0
MAX_ROTATION_STD_RAD = 1.0
#: Most disturbances in one table array.
MAX_DISTURBANCES = 16

_Force = Annotated[float, Strict(), Field(ge=-MAX_FORCE_N, le=MAX_FORCE_N, allow_inf_nan=False)]
_Torque = Annotated[
    float, Strict(), Field(ge=-MAX_TORQUE_NM, le=MAX_TORQUE_NM, allow_inf_nan=False)
]
_Offset = Annotated[float, Strict(), Field(ge=-MAX_OFFSET_M, le=MAX_OFFSET_M, allow_inf_nan=False)]
_NonNeg = Annotated[float, Strict(), Field(ge=0.0, allow_inf_nan=False)]
_Time = Annotated[float, Strict(), Field(ge=0.0, le=24 * 3600.0, allow_inf_nan=False)]
_Body = Annotated[str, Field(min_length=1, max_length=100, pattern=r"^[A-Za-z0-9_.-]+$")]


class _Spec(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    disturbance_known: bool = False
    """The wrench monitor adds this disturbance's estimated wrench to the motion wrench."""

    def to_dict(self) -> dict[str, Any]:
        """Plain form (the TOML table); stable key order."""
        return self.model_dump(mode="json")


class PayloadSpec(_Spec):
    """A rigid payload welded to the base."""

    kind: Literal["payload"] = "payload"
    mass_kg: Annotated[float, Strict(), Field(gt=0.0, le=MAX_PAYLOAD_KG, allow_inf_nan=False)]
    """Payload mass [kg]."""
    offset_m: tuple[_Offset, _Offset, _Offset] = (0.0, 0.0, 0.0)
    """Payload centre of mass in the base frame [m]."""
    inertia_kg_m2: tuple[_NonNeg, _NonNeg, _NonNeg] | None = None
    """Principal inertia about its centre, base-frame axes [kg m^2] (None: a 0.2 m solid
    cube of the mass)."""
    payload_known: bool = False
    """The robot model of the monitor (its momentum estimate) includes the payload."""

    @property
    def known(self) -> bool:
        return self.payload_known or self.disturbance_known

    def inertia(self) -> tuple[float, float, float]:
        """Principal inertia [kg m^2]: the given one, or a 0.2 m cube's (m a² / 6)."""
        if self.inertia_kg_m2 is not None:
            return self.inertia_kg_m2
        value = self.mass_kg * DEFAULT_PAYLOAD_SIZE_M**2 / 6.0
        return (value, value, value)


#: Edge of the solid cube whose inertia a payload has by default [m].
DEFAULT_PAYLOAD_SIZE_M = 0.2


class ImpulseSpec(_Spec):
    """Impacts at the times of a Poisson process."""

    kind: Literal["impulse"] = "impulse"
    rate_hz: Annotated[float, Strict(), Field(gt=0.0, le=MAX_RATE_HZ, allow_inf_nan=False)]
    """Mean impacts per second of simulated time [1/s]."""
    magnitude_n: Annotated[float, Strict(), Field(ge=0.0, le=MAX_FORCE_N, allow_inf_nan=False)]
    """Force of an impact [N]: the value (``fixed``), the mean (``normal``,
    ``exponential``) or the centre (``uniform``)."""
    magnitude_distribution: Literal["fixed", "uniform", "normal", "exponential"] = "fixed"
    magnitude_spread_n: Annotated[
        float, Strict(), Field(ge=0.0, le=MAX_FORCE_N, allow_inf_nan=False)
    ] = 0.0
    """Half-width (``uniform``) or standard deviation (``normal``) [N]; draws below 0 N
    are 0 N."""
    direction: Literal["sphere", "horizontal", "vertical", "fixed"] = "sphere"
    """Uniform on the sphere; uniform in the world x-y plane (the rails' plane); +-z
    (away from or into the rails) with equal odds; or ``direction_vector``."""
    direction_vector: tuple[_Force, _Force, _Force] | None = None
    """World-frame direction of ``fixed`` (normalized)."""
    duration_s: Annotated[
        float, Strict(), Field(gt=0.0, le=MAX_DURATION_S, allow_inf_nan=False)
    ] = 0.05
    """How long one impact pushes [s] (applied in whole 10 ms monitoring chunks)."""
    start_s: _Time = 0.0
    """No impact before this simulated time [s]."""
    body: _Body = "base"
    """The MuJoCo body pushed (at its centre of mass): ``base`` or e.g. ``LF_link3``."""

    @model_validator(mode="after")
    def _direction(self) -> ImpulseSpec:
        if self.direction == "fixed":
            if self.direction_vector is None:
                raise ValueError("direction_vector: needed with direction = 'fixed'")
            if math.hypot(*self.direction_vector) < 1e-12:
                raise ValueError("direction_vector: must not be zero")
        elif self.direction_vector is not None:
            raise ValueError("direction_vector: only with direction = 'fixed'")
        return self


class ConstantSpec(_Spec):
    """A constant world-frame wrench."""

    kind: Literal["constant"] = "constant"
    force_n: tuple[_Force, _Force, _Force] = (0.0, 0.0, 0.0)
    """World-frame force at the body's centre of mass [N]."""
    torque_nm: tuple[_Torque, _Torque, _Torque] = (0.0, 0.0, 0.0)
    """World-frame torque [N m]."""
    start_s: _Time = 0.0
    """Applied from this simulated time on [s]."""
    body: _Body = "base"


class NoiseSpec(_Spec):
    """Noise of the base-pose estimate fed to the swing feedback and the rebase."""

    kind: Literal["noise"] = "noise"
    position_std_m: Annotated[
        float, Strict(), Field(ge=0.0, le=MAX_POSITION_STD_M, allow_inf_nan=False)
    ] = 0.0
    """Standard deviation of each position axis [m]."""
    rotation_std_rad: Annotated[
        float, Strict(), Field(ge=0.0, le=MAX_ROTATION_STD_RAD, allow_inf_nan=False)
    ] = 0.0
    """Standard deviation of each axis of the rotation-vector error [rad]."""


DisturbanceSpec = PayloadSpec | ImpulseSpec | ConstantSpec | NoiseSpec
_MODELS: dict[str, type[_Spec]] = {
    "payload": PayloadSpec,
    "impulse": ImpulseSpec,
    "constant": ConstantSpec,
    "noise": NoiseSpec,
}


class Disturbances:
    """The disturbances of one trial (any number, any kinds; at most one payload).

    Args:
        specs: the validated disturbances.
    """

    def __init__(self, specs: tuple[DisturbanceSpec, ...]) -> None:
        self.specs = specs

    def __bool__(self) -> bool:
        return bool(self.specs)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Disturbances) and self.specs == other.specs

    def __hash__(self) -> int:
        return hash(self.specs)

    def __repr__(self) -> str:
        return f"Disturbances({list(self.specs)!r})"

    def of_kind(self, kind: str) -> list[DisturbanceSpec]:
        return [s for s in self.specs if s.kind == kind]

    @property
    def payload(self) -> PayloadSpec | None:
        found = self.of_kind("payload")
        return found[0] if found and isinstance(found[0], PayloadSpec) else None

    def to_list(self) -> list[dict[str, Any]]:
        """Plain form: one dict per disturbance (what a job and a manifest carry)."""
        return [s.to_dict() for s in self.specs]


def parse_disturbances(raw: Any, field: str = "disturbance") -> Disturbances:
    """Validate a ``[disturbance]`` table, an array of them, or a list of dicts.

    Raises:
        ConfigError: naming the first offending field, e.g. ``disturbance.rate_hz`` or
            ``conditions.x.disturbance.1.kind``.
    """
    if isinstance(raw, Disturbances):
        return raw
    if isinstance(raw, Mapping):
        tables, indexed = [raw], False
    elif isinstance(raw, (list, tuple)):
        tables, indexed = list(raw), True
    else:
        raise ConfigError(field, "must be a table (or an array of tables)")
    if len(tables) > MAX_DISTURBANCES:
        raise ConfigError(field, f"{len(tables)} disturbances (at most {MAX_DISTURBANCES})")
    specs: list[DisturbanceSpec] = []
    for i, table in enumerate(tables):
        where = f"{field}.{i}" if indexed else field
        if not isinstance(table, Mapping):
            raise ConfigError(where, "must be a table")
        kind = table.get("kind")
        if kind not in _MODELS:
            raise ConfigError(f"{where}.kind", f"expected one of {', '.join(KINDS)}, got {kind!r}")
        try:
            spec = _MODELS[kind].model_validate(dict(table))
        except ValidationError as error:
            first = error.errors()[0]
            loc = ".".join(str(p) for p in first["loc"][:1])
            message = "unknown key" if first["type"] == "extra_forbidden" else first["msg"]
            message = message.removeprefix("Value error, ")
            if ": " in message and not loc:  # a model validator names its field
                loc, _, message = message.partition(": ")
            raise ConfigError(f"{where}.{loc}" if loc else where, message) from None
        specs.append(spec)  # type: ignore[arg-type]
    if sum(s.kind == "payload" for s in specs) > 1:
        raise ConfigError(field, "at most one payload")
    return Disturbances(tuple(specs))


def load_disturbances(path: str | Path) -> Disturbances:
    """Read a disturbance file (a ``[disturbance]`` table or ``[[disturbance]]`` array).

    Raises:
        ConfigError: naming the file or the field.
    """
    from microgait.robots.spec import parse_toml, read_config_text

    path = Path(path)
    data = parse_toml(read_config_text(path, "disturbance"), path, "disturbance")
    unknown = [key for key in data if key != "disturbance"]
    if unknown:
        raise ConfigError(str(unknown[0]), f"unknown section in {path} (expected [disturbance])")
    if "disturbance" not in data:
        raise ConfigError(str(path), "no [disturbance] table")
    return parse_disturbances(data["disturbance"])
