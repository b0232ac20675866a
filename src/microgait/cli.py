"""Command-line interface: one thin layer that parses, validates and calls the library.

Every user error (bad value, bad file, unknown name) is printed as one line,
``microgait: error: <field>: <problem>``, and exits with code 2 — never a traceback.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import click

from microgait import __version__
from microgait.errors import ConfigError, MicrogaitError

#: Exit code of every input error.
EXIT_USAGE = 2


def _fail(message: str) -> None:
    click.echo(f"microgait: error: {message}", err=True)
    sys.exit(EXIT_USAGE)


class _OneLineErrors(click.Group):
    """A click group whose usage and input errors are one line and exit code 2."""

    def main(self, *args, **kwargs):  # type: ignore[override]
        kwargs["standalone_mode"] = False
        try:
            return super().main(*args, **kwargs)
        except click.exceptions.Exit as done:
            sys.exit(done.exit_code)
        except click.exceptions.Abort:
            _fail("aborted")
        except click.ClickException as error:
            _fail(_click_message(error))
        except ConfigError as error:
            _fail(str(error))
        except MicrogaitError as error:
            _fail(str(error))


def _click_message(error: click.ClickException) -> str:
    message = error.format_message().replace("\n", " ")
    if isinstance(error, click.MissingParameter):
        return message
    if isinstance(error, click.BadParameter) and error.param is not None:
        name = error.param.opts[0] if getattr(error.param, "opts", None) else error.param.name
        return f"{name}: {error.message}"
    return message


def _seed(ctx: click.Context, param: click.Parameter, value: str | None) -> int | None:
    if value is None:
        return None
    try:
        seed = int(value, 10)
    except ValueError:
        raise click.BadParameter(f"must be a non-negative integer, got {value!r}") from None
    if seed < 0:
        raise click.BadParameter(f"must be a non-negative integer, got {value!r}")
    return seed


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
    click.echo(f"{'id':>4} {'pair':>4} {'side':<5} {'x':>8} {'y':>8} {'z':>8}  quaternion (w x y z)")
    for a in c.anchors:
        x, y, z = a.position
        q = " ".join(f"{v:+.4f}" for v in a.quaternion)
        click.echo(f"{a.id:>4} {a.pair:>4} {a.side:<5} {x:8.4f} {y:8.4f} {z:8.4f}  {q}")


@main.command()
@click.option("--robot", "robot_name", required=True, help="Built-in robot (ypp, rpp) or a robot TOML file.")
@click.option("--course-seed", required=True, callback=_seed, help="Course seed.")
@click.option("--base-height", type=float, default=0.8, show_default=True, help="Nominal base height [m].")
@click.option("--out", required=True, type=click.Path(dir_okay=False, path_type=Path), help="MJCF file to write.")
def scene(robot_name: str, course_seed: int, base_height: float, out: Path) -> None:
    """Write a self-contained MJCF of a trial's world (open it with python -m mujoco.viewer)."""
    from microgait.courses import generate_course
    from microgait.execution.scene import build_scene
    from microgait.robots import load_robot

    if not base_height > 0:
        raise ConfigError("--base-height", f"must be positive, got {base_height}")
    world = build_scene(load_robot(robot_name), generate_course(course_seed), base_height)
    try:
        out.write_text(world.spec.to_xml(), encoding="utf-8")
    except OSError as error:
        raise ConfigError("--out", f"cannot write {out}: {error.strerror}") from None
    click.echo(f"wrote {out} ({world.model.nbody} bodies, {world.model.nu} actuators)")


if __name__ == "__main__":  # pragma: no cover
    main()
