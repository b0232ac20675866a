"""The grippers' proximity readings: a ray along each gripper axis, cast when read.

A MuJoCo rangefinder casts its ray against every geom at every step (16 % of the walking
scene's ``mj_step``). The grasp monitor needs the range only for a stance gripper that has
lost touch, and observers (environments, plots) read it at their own rate, so the scene
keeps a user sensor slot per gripper (``RobotIndex.range_adr``, the rangefinders'
addresses) that MuJoCo leaves alone and :func:`update_ranges` fills on demand with exactly
what the rangefinder computed: the distance from the range site along its +z axis to the
nearest geom outside the gripper's body, or -1 when nothing is hit.
"""

from __future__ import annotations

from collections.abc import Iterable

import mujoco
import numpy as np

from microgait.robots.mjcf import RobotIndex


class GripperRanges:
    """Casts the grippers' proximity rays of one scene.

    Args:
        model: the compiled scene.
        index: its robot's addresses (``range_adr``, the range sites).
        limb_names: the robot's limbs in spec order.
    """

    def __init__(self, model: mujoco.MjModel, index: RobotIndex, limb_names: Iterable[str]) -> None:
        self.model = model
        self.adr = index.range_adr
        self.sites = np.array(
            [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"{n}_range") for n in limb_names],
            dtype=int,
        )
        self.bodies = model.site_bodyid[self.sites].copy()
        self._geom = np.zeros(1, dtype=np.int32)

    def cast(self, data: mujoco.MjData, k: int) -> float:
        """The range of gripper ``k`` in ``data``'s current kinematics [m] (-1: no hit)."""
        site = self.sites[k]
        axis = data.site_xmat[site].reshape(3, 3)[:, 2].copy()
        return float(
            mujoco.mj_ray(
                self.model,
                data,
                data.site_xpos[site],
                axis,
                None,
                1,
                int(self.bodies[k]),
                self._geom,
            )
        )

    def update(self, data: mujoco.MjData, limbs: Iterable[int] | None = None) -> np.ndarray:
        """Cast the rays of ``limbs`` (default: all), write them to their sensordata
        slots and return every slot (n_limbs,) [m]."""
        for k in range(len(self.sites)) if limbs is None else limbs:
            data.sensordata[self.adr[k]] = self.cast(data, k)
        return data.sensordata[self.adr].copy()


def update_ranges(
    model: mujoco.MjModel, data: mujoco.MjData, index: RobotIndex, limb_names: Iterable[str]
) -> np.ndarray:
    """Every gripper's range, written to its sensordata slot (see :class:`GripperRanges`)."""
    return GripperRanges(model, index, limb_names).update(data)
