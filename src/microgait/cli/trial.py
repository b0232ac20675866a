"""The ``trial`` command: one traversal, watched, recorded or exported."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import click

from microgait.cli._common import (
    _check_display,
    _check_output_file,
    _check_series_file,
    _condition_names,
    _LazyHelpOption,
    _parse_set,
    _seed,
    _wall_budget,
    main,
    robot_option,
)
from microgait.errors import ConfigError, KinematicsError


@main.command()
@robot_option
@click.option("--course-seed", required=True, callback=_seed, help="Course seed.")
@click.option(
    "--condition",
    default="baseline",
    show_default=True,
    cls=_LazyHelpOption,
    help_text=lambda: f"Gait condition: {_condition_names()}.",
)
@click.option(
    "--set",
    "overrides",
    multiple=True,
    metavar="KEY=VALUE",
    help="Override a gait parameter (repeatable), e.g. --set stride_length_m=0.4; an "
    "unknown KEY lists the valid ones.",
)
@click.option(
    "--strides",
    type=click.IntRange(min=1),
    default=None,
    help="Stop after N strides (a short traversal) instead of 10 m.",
)
@click.option("--json", "as_json", is_flag=True, help="Print the result as one JSON object.")
@click.option(
    "--video",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Render the trial headless to this MP4 (needs microgait[video]).",
)
@click.option("--view", is_flag=True, help="Open MuJoCo's interactive viewer on the running trial.")
@click.option(
    "--plot",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Write time series (wrench vs feasible-set margin, contacts, base speed) to PNG.",
)
@click.option(
    "--series",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Write the recorded time series (100 Hz) to this .parquet (needs microgait[data]), "
    ".csv or .npz file.",
)
@click.option(
    "--plan-out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Write every executed stride plan (targets, base and swing trajectories, joint "
    "trajectories at 50 Hz) to this JSON file (schema: microgait/schemas/plan.schema.json).",
)
@click.option(
    "--wall-budget",
    type=float,
    callback=_wall_budget,
    default=None,
    help="Wall-time budget [s]; past it the trial ends as timeout.",
)
@click.option("--quiet", "-q", is_flag=True, help="No progress display (shown only on a terminal).")
@click.option(
    "--disturbance",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Apply the disturbances (W_others) of this TOML file's [disturbance] table "
    "(docs/disturbances.md); the result carries their log.",
)
@click.option(
    "--study-seed",
    callback=_seed,
    default="0",
    show_default=True,
    help="Seed of the disturbances' random draws (with the course seed).",
)
def trial(
    robot_name: str,
    course_seed: int,
    condition: str,
    overrides: tuple[str, ...],
    strides: int | None,
    as_json: bool,
    video: Path | None,
    view: bool,
    plot: Path | None,
    series: Path | None,
    plan_out: Path | None,
    wall_budget: float | None,
    quiet: bool,
    disturbance: Path | None,
    study_seed: int,
) -> None:
    """Run one 10 m traversal of ROBOT on the course of COURSE_SEED (--strides N: N strides).

    The same trial as microgait.run_trial() in Python."""
    from microgait import api
    from microgait.execution.session import run_cli_trial
    from microgait.robots import load_robot

    robot = load_robot(robot_name)
    changes = _parse_set(overrides)
    gait = api.gait_params(condition, **changes)
    if view:
        _check_display()
    if series is not None:
        _check_series_file(series)
    for flag, path in (("--plot", plot), ("--video", video), ("--plan-out", plan_out)):
        if path is not None:
            _check_output_file(flag, path)
    disturbed = None
    if disturbance is not None:
        from microgait.disturbances import load_disturbances

        disturbed = load_disturbances(disturbance) or None
    try:
        result = run_cli_trial(
            robot,
            course_seed,
            gait,
            condition,
            strides=strides,
            video=video,
            view=view,
            plot=plot,
            wall_budget_s=wall_budget,
            live=not (as_json or quiet) and sys.stderr.isatty(),
            series=series,
            plan_out=plan_out,
            disturbance=disturbed,
            study_seed=study_seed,
        )
    except KinematicsError as error:  # no start stance: name what the user set
        culprit = next((k for k in ("base_height_m", "stance_length_m") if k in changes), None)
        where = f"gait.{culprit}" if culprit else "--robot"
        raise ConfigError(
            where,
            f"{error} (base height {gait.base_height_m:g} m, stance length "
            f"{gait.stance_length_m:g} m)",
        ) from None
    if as_json:
        click.echo(json.dumps(result.to_dict()))
    else:
        click.echo(result.summary())
