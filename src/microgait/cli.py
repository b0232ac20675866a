"""Command-line interface: one thin layer that parses, validates and calls the library.

Every user error (bad value, bad file, unknown name) is printed as one line,
``microgait: error: <field>: <problem>``, and exits with code 2 — never a traceback.
"""

from __future__ import annotations

import json
import math
import os
import re
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Any

import click

from microgait import __version__
from microgait.errors import ConfigError, KinematicsError, MicrogaitError, StudyInterrupted
from microgait.study.corrections import CORRECTION_CHOICES

#: Exit code of every input error.
EXIT_USAGE = 2
#: Longest error line printed [characters] (a field or value can quote a whole file).
MAX_ERROR_CHARS = 1000
#: Suffixes of ``trial --series FILE``, the format each names (TrialSeries.save).
SERIES_SUFFIXES = (".parquet", ".csv", ".npz")
#: A seed on the command line: ASCII digits only (no sign, underscore or other scripts).
_SEED_TEXT = re.compile(r"[0-9]+")


def _one_line(text: str) -> str:
    """``text`` with every non-printable character (newline, NUL, U+2028, ...) escaped."""
    return "".join(ch if ch.isprintable() else ascii(ch)[1:-1] for ch in text)


def _fail(message: str) -> None:
    line = _one_line(message)
    if len(line) > MAX_ERROR_CHARS:
        line = line[: MAX_ERROR_CHARS - 3] + "..."
    click.echo(f"microgait: error: {line}", err=True)
    sys.exit(EXIT_USAGE)


class _OneLineErrors(click.Group):
    """A click group whose usage and input errors are one line and exit code 2."""

    def main(self, *args: Any, **kwargs: Any) -> Any:
        kwargs["standalone_mode"] = False
        try:
            return super().main(*args, **kwargs)
        except click.exceptions.NoArgsIsHelpError as error:  # bare `microgait`: the help
            click.echo(error.ctx.get_help())
            sys.exit(EXIT_USAGE)
        except click.exceptions.Exit as done:
            sys.exit(done.exit_code)
        except click.exceptions.Abort:
            _fail("aborted")
        except click.ClickException as error:
            _fail(_click_message(error))
        except ConfigError as error:
            _fail(str(error))
        except StudyInterrupted as stop:  # not an input error: the shell's signal status
            click.echo(f"microgait: {_one_line(str(stop))}", err=True)
            sys.exit(stop.exit_code)
        except MicrogaitError as error:
            _fail(str(error))


def _click_message(error: click.ClickException) -> str:
    message = error.format_message().replace("\n", " ")
    if isinstance(error, click.MissingParameter) and error.param is not None:
        opts = getattr(error.param, "opts", None)
        return f"{opts[0] if opts else error.param.name}: {message}"
    if isinstance(error, (click.NoSuchOption, click.BadOptionUsage)):
        return f"{error.option_name}: {message}"
    if isinstance(error, click.BadParameter) and error.param is not None:
        name = error.param.opts[0] if getattr(error.param, "opts", None) else error.param.name
        return f"{name}: {error.message}"
    return message


def _seed(ctx: click.Context, param: click.Parameter, value: str | None) -> int | None:
    from microgait.courses.handrails import MAX_SEED

    if value is None:
        return None
    text = value.strip()
    if not _SEED_TEXT.fullmatch(text):
        raise click.BadParameter(f"must be a non-negative integer, got {value!r:.60}")
    digits = text.lstrip("0") or "0"  # int() refuses more than 4300 digits, zeros too
    if len(digits) > len(str(MAX_SEED)) or int(digits) > MAX_SEED:
        raise click.BadParameter(f"must be at most {MAX_SEED}, got {value!r:.60}")
    return int(digits)


