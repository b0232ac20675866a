"""Disturbance tables: validation with the field named, and reproducible random streams."""

from __future__ import annotations

import numpy as np
import pytest

from microgait.disturbances import load_disturbances, parse_disturbances
from microgait.disturbances.sampling import IMPULSE_STREAM, ImpactStream, disturbance_rng
from microgait.disturbances.spec import ImpulseSpec
from microgait.errors import ConfigError


def test_issue_format_parses(tmp_path):
    path = tmp_path / "d.toml"
    path.write_text(
        '[disturbance]\nkind = "constant"\nforce_n = [0.0, 20.0, 0.0]\n'
        "torque_nm = [0.0, 0.0, 0.0]\n"
    )
    dist = load_disturbances(path)
    assert dist.to_list()[0]["force_n"] == [0.0, 20.0, 0.0]
    assert dist.payload is None


def test_array_of_tables(tmp_path):
    path = tmp_path / "d.toml"
    path.write_text(
        '[[disturbance]]\nkind = "payload"\nmass_kg = 20.0\n'
        '[[disturbance]]\nkind = "noise"\nposition_std_m = 0.002\n'
    )
    dist = load_disturbances(path)
    assert [s.kind for s in dist.specs] == ["payload", "noise"]
    assert dist.payload is not None and dist.payload.inertia()[0] == pytest.approx(20.0 * 0.04 / 6)


@pytest.mark.parametrize(
    ("table", "field"),
    [
        ({"kind": "gust"}, "disturbance.kind"),
        ({"kind": "constant", "force": [1, 2, 3]}, "disturbance.force"),
        ({"kind": "impulse", "magnitude_n": 10.0}, "disturbance.rate_hz"),
        ({"kind": "impulse", "rate_hz": -1.0, "magnitude_n": 1.0}, "disturbance.rate_hz"),
        (
            {"kind": "impulse", "rate_hz": 1.0, "magnitude_n": 1.0, "direction": "fixed"},
            "disturbance.direction_vector",
        ),
        ({"kind": "payload", "mass_kg": 0.0}, "disturbance.mass_kg"),
        ({"kind": "noise", "position_std_m": "1"}, "disturbance.position_std_m"),
    ],
)
def test_errors_name_the_field(table, field):
    with pytest.raises(ConfigError) as info:
        parse_disturbances(table)
    assert info.value.field == field


def test_two_payloads_refused():
    with pytest.raises(ConfigError, match="at most one payload"):
        parse_disturbances([{"kind": "payload", "mass_kg": 1.0}] * 2)


def _impacts(study_seed: int, magnitude: float = 100.0):
    spec = ImpulseSpec(
        rate_hz=2.0,
        magnitude_n=magnitude,
        magnitude_distribution="uniform",
        magnitude_spread_n=0.5 * magnitude,
    )
    stream = ImpactStream(spec, disturbance_rng(study_seed, 3, IMPULSE_STREAM, 0))
    return [stream.due(t) for t in np.arange(0, 20, 0.5)]


def test_streams_are_reproducible_and_follow_the_study_seed():
    a, b, c = _impacts(0), _impacts(0), _impacts(1)
    flat = lambda runs: [(i.time_s, tuple(i.force_n)) for run in runs for i in run]  # noqa: E731
    assert flat(a) == flat(b)
    assert flat(a) != flat(c)


def test_level_scales_magnitudes_and_keeps_times_and_directions():
    low = [i for run in _impacts(0, 50.0) for i in run]
    high = [i for run in _impacts(0, 200.0) for i in run]
    assert [i.time_s for i in low] == [i.time_s for i in high]
    for a, b in zip(low, high):
        np.testing.assert_allclose(b.force_n, 4.0 * a.force_n, rtol=1e-12)


def test_poisson_rate():
    spec = ImpulseSpec(rate_hz=5.0, magnitude_n=1.0)
    stream = ImpactStream(spec, disturbance_rng(0, 0, IMPULSE_STREAM, 0))
    count = len(stream.due(2000.0))
    assert abs(count - 10000) < 4 * np.sqrt(10000)
