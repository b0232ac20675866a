"""Disturbances W_others of Eq. (1): payloads, impacts, constant wrenches, pose noise.

* :mod:`~microgait.disturbances.spec`: the ``[disturbance]`` table (validated specs).
* :mod:`~microgait.disturbances.sampling`: the seeded random streams and their draws.
* :mod:`~microgait.disturbances.application`: what a running trial applies and logs.

docs/disturbances.md describes the kinds, the seeding and the monitor's estimate.
"""

from microgait.disturbances.spec import (
    KINDS,
    ConstantSpec,
    Disturbances,
    DisturbanceSpec,
    ImpulseSpec,
    NoiseSpec,
    PayloadSpec,
    load_disturbances,
    parse_disturbances,
)

__all__ = [
    "KINDS",
    "ConstantSpec",
    "DisturbanceSpec",
    "Disturbances",
    "ImpulseSpec",
    "NoiseSpec",
    "PayloadSpec",
    "load_disturbances",
    "parse_disturbances",
]
