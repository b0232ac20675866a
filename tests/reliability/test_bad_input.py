"""Bad input never reaches a traceback: fuzzed study TOML, robot TOML, stance JSON and CLI
values each exit with code 2 and one stderr line ``microgait: error: <field>: <problem>``
naming the offending field, and a rejected study writes nothing to a ledger.

Every case starts from a valid input and breaks one thing, so the field the error must
name is known. Most cases call the CLI in this process (click's CliRunner); a few run the
real ``microgait`` process to prove that no traceback reaches stderr.
"""

from __future__ import annotations

import copy
import json
import math
import os
import re
import subprocess
import tempfile
import tomllib
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from reliability_support import (
    FIGURES,
    assert_names_field,
    error_line,
    invoke,
    ledger_rows,
    microgait_command,
    toml_dumps,
)

from microgait.courses.handrails import MAX_SEED
from microgait.planning.gait import GaitParams
from microgait.robots import builtin_path
from microgait.robots.spec import MAX_LENGTH_M, MAX_MASS_KG, MIN_LENGTH_M, MIN_MASS_KG
from microgait.study.config import MAX_COURSES
from microgait.wrench.stance_file import MAX_CONE_FACETS, MAX_MAGNITUDE

#: Examples per fuzz test (about 5 ms each in-process; the suite's budget is 3 min). Set
#: MICROGAIT_FUZZ_EXAMPLES for a longer hunt, and MICROGAIT_FUZZ_RANDOM=1 for new inputs
#: (by default every run draws the same inputs, so CI is reproducible).
EXAMPLES = int(os.environ.get("MICROGAIT_FUZZ_EXAMPLES", "250"))
FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=None,
    derandomize=not os.environ.get("MICROGAIT_FUZZ_RANDOM"),
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)

#: A valid study that would run one short trial (so an input wrongly accepted is cheap).
TINY_STUDY: dict[str, Any] = {
    "study": {
        "name": "fuzz",
        "seed": 0,
        "courses": "0:1",
        "robots": ["ypp"],
        "wall_time_budget_s": 60.0,
        "sim_time_budget_s": 30.0,
        "traversal_m": 0.3,
    },
    "conditions": {"baseline": {}, "speed-slow": {"max_base_speed_m_s": 0.1}},
}
YPP: dict[str, Any] = tomllib.loads(builtin_path("ypp").read_text(encoding="utf-8"))
STANCE: dict[str, Any] = {
    "contacts": [
        {"position": [0.35, 0.3, -0.5], "normal": [0.0, 0.0, 1.0]},
        {"position": [0.35, -0.3, -0.5], "normal": [0.0, 0.0, 1.0]},
        {"position": [-0.35, 0.3, -0.5], "normal": [0.0, 0.0, 1.0]},
    ],
    "friction": 1.0,
    "push_force": 260.0,
    "grasp_force": 260.0,
}


# -- value strategies --------------------------------------------------------------------
NAN_INF = st.sampled_from([math.nan, math.inf, -math.inf])
SHORT_TEXT = st.text(max_size=8)
#: Values of the wrong type for a number (representable in TOML and JSON).
NOT_A_NUMBER = st.one_of(
    SHORT_TEXT,
    st.booleans(),
    st.lists(st.integers(-3, 3), max_size=2),
    st.dictionaries(st.sampled_from(["a", "b"]), st.integers(0, 3), max_size=1),
)
NEGATIVE = st.one_of(
    st.floats(max_value=-1e-12, allow_nan=False, allow_infinity=False),
    st.integers(max_value=-1),
)


def bad_number(low: float | None, high: float | None, *, low_open: bool) -> st.SearchStrategy:
    """Values outside ``(low, high]`` / ``[low, high]``, non-finite, or not numbers."""
    options = [NAN_INF, NOT_A_NUMBER]
    if low is not None:
        below = st.floats(max_value=low, allow_nan=False, allow_infinity=False)
        if not low_open:
            below = below.filter(lambda v: v < low)
        options.append(below)
        if low_open:
            options.append(st.just(low))
    if high is not None:
        options.append(
            st.floats(min_value=high, allow_nan=False, allow_infinity=False).filter(
                lambda v: v > high
            )
        )
    return st.one_of(options)


def bad_int(low: int, high: int | None) -> st.SearchStrategy:
    options = [
        st.integers(max_value=low - 1),
        st.floats(allow_nan=True).filter(lambda v: not (math.isfinite(v) and v.is_integer())),
        st.booleans(),
        SHORT_TEXT,
    ]
    if high is not None:
        options.append(st.integers(min_value=high + 1))
    return st.one_of(options)


def key_text(exclude: set[str] | frozenset[str]) -> st.SearchStrategy[str]:
    """A key that is not one of ``exclude`` (any printable or control characters)."""
    return st.text(min_size=1, max_size=12).filter(lambda k: k not in exclude)


# -- study TOML --------------------------------------------------------------------------
def _gait_constraints(name: str) -> tuple[float | None, float | None, bool]:
    low = high = None
    low_open = False
    for item in GaitParams.model_fields[name].metadata:
        if hasattr(item, "gt"):
            low, low_open = item.gt, True
        if hasattr(item, "ge"):
            low = item.ge
        if hasattr(item, "le"):
            high = item.le
    return low, high, low_open


NUMERIC_GAIT = [n for n, f in GaitParams.model_fields.items() if f.annotation is float]


