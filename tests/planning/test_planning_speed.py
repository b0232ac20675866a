"""The planner's fast paths (issue 14) against the reference computations they replace.

Each rewritten piece is compared with the straightforward numpy / scipy form it stands for,
to rounding (the issue allows planning results to change within a stated tolerance; the
reference trials' metrics moved by < 1e-11 relative).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from microgait.kinematics.rotation import relative_rotvec
from microgait.planning.swing import SwingPlan, plan_swing
from microgait.planning.swing_stages import quintic_rest_to_rest
from microgait.planning.swing_transit import TransitCurve
from microgait.wrench.directions import unit_row_groups, unit_rows


def _scipy_relative_rotvec(R_a: np.ndarray, R_b: np.ndarray) -> np.ndarray:
    rotations = Rotation.from_matrix(np.stack([R_a, R_b]))
    return (rotations[0].inv() * rotations[1]).as_rotvec()


def test_relative_rotvec_matches_scipy_at_every_angle() -> None:
    rng = np.random.default_rng(7)
    for k in range(3000):
        R_a = Rotation.random(random_state=rng).as_matrix()
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        angle = (
            10.0 ** rng.uniform(-10.0, 0.0),  # tiny (the series branch)
            np.pi - 10.0 ** rng.uniform(-7.0, -1.0),  # near pi (a diagonal-led quaternion)
            rng.uniform(0.0, np.pi),
        )[k % 3]
        R_b = R_a @ Rotation.from_rotvec(angle * axis).as_matrix()
        np.testing.assert_allclose(
            relative_rotvec(R_a, R_b), _scipy_relative_rotvec(R_a, R_b), rtol=0, atol=5e-15
        )
    np.testing.assert_array_equal(relative_rotvec(np.eye(3), np.eye(3)), np.zeros(3))


def test_transit_length_matches_a_fresh_gauss_legendre_rule() -> None:
    R_s = Rotation.from_euler("xyz", [6.0, -9.0, 12.0], degrees=True).as_matrix()
    R_t = Rotation.from_euler("xyz", [-12.0, 7.0, 40.0], degrees=True).as_matrix()
    curve = TransitCurve(
        np.array([0.05, 0.32, 0.01]), R_s, np.array([0.62, 0.35, 0.05]), R_t, 0.05, 0.05
    )
    nodes, weights = np.polynomial.legendre.leggauss(5)
    total = 0.0
    for left in np.arange(16) / 16.0:
        u = left + (nodes + 1.0) / 32.0
        total += float(weights @ np.linalg.norm(curve.dp_du(u), axis=1)) / 32.0
    assert abs(curve.length_m() - total) <= 1e-15 * total


def test_quintic_kernel_is_the_numpy_formula_bitwise() -> None:
    tau = np.concatenate([[0.0, 0.5, 1.0], np.random.default_rng(1).uniform(0.0, 1.0, 5000)])
    u, du, d2u = quintic_rest_to_rest(tau)
    np.testing.assert_array_equal(u, np.clip(tau**3 * (10.0 + tau * (-15.0 + 6.0 * tau)), 0, 1))
    np.testing.assert_array_equal(du, 30.0 * tau**2 * (1.0 - tau) ** 2)
    np.testing.assert_array_equal(d2u, 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau))


def _reference_samples(plan: SwingPlan, t: np.ndarray) -> dict[str, np.ndarray]:
    """The swing's states by the numpy formulas the compiled sampling replaced: stage by
    ``searchsorted``, the slerp by scipy, the transit derivatives by ``np.cross``."""
    times = np.clip(t, 0.0, plan.swing_duration_s)
    stage = np.searchsorted(plan.stage_times[1:5], times, side="right") + 1
    begin, duration = plan.stage_times[stage - 1], np.diff(plan.stage_times)[stage - 1]
    safe = np.where(duration > 0.0, duration, 1.0)
    tau = np.clip(np.where(duration > 0.0, (times - begin) / safe, 1.0), 0.0, 1.0)
    u = np.clip(tau**3 * (10.0 + tau * (-15.0 + 6.0 * tau)), 0.0, 1.0)
    udot = np.where(duration > 0.0, 30.0 * tau**2 * (1.0 - tau) ** 2 / safe, 0.0)
    uddot = np.where(duration > 0.0, 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / safe**2, 0.0)
    v = _scipy_relative_rotvec(plan.R_start, plan.R_target)
    lift = 4.0 * plan.lift_m
    out = {k: np.zeros((len(t), 3)) for k in ("p", "v", "a", "w", "dw")}
    out["R"] = np.zeros((len(t), 3, 3))
    lines = {
        2: (plan.p_start, plan.retreat_end_position, plan.R_start),
        4: (plan.approach_start_position, plan.final_position, plan.R_target),
    }
    for i, (k, ui) in enumerate(zip(stage, u)):
        if k in (1, 5):
            out["p"][i] = plan.p_start if k == 1 else plan.final_position
            out["R"][i] = plan.R_start if k == 1 else plan.R_target
        elif k in lines:
            a, b, R = lines[k]
            out["p"][i], out["R"][i] = (1 - ui) * a + ui * b, R
            out["v"][i], out["a"][i] = udot[i] * (b - a), uddot[i] * (b - a)
        else:
            R = plan.R_start @ Rotation.from_rotvec(ui * v).as_matrix()
            o = np.array([0.0, 0.0, plan.clearance_m + lift * ui * (1 - ui)])
            do, d2o = np.array([0.0, 0.0, lift * (1 - 2 * ui)]), np.array([0.0, 0.0, -2 * lift])
            dp = plan.p_target - plan.p_start + R @ (np.cross(v, o) + do)
            d2p = R @ (np.cross(v, np.cross(v, o)) + 2 * np.cross(v, do) + d2o)
            out["p"][i] = plan.p_start + ui * (plan.p_target - plan.p_start) + R @ o
            out["R"][i] = R
            out["v"][i], out["a"][i] = dp * udot[i], d2p * udot[i] ** 2 + dp * uddot[i]
            out["w"][i], out["dw"][i] = udot[i] * (R_s_v := plan.R_start @ v), uddot[i] * R_s_v
    return out


def test_compiled_swing_sampling_matches_the_numpy_reference() -> None:
    rng = np.random.default_rng(3)
    for k in range(6):
        R_s = Rotation.random(random_state=rng).as_matrix()
        R_t = R_s @ Rotation.from_rotvec(rng.normal(size=3) * (0.0 if k == 0 else 0.6)).as_matrix()
        plan = plan_swing(
            rng.normal(size=3) * 0.3,
            R_s,
            rng.normal(size=3) * 0.3,
            R_t,
            clearance_m=0.05,
            lift_m=0.0 if k == 1 else 0.06,
            preload_m=0.003,
            release_time_s=0.0 if k == 2 else 0.2,
            grasp_time_s=0.25,
            swing_duration_s=2.5,
        )
        t = np.concatenate([np.linspace(-0.2, 2.7, 301), plan.stage_times])
        got, ref = plan.sample(t), _reference_samples(plan, t)
        for name, value in (
            ("p", got.positions),
            ("R", got.rotations),
            ("v", got.velocities),
            ("a", got.accelerations),
            ("w", got.angular_velocity),
            ("dw", got.angular_acceleration),
        ):
            scale = max(1.0, float(np.max(np.abs(ref[name]))))
            np.testing.assert_allclose(value, ref[name], rtol=0, atol=1e-14 * scale, err_msg=name)
        u = np.linspace(0.0, 1.0, 37)
        dp_du = plan.transit.evaluate(u)[2]
        np.testing.assert_allclose(dp_du, plan.transit.dp_du(u), rtol=0, atol=1e-14)


def test_unit_row_groups_is_unit_rows_per_group_bitwise() -> None:
    rows = np.random.default_rng(5).normal(size=(40, 3))
    rows[[3, 17, 18]] = 0.0
    sizes = [5, 10, 12, 0, 13]
    first = 0
    for size, group in zip(sizes, unit_row_groups(rows, sizes)):
        np.testing.assert_array_equal(group, unit_rows(rows[first : first + size], "rows"))
        first += size
