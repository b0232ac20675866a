"""Interactive conveniences around a trial: live progress, video, viewer and plots."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import mujoco
import numpy as np

from microgait.errors import ConfigError
from microgait.execution.trial import TrialOptions, TrialResult, TrialRunner
from microgait.planning.gait import GaitParams
from microgait.robots.spec import RobotSpec

#: Video frame size [px] and rate [Hz].
VIDEO_SIZE = (640, 480)
VIDEO_FPS = 30


class _VideoWriter:
    """Headless MP4 rendering with mujoco.Renderer (EGL/OSMesa) and imageio-ffmpeg."""

    def __init__(self, path: Path, model: mujoco.MjModel) -> None:
        os.environ.setdefault("MUJOCO_GL", "egl")
        try:
            import imageio_ffmpeg
        except ImportError:
            raise ConfigError(
                "--video", "needs the video extra: pip install 'microgait[video]'"
            ) from None
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            self.renderer = mujoco.Renderer(model, height=VIDEO_SIZE[1], width=VIDEO_SIZE[0])
        except Exception as error:  # noqa: BLE001 - GL back ends fail in many ways
            raise ConfigError(
                "--video", f"cannot render headless ({error}); try MUJOCO_GL=osmesa"
            ) from None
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
        self.renderer.update_scene(data, camera=self.camera)
        self.writer.send(np.ascontiguousarray(self.renderer.render()))
        self.frames += 1

    def close(self) -> None:
        self.writer.close()
        self.renderer.close()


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
) -> TrialResult:
    """Run a trial for the CLI with the requested outputs."""
    options = TrialOptions(
        wall_time_budget_s=wall_budget_s,
        max_strides=strides,
        progress=_live_progress if live else None,
        record_every=10 if plot else 0,
    )
    runner = TrialRunner(robot, course_seed, gait, condition, options)
    callbacks = []
    writer = None
    viewer = None
    if video is not None:
        writer = _VideoWriter(video, runner.model)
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
        options.frame_callback = lambda m, d: [cb(m, d) for cb in callbacks]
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
    return result