def bad_gait_value(name: str) -> st.SearchStrategy:
    if name == "swing_order":
        return st.one_of(
            SHORT_TEXT.filter(lambda s: s.strip() not in ("opt", "amble", "trot")), st.integers()
        )
    if name == "overlap":  # --set strips its value: " opt" would be valid there
        return st.one_of(
            SHORT_TEXT.filter(lambda s: s.strip() != "opt" and not _is_fraction_text(s)),
            st.floats().filter(lambda v: not 0.0 <= v <= 1.0),
            st.booleans(),
            st.integers().filter(lambda v: v not in (0, 1)),
        )
    low, high, low_open = _gait_constraints(name)
    if name in ("max_base_speed_m_s", "swing_speed_limit_m_s"):
        low, low_open = 0.01, False  # MIN_SPEED_M_S
    return bad_number(low, high, low_open=low_open)


def _is_fraction_text(text: str) -> bool:
    try:
        value = float(text)
    except ValueError:
        return False
    return 0.0 <= value <= 1.0


STUDY_VALUES = {
    "seed": st.one_of(
        st.integers(max_value=-1),
        st.integers(min_value=MAX_SEED + 1),
        st.floats(),
        st.booleans(),
        SHORT_TEXT,
    ),
    "courses": st.one_of(
        st.tuples(st.integers(0, 50), st.integers(0, 50))
        .filter(lambda ab: ab[0] >= ab[1])
        .map(lambda ab: f"{ab[0]}:{ab[1]}"),
        st.integers(1, 9).map(lambda a: f"-{a}:{a + 3}"),
        st.integers(0, 5).map(lambda a: f"{a}:{a + MAX_COURSES + 1}"),
        st.just(f"0:{MAX_SEED + 5}"),
        SHORT_TEXT.filter(lambda s: not re.fullmatch(r"\s*[0-9]+\s*:\s*[0-9]+\s*", s)),
        st.sampled_from(["1:2:3", "٣:٥", "0x1:0x5", "1.0:3", " : ", "0:1e3"]),
        st.lists(st.integers(max_value=-1), min_size=1, max_size=3),
        st.lists(st.integers(0, 5), min_size=2, max_size=4).filter(lambda v: len(set(v)) < len(v)),
        st.just([]),
        st.lists(st.floats(), min_size=1, max_size=2),
        st.lists(st.booleans(), min_size=1, max_size=2),
        st.floats(),
        st.booleans(),
        st.integers(),
    ),
    "robots": st.one_of(
        SHORT_TEXT,
        st.integers(),
        st.just([]),
        st.lists(SHORT_TEXT.filter(lambda s: s not in ("ypp", "rpp")), min_size=1, max_size=2),
        st.lists(SHORT_TEXT.map(lambda s: f"/nonexistent/{s}.toml"), min_size=1, max_size=2),
        st.lists(st.integers(), min_size=1, max_size=2),
        st.just(["ypp", "ypp"]),
    ),
    "workers": bad_int(1, None),
    "wall_time_budget_s": bad_number(0.0, None, low_open=True),
    "sim_time_budget_s": bad_number(0.0, None, low_open=True),
    "traversal_m": bad_number(0.0, 10.0, low_open=True),
    "name": st.one_of(
        st.just(""),
        st.text(min_size=1, max_size=8).map(lambda s: s + "\n"),
        st.integers(),
        st.booleans(),
    ),
}


@st.composite
def bad_studies(draw) -> tuple[dict[str, Any], str, bool]:
    """(study dict, field the error must name, whether a sub-field may be named)."""
    data = copy.deepcopy(TINY_STUDY)
    kind = draw(
        st.sampled_from(
            [
                "study-key",
                "section",
                "study-value",
                "gait-key",
                "gait-value",
                "condition-name",
                "condition-table",
                "conditions",
                "duplicate-condition",
            ]
        )
    )
    if kind == "study-key":
        key = draw(key_text(set(data["study"]) | {"workers"}))
        data["study"][key] = draw(st.integers())
        return data, f"study.{key}", False
    if kind == "section":
        key = draw(key_text({"study", "conditions"}))
        data[key] = draw(st.one_of(st.integers(), st.just({"x": 1})))
        return data, key, False
    if kind == "study-value":
        key = draw(st.sampled_from(sorted(STUDY_VALUES)))
        data["study"][key] = draw(STUDY_VALUES[key])
        return data, f"study.{key}", key in ("courses", "robots")
    condition = draw(st.sampled_from(["baseline", "speed-slow"]))
    if kind == "gait-key":
        key = draw(key_text(set(GaitParams.model_fields)))
        data["conditions"][condition][key] = draw(st.integers(0, 3))
        return data, f"conditions.{condition}.{key}", False
    if kind == "gait-value":
        name = draw(st.sampled_from([*NUMERIC_GAIT, "swing_order", "overlap"]))
        data["conditions"][condition][name] = draw(bad_gait_value(name))
        return data, f"conditions.{condition}.{name}", False
    if kind == "condition-name":
        name = draw(
            st.text(min_size=0, max_size=10).filter(
                lambda s: not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_-]*", s)
            )
        )
        data["conditions"][name] = {"stride_length_m": 0.3}
        return data, f"conditions.{name}", False
    if kind == "condition-table":
        data["conditions"][condition] = draw(st.one_of(st.integers(), SHORT_TEXT, st.booleans()))
        return data, f"conditions.{condition}", False
    if kind == "conditions":
        data["conditions"] = draw(st.one_of(st.integers(), SHORT_TEXT, st.just({})))
        return data, "conditions", False
    data["conditions"]["again"] = dict(data["conditions"]["speed-slow"])
    return data, "conditions.again", False


