"""Gait parameters: every knob of the planner, with units and bounds.

The paper's baseline: opt swing order, 30 % overlap of the shorter swing of each
overlapping pair, stride 0.6 m, maximum base travel speed 0.15 m/s, nominal base height
0.8 m. Parameters the paper does not give a number for carry documented defaults
(docs/decisions.md).
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    Strict,
    ValidationError,
    ValidationInfo,
    field_validator,
)

from microgait.constants import (
    DEFAULT_KD_PER_S,
    DEFAULT_KP_PER_S2,
    DEFAULT_SINGULARITY_THRESHOLD,
)
from microgait.errors import ConfigError
from microgait.planning.gait_conditions import (
    ALL_CONDITIONS,
    CONDITION_LIMB_COUNTS,
    CONDITIONS,
    HEXAPOD_CONDITIONS,
    check_condition,
    condition_applies,
    condition_params,
    conditions_for,
)
from microgait.planning.gait_overrides import parse_set_option

#: Slowest base or swing speed a gait may ask for [m/s]. The planner samples a stride at
#: the planning rate and the trial at 1 kHz, so a stride's arrays grow as 1/speed; at this
#: speed a 0.6 m stride already takes a minute of simulated time.
MIN_SPEED_M_S = 0.01
#: Fastest planning rate [Hz]: the 1 kHz control rate (faster IK samples are never used).
MAX_PLANNING_RATE_HZ = 1000.0
#: Longest release or grasp stage [s] (a stage longer than this cannot fit a trial budget).
MAX_STAGE_TIME_S = 10.0
#: Upper bounds of the gait's lengths, speeds, gains and weights: the largest values a
#: trial still fails plainly at (a planning or grasp failure) instead of overflowing the
#: planner's arithmetic into an ``error`` (1e308 did). Stride, stance and base height [m]
#: are bounded by the 10 m course; swing offsets [m] by a limb's size; the approach preload
#: [m] by a rail's thickness; speeds [m/s]; gains [1/s^2], [1/s]; score weights [-].
MAX_GAIT_LENGTH_M = 10.0
MAX_SWING_OFFSET_M = 1.0
MAX_PRELOAD_M = 0.05
MAX_SPEED_M_S = 10.0
MAX_KP_PER_S2 = 1.0e9
MAX_KD_PER_S = 1.0e6
MAX_SCORE_WEIGHT = 1.0e6

#: The wrench monitor's calibration against simulated detachment (probe sets 1 and 2,
#: 200 probes per robot each, 0.5 s load pulses; docs/wrench.md), for stances of 2 (or
#: fewer), 3 and 4+ engaged grippers: effective patch moment [N m], force and torque
#: deratings [-]; the threshold is the set's boundary [N].
MONITOR_PATCH_MOMENT_NM = (120.0, 120.0, 0.0)
MONITOR_FORCE_DERATING = (0.4, 0.2, 0.8)
MONITOR_TORQUE_DERATING = (0.2, 0.2, 0.3)
MONITOR_THRESHOLD_N = 0.0
#: The monitor's averaging window [s]: the calibration probe's load pulse (0.5 s hold).
MONITOR_WINDOW_S = 0.5
#: The compliant-sharing monitor set (``MonitorSettings.contact_model = "compliant"``,
#: wrench/compliant_set.py), fitted on probe sets 1, 2, 6 and 7 (docs/wrench.md): an
#: engaged gripper's effective friction [-], tipping moment capacity [N m] and torsion
#: arm [m] (torsion capacity per newton of normal force; its pull limit is the robot's
#: 260 N), and the limbs' rotational over tangential [m^2] and normal over tangential [-]
#: stiffness that share the load.
MONITOR_FRICTION = 0.4
MONITOR_TIPPING_MOMENT_NM = 50.0
MONITOR_TORSION_ARM_M = 0.05
MONITOR_MOMENT_STIFFNESS_M2 = 0.01
MONITOR_NORMAL_STIFFNESS_RATIO = 5.0

# Numbers are strict: a bool or a string ("0.5") is a wrong type, not a number.
PositiveFloat = Annotated[float, Strict(), Field(gt=0.0, allow_inf_nan=False)]
NonNegFloat = Annotated[float, Strict(), Field(ge=0.0, allow_inf_nan=False)]
Fraction = Annotated[float, Strict(), Field(ge=0.0, le=1.0, allow_inf_nan=False)]
Derating = Annotated[float, Strict(), Field(gt=0.0, le=1.0, allow_inf_nan=False)]
MomentNm = Annotated[float, Strict(), Field(ge=0.0, le=1000.0, allow_inf_nan=False)]
#: One value per stance size: 2 (or fewer), 3, 4 or more engaged grippers.
PerGraspCount = tuple[MomentNm, MomentNm, MomentNm]
PerGraspDerating = tuple[Derating, Derating, Derating]
StageTime = Annotated[float, Strict(), Field(gt=0.0, le=MAX_STAGE_TIME_S, allow_inf_nan=False)]
GaitLength = Annotated[float, Strict(), Field(gt=0.0, le=MAX_GAIT_LENGTH_M, allow_inf_nan=False)]
SwingOffset = Annotated[float, Strict(), Field(ge=0.0, le=MAX_SWING_OFFSET_M, allow_inf_nan=False)]
Speed = Annotated[float, Strict(), Field(gt=0.0, le=MAX_SPEED_M_S, allow_inf_nan=False)]
ScoreWeight = Annotated[float, Strict(), Field(ge=0.0, le=MAX_SCORE_WEIGHT, allow_inf_nan=False)]

SwingOrderPolicy = Literal["opt", "amble", "trot", "tripod", "ripple", "wave"]


class GaitParams(BaseModel):
    """All gait parameters of one trial."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    swing_order: SwingOrderPolicy = "opt"
    """Swing-order policy: opt (best contact configuration score), the quadruped gaits
    amble and trot, the hexapod gaits tripod, ripple and wave (planning/coordination.py)."""
    overlap: Literal["opt"] | Fraction = 0.3
    """Phase overlap of consecutive swings of an overlap group (pairs (1-2), (3-4), ...;
    tripod: triples; wave: none) as a fraction of the shorter swing, or opt."""
    max_overlap: Fraction = 0.5
    """Largest overlap the opt policy may choose [-]."""
    stride_length_m: GaitLength = 0.6
    """Prescribed stride length [m]."""
    max_base_speed_m_s: Speed = 0.15
    """Maximum base travel speed [m/s] (the trapezoid's cruise speed cap)."""
    base_height_m: GaitLength = 0.8
    """Nominal base height: clearance of the base frame from the contact plane [m]."""
    grasp_yaw: Literal["anchor", "free"] = "anchor"
    """Grasp orientation: "anchor" aligns the gripper with the anchor's 6D frame (a half
    turn about the normal allowed); "free" picks the rotation about the normal from the
    hip direction (the older behaviour)."""
    limb_collisions: Annotated[bool, Strict()] = True
    """Limbs, base and rails collide physically in MuJoCo; a contact between bodies that
    should not touch ends the trial (``self_collision``, ``rail_collision``). False: only
    grippers touch rails and self-collision is a planner check only (the older model)."""
    stance_length_m: GaitLength = 0.9
    """Distance between hind and front anchors of the start stance [m]."""
    base_blend_fraction: Annotated[float, Strict(), Field(gt=0.0, le=0.5)] = 0.3
    """Duration of each polynomial blend of the base trapezoid, as a fraction of the stride."""
    swing_speed_limit_m_s: Speed = 1.0
    """Peak end-effector speed allowed during a swing [m/s]."""
    swing_clearance_m: Annotated[
        float, Strict(), Field(gt=0.0, le=MAX_SWING_OFFSET_M, allow_inf_nan=False)
    ] = 0.05
    """Normal retreat / approach distance and transit offset along the contact z-axis [m]."""
    transit_lift_m: SwingOffset = 0.05
    """Extra mid-transit lift along the interpolated contact z-axis [m] (0 at both ends)."""
    release_time_s: StageTime = 0.2
    """Duration of the release stage sigma_1 [s]."""
    grasp_time_s: StageTime = 0.2
    """Duration of the grasp stage sigma_5 [s]."""
    approach_preload_m: Annotated[
        float, Strict(), Field(ge=0.0, le=MAX_PRELOAD_M, allow_inf_nan=False)
    ] = 0.003
    """Depth into the rail at which the normal approach ends [m] (engages the adhesion)."""
    singularity_threshold: Annotated[
        float, Strict(), Field(gt=0.0, le=1.0, allow_inf_nan=False)
    ] = DEFAULT_SINGULARITY_THRESHOLD
    """Inverse condition number below which a key-stage configuration is near-singular."""
    self_collision_margin_m: Annotated[
        float, Strict(), Field(ge=-0.2, le=0.5, allow_inf_nan=False)
    ] = 0.01
    """Minimum clearance between limb (and base) capsules along a planned stride [m]: the
    planner's self-collision predictor. Negative: the predictor accepts overlaps up to
    that depth, so the physics decides (to study the predictor)."""
    repair_radius_m: Annotated[float, Strict(), Field(ge=0.0, le=2.0, allow_inf_nan=False)] = 0.15
    """Plan modification: how far from a limb's nominal target point (its anchor's x plus
    the stride length) an alternative target anchor may lie along the course [m]. 0.15 m
    is half the nominal pair spacing: the tolerance the nominal target itself has, so a
    refined target keeps the prescribed stride length as well as the nominal one does."""
    repair_triggers: Literal["key_stage", "any"] = "key_stage"
    """What triggers the plan modification's target refinement: "key_stage" (key-stage IK
    failure or near-singularity, as the method states) or "any" (also rail clearance,
    branch switches and predicted self-collision; the older, wider repair)."""
    planning_rate_hz: Annotated[
        float, Strict(), Field(gt=0.0, le=MAX_PLANNING_RATE_HZ, allow_inf_nan=False)
    ] = 50.0
    """Rate of whole-body IK samples, interpolated to the 1 kHz controller [Hz]."""
    kp_per_s2: Annotated[float, Strict(), Field(gt=0.0, le=MAX_KP_PER_S2, allow_inf_nan=False)] = (
        DEFAULT_KP_PER_S2
    )
    """Computed-torque proportional gain (inertia-scaled) [1/s^2]."""
    kd_per_s: Annotated[float, Strict(), Field(gt=0.0, le=MAX_KD_PER_S, allow_inf_nan=False)] = (
        DEFAULT_KD_PER_S
    )
    """Computed-torque derivative gain (inertia-scaled) [1/s]."""
    monitor_contact_model: Literal["compliant", "gripper", "point"] = "compliant"
    """The wrench monitor's feasible set (docs/wrench.md): "compliant" (the load follows
    the stance limbs' stiffness and every engaged gripper stays within its own capacity;
    calibrated against simulated detachment, ``microgait probe-monitor``), "gripper"
    (point contacts plus each engaged gripper's patch moment, derated for load sharing;
    the earlier calibration) or "point" (the score's point-contact set)."""
    monitor_friction: Annotated[float, Strict(), Field(gt=0.0, le=5.0, allow_inf_nan=False)] = (
        MONITOR_FRICTION
    )
    """Compliant model: an engaged gripper's effective friction coefficient [-]."""
    monitor_tipping_moment_nm: Annotated[
        float, Strict(), Field(ge=0.0, le=10000.0, allow_inf_nan=False)
    ] = MONITOR_TIPPING_MOMENT_NM
    """Compliant model: an engaged gripper's tipping-moment capacity [N m] (an effective
    value for the probe's 0.5 s pulse, docs/wrench.md)."""
    monitor_torsion_arm_m: Annotated[
        float, Strict(), Field(ge=0.0, le=1.0, allow_inf_nan=False)
    ] = MONITOR_TORSION_ARM_M
    """Compliant model: torsion capacity per newton of (grasp + normal) force [m]."""
    monitor_moment_stiffness_m2: Annotated[
        float, Strict(), Field(gt=0.0, le=10.0, allow_inf_nan=False)
    ] = MONITOR_MOMENT_STIFFNESS_M2
    """Compliant model: the limbs' rotational over tangential stiffness [m^2]."""
    monitor_normal_stiffness_ratio: Annotated[
        float, Strict(), Field(gt=0.0, le=1000.0, allow_inf_nan=False)
    ] = MONITOR_NORMAL_STIFFNESS_RATIO
    """Compliant model: the limbs' normal over tangential stiffness [-]."""
    monitor_patch_moment_nm: PerGraspCount = MONITOR_PATCH_MOMENT_NM
    """Effective moment capacity of an engaged gripper's patch in the monitor's set, for
    stances of 2 (or fewer), 3 and 4+ engaged grippers [N m]."""
    monitor_force_derating: PerGraspDerating = MONITOR_FORCE_DERATING
    """Load-sharing derating of the monitor's set in force, for 2, 3 and 4+ grasps [-]."""
    monitor_torque_derating: PerGraspDerating = MONITOR_TORQUE_DERATING
    """Load-sharing derating of the monitor's set in torque, for 2, 3 and 4+ grasps [-]."""
    monitor_window_s: Annotated[float, Strict(), Field(ge=0.001, le=5.0, allow_inf_nan=False)] = (
        MONITOR_WINDOW_S
    )
    """Averaging window of the motion wrench the monitor checks [s]: the momentum change
    over it. The probe's load pulse (0.5 s) is the timescale its calibration holds for;
    the whole-body wrench metric keeps the paper's 0.1 s."""
    wrench_residual_threshold_n: Annotated[
        float, Strict(), Field(ge=-1000.0, le=10000.0, allow_inf_nan=False)
    ] = MONITOR_THRESHOLD_N
    """Stability threshold of the monitor: the trial stops when the motion-induced wrench
    lies farther than this outside the monitor's feasible set (residual, normalized wrench
    space) [N]; negative: it must lie at least that deep inside."""
    score_w_a: ScoreWeight = 1.0 / 3.0
    score_w_s: ScoreWeight = 1.0 / 3.0
    score_w_b: ScoreWeight = 1.0 / 3.0
    """Weights of the score's three terms, Eq. (2) [-] (at least one > 0)."""
    score_dx_m: Annotated[float, Strict(), Field(ge=0.0, le=1.0, allow_inf_nan=False)] = 0.01
    score_dtheta_rad: Annotated[float, Strict(), Field(ge=0.0, le=math.pi, allow_inf_nan=False)] = (
        0.01
    )

    @field_validator("overlap", mode="before")
    @classmethod
    def _overlap(cls, value: Any) -> Any:
        if isinstance(value, str) and value != "opt":  # strict: "0.5" is text, not a number
            raise ValueError(f"must be 'opt' or a fraction in [0, 1] (a number), got {value!r}")
        return value

    @field_validator("score_w_b")
    @classmethod
    def _some_score_weight(cls, value: float, info: ValidationInfo) -> float:
        if value == 0.0 and info.data.get("score_w_a") == 0.0 and info.data.get("score_w_s") == 0.0:
            raise ValueError("score_w_a, score_w_s and score_w_b are all 0: one must be > 0")
        return value

    @field_validator("max_base_speed_m_s", "swing_speed_limit_m_s")
    @classmethod
    def _not_too_slow(cls, value: float) -> float:
        if value < MIN_SPEED_M_S:
            raise ValueError(f"must be at least {MIN_SPEED_M_S} m/s, got {value}")
        return value

    def to_dict(self) -> dict[str, Any]:
        return self.model_dump(mode="json")


def gait_from_dict(data: dict[str, Any], field_prefix: str = "gait") -> GaitParams:
    """Validate gait parameters, raising ConfigError naming the field."""
    try:
        return GaitParams.model_validate(data)
    except ValidationError as error:
        first = error.errors()[0]
        loc = str(first["loc"][0]) if first["loc"] else ""  # the field (not a union member)
        message = "unknown parameter" if first["type"] == "extra_forbidden" else first["msg"]
        message = message.removeprefix("Value error, ")
        raise ConfigError(f"{field_prefix}.{loc}" if loc else field_prefix, message) from None


__all__ = [
    "ALL_CONDITIONS",
    "CONDITIONS",
    "CONDITION_LIMB_COUNTS",
    "HEXAPOD_CONDITIONS",
    "GaitParams",
    "check_condition",
    "condition_applies",
    "condition_params",
    "conditions_for",
    "gait_from_dict",
    "parse_set_option",
]
