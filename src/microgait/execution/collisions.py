"""Physical self-collision and rail collision, read from MuJoCo's contact list.

With ``limb_collisions`` the scene's link capsules, motor balls and base box collide
(:mod:`microgait.robots.mjcf`). Some contacts are the task: a gripper on the rail of the
anchor it holds, leaves or is about to grasp. Every other contact ends the trial:

* ``self_collision``: two bodies of the robot (different limbs, or a limb and the base);
* ``rail_collision``: a limb (link, motor ball or gripper) on a handrail other than its
  gripper's own anchors (the one it holds or leaves and the one it targets).

Only touching contacts count (``dist <= 0``): the grippers' detection band (``gap``) lists
contacts a few millimetres short that exert nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from microgait.courses.anchors import Course
from microgait.outcome import FailureReason
from microgait.robots.mjcf import BODY_BIT
from microgait.robots.spec import RobotSpec

#: Owner codes of geoms that are not a limb's.
BASE_OWNER = -1
RAIL_OWNER = -2
OTHER_OWNER = -3


@dataclass(frozen=True)
class Collision:
    """A forbidden contact: ``reason`` (``self_collision`` / ``rail_collision``) and text."""

    reason: FailureReason
    detail: str


class CollisionWatch:
    """Classifies the geoms of a scene once and checks the contact list on demand.

    Args:
        model: the compiled scene.
        robot: its robot (limbs in spec order).
        course: its course (rail geoms are named ``rail_<pair>_<side>``).
    """

    def __init__(self, model: mujoco.MjModel, robot: RobotSpec, course: Course) -> None:
        self.robot = robot
        owner = np.full(model.ngeom, OTHER_OWNER, dtype=int)
        rail_anchor = np.full(model.ngeom, -1, dtype=int)
        body_limb = np.full(model.nbody, OTHER_OWNER, dtype=int)
        base = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "base")
        body_limb[base] = BASE_OWNER
        for k, limb in enumerate(robot.limbs):
            for name in (
                [f"{limb.name}_mount"]
                + [f"{limb.name}_link{i}" for i in range(1, len(limb.joints) + 1)]
                + [f"{limb.name}_gripper"]
            ):
                b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
                if b >= 0:
                    body_limb[b] = k
        for g in range(model.ngeom):
            owner[g] = body_limb[model.geom_bodyid[g]]
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
            if name.startswith("rail_"):
                _, pair, side = name.split("_")
                owner[g] = RAIL_OWNER
                rail_anchor[g] = course.anchor(int(pair), side).id
        self.owner = owner
        self.rail_anchor = rail_anchor
        self.names = [
            mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) for g in range(model.ngeom)
        ]
        #: per limb, the anchor ids whose rails it may touch (set by the trial)
        self.allowed: list[set[int]] = [set() for _ in robot.limbs]
        #: the same as a (n_limbs, n_anchor_ids) table, for the compiled loop's copy of
        #: the check (:func:`microgait.execution._jit_loop.chunk_is_quiet`)
        self.allowed_table = np.zeros(
            (len(robot.limbs), max(int(rail_anchor.max()) + 1, 1)), dtype=bool
        )
        #: whether the body collides at all (``limb_collisions``); else only grippers do
        self.enabled = bool(np.any(model.geom_contype & BODY_BIT))

    def allow(self, limb: int, anchor_ids: set[int]) -> None:
        """The rails limb ``limb`` may touch from now on (held, left, or targeted)."""
        self.allowed[limb] = set(anchor_ids)
        row = self.allowed_table[limb]
        row[:] = False
        for a in anchor_ids:
            if 0 <= a < len(row):  # a rail-less anchor id has no geom to touch
                row[a] = True

    def check(self, data: mujoco.MjData) -> Collision | None:
        """The first forbidden touching contact of ``data``'s contact list, or None."""
        n = data.ncon
        if n == 0:
            return None
        contacts = data.contact
        touching = np.flatnonzero(contacts.dist[:n] <= 0.0)
        if len(touching) == 0:
            return None
        geoms = contacts.geom[:n][touching]
        owners = self.owner[geoms]
        for (g1, g2), (o1, o2) in zip(geoms.tolist(), owners.tolist()):
            if o1 == RAIL_OWNER or o2 == RAIL_OWNER:
                rail, limb, part = (g1, o2, g2) if o1 == RAIL_OWNER else (g2, o1, g1)
                if limb >= 0 and self.rail_anchor[rail] in self.allowed[limb]:
                    continue
                whose = f"limb {self.robot.limbs[limb].name}" if limb >= 0 else "the base"
                return Collision(
                    FailureReason.RAIL_COLLISION,
                    f"{self.names[part]} touched handrail {self.names[rail]} "
                    f"(not an anchor of {whose}) at t={data.time:.3f} s",
                )
            if o1 != o2 and o1 != OTHER_OWNER and o2 != OTHER_OWNER:
                return Collision(
                    FailureReason.SELF_COLLISION,
                    f"{self.names[g1]} touched {self.names[g2]} at t={data.time:.3f} s",
                )
        return None