@FUZZ
@given(case=bad_studies())
def test_fuzzed_study_toml_is_one_line_error_and_writes_no_ledger(case) -> None:
    data, field, prefix = case
    with tempfile.TemporaryDirectory() as tmp:
        config = Path(tmp) / "study.toml"
        config.write_text(toml_dumps(data), encoding="utf-8")
        parsed = tomllib.loads(config.read_text(encoding="utf-8"))
        assert _toml_roundtrip(parsed) == _toml_roundtrip(data)  # the writer is faithful
        out = Path(tmp) / "out"
        code, stderr = invoke(
            ["study", "--config", str(config), "--out", str(out), "--no-progress"]
        )
        assert_names_field(error_line(code, stderr), field, prefix=prefix)
        assert ledger_rows(out) == 0 and not (out / "trials.sqlite").exists()
    FIGURES["fuzz: study TOML"] += 1


def _toml_roundtrip(data: Any) -> Any:
    """What tomllib reads back for ``data`` (NaN compares unequal: map it to a marker)."""
    if isinstance(data, float) and math.isnan(data):
        return "NaN-marker"
    if isinstance(data, dict):
        return {k: _toml_roundtrip(v) for k, v in data.items()}
    if isinstance(data, list):
        return [_toml_roundtrip(v) for v in data]
    return data


# -- robot spec TOML --------------------------------------------------------------------
def _length() -> st.SearchStrategy:
    return bad_number(MIN_LENGTH_M, MAX_LENGTH_M, low_open=False)


