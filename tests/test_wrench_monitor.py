"""The trial's wrench monitor: the bound that lets it skip table queries is a true lower
bound, and skipping changes no result of a trial."""

from __future__ import annotations

import numpy as np
import pytest

from microgait.errors import ConfigError
from microgait.execution.monitor import MonitorSettings, WrenchMonitor
from microgait.execution.trial import TrialOptions, TrialRunner
from microgait.planning.gait import condition_params
from microgait.robots import load_robot
from microgait.wrench.compliant_set import CompliantStanceSet
from microgait.wrench.gripper_set import GripperWrenchSet


def _stance():
    """Four grippers on tilted rails: {limb: (gripper centre, normal, engaged)}."""
    rng = np.random.default_rng(4)
    names = ("LF", "RF", "LH", "RH")
    corners = [(0.4, 0.3, 0), (0.4, -0.3, 0), (-0.4, 0.3, 0), (-0.4, -0.3, 0)]
    contacts = {}
    for n, c in zip(names, corners):
        normal = np.array([0.0, 0.0, 1.0]) + 0.2 * rng.normal(size=3)
        normal /= np.linalg.norm(normal)
        contacts[n] = (np.array(c) + 0.02 * rng.normal(size=3), normal, True)
    return tuple((n, True) for n in names), contacts


def _monitor(model: str = "gripper") -> WrenchMonitor:
    settings = MonitorSettings(model, (25.0, 25.0, 25.0), (0.35, 0.4, 0.3), (0.35, 0.4, 0.3), 10.0)
    return WrenchMonitor(load_robot("ypp"), settings)


@pytest.mark.parametrize("model", ["compliant", "gripper", "point"])
def test_lower_bound_never_exceeds_the_margin(model: str) -> None:
    monitor = _monitor(model)
    key, contacts = _stance()
    com = np.array([0.0, 0.0, 0.35])
    rng = np.random.default_rng(0)
    assert monitor.lower_bound(key, com, np.zeros(6)) == -np.inf  # nothing queried yet
    monitor.rebuild(key, contacts, com)
    monitor.margin(com, np.array([5.0, 0.0, 0.0, 0.0, 1.0, 0.0]))
    gaps = []
    for _ in range(400):
        w = rng.normal(size=6) * rng.choice([1.0, 30.0, 300.0])
        c = com + 0.05 * rng.normal(size=3)  # the COM moves within a stance
        bound = monitor.lower_bound(key, c, w)
        fresh = _monitor(model)
        fresh._set, fresh._key, fresh._reference = monitor._set, key, monitor._reference
        exact = fresh.margin(c, w)
        assert bound <= exact + 1e-9
        gaps.append(exact - bound)
    # the bound is tight near the last queried wrench (it is what makes skipping pay)
    w0 = np.array(monitor._last_wrench)
    assert monitor.lower_bound(key, com, w0) == pytest.approx(monitor.last_margin, abs=1e-9)
    assert max(gaps) > 0.0
    # a new stance forgets the last query
    three = key[:3]
    monitor.rebuild(three, contacts, com)
    monitor.margin(com, np.zeros(6))
    assert monitor.lower_bound(key, com, np.zeros(6)) == -np.inf


def test_the_stance_set_counts_released_grippers_as_friction_only() -> None:
    """A touching gripper without adhesion adds push and friction, never pull."""
    monitor = _monitor()
    key, contacts = _stance()
    contacts["LF"] = (contacts["LF"][0], np.array([0.0, 0.0, 1.0]), True)
    com = np.array([0.0, 0.0, 0.35])
    toward_rails = np.array([[0.0, 0.0, -1.0, 0.0, 0.0, 0.0]])
    away = -toward_rails
    monitor.rebuild(key[1:], contacts, com)  # three engaged grippers
    pull_3, push_3 = monitor._set.support(toward_rails)[0], monitor._set.support(away)[0]
    released = ((key[0][0], False), *key[1:])
    monitor.rebuild(released, {**contacts, "LF": (*contacts["LF"][:2], False)}, com)
    assert monitor._set.n_contacts == 4 and not monitor._set.engaged[0]
    # still three engaged grippers (same derating): LF adds nothing toward the rails ...
    assert monitor._set.support(toward_rails)[0] == pytest.approx(pull_3, rel=1e-12)
    # ... and its cone's 260 N push away from them, derated like the rest
    assert monitor._set.support(away)[0] == pytest.approx(push_3 + 0.4 * 260.0, rel=1e-9)


def test_the_compliant_set_shares_the_load_among_engaged_grippers_only() -> None:
    """A touching gripper without adhesion is left out of the load sharing (it cannot pull;
    its push is not counted); with no gripper engaged the stance is its friction cones."""
    monitor = _monitor("compliant")
    key, contacts = _stance()
    com = np.array([0.0, 0.0, 0.35])
    monitor.rebuild(key[1:], contacts, com)
    three = monitor._set
    released = ((key[0][0], False), *key[1:])
    monitor.rebuild(released, {**contacts, "LF": (*contacts["LF"][:2], False)}, com)
    assert isinstance(monitor._set, CompliantStanceSet) and monitor._set.n_contacts == 3
    np.testing.assert_array_equal(monitor._set.distribution, three.distribution)
    loose = {n: (*c[:2], False) for n, c in contacts.items()}
    monitor.rebuild(tuple((n, False) for n, _ in key), loose, com)
    assert isinstance(monitor._set, GripperWrenchSet) and not monitor._set.engaged.any()
    assert monitor.margin(com, np.array([0.0, 0.0, -50.0, 0.0, 0.0, 0.0])) < 0.0  # no pull


def test_monitor_settings_name_an_unknown_model() -> None:
    with pytest.raises(ConfigError) as info:
        MonitorSettings("sticky")
    assert info.value.field == "contact_model"


@pytest.mark.slow
def test_skipping_queries_changes_no_trial_result() -> None:
    """With a time series the monitor queries the table every chunk (exact margins in the
    series); without, it skips where the bound decides. Same trial, to the bit."""
    results, queries = [], []
    for record in (0, 10):
        runner = TrialRunner(
            load_robot("rpp"),
            2,
            condition_params("baseline"),
            "baseline",
            TrialOptions(traversal_m=0.8, record_every=record),
        )
        query, calls = runner.wrench_monitor.margin, []
        runner.wrench_monitor.margin = lambda *a, _q=query, _c=calls: (_c.append(1), _q(*a))[1]
        results.append(runner.run())
        queries.append(len(calls))
    skipped, exact = results
    chunks = exact.sim_steps // 10
    assert exact.sim_steps > 5000 and queries[1] >= 0.9 * chunks  # (the filter warms up first)
    assert queries[0] < 0.5 * queries[1]  # most queries are skipped
    assert skipped.success and exact.success
    assert skipped.min_wrench_margin_n == exact.min_wrench_margin_n
    assert skipped.metrics == exact.metrics
    assert skipped.sim_steps == exact.sim_steps
