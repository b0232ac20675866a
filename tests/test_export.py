"""Robots out (issue 16, part 3): the URDF against MuJoCo, and ``microgait export``.

Pinocchio reads the URDF with a free-flyer root; forward kinematics of every body and site
frame (the grippers ``<limb>_gripper`` and their end-effector frames ``<limb>_ee`` among
them) and the joint-space mass matrix (CRBA) must match the MJCF model's at random
configurations to 1e-9.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
from click.testing import CliRunner

from microgait.cli import main
from microgait.robots import load_robot
from microgait.robots.mjcf import robot_model_spec
from microgait.robots.urdf import FIXED_SUFFIX, robot_urdf

#: Random configurations compared per robot, and the agreement required (FK [m] and [-],
#: mass matrix [kg, kg m, kg m^2]).
N_CONFIGURATIONS = 20
TOLERANCE = 1e-9


@pytest.fixture(scope="module")
def pin():
    return pytest.importorskip(
        "pinocchio", reason="Pinocchio is missing: pip install 'microgait[urdf]' (package pin)"
    )


def _write_urdf(robot_name: str, folder: Path) -> Path:
    path = folder / f"{robot_name}.urdf"
    path.write_text(robot_urdf(load_robot(robot_name)), encoding="utf-8")
    return path


def _random_qpos(model: mujoco.MjModel, rng: np.random.Generator) -> np.ndarray:
    """A base pose anywhere near the origin and every hinge uniform in its range."""
    qpos = np.empty(model.nq)
    qpos[0:3] = rng.uniform(-2.0, 2.0, 3)
    quat = rng.normal(size=4)
    qpos[3:7] = quat / np.linalg.norm(quat)
    for joint in range(1, model.njnt):
        low, high = model.jnt_range[joint]
        qpos[model.jnt_qposadr[joint]] = rng.uniform(low, high)
    return qpos


def _pinocchio_maps(pin, pin_model, model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    """(q_index, v_index): Pinocchio's q and v address of each MuJoCo hinge's qpos / dof."""
    q_index = np.zeros(model.nq, dtype=int)
    v_index = np.zeros(model.nv, dtype=int)
    for joint in range(1, model.njnt):
        pin_joint = pin_model.getJointId(model.joint(joint).name)
        assert pin_joint < pin_model.njoints, model.joint(joint).name
        q_index[model.jnt_qposadr[joint]] = pin_model.idx_qs[pin_joint]
        v_index[model.jnt_dofadr[joint]] = pin_model.idx_vs[pin_joint]
    return q_index, v_index


def _pinocchio_q(qpos: np.ndarray, q_index: np.ndarray) -> np.ndarray:
    """MuJoCo's qpos as Pinocchio's q: base (x y z, qx qy qz qw), hinges by name."""
    q = np.empty_like(qpos)
    q[0:3] = qpos[0:3]
    q[3:6], q[6] = qpos[4:7], qpos[3]
    q[q_index[7:]] = qpos[7:]
    return q


def _velocity_map(base_rotation: np.ndarray, v_index: np.ndarray) -> np.ndarray:
    """(nv, nv) T with v_pinocchio = T qvel_mujoco.

    MuJoCo's free joint: linear velocity of the base origin in the world frame, angular
    velocity in the base frame; Pinocchio's free flyer: both in the base frame.
    """
    nv = len(v_index)
    T = np.zeros((nv, nv))
    T[0:3, 0:3] = base_rotation.T
    T[3:6, 3:6] = np.eye(3)
    T[v_index[6:], np.arange(6, nv)] = 1.0
    return T


def test_urdf_kinematics_and_mass_matrix_match_mujoco(pin, robot_name: str, tmp_path: Path) -> None:
    robot = load_robot(robot_name)
    model = robot_model_spec(robot).compile()
    data = mujoco.MjData(model)
    pin_model = pin.buildModelFromUrdf(
        str(_write_urdf(robot_name, tmp_path)), pin.JointModelFreeFlyer()
    )
    pin_data = pin_model.createData()
    assert (pin_model.nq, pin_model.nv) == (model.nq, model.nv)
    q_index, v_index = _pinocchio_maps(pin, pin_model, model)
    frames = [(mujoco.mjtObj.mjOBJ_BODY, b, model.body(b).name) for b in range(1, model.nbody)]
    frames += [(mujoco.mjtObj.mjOBJ_SITE, s, model.site(s).name) for s in range(model.nsite)]
    for limb in robot.limb_names:  # the grippers are among them, under names a user finds
        assert pin_model.existFrame(f"{limb}_gripper") and pin_model.existFrame(f"{limb}_ee")
    rng = np.random.default_rng(16)
    fk_error = mass_error = 0.0
    mass_matrix = np.zeros((model.nv, model.nv))
    for _ in range(N_CONFIGURATIONS):
        data.qpos[:] = _random_qpos(model, rng)
        mujoco.mj_forward(model, data)
        q = _pinocchio_q(data.qpos, q_index)
        pin.framesForwardKinematics(pin_model, pin_data, q)
        for kind, index, name in frames:
            pose = pin_data.oMf[pin_model.getFrameId(name)]
            if kind == mujoco.mjtObj.mjOBJ_BODY:
                position, rotation = data.xpos[index], data.xmat[index]
            else:
                position, rotation = data.site_xpos[index], data.site_xmat[index]
            fk_error = max(
                fk_error,
                np.abs(pose.translation - position).max(),
                np.abs(pose.rotation - rotation.reshape(3, 3)).max(),
            )
        mujoco.mj_fullM(model, data, mass_matrix)
        # URDF has no rotor inertia: MuJoCo's armature sits on the diagonal only
        rigid = mass_matrix - np.diag(model.dof_armature)
        pin_mass = np.triu(pin.crba(pin_model, pin_data, q))
        pin_mass = pin_mass + np.triu(pin_mass, 1).T
        T = _velocity_map(data.xmat[1].reshape(3, 3), v_index)
        mass_error = max(mass_error, np.abs(T.T @ pin_mass @ T - rigid).max())
    print(f"{robot_name}: FK max error {fk_error:.2e}, CRBA max error {mass_error:.2e}")
    assert fk_error < TOLERANCE
    assert mass_error < TOLERANCE


def test_urdf_limits_match_the_spec(pin, robot_name: str, tmp_path: Path) -> None:
    robot = load_robot(robot_name)
    pin_model = pin.buildModelFromUrdf(str(_write_urdf(robot_name, tmp_path)))
    for limb in robot.limbs:
        for i, joint in enumerate(limb.joints, start=1):
            q = pin_model.idx_qs[pin_model.getJointId(f"{limb.name}_j{i}")]
            v = pin_model.idx_vs[pin_model.getJointId(f"{limb.name}_j{i}")]
            np.testing.assert_allclose(
                [pin_model.lowerPositionLimit[q], pin_model.upperPositionLimit[q]],
                np.radians(joint.range_deg),
                rtol=0,
                atol=1e-15,
            )
            assert pin_model.velocityLimit[v] == joint.velocity_limit_rad_s
            assert pin_model.effortLimit[v] == joint.torque_limit_nm


def test_urdf_in_mujoco_has_the_same_mass_and_joints(robot_name: str, tmp_path: Path) -> None:
    path = _write_urdf(robot_name, tmp_path)
    model = robot_model_spec(load_robot(robot_name)).compile()
    as_urdf = mujoco.MjModel.from_xml_path(str(path))  # loads as it is (base welded)
    assert as_urdf.njnt == model.njnt - 1
    # MuJoCo welds a URDF's root to the world and fuses it away; free it to weigh it
    spec = mujoco.MjSpec.from_file(str(path))
    spec.compiler.fusestatic = False
    spec.body("base").add_freejoint()
    floating = spec.compile()
    assert mujoco.mj_getTotalmass(floating) == pytest.approx(
        mujoco.mj_getTotalmass(model), rel=1e-12
    )
    assert mujoco.mj_getTotalmass(model) == pytest.approx(
        load_robot(robot_name).total_mass_kg, rel=1e-12
    )
    for joint in range(1, model.njnt):
        name = model.joint(joint).name
        np.testing.assert_array_equal(floating.joint(name).range, model.jnt_range[joint])
        np.testing.assert_array_equal(floating.joint(name).axis, model.jnt_axis[joint])
    for body in range(1, model.nbody):
        name = model.body(body).name
        assert floating.body(name).mass[0] == pytest.approx(model.body_mass[body], abs=1e-12)


def test_urdf_names_every_link_joint_once(tmp_path: Path) -> None:
    import xml.etree.ElementTree as ET

    root = ET.parse(_write_urdf("ypp", tmp_path)).getroot()
    links = [link.get("name") for link in root.iter("link")]
    joints = [joint.get("name") for joint in root.iter("joint")]
    assert len(set(links)) == len(links) and len(set(joints)) == len(joints)
    children = {joint.find("child").get("link") for joint in root.iter("joint")}
    assert set(links) - children == {"base"}  # the floating base: no parent joint
    assert "LF_gripper" + FIXED_SUFFIX in joints and "LF_ee" in links


# -- the command ------------------------------------------------------------------------
def _export(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "microgait.cli", "export", *args],
        capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip


def test_export_mjcf_writes_the_robot_model(tmp_path: Path) -> None:
    out = tmp_path / "rpp.xml"
    result = _export("--robot", "rpp", "--format", "mjcf", "--out", str(out))
    assert result.returncode == 0, result.stderr
    loaded = mujoco.MjModel.from_xml_path(str(out))
    model = robot_model_spec(load_robot("rpp")).compile()
    assert (loaded.nbody, loaded.njnt, loaded.nu, loaded.nsensor) == (
        model.nbody,
        model.njnt,
        model.nu,
        model.nsensor,
    )
    # full precision: the file compiles to the model microgait simulates (MjSpec.to_xml
    # alone prints 6 digits: inertias 3e-5 off, joint ranges 5e-6 rad)
    for field in (
        "body_pos",
        "body_quat",
        "body_ipos",
        "body_iquat",
        "body_mass",
        "body_inertia",
        "jnt_range",
        "jnt_axis",
        "dof_armature",
        "geom_size",
        "geom_pos",
        "site_pos",
        "actuator_ctrlrange",
        "actuator_forcerange",
        "actuator_gainprm",
    ):
        np.testing.assert_allclose(
            getattr(loaded, field), getattr(model, field), rtol=0, atol=1e-15, err_msg=field
        )
    assert str(out) in result.stdout


def test_export_urdf_from_a_robot_file(tmp_path: Path) -> None:
    from microgait.robots import builtin_path

    toml = tmp_path / "mine.toml"
    toml.write_text(
        builtin_path("ypp").read_text(encoding="utf-8").replace('name = "ypp"', 'name = "mine"', 1),
        encoding="utf-8",
    )
    out = tmp_path / "mine.urdf"
    args = ["export", "--robot", str(toml), "--format", "urdf", "--out", str(out)]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 0, result.output
    text = out.read_text(encoding="utf-8")
    assert '<robot name="mine">' in text and 'name="RH_j6"' in text


@pytest.mark.parametrize(
    "args, option",
    [
        (["--robot", "nosuch", "--format", "urdf"], "--robot"),
        (["--robot", "missing.toml", "--format", "urdf"], "--robot"),
        (["--robot", "ypp", "--format", "sdf"], "--format"),
        (["--robot", "ypp"], "--format"),
    ],
)
def test_export_bad_input_is_one_line(tmp_path: Path, args: list[str], option: str) -> None:
    result = CliRunner().invoke(main, ["export", *args, "--out", str(tmp_path / "x.urdf")])
    _assert_one_line(result, option)


@pytest.mark.parametrize("where", ["missing folder", "a directory"])
def test_export_unwritable_out_is_one_line(tmp_path: Path, where: str) -> None:
    out = tmp_path / "no" / "such" / "x.urdf" if where == "missing folder" else tmp_path
    args = ["export", "--robot", "ypp", "--format", "urdf", "--out", str(out)]
    result = CliRunner().invoke(main, args)
    _assert_one_line(result, "--out")


def _assert_one_line(result, option: str) -> None:
    assert result.exit_code == 2, result.output
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.stderr, result.stderr
    assert lines[0].startswith(f"microgait: error: {option}: "), lines[0]
