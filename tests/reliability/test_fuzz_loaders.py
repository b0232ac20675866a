"""Fuzzing the loaders themselves: study and robot TOML, stance JSON and ``--set``.

``test_bad_input.py`` breaks one field of a valid input at a time, so it knows which field
the error must name. These tests feed the loaders anything at all (random text and bytes,
random TOML and JSON documents that mix the real keys with junk, random ``key=value``
items) and check the one promise that holds for every input: the loader returns a valid
object or raises :class:`~microgait.errors.ConfigError`, promptly; never another
exception, never a hang.

The budget is small (about 20 s on a 2-core machine): ``MICROGAIT_FUZZ_LOADER_EXAMPLES``
sets the examples per test (default 300), ``MICROGAIT_FUZZ_RANDOM=1`` draws new inputs.
"""

from __future__ import annotations

import json
import math
import os
import string
import tempfile
import time
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from reliability_support import FIGURES, toml_dumps

from microgait.errors import ConfigError
from microgait.planning.gait import GaitParams, condition_params, parse_set_option
from microgait.robots.spec import load_robot_toml
from microgait.study.config import load_study
from microgait.wrench.stance_file import analyse_stance, load_stance_file

EXAMPLES = int(os.environ.get("MICROGAIT_FUZZ_LOADER_EXAMPLES", "300"))
FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=None,
    derandomize=not os.environ.get("MICROGAIT_FUZZ_RANDOM"),
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
#: Longest one load may take [s] (a hang or a blow-up shows as a slow load).
SLOW_S = 5.0

# -- documents ------------------------------------------------------------------------------
STUDY_KEYS = [
    "name",
    "seed",
    "courses",
    "robots",
    "workers",
    "wall_time_budget_s",
    "sim_time_budget_s",
    "traversal_m",
]
GAIT_KEYS = sorted(GaitParams.model_fields)
ROBOT_KEYS = [
    "name",
    "base",
    "gripper",
    "limbs",
    "limb_defaults",
    "description",
    "mass_kg",
    "size_m",
    "sphere_radius_m",
    "peripheral_count",
    "link_lengths_m",
    "joints",
    "axis",
    "range_deg",
    "mount_position_m",
    "side",
]
STANCE_KEYS = [
    "contacts",
    "position",
    "normal",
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
    "a",
    "s",
    "b",
]

NUMBERS = st.one_of(
    st.integers(-(10**20), 10**20),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, 1, -1, 0.5, 1e-300, 1e308, 2**63, 10**400]),
)
SCALARS = st.one_of(
    NUMBERS,
    st.booleans(),
    st.text(max_size=12),
    st.sampled_from(
        [
            "ypp",
            "rpp",
            "0:3",
            "opt",
            "left",
            "right",
            "roll",
            "pitch",
            "yaw",
            "x.toml",
            "٣:٥",
            "1_0",
        ]
    ),
)


def documents(keys: list[str]) -> st.SearchStrategy[Any]:
    """Nested tables whose keys are mostly real ones (so validation runs deep)."""
    key = st.one_of(st.sampled_from(keys), st.text(min_size=1, max_size=6))
    leaf = st.one_of(SCALARS, st.lists(SCALARS, max_size=6))
    return st.recursive(
        st.dictionaries(key, leaf, max_size=6),
        lambda inner: st.dictionaries(
            key, st.one_of(leaf, inner, st.lists(inner, max_size=4)), max_size=6
        ),
        max_leaves=30,
    )


@st.composite
def toml_texts(draw, keys: list[str]) -> str:
    kind = draw(st.sampled_from(["document", "text", "spliced"]))
    if kind == "text":
        return draw(st.text(alphabet=st.characters(codec="utf-8"), max_size=200))
    data = draw(documents(keys))
    try:
        text = toml_dumps({k: v for k, v in data.items()})
    except (TypeError, ValueError):
        text = ""
    if kind == "spliced":  # cut the document and splice in junk: malformed TOML
        cut = draw(st.integers(0, len(text)))
        junk = draw(st.text(alphabet=string.printable, max_size=20))
        text = text[:cut] + junk + text[cut:]
    return text


