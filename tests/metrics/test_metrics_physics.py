"""The whole-body wrench from MuJoCo momenta: a free body pushed by known external wrenches.

The signals are read after each ``mj_step`` as ``mj_subtreeVel``'s ``subtree_linvel`` /
``subtree_angmom`` of the root body, and checked equal to the ``subtreelinvel`` /
``subtreeangmom`` sensors the trial recorder reads (both are the state before integration).
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from microgait.metrics import MetricAccumulator, MovingDifference
from microgait.metrics.accumulators import WB_FILTER_WINDOW_S

TIMESTEP_S = 0.001
BOX_MASS_KG = 12.0
LINK_MASS_KG = 2.0
#: Steps per case: 0.1 s window plus 0.4 s of filtered samples.
N_STEPS = 500
NO_JOINTS = np.zeros(0)


def free_box_model(
    with_link: bool = False,
    integrator: mujoco.mjtIntegrator = mujoco.mjtIntegrator.mjINT_EULER,
) -> mujoco.MjModel:
    """A rotated anisotropic box with a freejoint in zero gravity (optionally a hinged link).

    The box starts tilted so that its principal axes are not the world axes: a torque in a
    general direction then has to act through the full inertia tensor.
    """
    spec = mujoco.MjSpec()
    spec.option.gravity = [0.0, 0.0, 0.0]
    spec.option.timestep = TIMESTEP_S
    spec.option.integrator = integrator
    base = spec.worldbody.add_body(name="base", pos=[0.3, -0.2, 1.0], quat=[0.9, 0.1, 0.3, 0.2])
    base.add_freejoint()
    base.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.3, 0.15, 0.08], mass=BOX_MASS_KG)
    # the robot's momentum sensors (robots/mjcf.py adds the same two on its base)
    for name, kind in (
        ("com_vel", mujoco.mjtSensor.mjSENS_SUBTREELINVEL),
        ("angmom", mujoco.mjtSensor.mjSENS_SUBTREEANGMOM),
    ):
        spec.add_sensor(name=name, type=kind, objtype=mujoco.mjtObj.mjOBJ_BODY, objname="base")
    if with_link:
        link = base.add_body(name="link", pos=[0.3, 0.0, 0.0])
        link.add_joint(
            name="hinge",
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=[0, 1, 1],
            armature=0.01,
            damping=0.3,
        )
        link.add_geom(
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[0, 0, 0, 0.4, 0, 0],
            size=[0.03, 0, 0],
            mass=LINK_MASS_KG,
        )
        spec.add_actuator(name="motor", target="hinge", trntype=mujoco.mjtTrn.mjTRN_JOINT)
    return spec.compile()


def run_free_box(force_n, torque_nm, offset_m=None) -> MetricAccumulator:
    """Push the box for N_STEPS with a constant world-frame wrench.

    Args:
        force_n: (3,) force [N]; torque_nm: (3,) torque [N m] (at the COM).
        offset_m: (3,) world-frame offset of the force's point of application from the COM
            (None: at the COM). The torque about the COM is then ``torque + offset x force``.
    """
    model = free_box_model()
    data = mujoco.MjData(model)
    body = model.body("base").id
    acc = MetricAccumulator(TIMESTEP_S, float(model.body_subtreemass[body]))
    for _ in range(N_STEPS):
        data.xfrc_applied[:] = 0.0
        data.qfrc_applied[:] = 0.0
        if offset_m is None:
            data.xfrc_applied[body, :3] = force_n
        else:
            point = data.xipos[body] + offset_m
            mujoco.mj_applyFT(
                model, data, np.asarray(force_n, float), np.zeros(3), point, body, data.qfrc_applied
            )
        data.xfrc_applied[body, 3:] = torque_nm
        mujoco.mj_step(model, data)
        mujoco.mj_subtreeVel(model, data)
        # the sensors (evaluated before integration) read the same state
        np.testing.assert_array_equal(data.sensor("com_vel").data, data.subtree_linvel[body])
        np.testing.assert_array_equal(data.sensor("angmom").data, data.subtree_angmom[body])
        acc.add_step(
            data.subtree_linvel[body], data.subtree_angmom[body], NO_JOINTS, NO_JOINTS, None
        )
    return acc


def test_constant_force_gives_its_magnitude():
    force = np.array([3.0, -4.0, 12.0])  # |F| = 13 N
    metrics = run_free_box(force, np.zeros(3)).result(None)
    assert metrics["wb_force_peak"] == pytest.approx(13.0, rel=1e-2)
    assert metrics["wb_force_rms"] == pytest.approx(13.0, rel=1e-2)
    assert metrics["wb_torque_peak"] < 1e-9


def test_constant_torque_gives_its_magnitude():
    torque = np.array([0.4, -0.2, 0.4])  # |tau| = 0.6 N m, off the principal axes
    acc = run_free_box(np.zeros(3), torque)
    metrics = acc.result(None)
    assert metrics["wb_torque_peak"] == pytest.approx(0.6, rel=1e-2)
    assert metrics["wb_torque_rms"] == pytest.approx(0.6, rel=1e-2)
    assert metrics["wb_force_peak"] < 1e-9
    np.testing.assert_allclose(acc.last_wb_wrench[3:], torque, atol=6e-3)


def test_force_off_the_com_gives_moment_about_the_com():
    """Torque = rate of change of angular momentum about the COM = r x F."""
    force = np.array([0.0, 6.0, 0.0])
    offset = np.array([0.2, 0.0, 0.15])  # r x F = (-0.9, 0, 1.2): |.| = 1.5 N m
    acc = run_free_box(force, np.zeros(3), offset_m=offset)
    metrics = acc.result(None)
    assert metrics["wb_force_peak"] == pytest.approx(6.0, rel=1e-2)
    assert metrics["wb_torque_peak"] == pytest.approx(1.5, rel=1e-2)
    assert metrics["wb_torque_rms"] == pytest.approx(1.5, rel=1e-2)
    np.testing.assert_allclose(acc.last_wb_wrench[3:], np.cross(offset, force), atol=1.5e-2)


def test_internal_motion_gives_no_whole_body_wrench():
    """Momentum conservation: a motor swinging a link on the free box moves no net momentum.

    The link's own momentum rate (the internal wrench the base supplies) is large; the
    whole-body wrench stays below 1 % of it (what is left is the integrator's O(dt) drift,
    with the trial's implicitfast integrator at 1 ms).
    """
    model = free_box_model(with_link=True, integrator=mujoco.mjtIntegrator.mjINT_IMPLICITFAST)
    data = mujoco.MjData(model)
    base, link = model.body("base").id, model.body("link").id
    acc = MetricAccumulator(TIMESTEP_S, float(model.body_subtreemass[base]))
    window = round(WB_FILTER_WINDOW_S / TIMESTEP_S)
    link_momentum = MovingDifference(6, window, TIMESTEP_S)
    link_force_peak = link_torque_peak = 0.0
    for _ in range(1000):
        data.ctrl[0] = 3.0 * np.sin(2.0 * np.pi * 1.5 * data.time)
        mujoco.mj_step(model, data)
        mujoco.mj_subtreeVel(model, data)
        acc.add_step(
            data.subtree_linvel[base], data.subtree_angmom[base], NO_JOINTS, NO_JOINTS, None
        )
        # the link's momentum about its own COM plus the moment of its linear momentum
        # about the whole-body COM: its contribution to the whole body's angular momentum
        p_link = LINK_MASS_KG * data.subtree_linvel[link]
        r = data.subtree_com[link] - data.subtree_com[base]
        rate = link_momentum.push(
            np.concatenate([p_link, data.subtree_angmom[link] + np.cross(r, p_link)])
        )
        if rate is not None:
            link_force_peak = max(link_force_peak, float(np.linalg.norm(rate[:3])))
            link_torque_peak = max(link_torque_peak, float(np.linalg.norm(rate[3:])))
    metrics = acc.result(None)
    assert link_force_peak > 5.0 and link_torque_peak > 1.0  # the link really moves
    assert metrics["wb_force_peak"] < 0.01 * link_force_peak
    assert metrics["wb_torque_peak"] < 0.01 * link_torque_peak