def _check_display() -> None:
    """``--view`` needs a display: on Linux without one GLFW prints a dump and exits 1."""
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        raise ConfigError(
            "--view",
            "needs a display (DISPLAY and WAYLAND_DISPLAY are not set); record the trial "
            "headless with --video FILE.mp4 instead",
        )
    if sys.platform.startswith("linux"):  # a display that is set but does not answer
        import warnings

        try:
            import glfw
        except ImportError:
            raise ConfigError("--view", "needs the glfw package (pip install glfw)") from None
        with warnings.catch_warnings():  # GLFW reports a failed init as a warning dump
            warnings.simplefilter("ignore")
            opened = glfw.init()
        if not opened:
            shown = os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
            raise ConfigError(
                "--view",
                f"cannot open the display {shown!r} (GLFW failed to start); record the trial "
                "headless with --video FILE.mp4 instead",
            )
        glfw.terminate()


def _check_output_file(flag: str, path: Path) -> None:
    """A file the command writes after a long run: check before the run that it can be."""
    folder = path.parent
    if path.is_dir():
        raise ConfigError(flag, f"{path} is a directory")
    if not folder.is_dir():
        raise ConfigError(flag, f"folder {str(folder)!r} does not exist")
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".microgait-check-"):
            pass
    except OSError as error:
        raise ConfigError(
            flag, f"cannot write in {str(folder)!r}: {error.strerror or error}"
        ) from None


def _check_series_file(path: Path) -> None:
    """``--series``: a known suffix, pyarrow for Parquet, and a writable place."""
    suffix = path.suffix.lower()
    if suffix not in SERIES_SUFFIXES:
        raise ConfigError(
            "--series", f"unknown format {suffix or path.name!r}: use {', '.join(SERIES_SUFFIXES)}"
        )
    if suffix == ".parquet":
        try:
            import pyarrow.parquet  # noqa: F401
        except ImportError:
            raise ConfigError(
                "--series", "writing .parquet needs pyarrow: pip install 'microgait[data]'"
            ) from None
    _check_output_file("--series", path)


def _parse_set(items: tuple[str, ...]) -> dict[str, Any]:
    """``--set KEY=VALUE`` items as typed gait overrides; an unknown KEY lists the valid ones."""
    from microgait.api import check_gait_keys
    from microgait.planning.gait import parse_set_option

    keys = [item.partition("=")[0].strip() for item in items if "=" in item]
    check_gait_keys([key for key in keys if key], "--set")
    return parse_set_option(items)


def _condition_names() -> str:
    from microgait.api import conditions

    return ", ".join(conditions())


