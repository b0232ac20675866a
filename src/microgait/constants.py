"""The defaults that more than one layer reads, each defined once.

Every other module imports these names; ``GaitParams`` (:mod:`microgait.planning.gait`)
is the home of the gait's own defaults.
"""

from __future__ import annotations

#: Distance the base must advance along the course (x) for a successful trial [m].
TRAVERSAL_M = 10.0

#: Default proportional gain of the computed-torque law [1/s^2] (inertia-scaled): stiff
#: enough that the closed chain of four anchored limbs and the base tracks the plan.
DEFAULT_KP_PER_S2 = 1.0e4
#: Default derivative gain [1/s]: over-damped for a limb alone, it damps the ~2 Hz mode of
#: the heavy base on its stance limbs (200 left it oscillating +-10 mm; 1000 chatters).
DEFAULT_KD_PER_S = 600.0

#: Inverse condition number of the limb Jacobian below which a configuration counts as
#: near-singular (the plan modification module's trigger) [-].
DEFAULT_SINGULARITY_THRESHOLD = 0.02
