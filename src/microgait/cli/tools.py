"""Measurement tools: ``bench`` (performance) and ``probe-monitor`` (the monitor's calibration)."""

from __future__ import annotations

import json
import time
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING

import click

from microgait.cli._common import (
    _check_writable,
    _parse_set,
    _seed,
    main,
)
from microgait.errors import ConfigError

if TYPE_CHECKING:
    from microgait.robots.spec import RobotSpec


def _robot_option(flag: str, value: str) -> RobotSpec:
    """A robot named on the command line: any built-in (``ALL_BUILTIN_ROBOTS``) or a robot
    TOML file; an unknown name or a bad file is a one-line error naming ``flag``."""
    from microgait.robots import load_robot

    try:
        return load_robot(value)
    except ConfigError as error:
        raise ConfigError(flag, error.message if error.field == "robot" else str(error)) from None


@main.command()
@click.option(
    "--robot",
    "robot_name",
    default="ypp",
    show_default=True,
    help="Robot to measure: a built-in (ypp, rpp, hex6, ypp7) or a robot TOML file.",
)
@click.option(
    "--repeats",
    type=click.IntRange(min=1),
    default=3,
    show_default=True,
    help="Repeats per figure.",
)
@click.option("--no-parallel", is_flag=True, help="Skip the 2-worker efficiency measurement.")
@click.option(
    "--memory-trials",
    type=click.IntRange(min=0),
    default=30,
    show_default=True,
    help="Trials of the memory-growth measurement (0 or < 4 skips it).",
)
@click.option(
    "--study",
    "with_study",
    is_flag=True,
    help="Also time a 2-worker study of 20 10 m trials (study_floor_ratio; minutes).",
)
@click.option("--json", "as_json", is_flag=True, help="Print the figures as one JSON object.")
def bench(
    robot_name: str,
    repeats: int,
    no_parallel: bool,
    memory_trials: int,
    with_study: bool,
    as_json: bool,
) -> None:
    """Measure step costs, planning time, throughput and memory (see docs/performance.md).

    A line per stage goes to stderr (with the elapsed time), so logs show progress."""
    from microgait.bench import format_bench, run_bench

    _robot_option("--robot", robot_name)
    start = time.perf_counter()

    def log(line: str) -> None:
        click.echo(f"[{time.perf_counter() - start:6.0f} s] {line}", err=True)

    result = run_bench(
        robot_name,
        repeats,
        parallel=not no_parallel,
        memory_trials=memory_trials,
        study=with_study,
        log=log,
    )
    click.echo(json.dumps(result) if as_json else format_bench(result))


@main.command("probe-monitor")
@click.option(
    "--probes",
    type=click.IntRange(min=1, max=100_000),
    default=200,
    show_default=True,
    help="Number of probes (random stances and loads).",
)
@click.option(
    "--seed",
    callback=_seed,
    default="2",
    show_default=True,
    help="Probe set seed (the defaults were calibrated on seed 1: use others to test).",
)
@click.option(
    "--robot",
    "robot_name",
    default="ypp,rpp",
    show_default=True,
    help="Robot: a built-in (ypp, rpp, hex6, ypp7) or a TOML file, or several separated by "
    "commas (--probes each).",
)
@click.option(
    "--workers",
    type=click.IntRange(min=1, max=256),
    default=1,
    show_default=True,
    help="Processes that simulate probes.",
)
@click.option(
    "--hold",
    "hold_s",
    type=click.FloatRange(min=0.0, max=30.0),
    default=0.5,
    show_default=True,
    help="How long each probe holds its load [s] (the gait's "
    "two-contact phases last 0.2-0.5 s; longer holds probe sustained loads).",
)
@click.option(
    "--calibrate",
    is_flag=True,
    help="Fit the monitor's patch moment and deratings to these probes and print them.",
)
@click.option(
    "--set",
    "overrides",
    multiple=True,
    metavar="KEY=VALUE",
    help="Monitor (gait) parameter overrides, e.g. monitor_contact_model=point.",
)
@click.option(
    "--plot",
    "plot_path",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Write the calibration plot (PNG).",
)
@click.option("--json", "as_json", is_flag=True, help="Print the result as JSON.")
def probe_monitor(
    probes: int,
    seed: int,
    robot_name: str,
    workers: int,
    hold_s: float,
    calibrate: bool,
    overrides: tuple[str, ...],
    plot_path: Path | None,
    as_json: bool,
) -> None:
    """Check the wrench monitor against simulated detachment (random stances, growing
    external wrenches): agreement, false-safe and false-unsafe rates."""
    from microgait.execution import monitor_probe as mp
    from microgait.planning.gait import GaitParams, gait_from_dict

    robots = [
        _robot_option("--robot", name.strip()) for name in robot_name.split(",") if name.strip()
    ]
    if not robots:
        raise ConfigError("--robot", "names no robot")
    gait = gait_from_dict(_parse_set(overrides)) if overrides else GaitParams()
    if plot_path is not None:
        _check_writable("--plot", plot_path)
    runs = [(robot, mp.run_probes(robot, probes, seed, workers, gait, hold_s)) for robot in robots]
    if calibrate:
        settings = mp.calibrate_many(runs)
    else:
        settings = mp.MonitorSettings.of(gait)
    cases = [c for _, robot_cases in runs for c in robot_cases]
    margins = [mp.probe_margin(c, settings, robot) for robot, rc in runs for c in rc]
    result = mp.evaluate(cases, margins, settings.threshold_n)
    result.update(
        robot=",".join(r.name for r in robots),
        seed=seed,
        **{k: list(v) if isinstance(v, tuple) else v for k, v in asdict(settings).items()},
        calibrated=calibrate,
        hold_s=hold_s,
    )
    if plot_path is not None:
        mp.calibration_plot(cases, margins, settings.threshold_n, str(plot_path))
    if as_json:
        click.echo(json.dumps(result))
        return
    click.echo(
        f"{result['robot']}, seed {seed}: {result['n']} probes, {result['let_go']} let go in the "
        f"simulation; agreement {result['agreement']:.3f}, false safe "
        f"{result['false_safe_rate']:.3f}, false unsafe {result['false_unsafe_rate']:.3f}"
    )

    def triple(values: tuple[float, ...]) -> str:
        return "/".join(f"{v:g}" for v in values)

    if settings.contact_model == "compliant":
        click.echo(
            f"monitor: compliant; friction {settings.friction:g}, tipping moment "
            f"{settings.tipping_moment_nm:g} N m, torsion arm {settings.torsion_arm_m:g} m, "
            f"moment stiffness {settings.moment_stiffness_m2:g} m^2, normal stiffness ratio "
            f"{settings.normal_stiffness_ratio:g}; threshold {settings.threshold_n:g} N "
            "(--set monitor_friction=... etc. to use other values)"
        )
    else:
        click.echo(
            f"monitor: {settings.contact_model}; for 2/3/4+ grasps: patch moment "
            f"{triple(settings.patch_moment_nm)} N m, force derating "
            f"{triple(settings.force_derating)}, torque derating "
            f"{triple(settings.torque_derating)}; threshold {settings.threshold_n:g} N"
        )
    for g, row in result["by_grasps"].items():
        click.echo(
            f"  {g} grasps: {row['n']} probes, {row['let_go']} let go, agreement "
            f"{row['agreement']:.3f}, false safe {row['false_safe']}, false unsafe {row['false_unsafe']}"
        )
