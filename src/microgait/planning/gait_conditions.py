"""The study's named gait conditions: each is one change from the baseline (methods.tex),
with the limb counts it applies to (quadruped and hexapod swing orders)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from microgait.errors import ConfigError

if TYPE_CHECKING:
    from microgait.planning.gait import GaitParams

#: The study's gait conditions, each one change from the baseline (methods.tex).
CONDITIONS: dict[str, dict[str, Any]] = {
    "baseline": {},
    "amble": {"swing_order": "amble"},
    "trot": {"swing_order": "trot"},
    "overlap-opt": {"overlap": "opt"},
    "overlap-50": {"overlap": 0.5},
    "stride-short": {"stride_length_m": 0.3},
    "speed-slow": {"max_base_speed_m_s": 0.10},
    "posture-low": {"base_height_m": 0.6},
}


#: Conditions of the canonical hexapod gaits, one change from the baseline each (six-limb
#: robots; not in CONDITIONS, so a study's default conditions stay the paper's eight).
HEXAPOD_CONDITIONS: dict[str, dict[str, Any]] = {
    "tripod": {"swing_order": "tripod"},
    "ripple": {"swing_order": "ripple"},
    "wave": {"swing_order": "wave"},
}
#: Every named condition.
ALL_CONDITIONS: dict[str, dict[str, Any]] = CONDITIONS | HEXAPOD_CONDITIONS
#: The limb counts a condition applies to; a condition not listed applies to any robot
#: (its changes need no particular limbs). amble and trot are quadruped orders (two limbs
#: a side), tripod, ripple and wave hexapod orders (three a side).
CONDITION_LIMB_COUNTS: dict[str, tuple[int, ...]] = {
    "amble": (4,),
    "trot": (4,),
    "tripod": (6,),
    "ripple": (6,),
    "wave": (6,),
}


def condition_applies(name: str, n_limbs: int) -> bool:
    """Whether condition ``name`` is defined for a robot of ``n_limbs`` limbs."""
    counts = CONDITION_LIMB_COUNTS.get(name)
    return counts is None or n_limbs in counts


def conditions_for(n_limbs: int) -> dict[str, dict[str, Any]]:
    """The named conditions that apply to a robot of ``n_limbs`` limbs (a fresh copy)."""
    return {
        name: dict(changes)
        for name, changes in ALL_CONDITIONS.items()
        if condition_applies(name, n_limbs)
    }


def check_condition(name: str, n_limbs: int, robot: str = "the robot") -> None:
    """Refuse a condition that does not apply to a robot of ``n_limbs`` limbs.

    Raises:
        ConfigError: (field ``condition``) naming the limb counts it applies to and the
            conditions that do apply; also for an unknown name.
    """
    if name not in ALL_CONDITIONS:
        raise ConfigError(
            "condition", f"unknown condition {name!r} (one of {', '.join(ALL_CONDITIONS)})"
        )
    if not condition_applies(name, n_limbs):
        counts = " or ".join(str(n) for n in CONDITION_LIMB_COUNTS[name])
        raise ConfigError(
            "condition",
            f"{name} applies to {counts}-limb robots; {robot} has {n_limbs} limbs "
            f"(its conditions: {', '.join(conditions_for(n_limbs))})",
        )


def condition_params(name: str, overrides: dict[str, Any] | None = None) -> GaitParams:
    """Gait parameters of a named condition, with optional overrides (``--set``)."""
    if name not in ALL_CONDITIONS:
        raise ConfigError(
            "condition", f"unknown condition {name!r} (one of {', '.join(ALL_CONDITIONS)})"
        )
    from microgait.planning.gait import gait_from_dict  # gait.py re-exports this module

    return gait_from_dict({**ALL_CONDITIONS[name], **(overrides or {})})
