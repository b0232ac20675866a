"""The [disturbance] table of a study: inherited, replaced, keyed, round-tripped."""

from __future__ import annotations

import pytest

from microgait.errors import ConfigError
from microgait.study.config import load_study, study_from_dict
from microgait.study.jobs import current_versions, expand_jobs, trial_key

PUSH = {"kind": "impulse", "rate_hz": 1.0, "magnitude_n": 50.0}


def _study(**extra):
    return study_from_dict(
        {
            "study": {"courses": "0:2", "robots": ["ypp"], "seed": 3},
            "conditions": {
                "baseline": {},
                "pushed": {"disturbance": PUSH},
                "slow": {"max_base_speed_m_s": 0.1},
            },
            **extra,
        }
    )


def test_conditions_carry_their_disturbance_and_jobs_their_seed():
    study = _study()
    assert study.condition("baseline").disturbance is None
    assert study.condition("pushed").disturbance.to_list()[0]["magnitude_n"] == 50.0
    jobs = expand_jobs(study)
    pushed = [j for j in jobs if j["condition"] == "pushed"]
    assert all(j["disturbance"][0]["kind"] == "impulse" for j in pushed)
    assert all("disturbance" not in j for j in jobs if j["condition"] != "pushed")
    assert {j["study_seed"] for j in jobs} == {3}


def test_undisturbed_keys_do_not_change_and_disturbed_keys_differ():
    jobs = expand_jobs(_study())
    versions = current_versions()
    plain = next(j for j in jobs if j["condition"] == "baseline")
    pushed = next(j for j in jobs if j["condition"] == "pushed")
    assert "disturbance" not in plain
    assert trial_key(plain, versions) != trial_key(pushed, versions)
    bare = {k: v for k, v in pushed.items() if k != "disturbance"}
    assert trial_key(bare, versions) == trial_key(plain, versions)


def test_study_level_table_applies_unless_replaced():
    study = _study(disturbance={"kind": "noise", "position_std_m": 0.001})
    assert study.condition("baseline").disturbance.specs[0].kind == "noise"
    assert study.condition("slow").disturbance.specs[0].kind == "noise"
    assert study.condition("pushed").disturbance.specs[0].kind == "impulse"


def test_same_gait_other_disturbance_is_a_condition_of_its_own():
    study = study_from_dict(
        {
            "study": {"courses": "0:1", "robots": ["ypp"]},
            "conditions": {"baseline": {}, "b-50": {"disturbance": PUSH}},
        }
    )
    assert len(study.conditions) == 2
    with pytest.raises(ConfigError, match="same gait parameters and disturbances"):
        study_from_dict(
            {
                "study": {"courses": "0:1", "robots": ["ypp"]},
                "conditions": {"a": {"disturbance": PUSH}, "b": {"disturbance": PUSH}},
            }
        )


def test_error_names_the_condition_field():
    with pytest.raises(ConfigError) as info:
        study_from_dict(
            {
                "study": {"courses": "0:1", "robots": ["ypp"]},
                "conditions": {"baseline": {}, "x": {"disturbance": {"kind": "impulse"}}},
            }
        )
    assert info.value.field == "conditions.x.disturbance.rate_hz"


def test_toml_round_trip(tmp_path):
    study = _study(disturbance={"kind": "constant", "force_n": [0.0, 5.0, 0.0]})
    path = tmp_path / "study.toml"
    path.write_text(study.to_toml())
    again = load_study(path)
    for a, b in zip(study.conditions, again.conditions):
        assert (a.name, a.params, a.disturbance) == (b.name, b.params, b.disturbance)
