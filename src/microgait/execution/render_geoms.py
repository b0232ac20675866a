"""What a video frame shows beyond the physics: render-only geoms and the gripper states.

A reference grid under the rails, a travel-axis arrow, and each gripper as a sphere
coloured by its state (:class:`GripperShown`, read from the simulation) are appended to a
frame's ``mjvScene`` after ``update_scene``: the physics model is never touched.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import mujoco
import numpy as np

from microgait.robots.mjcf import RobotIndex

#: Reference grid: line spacing [m], every how many lines one is a major (1 m) line, half
#: width of a line [m], how far it reaches past the course [m], and how far it lies below
#: the lowest rail [m].
GRID_SPACING_M = 0.5
GRID_MAJOR_EVERY = 2
GRID_LINE_HALF_WIDTH_M = 0.004
GRID_MARGIN_M = 1.0
GRID_DROP_M = 0.15
_GRID_MINOR_RGBA = (0.3, 0.32, 0.36, 1.0)
_GRID_MAJOR_RGBA = (0.55, 0.58, 0.64, 1.0)
#: The travel-axis arrow (+x, the course direction): length [m], shaft radius [m], colour.
AXIS_LENGTH_M = 1.0
AXIS_RADIUS_M = 0.015
_AXIS_RGBA = (0.85, 0.2, 0.2, 1.0)


class GripperShown(Enum):
    """A gripper's state as the video shows it, read from the simulation (adhesion command
    and touch sensor), so it is what the physics does, not what the plan intends."""

    HOLD = "hold"  # adhesion on, touching its rail
    GRASP = "grasp"  # adhesion on, no contact yet
    RELEASE = "release"  # adhesion off, still touching
    SWING = "swing"  # adhesion off, free


#: Colour of each state: the gripper marker (RGBA 0-1) and its overlay text.
STATE_RGBA: dict[GripperShown, tuple[float, float, float, float]] = {
    GripperShown.HOLD: (0.2, 0.8, 0.3, 1.0),
    GripperShown.GRASP: (0.95, 0.85, 0.2, 1.0),
    GripperShown.RELEASE: (0.95, 0.5, 0.1, 1.0),
    GripperShown.SWING: (0.35, 0.65, 1.0, 1.0),
}


def gripper_states(data: mujoco.MjData, index: RobotIndex) -> list[GripperShown]:
    """Each limb's :class:`GripperShown`, limbs in spec order."""
    states = []
    for k in range(index.n_limbs):
        gripping = data.ctrl[index.adhesion[k]] > 0.0
        touching = data.sensordata[index.touch_adr[k]] > 0.0
        if gripping:
            states.append(GripperShown.HOLD if touching else GripperShown.GRASP)
        else:
            states.append(GripperShown.RELEASE if touching else GripperShown.SWING)
    return states


@dataclass(frozen=True)
class RenderGeom:
    """A geom drawn into a frame's scene only: type, size (3,), position (3,), rotation
    (3, 3) [m, world frame], colour (4,)."""

    type: mujoco.mjtGeom
    size: np.ndarray
    pos: np.ndarray
    mat: np.ndarray
    rgba: np.ndarray


def reference_geoms(model: mujoco.MjModel, base_position: np.ndarray) -> list[RenderGeom]:
    """A grid of thin bars under the course and an arrow along +x from the origin.

    The grid spans the world body's geoms (the rails: their model poses are world poses)
    plus GRID_MARGIN_M and lies GRID_DROP_M below the lowest of them; without a course, a
    4 m square 2 m under ``base_position`` (3,) [m].
    """
    world = np.flatnonzero(model.geom_bodyid == 0)
    if world.size:
        low = model.geom_pos[world] - model.geom_rbound[world, None]
        high = model.geom_pos[world] + model.geom_rbound[world, None]
        lo, hi = low.min(axis=0) - GRID_MARGIN_M, high.max(axis=0) + GRID_MARGIN_M
        z = low[:, 2].min() - GRID_DROP_M
    else:
        lo, hi = base_position - 2.0, base_position + 2.0
        z = lo[2]
    xs = np.arange(np.floor(lo[0]), np.ceil(hi[0]) + 1e-9, GRID_SPACING_M)
    ys = np.arange(np.floor(lo[1]), np.ceil(hi[1]) + 1e-9, GRID_SPACING_M)
    w = GRID_LINE_HALF_WIDTH_M
    eye = np.eye(3)
    geoms = []

    def colour(value: float) -> np.ndarray:
        major = abs(value / GRID_SPACING_M) % GRID_MAJOR_EVERY < 1e-6
        return np.array(_GRID_MAJOR_RGBA if major else _GRID_MINOR_RGBA)

    half_x, half_y = (xs[-1] - xs[0]) / 2.0, (ys[-1] - ys[0]) / 2.0
    centre_x, centre_y = (xs[-1] + xs[0]) / 2.0, (ys[-1] + ys[0]) / 2.0
    box = mujoco.mjtGeom.mjGEOM_BOX
    for y in ys:
        geoms.append(
            RenderGeom(box, np.array([half_x, w, w]), np.array([centre_x, y, z]), eye, colour(y))
        )
    for x in xs:
        geoms.append(
            RenderGeom(box, np.array([w, half_y, w]), np.array([x, centre_y, z]), eye, colour(x))
        )
    # mjGEOM_ARROW points along its frame's z: rotate z onto +x
    to_x = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
    geoms.append(
        RenderGeom(
            mujoco.mjtGeom.mjGEOM_ARROW,
            np.array([AXIS_RADIUS_M, AXIS_RADIUS_M, AXIS_LENGTH_M]),
            np.array([0.0, 0.0, z + 2.0 * w]),
            to_x,
            np.array(_AXIS_RGBA),
        )
    )
    return geoms


def add_render_geoms(scene: mujoco.MjvScene, geoms: list[RenderGeom]) -> None:
    """Append ``geoms`` to a scene already updated for this frame (as many as fit)."""
    for geom in geoms:
        if scene.ngeom >= scene.maxgeom:
            return
        mujoco.mjv_initGeom(
            scene.geoms[scene.ngeom],
            geom.type,
            geom.size,
            geom.pos,
            geom.mat.ravel(),
            geom.rgba.astype(np.float32),
        )
        scene.ngeom += 1


def state_rgb(state: GripperShown) -> tuple[int, int, int]:
    """The overlay text colour of a gripper state (RGB, 0-255): its marker's colour."""
    red, green, blue, _ = STATE_RGBA[state]
    return round(255 * red), round(255 * green), round(255 * blue)
