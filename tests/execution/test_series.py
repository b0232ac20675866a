"""The recorded time series of a real trial: names, shapes, consistency, and files."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from microgait.execution.series import SIGNALS, TrialSeries
from microgait.execution.trial import TrialOptions, TrialRunner
from microgait.planning.gait import condition_params
from microgait.robots import load_robot


@pytest.fixture(scope="module")
def recorded():
    runner = TrialRunner(
        load_robot("ypp"),
        2,
        condition_params("baseline"),
        "baseline",
        TrialOptions(max_strides=1, record_every=20),
    )
    result = runner.run()
    return runner, result


def test_every_signal_is_recorded_with_its_shape(recorded) -> None:
    runner, result = recorded
    series = result.series
    assert isinstance(series, TrialSeries) and series is runner.series
    n = series.n_samples
    assert n == pytest.approx(result.sim_steps / 20, abs=2)
    assert set(series) == set(SIGNALS) and set(series.units) == set(SIGNALS)
    L = len(runner.limb_names)
    assert series["joint_position"].shape == (n, 6 * L)
    assert series["holding"].shape == (n, L)
    assert series["wholebody_wrench"].shape == (n, 6)
    assert series["base_quaternion"].shape == (n, 4)
    with pytest.raises(ValueError):
        series["time"][0] = 1.0  # read-only


def test_signals_agree_with_each_other(recorded) -> None:
    runner, result = recorded
    s = result.series
    t = s["time"]
    assert np.all(np.diff(t) > 0) and t[-1] <= result.traversal_time_s + 1e-9
    np.testing.assert_allclose(s["speed"], np.linalg.norm(s["base_linear_velocity"], axis=1))
    np.testing.assert_allclose(s["distance"], s["base_position"][:, 0] - runner.x_start)
    np.testing.assert_allclose(np.linalg.norm(s["base_quaternion"], axis=1), 1.0, atol=1e-9)
    # in one stride every limb lets go and re-grasps; at least two always hold
    holding = s["holding"].astype(bool)
    assert holding[-1].all()
    assert (~holding).any(axis=0).all() and (holding.sum(axis=1) >= 2).all()
    # adhesion is off exactly while a limb does not hold, except in the grasp stage
    assert ((s["adhesion"] > 0) >= holding).all()
    # the wrench is NaN until the 0.1 s window has filled, finite afterwards
    late = t > 0.1 + 1e-9
    assert np.isfinite(s["wholebody_wrench"][late]).all()
    # the joint torques are the applied (saturated) ones
    limits = np.array([j.torque_limit_nm for l in runner.robot.limbs for j in l.joints])
    assert (np.abs(s["joint_torque"]) <= limits + 1e-9).all()
    # the swing wrench exists only while some limb swings freely
    assert np.isnan(s["swing_wrench"][holding.all(axis=1)]).all()


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_series_files_round_trip(recorded, tmp_path, suffix) -> None:
    _, result = recorded
    path = result.series.save(tmp_path / f"s{suffix}")
    flat = result.series.flat_columns()
    if suffix == ".npz":
        data = np.load(path)
        for name in SIGNALS:
            np.testing.assert_array_equal(data[name], result.series[name])
        assert list(data["limb_names"]) == result.series.limb_names
    else:
        header = path.read_text().splitlines()[0].split(",")
        assert header == list(flat)
        table = np.loadtxt(path, delimiter=",", skiprows=1)
        np.testing.assert_allclose(table[:, header.index("time")], flat["time"], rtol=1e-15)
        assert "joint_position.LF.3" in header and "wholebody_wrench.tz" in header


def test_unknown_suffix_is_refused(recorded, tmp_path) -> None:
    _, result = recorded
    with pytest.raises(ValueError, match=r"\.npz, \.csv or \.parquet"):
        result.series.save(tmp_path / "s.xlsx")


def test_no_series_unless_recorded() -> None:
    runner = TrialRunner(
        load_robot("ypp"),
        2,
        condition_params("baseline"),
        "baseline",
        TrialOptions(max_strides=0),
    )
    result = runner.run()
    assert result.series is None and runner.series.n_samples == 0
    assert result.outcome == "completed_strides" and result.strides == 0


@pytest.mark.slow
def test_a_seven_joint_robot_records_every_joint_and_keeps_its_own_rail_contacts() -> None:
    """ypp7: the per-joint signals have 7 columns per limb, and the last link (link7) is a
    limb body of the collision watch (its contact with its own rail is allowed)."""
    robot = load_robot("ypp7")
    runner = TrialRunner(
        robot, 2, condition_params("baseline"), "baseline",
        TrialOptions(max_strides=1, record_every=20),
    )  # fmt: skip
    result = runner.run()
    assert result.failure_reason is None, result.failure_detail
    series = result.series
    assert series["joint_position"].shape[1] == sum(len(l.joints) for l in robot.limbs) == 28
    labels = series.flat_columns()
    assert "joint_position.LF.7" in labels and "joint_torque.RH.7" in labels
    watch, model = runner.collisions, runner.model
    link7 = {
        b for b in range(model.nbody)
        if (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or "").endswith("_link7")
    }  # fmt: skip
    geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] in link7]
    assert len(link7) == 4 and geoms
    assert all(watch.owner[g] >= 0 for g in geoms)  # each belongs to its limb
