"""A trial for the command line: live progress, video, viewer, plots and file outputs.

:func:`run_cli_trial` runs the API's trial with what ``microgait trial`` asked for. The
video is drawn by :mod:`microgait.execution.video_writer` with the render-only geoms of
:mod:`microgait.execution.render_geoms` (their names are re-exported here).
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, cast

import mujoco

from microgait.errors import ConfigError
from microgait.execution.render_geoms import (
    AXIS_LENGTH_M,
    AXIS_RADIUS_M,
    GRID_DROP_M,
    GRID_LINE_HALF_WIDTH_M,
    GRID_MAJOR_EVERY,
    GRID_MARGIN_M,
    GRID_SPACING_M,
    GripperShown,
    RenderGeom,
    add_render_geoms,
    gripper_states,
    reference_geoms,
)
from microgait.execution.trial import TrialResult
from microgait.execution.video_writer import (
    OVERLAY_FONT_PX,
    OVERLAY_MARGIN_PX,
    VIDEO_FPS,
    VIDEO_SIZE,
    Overlay,
    VideoWriter,
)
from microgait.planning.gait import GaitParams
from microgait.planning.stride import StridePlanner
from microgait.robots.spec import RobotSpec

__all__ = [  # the CLI trial and what its callers import from here (re-exported)
    "AXIS_LENGTH_M",
    "AXIS_RADIUS_M",
    "GRID_DROP_M",
    "GRID_LINE_HALF_WIDTH_M",
    "GRID_MAJOR_EVERY",
    "GRID_MARGIN_M",
    "GRID_SPACING_M",
    "OVERLAY_FONT_PX",
    "OVERLAY_MARGIN_PX",
    "VIDEO_FPS",
    "VIDEO_SIZE",
    "GripperShown",
    "Overlay",
    "RenderGeom",
    "VideoWriter",
    "add_render_geoms",
    "gripper_states",
    "reference_geoms",
    "run_cli_trial",
]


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
        writer = VideoWriter(video, runner)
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
