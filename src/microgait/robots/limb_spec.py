"""The spec of one limb: a serial chain of 4 to 8 revolute joints and straight links.

The rules (docs/robots.md):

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
from typing import Annotated

import numpy as np
from pydantic import Field, Strict, model_validator

from microgait.robots.fields import (
    FiniteFloat,
    FrozenModel,
    Length,
    LinearDensity,
    NonNegFloat,
    Side,
    Vec3,
)
from microgait.robots.parts import JointSpec

#: Longest limb name [characters] (it names MuJoCo bodies, joints and sites).
MAX_LIMB_NAME_CHARS = 32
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


class LimbSpec(FrozenModel):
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