class _LazyHelpOption(click.Option):
    """An option whose help text is made when ``--help`` is shown (``help_text()``), so
    that what it lists (the conditions) is imported only then."""

    def __init__(self, *args: Any, help_text: Callable[[], str], **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._help_text = help_text

    def get_help_record(self, ctx: click.Context) -> tuple[str, str] | None:
        self.help = self._help_text()
        return super().get_help_record(ctx)


def _positive_finite(
    ctx: click.Context, param: click.Parameter, value: float | None
) -> float | None:
    if value is not None and not (math.isfinite(value) and value > 0):
        raise click.BadParameter(f"must be a positive finite number, got {value}")
    return value


def _wall_budget(ctx: click.Context, param: click.Parameter, value: float | None) -> float | None:
    from microgait.study.config import MAX_WALL_TIME_BUDGET_S

    value = _positive_finite(ctx, param, value)
    if value is not None and value > MAX_WALL_TIME_BUDGET_S:
        raise click.BadParameter(f"must be at most {MAX_WALL_TIME_BUDGET_S:g} s, got {value:g}")
    return value


_correction_option = click.option(
    "--correction",
    type=click.Choice(CORRECTION_CHOICES),
    default="none",
    show_default=True,
    help="Which p-values mark a change significant in the report and its heatmaps: none "
    "(the paper's uncorrected paired t-test at 0.05), holm (Holm-Bonferroni) or bh "
    "(Benjamini-Hochberg), over all tests of the report.",
)


@click.group(cls=_OneLineErrors, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="microgait")
def main() -> None:
    """microgait: plan, simulate and evaluate grasp-based dynamic locomotion of
    multi-limbed robots in microgravity (MuJoCo)."""


@main.command()
@click.option("--seed", required=True, callback=_seed, help="Course seed (non-negative integer).")
@click.option("--json", "as_json", is_flag=True, help="Print the course as one JSON object.")
def course(seed: int, as_json: bool) -> None:
    """Print the randomized handrail course of SEED."""
    from microgait.courses import generate_course

    c = generate_course(seed)
    if as_json:
        click.echo(json.dumps(c.to_dict()))
        return
    click.echo(f"course seed {seed}: {c.n_pairs} handrail pairs, {len(c.anchors)} anchors")
    click.echo(
        f"{'id':>4} {'pair':>4} {'side':<5} {'x':>8} {'y':>8} {'z':>8}  quaternion (w x y z)"
    )
    for a in c.anchors:
        x, y, z = a.position
        q = " ".join(f"{v:+.4f}" for v in a.quaternion)
        click.echo(f"{a.id:>4} {a.pair:>4} {a.side:<5} {x:8.4f} {y:8.4f} {z:8.4f}  {q}")


@main.command()
@click.option(
    "--robot", "robot_name", required=True, help="Built-in robot (ypp, rpp) or a robot TOML file."
)
@click.option("--course-seed", required=True, callback=_seed, help="Course seed.")
@click.option(
    "--base-height", type=float, default=0.8, show_default=True, help="Nominal base height [m]."
)
@click.option(
    "--out",
    required=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="MJCF file to write.",
)
def scene(robot_name: str, course_seed: int, base_height: float, out: Path) -> None:
    """Write a self-contained MJCF of a trial's world (open it with python -m mujoco.viewer)."""
    from microgait.courses import generate_course
    from microgait.execution.scene import build_scene
    from microgait.robots import load_robot

    if not (math.isfinite(base_height) and base_height > 0):
        raise ConfigError("--base-height", f"must be positive and finite, got {base_height}")
    try:
        world = build_scene(load_robot(robot_name), generate_course(course_seed), base_height)
    except KinematicsError as error:  # no start stance at this height (or for this robot)
        raise ConfigError("--base-height", f"{error} at base height {base_height} m") from None
    try:
        out.write_text(world.spec.to_xml(), encoding="utf-8")
    except OSError as error:
        raise ConfigError("--out", f"cannot write {out}: {error.strerror}") from None
    click.echo(f"wrote {out} ({world.model.nbody} bodies, {world.model.nu} actuators)")


@main.command()
@click.option(
    "--robot", "robot_name", required=True, help="Built-in robot (ypp, rpp) or a robot TOML file."
)
@click.option(
    "--format",
    "fmt",
    required=True,
    type=click.Choice(["mjcf", "urdf"]),
    help="mjcf: the robot's MuJoCo model alone (no course); urdf: the same links, "
    "joints, limits and inertias with a floating root link 'base' (ROS, Pinocchio).",
)
@click.option("--out", required=True, type=click.Path(path_type=Path), help="File to write.")
def export(robot_name: str, fmt: str, out: Path) -> None:
    """Write a robot model for other tools (the world with a course: microgait scene)."""
    from microgait.robots import load_robot
    from microgait.robots.mjcf import robot_model_spec
    from microgait.robots.mjcf_text import spec_to_xml
    from microgait.robots.urdf import model_urdf

    try:
        robot = load_robot(robot_name)
    except ConfigError as error:  # name the option (a spec's own field stays in the message)
        message = error.message if error.field == "robot" else str(error)
        raise ConfigError("--robot", message) from None
    _check_output_file("--out", out)
    spec = robot_model_spec(robot)
    model = spec.compile()
    text = spec_to_xml(spec) if fmt == "mjcf" else model_urdf(model, robot)
    try:
        out.write_text(text, encoding="utf-8")
    except OSError as error:
        raise ConfigError("--out", f"cannot write {out}: {error.strerror or error}") from None
    click.echo(
        f"wrote {out} ({fmt}: {model.nbody - 1} bodies, {model.njnt - 1} joints, "
        f"{model.body_mass.sum():.3f} kg)"
    )


@main.command()
@click.option(
    "--input",
    "input_path",
    required=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="Stance JSON: contacts, friction, push_force, grasp_force, optional directions/wrench/weights.",
)
@click.option("--json", "as_json", is_flag=True, help="Print the analysis as one JSON object.")
def wrench(input_path: Path, as_json: bool) -> None:
    """Analyse a stance by hand: support functions, wrench membership and margin, score."""
    from microgait.wrench import analyse_stance, format_stance_report, load_stance_file

    result = analyse_stance(load_stance_file(input_path))
    click.echo(json.dumps(result) if as_json else format_stance_report(result))


@main.command()
@click.option(
    "--robot", "robot_name", required=True, help="Built-in robot (ypp, rpp) or a robot TOML file."
)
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
        for flag, used in (("--video", video), ("--view", view), ("--plan-out", plan_out)):
            if used:
                raise ConfigError(flag, "not available with --disturbance yet")
    try:
        if disturbed is not None:
            result = _disturbed_trial(
                robot,
                course_seed,
                gait,
                condition,
                strides,
                disturbed,
                study_seed,
                wall_budget,
                plot,
                series,
            )
        else:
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


def _disturbed_trial(
    robot: Any,
    course_seed: int,
    gait: Any,
    condition: str,
    strides: int | None,
    disturbance: Any,
    study_seed: int,
    wall_budget: float | None,
    plot: Path | None,
    series: Path | None,
) -> Any:
    """``trial --disturbance``: the API's trial with W_others (no video, viewer or plan
    export yet: execution/session.py does not pass a disturbance on)."""
    from microgait import api

    runner = api.runner_for(
        robot,
        course_seed,
        gait,
        condition,
        strides=strides,
        record=bool(plot or series),
        disturbance=disturbance,
        study_seed=study_seed,
    )
    runner.options.wall_time_budget_s = wall_budget
    result = runner.run()
    if plot is not None:
        from microgait.metrics.plots import plot_trial

        plot_trial(runner, result, plot)
    if series is not None:
        runner.series.save(series)
    return result


@main.command()
@click.option(
    "--config",
    "config_path",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Study TOML file (default: the paper's study).",
)
@click.option(
    "--quick", is_flag=True, help="A small study (2 courses, both robots, all conditions, 2 m)."
)
@click.option("--robots", default=None, help="Comma-separated robots, e.g. ypp,rpp.")
@click.option(
    "--conditions",
    default=None,
    cls=_LazyHelpOption,
    help_text=lambda: (
        f"Comma-separated conditions, e.g. baseline,speed-slow (of {_condition_names()})."
    ),
)
@click.option("--courses", default=None, help="Half-open range of course seeds A:B, e.g. 0:100.")
@click.option(
    "--workers",
    type=click.IntRange(min=1, max=256),
    default=None,  # MAX_WORKERS
    help="Worker processes (default: all cores; at most 256).",
)
@click.option(
    "--out",
    "out_dir",
    required=True,
    type=click.Path(file_okay=False, path_type=Path),
    help="Study directory (ledger trials.sqlite, report).",
)
@click.option("--no-progress", is_flag=True, help="No progress bar.")
@click.option(
    "--executor",
    "executor_kind",
    type=click.Choice(["local", "dask"]),
    default="local",
    show_default=True,
    help="Where trials run: a process pool here, or a Dask cluster (microgait[cluster]).",
)
@click.option(
    "--scheduler",
    default=None,
    metavar="ADDRESS",
    help="Dask scheduler to use, tcp://HOST:PORT or tls://HOST:PORT (default: a local cluster on loopback).",
)
@click.option(
    "--tls-ca",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="CA certificate (PEM) of a tls:// scheduler.",
)
@click.option(
    "--tls-cert",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Client certificate (PEM) for a tls:// scheduler.",
)
@click.option(
    "--tls-key",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Client private key (PEM) for a tls:// scheduler.",
)
@click.option(
    "--insecure",
    is_flag=True,
    help="Allow a plain tcp:// --scheduler on another machine (unencrypted, "
    "unauthenticated); refused otherwise.",
)
@click.option(
    "--paper",
    is_flag=True,
    help="The paper's study: 100 courses x 2 robots x 8 conditions (1600 trials, 10 m).",
)
@click.option(
    "--force",
    is_flag=True,
    help="Write into a non-empty folder that is not a study (its report.md, "
    "trials.csv, ... are overwritten).",
)
@_correction_option
def study(
    config_path: Path | None,
    quick: bool,
    robots: str | None,
    conditions: str | None,
    courses: str | None,
    workers: int | None,
    out_dir: Path,
    no_progress: bool,
    executor_kind: str,
    scheduler: str | None,
    tls_ca: Path | None,
    tls_cert: Path | None,
    tls_key: Path | None,
    insecure: bool,
    paper: bool,
    force: bool,
    correction: str,
) -> None:
    """Run a design study (resumable: finished trials are skipped) and write its report.

    Without --config or --quick it runs the paper's study (also --paper)."""
    from microgait.study.config import apply_overrides, default_study, load_study, quick_study
    from microgait.study.runner import run_study

    if config_path is not None and quick:
        raise ConfigError("--quick", "cannot be combined with --config")
    if paper and (config_path is not None or quick):
        raise ConfigError("--paper", "cannot be combined with --config or --quick")
    if insecure and executor_kind != "dask":
        raise ConfigError("--insecure", "needs --executor dask")
    if executor_kind == "local":
        dask_only = {
            "--scheduler": scheduler,
            "--tls-ca": tls_ca,
            "--tls-cert": tls_cert,
            "--tls-key": tls_key,
        }
        for flag, value in dask_only.items():
            if value is not None:
                raise ConfigError(flag, "needs --executor dask")
    elif scheduler is not None and workers is not None:
        raise ConfigError(
            "--workers", "sizes the local Dask cluster; a --scheduler has its own workers"
        )
    definition = (
        load_study(config_path) if config_path else (quick_study() if quick else default_study())
    )
    definition = apply_overrides(
        definition, robots=robots, conditions=conditions, courses=courses, workers=workers
    )
    if executor_kind == "local":
        summary = run_study(
            definition,
            out_dir,
            workers=workers,
            progress=not no_progress,
            correction=correction,
            force=force,
            config_path=config_path,
        )
    else:
        from microgait.study.dask_executor import (
            DaskExecutor,
            TLSFiles,
            check_scheduler_security,
            parse_scheduler_address,
        )

        tls = TLSFiles.from_options(tls_ca, tls_cert, tls_key)
        if scheduler is not None:  # before Dask is imported or anything is written
            check_scheduler_security(
                parse_scheduler_address(scheduler), tls=tls is not None, insecure=insecure
            )
        local_workers = None if scheduler else definition.workers
        with DaskExecutor(
            workers=local_workers, scheduler=scheduler, tls=tls, insecure=insecure
        ) as executor:
            summary = run_study(
                definition,
                out_dir,
                progress=not no_progress,
                executor=executor,
                correction=correction,
                force=force,
                config_path=config_path,
            )
    click.echo(
        f"{summary.total} trials ({summary.skipped} already done, {summary.ran} run) in "
        f"{summary.wall_time_s:.0f} s: {summary.succeeded} succeeded, {summary.failed} failed "
        f"{dict(summary.failure_reasons) if summary.failure_reasons else ''}".rstrip()
    )
    click.echo(f"report: {out_dir / 'report.md'}")


@main.command()
@click.option(
    "--robot", "robot_name", required=True, help="Built-in robot (ypp, rpp) or a robot TOML file."
)
@click.option(
    "--condition",
    default="baseline",
    show_default=True,
    cls=_LazyHelpOption,
    help_text=lambda: f"Gait condition: {_condition_names()}.",
)
@click.option("--courses", default="0:10", show_default=True, help="Course seeds A:B.")
@click.option(
    "--kind",
    type=click.Choice(["impulse", "constant", "payload", "noise"]),
    required=True,
    help="Disturbance kind; its level: impulse and constant [N], payload [kg], noise [mm].",
)
@click.option("--levels", required=True, help="Comma-separated levels, e.g. 0,50,100,200.")
@click.option(
    "--disturbance",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Template [disturbance] table of --kind whose size the level sets (default: "
    "docs/disturbances.md).",
)
@click.option(
    "--seed",
    "study_seed",
    callback=_seed,
    default="0",
    show_default=True,
    help="Study seed (the impacts' and noise's random streams).",
)
@click.option("--distance", type=float, default=None, help="Traversal distance [m] (10 m).")
@click.option("--workers", type=click.IntRange(min=1), default=None, help="Worker processes.")
@click.option(
    "--out",
    "out_dir",
    required=True,
    type=click.Path(file_okay=False, path_type=Path),
    help="Study folder (ledger, report, robustness.csv and robustness.png).",
)
@click.option("--no-progress", is_flag=True, help="No progress display.")
@click.option("--force", is_flag=True, help="Write into a non-empty folder that is no study.")
def robustness(
    robot_name: str,
    condition: str,
    courses: str,
    kind: str,
    levels: str,
    disturbance: Path | None,
    study_seed: int,
    distance: float | None,
    workers: int | None,
    out_dir: Path,
    no_progress: bool,
    force: bool,
) -> None:
    """Success rate and failure reasons of ROBOT's CONDITION against disturbance level
    (a study: level 0 undisturbed, each other level a condition)."""
    from microgait import api
    from microgait.study.config import Condition, parse_course_range
    from microgait.study.robustness import parse_levels, robustness_study
    from microgait.study.runner import run_study

    template = None
    if disturbance is not None:
        from microgait.disturbances import load_disturbances

        specs = load_disturbances(disturbance).to_list()
        if len(specs) != 1:
            raise ConfigError("--disturbance", "a template holds exactly one disturbance")
        template = specs[0]
    if distance is not None and not (0.0 < distance <= 10.0):
        raise ConfigError("--distance", f"must be in (0, 10] m, got {distance:g}")
    definition = robustness_study(
        robot_name,
        Condition(condition, api.gait_params(condition)),
        parse_course_range(courses),
        kind,
        parse_levels(levels),
        template,
        seed=study_seed,
        traversal_m=distance,
        **({"workers": workers} if workers else {}),
    )
    summary = run_study(definition, out_dir, progress=not no_progress, force=force)
    from microgait.study.ledger import Ledger, ledger_path
    from microgait.study.manifest import read_manifest
    from microgait.study.robustness import curves

    with Ledger(ledger_path(out_dir), readonly=True) as ledger:
        rows = ledger.rows()
    keys = {t[0] for t in (read_manifest(out_dir) or {}).get("trials", [])}
    found = curves([r for r in rows if r["key"] in keys], read_manifest(out_dir))
    for curve in found:
        click.echo(f"{curve.robot} / {curve.name}: {curve.kind} level [{curve.unit}]")
        for p in curve.points:
            reasons = ", ".join(f"{r} {n}" for r, n in sorted(p.reasons.items()))
            click.echo(
                f"  {p.level:>8g}  {p.successes}/{p.trials} succeeded"
                + (f"  ({reasons})" if reasons else "")
            )
    click.echo(
        f"{summary.total} trials ({summary.skipped} already done, {summary.ran} run); "
        f"curves: {out_dir / 'robustness.csv'}, {out_dir / 'robustness.png'}; "
        f"report: {out_dir / 'report.md'}"
    )


@main.command()
@click.option(
    "--space",
    "space_path",
    required=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="The search space TOML (examples/search_space.toml).",
)
@click.option("--workers", type=click.IntRange(min=1), default=None, help="Worker processes.")
@click.option(
    "--out",
    "out_dir",
    required=True,
    type=click.Path(file_okay=False, path_type=Path),
    help="Search folder: trials.sqlite, points.csv, sensitivity.csv, pareto.csv and plots.",
)
@click.option("--force", is_flag=True, help="Write into a non-empty folder that is no study.")
def search(space_path: Path, workers: int | None, out_dir: Path, force: bool) -> None:
    """Design-space search: Sobol' sensitivity, a grid or a multi-objective Optuna search
    over gait parameters and robot spec fields (needs microgait[search]; docs/search.md)."""
    from microgait.search import load_space, run_search
    from microgait.search.run import check_extras

    space = load_space(space_path)
    check_extras()
    outcome = run_search(space, out_dir, workers=workers, force=force, keep=[space_path])
    feasible = sum(
        1 for r in outcome.results if r.successes and r.success_rate >= space.min_success_rate
    )
    click.echo(
        f"{space.strategy}: {len(outcome.results)} points ({feasible} feasible), "
        f"{outcome.trials_run} trials run; baseline success "
        f"{outcome.baseline.successes}/{outcome.baseline.trials}"
    )
    for path in outcome.files:
        click.echo(f"  {path}")


@main.command()
@click.argument("out_dir", type=click.Path(file_okay=False, path_type=Path))
@click.option(
    "--out",
    "dest",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="Write the report files here (default: the study directory; use it for a "
    "study on read-only storage).",
)
@_correction_option
def report(out_dir: Path, dest: Path | None, correction: str) -> None:
    """(Re)write the report of a study directory: tables, statistics, heatmaps."""
    from microgait.study.report import write_report

    for path in write_report(out_dir, correction, dest=dest):
        click.echo(str(path))


@main.command()
@click.option("--robot", "robot_name", default="ypp", show_default=True, help="Robot to measure.")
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
    default=12,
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
    from microgait.robots import BUILTIN_ROBOTS

    if robot_name not in BUILTIN_ROBOTS:
        raise ConfigError(
            "--robot", f"unknown robot {robot_name!r} (one of {', '.join(BUILTIN_ROBOTS)})"
        )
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


if __name__ == "__main__":  # pragma: no cover
    main()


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
    help="Robot name or TOML file, or several separated by commas (--probes each).",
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
    from microgait.robots import load_robot

    robots = [load_robot(name.strip()) for name in robot_name.split(",") if name.strip()]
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
            f"monitor: {settings.contact_model}; for 2/3/4 grasps: patch moment "
            f"{triple(settings.patch_moment_nm)} N m, force derating "
            f"{triple(settings.force_derating)}, torque derating "
            f"{triple(settings.torque_derating)}; threshold {settings.threshold_n:g} N"
        )
    for g, row in result["by_grasps"].items():
        click.echo(
            f"  {g} grasps: {row['n']} probes, {row['let_go']} let go, agreement "
            f"{row['agreement']:.3f}, false safe {row['false_safe']}, false unsafe {row['false_unsafe']}"
        )


def _check_writable(flag: str, path: Path) -> None:
    """A file the command will write: its folder exists and accepts files."""
    import os

    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise ConfigError(flag, f"folder {str(folder)!r} does not exist")
    if not os.access(folder, os.W_OK):
        raise ConfigError(flag, f"folder {str(folder)!r} is not writable")
