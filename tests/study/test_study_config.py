"""Study definitions: TOML files validate with one-line errors naming the field; the CLI
overrides; expansion into jobs; content-hash keys; random streams."""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import numpy as np
import pytest

from microgait.errors import ConfigError
from microgait.planning.gait import CONDITIONS, GaitParams
from microgait.robots import builtin_path
from microgait.study.config import (
    apply_overrides,
    default_study,
    load_study,
    quick_study,
    study_from_dict,
)
from microgait.study.jobs import current_versions, expand_jobs, trial_key, trial_seed_sequence

GOOD = """
[study]
name = "small"
seed = 3
courses = [4, 9, 2]
robots = ["rpp", "ypp"]
workers = 2
wall_time_budget_s = 120.0
sim_time_budget_s = 90.0

[conditions.baseline]
kp_per_s2 = 20000.0

[conditions.speed-slow]
max_base_speed_m_s = 0.10

[conditions.overlap-opt]
overlap = "opt"
"""


def write(tmp_path: Path, text: str, name: str = "study.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_good_file(tmp_path: Path) -> None:
    study = load_study(write(tmp_path, GOOD))
    assert (study.name, study.seed, study.workers) == ("small", 3, 2)
    assert study.courses == (4, 9, 2)
    assert study.robots == ("rpp", "ypp")
    assert study.condition_names == ("baseline", "speed-slow", "overlap-opt")
    assert (study.wall_time_budget_s, study.sim_time_budget_s) == (120.0, 90.0)
    # every condition is a change from the baseline, which changes the defaults
    slow = study.condition("speed-slow").params
    assert slow.max_base_speed_m_s == 0.10 and slow.kp_per_s2 == 20000.0
    assert study.condition("overlap-opt").params.overlap == "opt"
    assert study.condition_changes()["speed-slow"] == {"max_base_speed_m_s": 0.10}
    assert study.condition_changes()["baseline"] == {"kp_per_s2": 20000.0}


def test_toml_round_trip(tmp_path: Path) -> None:
    for study in (load_study(write(tmp_path, GOOD)), default_study(), quick_study()):
        again = load_study(write(tmp_path, study.to_toml(), "again.toml"))
        assert again == study


def test_default_is_the_paper_study() -> None:
    study = default_study()
    assert study.robots == ("ypp", "rpp")
    assert study.condition_names == tuple(CONDITIONS)
    assert study.courses == tuple(range(100))
    assert study.n_trials == 2 * 8 * 100
    for condition in study.conditions:
        assert condition.params == GaitParams(**CONDITIONS[condition.name])
    quick = quick_study()
    assert quick.robots == study.robots and quick.conditions == study.conditions
    assert 1 <= len(quick.courses) <= 5


def test_robot_file_relative_to_study(tmp_path: Path) -> None:
    text = builtin_path("ypp").read_text(encoding="utf-8").replace('name = "ypp"', 'name = "ypp2"')
    (tmp_path / "robots").mkdir()
    write(tmp_path / "robots", text, "mine.toml")
    study = load_study(write(tmp_path, '[study]\nrobots = ["ypp", "robots/mine.toml"]\n'))
    assert study.robots[1] == str((tmp_path / "robots" / "mine.toml").resolve())
    assert {job["robot_name"] for job in expand_jobs(study)} == {"ypp", "ypp2"}


BAD = [
    ("[studdy]\nname = 'x'\n", "studdy", "unknown section"),
    ("[study]\nfoo = 1\n", "study.foo", "unknown key"),
    ("[study]\nname = ''\n", "study.name", ""),
    ("[study]\nseed = -1\n", "study.seed", "greater than or equal to 0"),
    ("[study]\nseed = true\n", "study.seed", ""),
    ("[study]\ncourses = '5:5'\n", "study.courses", "A < B"),
    ("[study]\ncourses = 'a:b'\n", "study.courses", "range"),
    ("[study]\ncourses = [1, -2]\n", "study.courses.1", "non-negative"),
    ("[study]\ncourses = [1, 1]\n", "study.courses", "duplicate"),
    ("[study]\ncourses = []\n", "study.courses", "at least one"),
    ("[study]\nrobots = ['ypp', 'xyz']\n", "study.robots.1", "unknown robot"),
    ("[study]\nrobots = ['ypp', 'ypp']\n", "study.robots.1", "duplicate robot"),
    ("[study]\nrobots = ['ypp', 'missing.toml']\n", "study.robots.1", "file not found"),
    ("[study]\nrobots = []\n", "study.robots", ""),
    ("[study]\nworkers = 0\n", "study.workers", ""),
    ("[study]\nwall_time_budget_s = 0\n", "study.wall_time_budget_s", "greater than 0"),
    ("[study]\nsim_time_budget_s = nan\n", "study.sim_time_budget_s", ""),
    (
        "[conditions.speed-slow]\nmax_base_speed_m_s = 0\n",
        "conditions.speed-slow.max_base_speed_m_s",
        "Input should be greater than 0",
    ),
    (
        "[conditions.baseline]\n[conditions.x]\nswing_order = 'gallop'\n",
        "conditions.x.swing_order",
        "",
    ),
    ("[conditions.x]\nnot_a_parameter = 1\n", "conditions.x.not_a_parameter", "unknown parameter"),
    ('[conditions."bad name"]\n', "conditions.bad name", "names use"),
    (
        "[conditions.baseline]\n[conditions.same]\noverlap = 0.3\n",
        "conditions.same",
        "same gait parameters as conditions.baseline",
    ),
    ("conditions = 3\n", "conditions", "table"),
    ("[conditions]\n", "conditions", "at least one"),
    ("[study\n", "study", "malformed TOML"),
]


@pytest.mark.parametrize(("text", "field", "words"), BAD, ids=[b[1] + ":" + b[2] for b in BAD])
def test_bad_file_names_the_field(tmp_path: Path, text: str, field: str, words: str) -> None:
    with pytest.raises(ConfigError) as caught:
        load_study(write(tmp_path, text))
    assert caught.value.field == field, str(caught.value)
    assert words in caught.value.message
    assert "\n" not in str(caught.value)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="file not found"):
        load_study(tmp_path / "nope.toml")


