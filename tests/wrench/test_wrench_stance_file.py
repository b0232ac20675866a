"""Stance file back end of ``microgait wrench``: validation, analysis, report."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
from wrench_cases import STANCE_POSITIONS_M

from microgait.errors import ConfigError
from microgait.wrench import (
    ContactModel,
    DisturbanceDirections,
    FeasibleWrenchSet,
    ScoreParams,
    analyse_stance,
    contact_configuration_score,
    format_stance_report,
    load_stance_file,
)

VALID = {
    "contacts": [{"position": list(p), "normal": [0, 0, 1]} for p in STANCE_POSITIONS_M],
    "friction": 0.8,
    "push_force": 200,
    "grasp_force": 260,
    "facets": 6,
    "directions": [[1, 0, 0], [0, 2, 0], [0, 0, -1]],
    "wrench": [20, 0, 10, 0, 15, 0],
    "weights": {"a": 0.5, "s": 0.5},
    "dx": 0.02,
    "dtheta": 0.01,
    "reference": [0.0, 0.0, 0.1],
    "length_scale": 1.5,
    "swing_directions": [[1, 0, 0.5]],
}


def test_analysis_matches_the_library() -> None:
    result = analyse_stance(copy.deepcopy(VALID))
    model = ContactModel(friction_coefficient=0.8, cone_facets=6, max_push_force_n=200)
    wrench_set = FeasibleWrenchSet(
        STANCE_POSITIONS_M, np.tile([0, 0, 1.0], (4, 1)), model, [0, 0, 0.1], 1.5
    )
    unit = np.array([[1, 0, 0], [0, 1, 0], [0, 0, -1.0]])
    np.testing.assert_allclose(result["directions"], unit)
    np.testing.assert_allclose(result["force_support"], wrench_set.force_support(unit))
    np.testing.assert_allclose(result["torque_support"], wrench_set.torque_support(unit))
    wrench = np.array(VALID["wrench"], dtype=float)
    assert result["contains"] is wrench_set.contains(wrench)
    assert result["margin"] == pytest.approx(wrench_set.margin(wrench), abs=1e-6)
    swing = np.array([[1, 0, 0.5]])
    expected = contact_configuration_score(
        wrench_set,
        ScoreParams(w_a=0.5, w_s=0.5, w_b=0.0, dx_m=0.02, dtheta_rad=0.01),
        swing=DisturbanceDirections(swing, swing),
        arbitrary=DisturbanceDirections(unit, unit),
    )
    assert result["score"] == pytest.approx(
        {"total": expected.total, "a": expected.a, "s": expected.s, "b": expected.b}
    )
    json.dumps(result)  # plain JSON types only


def test_minimal_file_uses_defaults() -> None:
    result = analyse_stance({"contacts": VALID["contacts"]})
    assert len(result["force_support"]) == 200
    assert "contains" not in result and "margin" not in result
    assert result["score"]["s"] == pytest.approx(result["score"]["a"])
    report = format_stance_report(result)
    assert "contacts: 4" in report and "score s =" in report


def test_report_mentions_the_wrench_verdict() -> None:
    outside = copy.deepcopy(VALID)
    outside["wrench"] = [5000, 0, 0, 0, 0, 0]
    result = analyse_stance(outside)
    assert result["contains"] is False and result["margin"] < 0
    assert "OUTSIDE" in format_stance_report(result)


def _with(path: str, value: object) -> dict:
    data = copy.deepcopy(VALID)
    target = data
    keys = path.split(".")
    for key in keys[:-1]:
        target = target[int(key)] if isinstance(target, list) else target[key]
    last = keys[-1]
    if value is _DELETE:
        del target[last]
    elif isinstance(target, list):
        target[int(last)] = value
    else:
        target[last] = value
    return data


_DELETE = object()


@pytest.mark.parametrize(
    ("path", "value", "field"),
    [
        ("contacts", [], "contacts"),
        ("contacts", "four", "contacts"),
        ("contacts.2", [0, 0, 1], "contacts.2"),
        ("contacts.2.normal", [0, 0, 0], "contacts.2.normal"),
        ("contacts.1.normal", [0, 1], "contacts.1.normal"),
        ("contacts.0.position", [0, "x", 0], "contacts.0.position"),
        ("contacts.0.position", [0, float("nan"), 0], "contacts.0.position"),
        ("contacts.3.position", _DELETE, "contacts.3.position"),
        ("contacts.3.radius", 0.05, "contacts.3.radius"),
        ("friction", -0.5, "friction"),
        ("friction", "high", "friction"),
        ("push_force", -1, "push_force"),
        ("grasp_force", float("inf"), "grasp_force"),
        ("grasp_force", True, "grasp_force"),
        ("facets", 2, "facets"),
        ("facets", 6.5, "facets"),
        ("directions", [[1, 0, 0], [0, 0, 0]], "directions.1"),
        ("directions", [], "directions"),
        ("wrench", [1, 2, 3], "wrench"),
        ("weights", {"a": -1}, "weights.a"),
        ("weights", {"x": 1}, "weights.x"),
        ("weights", {"a": 0, "s": 0}, "weights"),
        ("weights", [1, 0, 0], "weights"),
        ("dx", -0.01, "dx"),
        ("dtheta", None, "dtheta"),
        ("reference", [0, 0], "reference"),
        ("length_scale", 0, "length_scale"),
        ("swing_directions", [[0, 0, 0]], "swing_directions.0"),
        ("base_directions", "x", "base_directions"),
        ("gravity", 9.81, "gravity"),
    ],
)
def test_each_bad_field_is_named(path: str, value: object, field: str) -> None:
    with pytest.raises(ConfigError) as info:
        analyse_stance(_with(path, value))
    assert info.value.field == field


def test_push_and_grasp_cannot_both_be_zero() -> None:
    data = copy.deepcopy(VALID)
    data["push_force"], data["grasp_force"] = 0, 0
    with pytest.raises(ConfigError) as info:
        analyse_stance(data)
    assert info.value.field == "grasp_force"


def test_load_stance_file(tmp_path: Path) -> None:
    good = tmp_path / "stance.json"
    good.write_text(json.dumps(VALID))
    assert load_stance_file(good) == VALID
    with pytest.raises(ConfigError) as info:
        load_stance_file(tmp_path / "missing.json")
    assert "missing.json" in info.value.field
    bad = tmp_path / "bad.json"
    bad.write_text('{"contacts": [}')
    with pytest.raises(ConfigError, match="invalid JSON at line 1"):
        load_stance_file(bad)
    array = tmp_path / "array.json"
    array.write_text("[1, 2]")
    with pytest.raises(ConfigError, match="JSON object"):
        load_stance_file(array)
    with pytest.raises(ConfigError):
        analyse_stance([1, 2])  # type: ignore[arg-type]
