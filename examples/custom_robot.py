"""A custom robot: the built-in ypp with 10 % longer limbs and a lighter base, as a TOML file.

    python examples/custom_robot.py --out my_robot.toml --strides 1

Copies ypp's spec, edits three lines (every field carries its unit in its name), loads the
file with the public API (an invalid value would be a ConfigError naming the field), and
runs a short trial with it. The same file works wherever the CLI takes a robot
(``microgait trial --robot my_robot.toml ...``, ``microgait export --robot my_robot.toml``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import microgait
from microgait.robots import builtin_path

#: The lines of ypp.toml to change, and what they become.
EDITS = {
    'name = "ypp"': 'name = "ypp_long"',
    "link_lengths_m = [0.676, 0.806, 0.200]": "link_lengths_m = [0.744, 0.887, 0.200]",
    "mass_kg = 200.0": "mass_kg = 150.0",
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", default="my_robot.toml")
    parser.add_argument("--course-seed", type=int, default=0)
    parser.add_argument("--strides", type=int, default=1)
    args = parser.parse_args()

    text = builtin_path("ypp").read_text(encoding="utf-8")
    for old, new in EDITS.items():
        if old not in text:
            raise SystemExit(f"ypp.toml has no line {old!r} any more: update EDITS")
        text = text.replace(old, new, 1)
    path = Path(args.out)
    path.write_text(text, encoding="utf-8")

    robot = microgait.load_robot(path)
    print(f"{robot.name}: {len(robot.limbs)} limbs, total mass {robot.total_mass_kg:.2f} kg")
    for limb in robot.limbs:
        print(f"  {limb.name}: links {limb.link_lengths_m} m")
    result = microgait.run_trial(robot, args.course_seed, strides=args.strides, record=False)
    print(result.summary())


if __name__ == "__main__":
    main()