def test_overrides() -> None:
    study = apply_overrides(
        default_study(), robots="rpp", conditions="speed-slow, baseline", courses="10:13", workers=3
    )
    assert study.robots == ("rpp",)
    assert study.condition_names == ("baseline", "speed-slow")  # the study's order
    assert study.courses == (10, 11, 12)
    assert study.workers == 3
    assert apply_overrides(study) == study


@pytest.mark.parametrize(
    ("kwargs", "flag"),
    [
        ({"conditions": "baseline,gallop"}, "--conditions"),
        ({"conditions": ""}, "--conditions"),
        ({"robots": "ypp,xyz"}, "--robots"),
        ({"robots": "ypp,ypp"}, "--robots"),
        ({"courses": "3:1"}, "--courses"),
        ({"courses": "2:2"}, "--courses"),
        ({"courses": "-1:3"}, "--courses"),
        ({"courses": "abc"}, "--courses"),
        ({"courses": "0,1"}, "--courses"),
        ({"workers": 0}, "--workers"),
    ],
)
def test_bad_override_names_the_flag(kwargs: dict, flag: str) -> None:
    with pytest.raises(ConfigError) as caught:
        apply_overrides(default_study(), **kwargs)
    assert caught.value.field == flag


def test_expansion_order_and_count() -> None:
    study = apply_overrides(default_study(), courses="5:9")
    jobs = expand_jobs(study)
    assert len(jobs) == 2 * 8 * 4 == study.n_trials
    labels = [(j["robot_name"], j["condition"], j["course_seed"]) for j in jobs]
    expected = [(r, c, s) for r in ("ypp", "rpp") for c in CONDITIONS for s in range(5, 9)]
    assert labels == expected
    first = jobs[0]
    assert set(first) == {
        "robot_name",
        "robot",
        "condition",
        "params",
        "course_seed",
        "study_seed",
        "wall_time_budget_s",
        "sim_time_budget_s",
        "traversal_m",
    }
    assert first["study_seed"] == study.seed
    assert first["traversal_m"] == 10.0
    assert first["params"] == GaitParams().to_dict()
    assert jobs[8 * 4]["robot"]["name"] == "rpp"
    assert json.loads(json.dumps(jobs)) == jobs
    assert pickle.loads(pickle.dumps(jobs)) == jobs


def test_keys() -> None:
    study = apply_overrides(default_study(), courses="0:3")
    versions = current_versions()
    jobs = expand_jobs(study)
    keys = [trial_key(job, versions) for job in jobs]
    assert len(set(keys)) == len(jobs)
    assert keys == [trial_key(job, versions) for job in expand_jobs(study)]
    job = jobs[0]
    assert trial_key({**job, "condition": "renamed"}, versions) == keys[0]
    assert trial_key({**job, "wall_time_budget_s": 1.0}, versions) == keys[0]
    changed = {**job, "params": {**job["params"], "kp_per_s2": 2e4}}
    assert trial_key(changed, versions) != keys[0]
    assert trial_key({**job, "study_seed": 1}, versions) != keys[0]
    assert trial_key({**job, "sim_time_budget_s": 1.0}, versions) != keys[0]
    assert trial_key(job, {**versions, "mujoco": "9.9.9"}) != keys[0]
    assert set(versions) == {"microgait", "mujoco", "numpy"}


def test_seed_streams() -> None:
    def draw(course: int, study: int) -> np.ndarray:
        return np.random.default_rng(trial_seed_sequence(course, study)).random(4)

    np.testing.assert_array_equal(draw(3, 0), draw(3, 0))
    assert not np.allclose(draw(3, 0), draw(4, 0))
    assert not np.allclose(draw(3, 0), draw(3, 1))
    children = trial_seed_sequence(3, 0).spawn(2)
    assert not np.allclose(
        np.random.default_rng(children[0]).random(4), np.random.default_rng(children[1]).random(4)
    )


def test_study_from_dict_rejects_non_table() -> None:
    with pytest.raises(ConfigError) as caught:
        study_from_dict({"study": 3})
    assert caught.value.field == "study"
