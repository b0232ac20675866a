"""The building blocks of every robot spec model: units, bounds and strict number types.

Each physical field of a spec (:mod:`microgait.robots.spec`, :mod:`~microgait.robots.parts`,
:mod:`~microgait.robots.limb_spec`) is one of the annotated types below, so its unit and
its bounds are stated once. Numbers are strict: a bool or a string (``"0.5"``) is a wrong
type, not a number. Joint axes are named in their frame: ``roll`` = x, ``pitch`` = y,
``yaw`` = z.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, Strict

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

PositiveFloat = Annotated[float, Strict(), Field(gt=0.0, allow_inf_nan=False)]
NonNegFloat = Annotated[float, Strict(), Field(ge=0.0, allow_inf_nan=False)]
FiniteFloat = Annotated[float, Strict(), Field(allow_inf_nan=False)]
Length = Annotated[float, Strict(), Field(ge=MIN_LENGTH_M, le=MAX_LENGTH_M, allow_inf_nan=False)]
Offset = Annotated[float, Strict(), Field(ge=-MAX_LENGTH_M, le=MAX_LENGTH_M, allow_inf_nan=False)]
Mass = Annotated[float, Strict(), Field(ge=MIN_MASS_KG, le=MAX_MASS_KG, allow_inf_nan=False)]
NonNegMass = Annotated[float, Strict(), Field(ge=0.0, le=MAX_MASS_KG, allow_inf_nan=False)]
LinearDensity = Mass
Vec3 = tuple[Offset, Offset, Offset]


class FrozenModel(BaseModel):
    """Base of every spec model: immutable, and an unknown field is an error."""

    model_config = ConfigDict(frozen=True, extra="forbid")
