"""Shared parts of the command line: the one-line error group, value checks, ``main``.

Every user error (bad value, bad file, unknown name) is printed as one line,
``microgait: error: <field>: <problem>``, and exits with code 2 — never a traceback.
"""

from __future__ import annotations

import math
import os
import re
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import click

from microgait import __version__
from microgait.errors import ConfigError, MicrogaitError, StudyInterrupted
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
    from microgait.planning.gait import ALL_CONDITIONS, CONDITION_LIMB_COUNTS

    return ", ".join(
        name
        + (
            f" ({'/'.join(map(str, CONDITION_LIMB_COUNTS[name]))} limbs)"
            if name in CONDITION_LIMB_COUNTS
            else ""
        )
        for name in ALL_CONDITIONS
    )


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


def _check_writable(flag: str, path: Path) -> None:
    """A file the command will write: its folder exists and accepts files."""
    import os

    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise ConfigError(flag, f"folder {str(folder)!r} does not exist")
    if not os.access(folder, os.W_OK):
        raise ConfigError(flag, f"folder {str(folder)!r} is not writable")


#: ``--robot`` of the commands that take one robot (trial, scene, export, robustness): one
#: definition, so that its help names the built-ins in one place.
robot_option = click.option(
    "--robot",
    "robot_name",
    required=True,
    help="Built-in robot (ypp, rpp, hex6, ypp7) or a robot TOML file.",
)
