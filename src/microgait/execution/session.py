"""Interactive conveniences around a trial: live progress, video, viewer and plots.

Video: MuJoCo renders each frame offscreen (``mujoco.Renderer``; the headless OpenGL back end
was chosen when microgait was imported, :mod:`microgait._gl`), microgait adds render-only
geoms to the frame's scene (a reference grid under the rails, a travel-axis arrow, and each
gripper as a sphere coloured by its state: the physics model is never touched), then draws a
text overlay (simulated time, stride, base advance, each gripper's state) with Pillow, which
imageio (the ``video`` extra) already requires, and imageio-ffmpeg encodes H.264.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import Any, cast

import mujoco
import numpy as np

from microgait import _gl
from microgait.errors import ConfigError
from microgait.execution.trial import TrialResult, TrialRunner
from microgait.planning.gait import GaitParams
from microgait.planning.stride import StridePlanner
from microgait.robots.mjcf import RobotIndex
from microgait.robots.spec import RobotSpec

#: Video frame size [px] and rate [Hz].
VIDEO_SIZE = (640, 480)
VIDEO_FPS = 30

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
#: Overlay text size [px], margin [px] and backing box colour (RGBA, 0-255).
OVERLAY_FONT_PX = 15
OVERLAY_MARGIN_PX = 8
_OVERLAY_BOX_RGBA = (0, 0, 0, 150)


class GripperShown(Enum):
    """A gripper's state as the video shows it, read from the simulation (adhesion command
    and touch sensor), so it is what the physics does, not what the plan intends."""

    HOLD = "hold"  # adhesion on, touching its rail
    GRASP = "grasp"  # adhesion on, no contact yet
    RELEASE = "release"  # adhesion off, still touching
    SWING = "swing"  # adhesion off, free


#: Colour of each state: the gripper marker (RGBA 0-1) and its overlay text.
_STATE_RGBA: dict[GripperShown, tuple[float, float, float, float]] = {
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


class _Overlay:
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


class _VideoWriter:
    """Headless MP4 of a trial: mujoco.Renderer, render-only reference geoms and gripper
    markers, a text overlay, imageio-ffmpeg."""

    def __init__(self, path: Path, runner: TrialRunner) -> None:
        try:
            import imageio_ffmpeg

            self.overlay = _Overlay()  # Pillow: a dependency of imageio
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
                np.array(_STATE_RGBA[state]),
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
                for piece in ((f"{name} ", white), (f"{state.value}   ", _rgb(state)))
            ],
        ]
        return self.overlay.draw(self.renderer.render(), lines)

    def close(self) -> None:
        self.writer.close()
        self.renderer.close()


def _rgb(state: GripperShown) -> tuple[int, int, int]:
    red, green, blue, _ = _STATE_RGBA[state]
    return round(255 * red), round(255 * green), round(255 * blue)


def _live_progress(distance: float, stride: int, sim_time: float) -> None:
    sys.stderr.write(
        f"\r  distance {distance:6.2f} m   stride {stride:3d}   t_sim {sim_time:7.2f} s"
    )
    sys.stderr.flush()


def run_cli_trial(
    robot: RobotSpec,
    course_seed: int,
    gait: GaitParams,
    condition: str,
    strides: int | None = None,
    video: Path | None = None,
    view: bool = False,
    plot: Path | None = None,
    wall_budget_s: float | None = None,
    live: bool = True,
    series: Path | None = None,
    plan_out: Path | None = None,
    disturbance: Any = None,
    study_seed: int = 0,
) -> TrialResult:
    """Run a trial for the CLI with the requested outputs (and the disturbances W_others of
    ``disturbance``, drawn from ``study_seed``, see :mod:`microgait.disturbances`).

    The trial is :func:`microgait.api.runner_for`'s (the Python API's); it records its
    time series only for ``plot`` or ``series``. ``live`` writes a one-line progress
    display to stderr (the CLI passes it only for a terminal). ``series`` is written by
    suffix (``TrialSeries.save``); ``plan_out`` gets every stride plan the trial started
    (:mod:`microgait.execution.plan_export`).
    """
    from microgait.api import runner_for

    runner = runner_for(
        robot,
        course_seed,
        gait,
        condition,
        strides=strides,
        record=bool(plot or series),
        disturbance=disturbance,
        study_seed=study_seed,
    )
    options = runner.options
    options.wall_time_budget_s = wall_budget_s
    options.progress = _live_progress if live else None
    recorder = None
    if plan_out is not None:
        from microgait.execution.plan_export import PlanRecorder

        recorder = PlanRecorder(runner.planner, clock=lambda: float(runner.data.time))
        runner.planner = cast(StridePlanner, recorder)  # a stand-in: plan() and the rest
    callbacks: list[Callable[[mujoco.MjModel, mujoco.MjData], object]] = []
    writer = None
    viewer = None
    if video is not None:
        writer = _VideoWriter(video, runner)
        callbacks.append(writer)
    if view:
        try:
            import mujoco.viewer

            viewer = mujoco.viewer.launch_passive(runner.model, runner.data)
        except Exception as error:  # noqa: BLE001
            raise ConfigError(
                "--view", f"cannot open the viewer ({error}); is there a display?"
            ) from None
        callbacks.append(lambda m, d: viewer.sync())
    if callbacks:

        def each_frame(model: mujoco.MjModel, data: mujoco.MjData) -> None:
            for callback in callbacks:
                callback(model, data)

        options.frame_callback = each_frame
    try:
        result = runner.run()
    finally:
        if writer is not None:
            writer.close()
        if viewer is not None:
            viewer.close()
        if live:
            sys.stderr.write("\n")
    if plot is not None:
        from microgait.metrics.plots import plot_trial

        plot_trial(runner, result, plot)
    if series is not None:
        runner.series.save(series)
    if plan_out is not None and recorder is not None:
        from microgait.execution.plan_export import plan_document, write_plan

        document = plan_document(
            recorder.strides, robot, course_seed, condition, gait, runner.strides
        )
        write_plan(plan_out, document)
    return result
