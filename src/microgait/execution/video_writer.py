"""The video of a trial: headless frames, a text overlay, an H.264 file.

MuJoCo renders each frame offscreen (``mujoco.Renderer``; the headless OpenGL back end
was chosen when microgait was imported, :mod:`microgait._gl`), the render-only geoms of
:mod:`microgait.execution.render_geoms` are added to the frame's scene, then a text
overlay (simulated time, stride, base advance, each gripper's state) is drawn with Pillow,
which imageio (the ``video`` extra) already requires, and imageio-ffmpeg encodes H.264.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from microgait import _gl
from microgait.errors import ConfigError
from microgait.execution.render_geoms import (
    STATE_RGBA,
    RenderGeom,
    add_render_geoms,
    gripper_states,
    reference_geoms,
    state_rgb,
)
from microgait.execution.trial import TrialRunner

#: Video frame size [px] and rate [Hz].
VIDEO_SIZE = (640, 480)
VIDEO_FPS = 30
#: Overlay text size [px], margin [px] and backing box colour (RGBA, 0-255).
OVERLAY_FONT_PX = 15
OVERLAY_MARGIN_PX = 8
_OVERLAY_BOX_RGBA = (0, 0, 0, 150)


class Overlay:
    """Text lines drawn into the top-left corner of a frame over a dark box (Pillow)."""

    def __init__(self) -> None:
        from PIL import Image, ImageDraw, ImageFont

        self._image, self._draw = Image, ImageDraw
        try:
            self.font = ImageFont.load_default(size=OVERLAY_FONT_PX)
        except (TypeError, OSError, ImportError):  # Pillow < 10.1 or no FreeType: bitmap
            self.font = ImageFont.load_default()
        self.line_px = OVERLAY_FONT_PX + 4

    def draw(self, frame: np.ndarray, lines: list[list[tuple[str, tuple[int, ...]]]]) -> np.ndarray:
        """``frame`` (h, w, 3) uint8 with ``lines``: each a list of (text, RGB) pieces."""
        image = self._image.fromarray(frame).convert("RGBA")
        layer = self._image.new("RGBA", image.size, (0, 0, 0, 0))
        draw = self._draw.Draw(layer)
        widths = [sum(draw.textlength(text, font=self.font) for text, _ in line) for line in lines]
        m = OVERLAY_MARGIN_PX
        draw.rectangle(
            [m // 2, m // 2, m + max(widths, default=0) + m // 2, m + self.line_px * len(lines)],
            fill=_OVERLAY_BOX_RGBA,
        )
        for row, line in enumerate(lines):
            x = float(m)
            for text, rgb in line:
                draw.text((x, m + row * self.line_px), text, font=self.font, fill=(*rgb, 255))
                x += draw.textlength(text, font=self.font)
        return np.asarray(self._image.alpha_composite(image, layer).convert("RGB"))


class VideoWriter:
    """Headless MP4 of a trial: mujoco.Renderer, render-only reference geoms and gripper
    markers, a text overlay, imageio-ffmpeg."""

    def __init__(self, path: Path, runner: TrialRunner) -> None:
        try:
            import imageio_ffmpeg

            self.overlay = Overlay()  # Pillow: a dependency of imageio
        except ImportError:
            raise ConfigError(
                "--video", "needs the video extra: pip install 'microgait[video]'"
            ) from None
        model = runner.model
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            self.renderer = mujoco.Renderer(model, height=VIDEO_SIZE[1], width=VIDEO_SIZE[0])
        except Exception as error:  # noqa: BLE001 - GL back ends fail in many ways
            raise ConfigError("--video", _gl.missing_backend_message(error)) from None
        self.runner = runner
        self.index = runner.index
        self.limbs = runner.robot.limb_names
        self.marker_radius_m = runner.robot.gripper.sphere_radius_m * 1.05
        self.reference = reference_geoms(model, runner.data.qpos[0:3])
        self.x_start = float(runner.data.qpos[0])
        self.writer = imageio_ffmpeg.write_frames(
            str(path),
            VIDEO_SIZE,
            fps=VIDEO_FPS,
            codec="libx264",
            macro_block_size=16,
            pix_fmt_out="yuv420p",
        )
        self.writer.send(None)
        self.camera = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "follow")
        self.frames = 0

    def __call__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.writer.send(np.ascontiguousarray(self.frame(data)))
        self.frames += 1

    def frame(self, data: mujoco.MjData) -> np.ndarray:
        """One (h, w, 3) uint8 frame of the trial's current state."""
        self.renderer.update_scene(data, camera=self.camera)
        states = gripper_states(data, self.index)
        markers = [
            RenderGeom(
                mujoco.mjtGeom.mjGEOM_SPHERE,
                np.full(3, self.marker_radius_m),
                data.xpos[body].copy(),
                np.eye(3),
                np.array(STATE_RGBA[state]),
            )
            for body, state in zip(self.index.gripper_body, states)
        ]
        add_render_geoms(self.renderer.scene, self.reference + markers)
        white = (255, 255, 255)
        advance = float(data.qpos[0]) - self.x_start
        status = f"t {data.time:7.2f} s   stride {self.runner.strides + 1}   x {advance:+.2f} m"
        lines: list[list[tuple[str, tuple[int, ...]]]] = [
            [(status, white)],
            [
                piece
                for name, state in zip(self.limbs, states)
                for piece in ((f"{name} ", white), (f"{state.value}   ", state_rgb(state)))
            ],
        ]
        return self.overlay.draw(self.renderer.render(), lines)

    def close(self) -> None:
        self.writer.close()
        self.renderer.close()
