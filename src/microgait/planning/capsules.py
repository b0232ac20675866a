"""The capsule model of a robot's limbs, which the self-collision checker tests.

The MuJoCo scene collides grippers with handrails only, so limb-limb and limb-base
contacts along a planned motion must be caught here, geometrically. Each limb is a
chain of capsules (a capsule is a segment swept by a ball; a ball is a capsule of zero
length) and the base is its box:

=============  ==========================  ==========================================
name           segment                     radius
=============  ==========================  ==========================================
``X.hip``      hip (ball)                  0.8 x max motor radius of joints 1-2
``X.link1``    hip -> knee                 ``link_radius_m``
``X.knee``     knee (ball)                 0.8 x motor radius of joint 3
``X.link2``    knee -> wrist centre        ``link_radius_m``
``X.wrist``    wrist centre (ball)         0.8 x max motor radius of joints 4-6
``X.link3``    wrist -> end-effector       0.6 x ``link_radius_m``
``X.gripper``  end-effector centre (ball)  ``gripper.sphere_radius_m``
``base``       box ``base.size_m`` centred at the base origin, axes = base frame
=============  ==========================  ==========================================

The radii are those of the visual geoms of :mod:`microgait.robots.mjcf_limb` (link 3 is
thinner, motor balls are drawn at 0.8 x the actuator's inertia sphere). A motor ball
no larger than a link capsule ending at the same point lies inside that capsule and is
left out.

Chain points are the hip, then each link's end (the end-effector last): for the paper's
layout :data:`~microgait.kinematics.limb.HIP`, ``KNEE``, ``WRIST`` and ``EE``.
"""

from __future__ import annotations

from dataclasses import dataclass

from microgait.robots.limb_spec import LimbSpec
from microgait.robots.spec import RobotSpec

#: Link 3 capsule radius as a fraction of ``link_radius_m`` (as in the MJCF).
LINK3_RADIUS_FACTOR = 0.6
#: Motor ball radius as a fraction of ``JointSpec.motor_radius_m`` (the MJCF visual).
MOTOR_BALL_FACTOR = 0.8
#: Fraction of link 1 (from the hip) that is exempt from the base check.
LINK1_BASE_EXEMPT_FRACTION = 0.5


@dataclass(frozen=True)
class Capsule:
    """One capsule of the limb model.

    Attributes:
        name: ``"<limb>.<part>"``, e.g. ``"LF.link2"``.
        limb_index: index of the limb in ``robot.limbs``.
        start: chain point of the segment start (:data:`HIP` ... :data:`EE`).
        end: chain point of the segment end (``end == start`` for a ball).
        radius_m: capsule radius [m].
        base_from: fraction of the segment (from ``start``) beyond which it is checked
            against the base box; None: not checked against the base.
    """

    name: str
    limb_index: int
    start: int
    end: int
    radius_m: float
    base_from: float | None

    @property
    def is_ball(self) -> bool:
        return self.start == self.end


def _limb_parts(
    robot: RobotSpec, limb: LimbSpec
) -> list[tuple[str, int, int, float, float | None]]:
    """(name, start point, end point, radius, base_from) of a limb's capsules, proximal
    to distal: a ball at each joint point (the largest motor there), a capsule along each
    link (the last one thinner), the gripper ball at the end-effector.

    Chain points are the hip (0), then each link's end (the end-effector last); for the
    paper's layout they are :data:`HIP`, :data:`KNEE`, :data:`WRIST`, :data:`EE` and the
    parts those of the module docstring's table. Balls at other joint points are named
    ``joint<i>`` after their first joint, links ``link<i>``.
    """
    motor = [MOTOR_BALL_FACTOR * j.motor_radius_m for j in limb.joints]
    n_links = len(limb.link_lengths_m)
    # the joints at each chain point before the end-effector (1-based)
    groups: list[list[int]] = [[]]
    carriers = set(limb.link_carriers)
    for i in range(1, len(limb.joints) + 1):
        groups[-1].append(i)
        if i in carriers and i < len(limb.joints):
            groups.append([])
    names = {0: "hip", n_links - 1: "wrist"} | ({1: "knee"} if n_links == 3 else {})
    parts: list[tuple[str, int, int, float, float | None]] = []
    for point, group in enumerate(groups):
        ball = max(motor[i - 1] for i in group)
        parts.append(
            (names.get(point, f"joint{group[0]}"), point, point, ball, None if point == 0 else 0.0)
        )
        last = point == n_links - 1
        parts.append(
            (
                f"link{point + 1}",
                point,
                point + 1,
                LINK3_RADIUS_FACTOR * limb.link_radius_m if last else limb.link_radius_m,
                LINK1_BASE_EXEMPT_FRACTION if point == 0 else 0.0,
            )
        )
    parts.append(("gripper", n_links, n_links, robot.gripper.sphere_radius_m, 0.0))
    return parts


def robot_capsules(robot: RobotSpec, include_motor_balls: bool = True) -> tuple[Capsule, ...]:
    """The capsule model of every limb (see the module docstring for the table).

    Args:
        robot: the robot.
        include_motor_balls: add the hip, knee and wrist motor balls (each only where
            it is larger than the link capsules ending at its point).

    Returns:
        Capsules, limb by limb in ``robot.limbs`` order, proximal to distal.
    """
    out: list[Capsule] = []
    for index, limb in enumerate(robot.limbs):
        r_link = limb.link_radius_m
        for part, start, end, radius, base_from in _limb_parts(robot, limb):
            is_motor_ball = start == end and part != "gripper"
            if is_motor_ball and (not include_motor_balls or radius <= r_link):
                continue  # absent, or inside the link capsules that end here
            out.append(Capsule(f"{limb.name}.{part}", index, start, end, radius, base_from))
    return tuple(out)