ROBOT_LEAVES: dict[str, st.SearchStrategy] = {
    "base.mass_kg": bad_number(MIN_MASS_KG, MAX_MASS_KG, low_open=False),
    "base.size_m.*": _length(),
    "gripper.sphere_radius_m": _length(),
    "gripper.sphere_mass_kg": bad_number(MIN_MASS_KG, MAX_MASS_KG, low_open=False),
    "gripper.peripheral_count": bad_int(0, 12),
    "gripper.peripheral_radius_m": _length(),
    "gripper.peripheral_ring_radius_m": _length(),
    "gripper.peripheral_mass_kg": bad_number(0.0, MAX_MASS_KG, low_open=False),
    "gripper.grasp_force_n": bad_number(0.0, None, low_open=True),
    "gripper.friction": bad_number(0.0, None, low_open=True),
    "limbs.#.link_lengths_m.*": _length(),
    "limbs.#.link_density_kg_m": bad_number(MIN_MASS_KG, MAX_MASS_KG, low_open=False),
    "limbs.#.link_radius_m": _length(),
    "limbs.#.mount_position_m.*": bad_number(-MAX_LENGTH_M, MAX_LENGTH_M, low_open=False),
    "limbs.#.mount_yaw_deg": st.one_of(NAN_INF, NOT_A_NUMBER),
    "limbs.#.side": st.one_of(
        SHORT_TEXT.filter(lambda s: s not in ("left", "right")), st.integers()
    ),
    "limbs.#.name": st.one_of(
        st.text(max_size=6).filter(lambda s: not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", s)),
        st.integers(),
    ),
    "limbs.#.joints.#.axis": st.one_of(
        SHORT_TEXT.filter(lambda s: s not in ("roll", "pitch", "yaw")), st.integers(), st.booleans()
    ),
    "limbs.#.joints.#.mass_kg": bad_number(MIN_MASS_KG, MAX_MASS_KG, low_open=False),
    "limbs.#.joints.#.torque_limit_nm": bad_number(0.0, None, low_open=True),
    "limbs.#.joints.#.velocity_limit_rad_s": bad_number(0.0, None, low_open=True),
    "limbs.#.joints.#.armature_kgm2": bad_number(0.0, None, low_open=False),
    "limbs.#.joints.#.damping_nms": bad_number(0.0, None, low_open=False),
    "limbs.#.joints.#.motor_radius_m": _length(),
    "limbs.#.joints.#.range_deg.*": st.one_of(NAN_INF, NOT_A_NUMBER),
    "name": st.one_of(
        st.text(max_size=6).filter(lambda s: not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]*", s)),
        st.integers(),
    ),
}
LIST_LENGTHS = {
    "base.size_m": 3,
    "limbs.#.link_lengths_m": 3,
    "limbs.#.mount_position_m": 3,
    "limbs.#.joints": 6,
    "limbs.#.joints.#.range_deg": 2,
}
TABLES = ["base", "gripper", "limbs.#", "limbs.#.joints.#", "limb_defaults"]
REQUIRED = [
    "name",
    "base",
    "gripper",
    "limbs",
    "base.mass_kg",
    "base.size_m",
    "gripper.sphere_radius_m",
    "gripper.grasp_force_n",
    "limbs.#.name",
    "limbs.#.side",
    "limbs.#.mount_position_m",
    "limbs.#.link_lengths_m",
    "limbs.#.joints.#.axis",
    "limbs.#.joints.#.range_deg",
]


def _robot_with_own_limbs() -> dict[str, Any]:
    """ypp with limb_defaults merged into each limb (so each field has one place)."""
    data = copy.deepcopy(YPP)
    defaults = data.pop("limb_defaults")
    data["limbs"] = [{**copy.deepcopy(defaults), **limb} for limb in data["limbs"]]
    return data


def _resolve(pattern: str, draw) -> list[str | int]:
    parts: list[str | int] = []
    for part in pattern.split("."):
        if part == "#":
            parts.append(draw(st.integers(0, 3) if parts[-1] == "limbs" else st.integers(0, 5)))
        elif part == "*":
            parts.append(-1)  # filled by the caller (vector index)
        else:
            parts.append(part)
    return parts


def _set(data: Any, path: list[str | int], value: Any) -> None:
    for part in path[:-1]:
        data = data[part]
    data[path[-1]] = value


@st.composite
def bad_robots(draw) -> tuple[dict[str, Any], str, bool]:
    kind = draw(st.sampled_from(["value", "length", "table", "missing", "unknown", "defaults"]))
    data = _robot_with_own_limbs()
    if kind == "defaults":  # limb_defaults kept: a bad default names the first limb
        data = copy.deepcopy(YPP)
        data["limb_defaults"]["link_lengths_m"] = [0.5, draw(_length()), 0.2]
        return data, "limbs.0.link_lengths_m.1", False
    if kind == "value":
        pattern = draw(st.sampled_from(sorted(ROBOT_LEAVES)))
        path = _resolve(pattern, draw)
        if path[-1] == -1:
            path[-1] = draw(st.integers(0, 1 if pattern.endswith("range_deg.*") else 2))
        _set(data, path, draw(ROBOT_LEAVES[pattern]))
        return data, ".".join(map(str, path)), False
    if kind == "length":
        pattern = draw(st.sampled_from(sorted(LIST_LENGTHS)))
        path = _resolve(pattern, draw)
        size = draw(
            st.integers(0, LIST_LENGTHS[pattern] + 2).filter(lambda n: n != LIST_LENGTHS[pattern])
        )
        current = data
        for part in path:
            current = current[part]
        _set(data, path, (list(current) * 3)[:size])
        return data, ".".join(map(str, path)), True
    if kind == "table":
        pattern = draw(st.sampled_from(TABLES))
        path = _resolve(pattern, draw)
        value = draw(st.one_of(st.integers(), SHORT_TEXT, st.lists(st.integers(), max_size=2)))
        if pattern == "limb_defaults":
            data["limb_defaults"] = value
        else:
            _set(data, path, value)
        return data, ".".join(map(str, path)), False
    if kind == "missing":
        path = _resolve(draw(st.sampled_from(REQUIRED)), draw)
        parent = data
        for part in path[:-1]:
            parent = parent[part]
        del parent[path[-1]]
        return data, ".".join(map(str, path)), False
    pattern = draw(st.sampled_from(["", "base", "gripper", "limbs.#", "limbs.#.joints.#"]))
    path = _resolve(pattern, draw) if pattern else []
    table = data
    for part in path:
        table = table[part]
    key = draw(
        key_text(
            set(table)
            | {
                "limb_defaults",
                "description",
                "armature_kgm2",
                "damping_nms",
                "motor_radius_m",
                "link_radius_m",
                "mount_yaw_deg",
                "friction",
            }
        )
    )
    table[key] = 1
    return data, ".".join(map(str, [*path, key])), False


def _robot_args(command: str, robot: Path, tmp: Path, config: Path) -> tuple[list[str], str]:
    """CLI arguments that load ``robot`` first, and the prefix the error line carries."""
    if command == "scene":
        return [
            "scene",
            "--robot",
            str(robot),
            "--course-seed",
            "0",
            "--out",
            str(tmp / "w.xml"),
        ], ""
    if command == "trial":
        return [
            "trial",
            "--robot",
            str(robot),
            "--course-seed",
            "0",
            "--strides",
            "1",
            "--json",
        ], ""
    return (
        [
            "study",
            "--config",
            str(config),
            "--robots",
            str(robot),
            "--out",
            str(tmp / "out"),
            "--no-progress",
        ],
        "--robots: ",
    )


@FUZZ
@given(case=bad_robots(), command=st.sampled_from(["scene", "trial", "study"]))
def test_fuzzed_robot_toml_is_one_line_error(case, command: str) -> None:
    data, field, prefix = case
    with tempfile.TemporaryDirectory() as name:
        tmp = Path(name)
        robot = tmp / "robot.toml"
        robot.write_text(toml_dumps(data), encoding="utf-8")
        config = tmp / "study.toml"
        config.write_text(toml_dumps(TINY_STUDY), encoding="utf-8")
        args, lead = _robot_args(command, robot, tmp, config)
        line = error_line(*invoke(args))
        assert line.startswith("microgait: error: " + lead), line
        assert_names_field(
            "microgait: error: " + line.removeprefix("microgait: error: " + lead),
            field,
            prefix=prefix,
        )
        assert not (tmp / "w.xml").exists() and ledger_rows(tmp / "out") == 0
    FIGURES["fuzz: robot TOML"] += 1


# -- stance JSON (microgait wrench --input) --------------------------------------------------
VECTOR_BAD = st.one_of(
    st.lists(st.floats(-1, 1), max_size=5).filter(lambda v: len(v) != 3),
    st.lists(st.one_of(NAN_INF, SHORT_TEXT, st.booleans(), st.none()), min_size=3, max_size=3),
    st.lists(st.floats(min_value=MAX_MAGNITUDE * 1.01, max_value=1e300), min_size=3, max_size=3),
    st.just([10**400, 0, 0]),
    SHORT_TEXT,
    st.integers(),
    st.none(),
)
NUMBER_BAD = st.one_of(
    NEGATIVE,
    NAN_INF,
    SHORT_TEXT,
    st.booleans(),
    st.none(),
    st.lists(st.integers(), max_size=1),
    st.floats(min_value=MAX_MAGNITUDE * 1.01, max_value=1e308),
    st.integers(min_value=10**7),
    st.just(10**400),
)


@st.composite
def bad_stances(draw) -> tuple[Any, str, bool]:
    data = copy.deepcopy(STANCE)
    i = draw(st.integers(0, 2))
    kind = draw(
        st.sampled_from(
            [
                "key",
                "contact-key",
                "contacts",
                "contact",
                "missing",
                "position",
                "normal",
                "number",
                "facets",
                "vectors",
                "weights",
                "both-zero",
                "top",
            ]
        )
    )
    if kind == "key":
        key = draw(
            key_text(
                {
                    "contacts",
                    "friction",
                    "push_force",
                    "grasp_force",
                    "facets",
                    "directions",
                    "wrench",
                    "weights",
                    "dx",
                    "dtheta",
                    "reference",
                    "length_scale",
                    "swing_directions",
                    "base_directions",
                }
            )
        )
        data[key] = 1
        return data, key, False
    if kind == "contact-key":
        key = draw(key_text({"position", "normal"}))
        data["contacts"][i][key] = [0, 0, 1]
        return data, f"contacts.{i}.{key}", False
    if kind == "contacts":
        data["contacts"] = draw(
            st.one_of(st.just([]), SHORT_TEXT, st.integers(), st.none(), st.just({"a": 1}))
        )
        return data, "contacts", False
    if kind == "contact":
        data["contacts"][i] = draw(
            st.one_of(st.integers(), SHORT_TEXT, st.lists(st.integers(), max_size=3))
        )
        return data, f"contacts.{i}", False
    if kind == "missing":
        key = draw(st.sampled_from(["position", "normal", "contacts"]))
        if key == "contacts":
            del data["contacts"]
            return data, "contacts", False
        del data["contacts"][i][key]
        return data, f"contacts.{i}.{key}", False
    if kind in ("position", "normal"):
        bad = (
            VECTOR_BAD
            if kind == "position"
            else st.one_of(
                VECTOR_BAD, st.just([0, 0, 0]), st.just([1e-300, 0, 0]), st.just([0.0, -0.0, 0.0])
            )
        )
        data["contacts"][i][kind] = draw(bad)
        return data, f"contacts.{i}.{kind}", False
    if kind == "number":
        key = draw(
            st.sampled_from(
                ["friction", "push_force", "grasp_force", "dx", "dtheta", "length_scale"]
            )
        )
        bad = NUMBER_BAD if key != "length_scale" else st.one_of(NUMBER_BAD, st.just(0))
        data[key] = draw(bad)
        return data, key, False
    if kind == "facets":
        data["facets"] = draw(
            st.one_of(
                st.integers(max_value=2),
                st.integers(min_value=MAX_CONE_FACETS + 1),
                st.floats(),
                st.booleans(),
                SHORT_TEXT,
                st.none(),
            )
        )
        return data, "facets", False
    if kind == "vectors":
        key = draw(
            st.sampled_from(
                ["directions", "swing_directions", "base_directions", "wrench", "reference"]
            )
        )
        if key in ("wrench", "reference"):
            size = 6 if key == "wrench" else 3
            data[key] = draw(
                st.one_of(
                    st.lists(st.floats(-1, 1), max_size=8).filter(lambda v: len(v) != size),
                    st.lists(
                        st.one_of(NAN_INF, SHORT_TEXT, st.booleans()), min_size=size, max_size=size
                    ),
                    st.integers(),
                    SHORT_TEXT,
                )
            )
            return data, key, False
        which = draw(st.sampled_from(["list", "row"]))
        if which == "list":
            data[key] = draw(st.one_of(st.just([]), SHORT_TEXT, st.integers(), st.just({"a": 1})))
            return data, key, False
        data[key] = [[1.0, 0.0, 0.0], draw(st.one_of(VECTOR_BAD, st.just([0, 0, 0])))]
        return data, f"{key}.1", False
    if kind == "weights":
        which = draw(st.sampled_from(["table", "key", "value", "zero"]))
        if which == "table":
            data["weights"] = draw(
                st.one_of(st.integers(), SHORT_TEXT, st.lists(st.integers(), max_size=3))
            )
            return data, "weights", False
        if which == "key":
            key = draw(key_text({"a", "s", "b"}))
            data["weights"] = {key: 1}
            return data, f"weights.{key}", False
        if which == "value":
            key = draw(st.sampled_from(["a", "s", "b"]))
            data["weights"] = {"a": 1, key: draw(NUMBER_BAD)}
            return data, f"weights.{key}", False
        data["weights"] = {"a": 0, "s": 0.0}
        return data, "weights", False
    if kind == "both-zero":
        data["push_force"], data["grasp_force"] = 0, 0.0
        return data, "grasp_force", False
    return (
        draw(
            st.one_of(
                st.lists(st.integers(), max_size=2),
                st.integers(),
                SHORT_TEXT,
                st.none(),
                st.booleans(),
            )
        ),
        "<path>",
        False,
    )


@st.composite
def bad_stance_files(draw) -> tuple[bytes, str, bool]:
    """Raw file bytes (malformed JSON, not UTF-8, nested too deeply, huge integers) or a
    JSON-encoded bad stance."""
    kind = draw(st.sampled_from(["stance"] * 6 + ["malformed", "binary", "deep", "digits"]))
    if kind == "stance":
        data, field, prefix = draw(bad_stances())
        return json.dumps(data, allow_nan=True).encode(), field, prefix
    if kind == "malformed":
        text = draw(st.text(max_size=30)).strip()
        good_json = True
        try:
            json.loads(text)
        except ValueError:
            good_json = False
        return ("{" + text if good_json else text).encode(), "<path>", False
    if kind == "binary":
        return b"\xff\xfe" + draw(st.binary(max_size=20)), "<path>", False
    if kind == "deep":
        depth = draw(st.integers(5_000, 200_000))
        return ('{"contacts": ' + "[" * depth + "]" * depth + "}").encode(), "<path>", False
    digits = draw(st.integers(4_301, 20_000))
    return ('{"contacts": [], "friction": ' + "7" * digits + "}").encode(), "<path>", False


@FUZZ
@given(case=bad_stance_files())
def test_fuzzed_stance_json_is_one_line_error(case) -> None:
    payload, field, prefix = case
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "stance.json"
        path.write_bytes(payload)
        line = error_line(*invoke(["wrench", "--input", str(path)]))
        assert_names_field(line, str(path) if field == "<path>" else field, prefix=prefix)
    FIGURES["fuzz: stance JSON"] += 1


# -- CLI values ----------------------------------------------------------------------------
SEED_BAD = st.one_of(
    st.text(max_size=10).filter(lambda s: not re.fullmatch(r"\s*[0-9]+\s*", s)),
    st.integers(max_value=-1).map(str),
    st.integers(min_value=MAX_SEED + 1).map(str),
    st.sampled_from(["1e3", "0x10", "+3", "1_000", "٣", "3.0", "", " ", "9" * 5000]),
)
NUMERIC_SET = list(NUMERIC_GAIT)


@st.composite
def bad_set_items(draw) -> tuple[str, str]:
    """One bad ``--set`` item and the field its error names."""
    kind = draw(st.sampled_from(["format", "unknown", "not-number", "non-finite", "range", "enum"]))
    if kind == "format":
        item = draw(
            st.one_of(
                st.text(max_size=10).filter(lambda s: "=" not in s),
                st.text(max_size=6).map(lambda s: "=" + s),
                st.just(" =1"),
            )
        )
        return item, "--set"
    if kind == "unknown":
        key = draw(
            st.text(min_size=1, max_size=10).filter(
                lambda s: "=" not in s and s.strip() and s.strip() not in GaitParams.model_fields
            )
        )
        return f"{key}={draw(st.integers())}", f"--set {key.strip()}"
    key = draw(st.sampled_from(NUMERIC_SET))
    if kind == "not-number":
        raw = draw(SHORT_TEXT.filter(lambda s: "=" not in s and not _floatable(s)))
        return f"{key}={raw}", f"--set {key}"
    if kind == "non-finite":
        raw = draw(st.sampled_from(["nan", "NaN", "inf", "-inf", "Infinity", "1e400", "-1e999"]))
        return f"{key}={raw}", f"--set {key}"
    if kind == "range":
        value = draw(
            bad_gait_value(key).filter(
                lambda v: (
                    isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                )
            )
        )
        return f"{key}={value!r}", f"gait.{key}"
    key = draw(st.sampled_from(["swing_order", "overlap"]))
    value = draw(bad_gait_value(key).filter(lambda v: isinstance(v, str) and "=" not in v))
    return f"{key}={value}", f"gait.{key}"


def _floatable(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


STUDY_FLAGS = {
    "--robots": st.one_of(
        st.lists(
            SHORT_TEXT.filter(
                lambda s: (
                    "," not in s
                    and s.strip() not in ("", "ypp", "rpp")
                    and not s.strip().endswith(".toml")
                )
            ),
            min_size=1,
            max_size=3,
        ).map(lambda names: ",".join(["ypp", *names])),
        st.sampled_from(["", ",", " , ", "ypp,ypp", "nope.toml", "/nonexistent/r.toml"]),
    ),
    "--conditions": st.one_of(
        st.lists(
            SHORT_TEXT.filter(
                lambda s: "," not in s and s.strip() not in ("", "baseline", "speed-slow")
            ),
            min_size=1,
            max_size=3,
        ).map(lambda names: ",".join(["baseline", *names])),
        st.sampled_from(["", ",", "amble"]),  # amble: a paper condition, not in this study
    ),
    "--courses": st.one_of(
        STUDY_VALUES["courses"].filter(lambda v: isinstance(v, str)),
        st.sampled_from(["3", "0:", ":5", "0:1,2:3", "[0, 1]"]),
    ),
    "--workers": st.one_of(
        st.integers(max_value=0).map(str),
        SHORT_TEXT.filter(lambda s: not _positive_int_text(s)),
        st.sampled_from(["1.5", "two", "-1", "0"]),
    ),
}


def _positive_int_text(text: str) -> bool:
    """Whether click's INT type would accept ``text`` as a positive integer (it uses int(),
    which also takes " 5", "+5", "1_0" and non-ASCII digits)."""
    try:
        return int(text) >= 1
    except ValueError:
        return False


@st.composite
def bad_cli_calls(draw, config: Path, out: Path) -> tuple[list[str], str]:
    kind = draw(
        st.sampled_from(
            ["course --seed", "scene --course-seed", "trial --course-seed", "trial --set", "study"]
        )
    )
    if kind == "course --seed":
        return ["course", f"--seed={draw(SEED_BAD)}"], "--seed"
    if kind == "scene --course-seed":
        return [
            "scene",
            "--robot",
            "ypp",
            f"--course-seed={draw(SEED_BAD)}",
            "--out",
            str(out / "w.xml"),
        ], "--course-seed"
    if kind == "trial --course-seed":
        return [
            "trial",
            "--robot",
            "ypp",
            f"--course-seed={draw(SEED_BAD)}",
            "--strides",
            "1",
            "--json",
        ], "--course-seed"
    if kind == "trial --set":
        item, field = draw(bad_set_items())
        return [
            "trial",
            "--robot",
            "ypp",
            "--course-seed",
            "0",
            "--strides",
            "1",
            "--json",
            "--set",
            item,
        ], field
    flag = draw(st.sampled_from(sorted(STUDY_FLAGS)))
    return [
        "study",
        "--config",
        str(config),
        "--out",
        str(out / "out"),
        "--no-progress",
        f"{flag}={draw(STUDY_FLAGS[flag])}",
    ], flag


@FUZZ
@given(data=st.data())
def test_fuzzed_cli_values_are_one_line_errors(data) -> None:
    with tempfile.TemporaryDirectory() as name:
        tmp = Path(name)
        config = tmp / "study.toml"
        config.write_text(toml_dumps(TINY_STUDY), encoding="utf-8")
        args, field = data.draw(bad_cli_calls(config, tmp))
        assert_names_field(error_line(*invoke(args)), field)
        assert ledger_rows(tmp / "out") == 0 and not (tmp / "w.xml").exists()
    FIGURES["fuzz: CLI values"] += 1


# -- regressions found by the fuzzers, and the real process ---------------------------------
REGRESSIONS = [
    # (study TOML text, field)
    ('[study]\nrobots = ["a\\u0000b.toml"]\n', "study.robots.0"),  # NUL: ValueError in resolve
    ("[study]\nseed = " + "9" * 5000 + "\n", "study"),  # beyond int digit limit: ValueError
    ("x = " + "[" * 5000 + "]" * 5000 + "\n", "study"),  # RecursionError in tomllib
    ("[study]\nseed = 18446744073709551616\n", "study.seed"),  # > SQLite INTEGER
    ('[study]\ncourses = "0:100000000000"\n', "study.courses"),  # MemoryError
    ("[study]\ncourses = [18446744073709551616]\n", "study.courses.0"),
    ('[study]\ncourses = "٣:٥"\n', "study.courses"),  # non-ASCII digits
    ('[study]\nwall_time_budget_s = "600"\n', "study.wall_time_budget_s"),  # a string number
    ("[study]\nsim_time_budget_s = true\n", "study.sim_time_budget_s"),  # a bool number
    ('[conditions.baseline]\n[conditions."x\\n"]\nstride_length_m = 0.3\n', "conditions.x\n"),
    ("[conditions.baseline]\nstride_length_m = true\n", "conditions.baseline.stride_length_m"),
    ('[conditions.baseline]\n"a.b" = 1\n', "conditions.baseline.a.b"),
    (
        "[conditions.baseline]\nmax_base_speed_m_s = 1e-300\n",
        "conditions.baseline.max_base_speed_m_s",
    ),  # ValueError: array too large in planning
    ("[conditions.baseline]\nplanning_rate_hz = 1e300\n", "conditions.baseline.planning_rate_hz"),
    # 100 000 seeds with one duplicate: the duplicate check was quadratic (minutes)
    ("[study]\ncourses = [" + ", ".join(map(str, range(99_999))) + ", 7]\n", "study.courses"),
]


@pytest.mark.parametrize(("text", "field"), REGRESSIONS, ids=[f for _, f in REGRESSIONS])
def test_study_regressions(tmp_path: Path, text: str, field: str) -> None:
    config = tmp_path / "study.toml"
    config.write_text(text, encoding="utf-8")
    line = error_line(*invoke(["study", "--config", str(config), "--out", str(tmp_path / "o")]))
    assert_names_field(line, field)
    assert ledger_rows(tmp_path / "o") == 0
    FIGURES["fuzz: regression inputs"] += 1


ROBOT_REGRESSIONS = [
    # (mutation of ypp, field): each crashed MuJoCo's compiler or numpy before the fix
    (("limb_defaults", "joints", 0, "mass_kg"), 0.0, "limbs.0.joints.0.mass_kg"),
    (("base", "mass_kg"), 1e-30, "base.mass_kg"),
    (("gripper", "sphere_radius_m"), 1e300, "gripper.sphere_radius_m"),
    (("limb_defaults", "link_lengths_m"), [1e300, 0.8, 0.2], "limbs.0.link_lengths_m.0"),
    (("base", "size_m"), [1e300, 0.6, 0.1], "base.size_m.0"),
    (("gripper", "peripheral_count"), True, "gripper.peripheral_count"),
    (("base", "mass_kg"), "200", "base.mass_kg"),
]


@pytest.mark.parametrize(
    ("path", "value", "field"), ROBOT_REGRESSIONS, ids=[f for _, _, f in ROBOT_REGRESSIONS]
)
def test_robot_regressions(tmp_path: Path, path: tuple, value: Any, field: str) -> None:
    data = copy.deepcopy(YPP)
    _set(data, list(path), value)
    robot = tmp_path / "robot.toml"
    robot.write_text(toml_dumps(data), encoding="utf-8")
    args = ["scene", "--robot", str(robot), "--course-seed", "0", "--out", str(tmp_path / "w.xml")]
    assert_names_field(error_line(*invoke(args)), field)
    FIGURES["fuzz: regression inputs"] += 1


COURSE_REGRESSIONS = [
    ({"traversal_m": math.inf}, "course.traversal_m"),  # OverflowError in n_pairs
    ({"margin_m": math.nan}, "course.margin_m"),
    ({"pair_dx_m": (1e-300, 0.3)}, "course.pair_dx_m"),  # 1e301 pairs: MemoryError
    ({"rail_half_size_m": (0.06, 0.0, 0.015)}, "course.rail_half_size_m"),
]


@pytest.mark.parametrize(
    ("changes", "field"), COURSE_REGRESSIONS, ids=[f for _, f in COURSE_REGRESSIONS]
)
def test_course_params_regressions(changes: dict, field: str) -> None:
    from microgait.courses import CourseParams
    from microgait.errors import ConfigError

    with pytest.raises(ConfigError) as caught:
        CourseParams(**changes)
    assert caught.value.field == field
    FIGURES["fuzz: regression inputs"] += 1


CLI_REGRESSIONS = [
    (
        ["scene", "--robot", "ypp", "--course-seed", "0", "--base-height", "inf", "--out", "w.xml"],
        "--base-height",
    ),  # LinAlgError
    (
        ["scene", "--robot", "ypp", "--course-seed", "0", "--base-height", "1e9", "--out", "w.xml"],
        "--base-height",
    ),  # a KinematicsError without a field
    (["trial", "--robot", "ypp", "--course-seed", "0", "--wall-budget", "nan"], "--wall-budget"),
    (["course", "--seed", str(2**64)], "--seed"),
    (["course", "--seed", "٣"], "--seed"),
    (["course", "--sed", "3"], "--sed"),
]


@pytest.mark.parametrize(("args", "field"), CLI_REGRESSIONS, ids=[f for _, f in CLI_REGRESSIONS])
def test_cli_regressions(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, args, field) -> None:
    monkeypatch.chdir(tmp_path)
    assert_names_field(error_line(*invoke(args)), field)
    assert not (tmp_path / "w.xml").exists()
    FIGURES["fuzz: regression inputs"] += 1


def test_real_process_prints_one_line_and_no_traceback(tmp_path: Path) -> None:
    """The installed entry point, in fresh processes, on one bad input of each kind."""
    study = tmp_path / "study.toml"
    study.write_text('[study]\ncourses = "5:2"\n', encoding="utf-8")
    robot = tmp_path / "robot.toml"
    robot.write_text(builtin_path("ypp").read_text().replace("mass_kg = 200.0", "mass_kg = nan"))
    stance = tmp_path / "stance.json"
    stance.write_bytes(b'{"contacts": [{"position": [0, 0, 0], "normal": [0, 0, 0]}]}')
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100_000)
    cases = [
        (["study", "--config", str(study), "--out", str(tmp_path / "o")], "study.courses"),
        (["study", "--quick", "--workers", "0", "--out", str(tmp_path / "o")], "--workers"),
        (
            [
                "scene",
                "--robot",
                str(robot),
                "--course-seed",
                "1",
                "--out",
                str(tmp_path / "w.xml"),
            ],
            "base.mass_kg",
        ),
        (["wrench", "--input", str(stance)], "contacts.0.normal"),
        (["wrench", "--input", str(deep)], str(deep)),
        (
            ["trial", "--robot", "ypp", "--course-seed", "1", "--set", "kp_per_s2=nan"],
            "--set kp_per_s2",
        ),
        (["course", "--seed=-1"], "--seed"),
    ]
    for args, field in cases:
        proc = subprocess.run(
            [*microgait_command(), *args],
            capture_output=True,
            text=True,
            timeout=120,
            cwd=tmp_path,
            check=False,
        )
        assert_names_field(error_line(proc.returncode, proc.stderr), field)
        assert proc.stdout == ""
        FIGURES["fuzz: real processes"] += 1
    assert ledger_rows(tmp_path / "o") == 0


# -- accepted extremes never crash -----------------------------------------------------------
def _log_uniform(low: float, high: float) -> st.SearchStrategy[float]:
    return st.floats(math.log(low), math.log(high)).map(lambda v: min(max(math.exp(v), low), high))


VALID_EXTREMES: dict[str, st.SearchStrategy] = {
    "base.mass_kg": _log_uniform(MIN_MASS_KG, MAX_MASS_KG),
    "base.size_m.*": _log_uniform(MIN_LENGTH_M, MAX_LENGTH_M),
    # the peripheral spheres (radius 0.008 m on a 0.02 m ring) must lie within the sphere
    "gripper.sphere_radius_m": _log_uniform(0.028, MAX_LENGTH_M),
    "gripper.sphere_mass_kg": _log_uniform(MIN_MASS_KG, MAX_MASS_KG),
    "gripper.peripheral_ring_radius_m": _log_uniform(MIN_LENGTH_M, 0.035 - 0.008),
    "gripper.peripheral_mass_kg": _log_uniform(MIN_MASS_KG, MAX_MASS_KG),
    "limbs.#.link_lengths_m.*": _log_uniform(MIN_LENGTH_M, MAX_LENGTH_M),
    "limbs.#.link_density_kg_m": _log_uniform(MIN_MASS_KG, MAX_MASS_KG),
    "limbs.#.link_radius_m": _log_uniform(MIN_LENGTH_M, 0.5),  # hips are >= 0.6 m apart
    "limbs.#.joints.#.mass_kg": _log_uniform(MIN_MASS_KG, MAX_MASS_KG),
    "limbs.#.joints.#.motor_radius_m": _log_uniform(MIN_LENGTH_M, MAX_LENGTH_M),
    "limbs.#.joints.#.armature_kgm2": st.one_of(st.just(0.0), _log_uniform(1e-12, 1e12)),
    "limbs.#.joints.#.torque_limit_nm": _log_uniform(1e-12, 1e12),
}


@settings(FUZZ, max_examples=max(EXAMPLES // 5, 10))
@given(data=st.data())
def test_accepted_extreme_robots_build_or_fail_with_a_microgait_error(data) -> None:
    """What the spec accepts never reaches MuJoCo's compiler as an error (a ValueError
    traceback): the bounds of robots/spec.py keep every inertia above mjMINVAL."""
    from microgait.courses import generate_course
    from microgait.errors import MicrogaitError
    from microgait.execution.scene import build_scene
    from microgait.robots.spec import robot_from_dict

    robot = _robot_with_own_limbs()
    pattern = data.draw(st.sampled_from(sorted(VALID_EXTREMES)))
    path = _resolve(pattern, data.draw)
    if path[-1] == -1:
        path[-1] = data.draw(st.integers(0, 2))
    _set(robot, path, data.draw(VALID_EXTREMES[pattern]))
    spec = robot_from_dict(robot)  # accepted
    try:
        build_scene(spec, generate_course(0), 0.8)
    except MicrogaitError:
        pass  # e.g. a start stance out of reach: one line at the CLI
    FIGURES["fuzz: accepted extreme robots built"] += 1
