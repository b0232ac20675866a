"""``render_mode="rgb_array"``: the frames of ``microgait trial --video``.

The frame is drawn by :meth:`microgait.execution.video_writer.VideoWriter.frame` itself (the
follow camera, the reference grid, the gripper markers coloured by state and the text
overlay); :class:`EnvFrames` only sets up what that method reads, without opening an MP4
writer. (A frame drawer factored out of ``session.py`` would make this a plain call.)
"""

from __future__ import annotations

from typing import Protocol

import mujoco
import numpy as np

from microgait import _gl
from microgait.errors import ConfigError
from microgait.execution.render_geoms import reference_geoms
from microgait.execution.video_writer import VIDEO_SIZE, Overlay, VideoWriter
from microgait.robots.mjcf import RobotIndex
from microgait.robots.spec import RobotSpec


class StrideCount(Protocol):
    """What the overlay reads of its trial: the strides done."""

    strides: int


class EnvFrames(VideoWriter):
    """``VideoWriter``'s frames of one environment's world, no video file.

    Args:
        model, data: the world to draw.
        index, robot: its robot.
        counter: gives the stride count the overlay shows (``counter.strides``).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        index: RobotIndex,
        robot: RobotSpec,
        counter: StrideCount,
    ) -> None:
        try:
            self.overlay = Overlay()
        except ImportError:
            raise ConfigError(
                "render_mode", "needs Pillow: pip install 'microgait[video]'"
            ) from None
        try:
            self.renderer = mujoco.Renderer(model, height=VIDEO_SIZE[1], width=VIDEO_SIZE[0])
        except Exception as error:  # noqa: BLE001 - GL back ends fail in many ways
            raise ConfigError("render_mode", _gl.missing_backend_message(error)) from None
        self.runner = counter  # type: ignore[assignment]  # frame() reads .strides only
        self.index, self.limbs = index, robot.limb_names
        self.marker_radius_m = robot.gripper.sphere_radius_m * 1.05
        self.reference = reference_geoms(model, data.qpos[0:3])
        self.x_start = float(data.qpos[0])
        self.camera = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "follow")
        self.frames = 0

    def __call__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        raise TypeError("EnvFrames draws frames (frame(data)); it writes no video")

    def close(self) -> None:
        self.renderer.close()


def frame_of(frames: EnvFrames, data: mujoco.MjData) -> np.ndarray:
    """(h, w, 3) uint8: the current frame."""
    return np.ascontiguousarray(frames.frame(data))