def _timed_load(load, *args) -> str:
    started = time.perf_counter()
    try:
        load(*args)
        outcome = "accepted"
    except ConfigError:
        outcome = "clean errors"
    elapsed = time.perf_counter() - started
    assert elapsed < SLOW_S, f"{load.__name__} took {elapsed:.1f} s"  # a hang or blow-up
    FIGURES["fuzz loaders: cases"] += 1
    FIGURES[f"fuzz loaders: {outcome}"] += 1
    FIGURES["fuzz loaders: tracebacks or hangs"] += 0  # any would have failed the test
    return outcome


# -- the tests ----------------------------------------------------------------------------------
@FUZZ
@given(text=toml_texts(STUDY_KEYS + ["study", "conditions", "baseline", *GAIT_KEYS[:12]]))
def test_the_study_loader_accepts_or_raises_config_error(text: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "study.toml"
        path.write_text(text, encoding="utf-8")
        _timed_load(load_study, path)


@FUZZ
@given(text=toml_texts(ROBOT_KEYS))
def test_the_robot_loader_accepts_or_raises_config_error(text: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "robot.toml"
        path.write_text(text, encoding="utf-8")
        _timed_load(load_robot_toml, path)


@st.composite
def stance_bytes(draw) -> bytes:
    kind = draw(st.sampled_from(["document", "stance", "bytes", "spliced"]))
    if kind == "bytes":
        return draw(st.binary(max_size=200))
    if kind == "stance":  # near-valid: a few contacts with random numbers
        n = draw(st.integers(0, 4))
        vector = st.lists(NUMBERS, min_size=2, max_size=4)
        contacts = [{"position": draw(vector), "normal": draw(vector)} for _ in range(n)]
        data: Any = {"contacts": contacts}
        for key in draw(st.lists(st.sampled_from(STANCE_KEYS[3:]), max_size=3, unique=True)):
            data[key] = draw(st.one_of(SCALARS, st.lists(NUMBERS, max_size=6)))
    else:
        data = draw(documents(STANCE_KEYS))
    try:
        text = json.dumps(data)  # NaN and Infinity as Python writes them: the loader copes
    except (TypeError, ValueError):
        text = "{}"
    if kind == "spliced":
        cut = draw(st.integers(0, len(text)))
        text = text[:cut] + draw(st.text(max_size=10)) + text[cut:]
    return text.encode("utf-8", "surrogatepass")


def _load_and_analyse(path: Path) -> None:
    analyse_stance(load_stance_file(path))


@FUZZ
@given(raw=stance_bytes())
def test_the_stance_loader_accepts_or_raises_config_error(raw: bytes) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "stance.json"
        path.write_bytes(raw)
        _timed_load(_load_and_analyse, path)


SET_ITEMS = st.one_of(
    st.text(max_size=30),
    st.builds(
        lambda k, v: f"{k}={v}",
        st.one_of(st.sampled_from(GAIT_KEYS), st.text(max_size=8)),
        st.one_of(
            st.text(max_size=12),
            NUMBERS.map(
                lambda n: repr(n) if not isinstance(n, float) or math.isfinite(n) else str(n)
            ),
            st.sampled_from(
                [
                    "opt",
                    "true",
                    "False",
                    "1_000",
                    "٣",
                    "1e400",
                    "nan",
                    " 0.3 ",
                    "1,2,3",
                    "0.1,0.2,0.3",
                    "1,2",
                    "+.5",
                    "-0",
                ]
            ),
        ),
    ),
)


def _parse_and_build(items: list[str]) -> None:
    condition_params("baseline", parse_set_option(items))


@FUZZ
@given(items=st.lists(SET_ITEMS, max_size=4))
def test_the_set_parser_accepts_or_raises_config_error(items: list[str]) -> None:
    _timed_load(_parse_and_build, items)
