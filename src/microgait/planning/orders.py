"""Swing orders for any number of limbs, scored by Eq. (2) (the ``opt`` policy's candidates).

Up to :data:`MAX_EXHAUSTIVE_LIMBS` limbs every permutation is scored (24 for a quadruped,
in :func:`~microgait.planning.coordination.all_orders`' enumeration order). Beyond that
the permutations are too many (720 for six limbs), and a **beam search** over the same
score picks the candidates:

* a partial order (a prefix) is scored by its completion: the prefix followed by the
  remaining limbs in spec order, scored as a whole stride by the order scorer (a
  stride's timing, and so each configuration's interval, depends on the whole order);
* level k extends each of the best :data:`BEAM_WIDTH` prefixes of length k - 1 by every
  limb not in it and keeps the best ``BEAM_WIDTH`` of them (ties: generation order,
  which follows the spec order); the last level holds complete orders;
* the robot's canonical gaits (tripod, ripple, wave for a hexapod) are scored with them.

Every complete order scored on the way (the completions and the canonical orders) is a
candidate: the planner tries them by falling score, as it tries the 24 of a quadruped.
For six limbs a beam of 6 scores 6 + 30 + 24 + 18 + 12 + 6 completions and the 3
canonical orders, at most 99 of the 720 permutations, in at most seven batched scorer
calls (orders already scored are not scored again).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from microgait.errors import ConfigError
from microgait.planning.coordination import all_orders, canonical_gaits, canonical_order
from microgait.robots.spec import RobotSpec

#: Limb counts up to which every permutation is scored (4! = 24).
MAX_EXHAUSTIVE_LIMBS = 4
#: Prefixes kept at each level of the beam search.
BEAM_WIDTH = 6

#: A swing order: limb names in swing order.
Order = tuple[str, ...]
#: Scores of many orders, in their order (the order scorer's batched call).
ScoreOrders = Callable[[Sequence[Order]], Sequence[float]]


def _complete(prefix: Order, limbs: Sequence[str]) -> Order:
    """``prefix`` followed by the limbs it lacks, in spec order."""
    return prefix + tuple(l for l in limbs if l not in prefix)


def search_orders(
    limbs: Sequence[str],
    score: ScoreOrders,
    extra: Sequence[Order] = (),
    beam_width: int = BEAM_WIDTH,
) -> dict[Order, float]:
    """Candidate swing orders and their scores (see the module docstring).

    Args:
        limbs: the limb names in spec order.
        score: scores of a list of complete orders (higher is better).
        extra: orders scored besides the search's (the canonical gaits; ignored for an
            exhaustive search, which has them all).
        beam_width: prefixes kept per level.

    Returns:
        Every scored order with its score, in the order first scored (for
        :data:`MAX_EXHAUSTIVE_LIMBS` limbs or fewer: every permutation, enumerated).
    """
    if len(limbs) <= MAX_EXHAUSTIVE_LIMBS:
        orders = all_orders(limbs)
        return dict(zip(orders, score(orders)))
    scored: dict[Order, float] = {}

    def score_new(orders: Sequence[Order]) -> None:
        new = list(dict.fromkeys(o for o in orders if o not in scored))
        if new:
            scored.update(zip(new, score(new)))

    beam: list[Order] = [()]
    for _ in range(len(limbs)):
        prefixes = [p + (l,) for p in beam for l in limbs if l not in p]
        completions = [_complete(p, limbs) for p in prefixes]
        score_new(completions)
        ranked = sorted(range(len(prefixes)), key=lambda i: -scored[completions[i]])
        beam = [prefixes[i] for i in ranked[:beam_width]]
    score_new(list(extra))
    return scored


def canonical_candidates(robot: RobotSpec) -> list[Order]:
    """The orders of the canonical gaits defined for the robot's limb count (those its
    sides fit: a 4-limb robot with three limbs on one side has none)."""
    out = []
    for gait in canonical_gaits(len(robot.limbs)):
        try:
            out.append(canonical_order(robot, gait))
        except ConfigError:
            continue
    return out


def ranked(scores: dict[Order, float]) -> list[Order]:
    """The orders by falling score (stable: ties keep their first-scored order)."""
    return sorted(scores, key=lambda o: -scores[o])
