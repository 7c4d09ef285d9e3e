"""The MuJoCo Panda compiles, steps without warnings, tracks; limits are well formed."""

import mujoco
import numpy as np
import pytest

from robots import collision_groups as cg
from robots.panda import (
    ARM_JOINT_NAMES,
    HOME_Q_RAD,
    PANDA_LIMITS,
    InvalidJointVector,
    mujoco_model,
    panda_spec,
    servo_command,
    urdf_path,
    within_position_limits,
)
from robots.panda.urdf import load_urdf

CTRL_HZ = 30.0
TRACKING_TOL_RAD = 1.5e-3  # measured 1.14 mrad max over joints for the reference below


def _warnings(data: mujoco.MjData) -> int:
    return int(sum(w.number for w in data.warning))


def test_limits_shapes_and_order():
    for name in ("q_min_rad", "q_max_rad", "qd_max_radps", "qdd_max_radps2", "qddd_max_radps3"):
        arr = getattr(PANDA_LIMITS, name)
        assert arr.shape == (7,) and not arr.flags.writeable
    assert np.all(PANDA_LIMITS.q_min_rad < PANDA_LIMITS.q_max_rad)
    assert within_position_limits(HOME_Q_RAD)
    assert not within_position_limits(PANDA_LIMITS.q_max_rad + 0.01)
    with pytest.raises(InvalidJointVector):
        within_position_limits(np.zeros(6))


def test_limits_match_urdf():
    robot = load_urdf(urdf_path())
    for i, name in enumerate(ARM_JOINT_NAMES):
        joint = robot.joints[name]
        assert joint.lower == PANDA_LIMITS.q_min_rad[i] and joint.upper == PANDA_LIMITS.q_max_rad[i]
        assert joint.velocity == pytest.approx(PANDA_LIMITS.qd_max_radps[i])


def test_model_structure():
    model = mujoco_model()
    assert model.body(1).name == "panda_link0"
    np.testing.assert_allclose(model.body_pos[1], 0.0)
    assert tuple(model.joint(i).name for i in range(model.njnt)) == ARM_JOINT_NAMES
    assert tuple(model.actuator(i).name for i in range(model.nu)) == ARM_JOINT_NAMES
    np.testing.assert_allclose(model.jnt_range, np.c_[PANDA_LIMITS.q_min_rad, PANDA_LIMITS.q_max_rad])
    np.testing.assert_allclose(model.actuator_ctrlrange, model.jnt_range)
    assert np.all(model.body_gravcomp[1:] == 1.0)
    np.testing.assert_allclose(model.key("home").qpos, HOME_Q_RAD)
    robot = load_urdf()
    for b in range(1, model.nbody):
        inertial = robot.links[model.body(b).name].inertial
        assert model.body_mass[b] == pytest.approx(inertial.mass_kg)
        ixx, iyy, izz, ixy, ixz, iyz = inertial.inertia_kgm2
        urdf_inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        principal = np.sort(np.linalg.eigvalsh(urdf_inertia))
        np.testing.assert_allclose(np.sort(model.body_inertia[b]), principal, atol=1e-9)
    for g in range(model.ngeom):
        geom = model.geom(g)
        if geom.type[0] == mujoco.mjtGeom.mjGEOM_MESH:
            assert (geom.contype[0], geom.conaffinity[0], geom.group[0]) == (0, 0, cg.GROUP_VISUAL)
        else:
            expected = cg.HUMAN if geom.name == "panda_link0_capsule" else cg.ROBOT_CONAFFINITY
            assert (geom.contype[0], geom.conaffinity[0]) == (cg.ROBOT_CONTYPE, expected)
            assert geom.group[0] == cg.GROUP_COLLISION


def test_random_step_commands_without_warnings():
    model = mujoco_model()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    rng = np.random.default_rng(0)
    steps_per_tick = round(1.0 / (CTRL_HZ * model.opt.timestep))
    for k in range(round(1.0 / model.opt.timestep)):
        if k % steps_per_tick == 0:
            data.ctrl[:] = rng.uniform(PANDA_LIMITS.q_min_rad, PANDA_LIMITS.q_max_rad)
        mujoco.mj_step(model, data)
    assert _warnings(data) == 0
    assert np.all(np.isfinite(data.qpos))


def _reference(t: float) -> tuple[np.ndarray, np.ndarray]:
    """Smooth reference sampled at 30 Hz and cubic-Hermite interpolated [rad], [rad/s]."""
    w = 2 * np.pi * 0.5 * np.array([1.0, 0.8, 1.1, 0.9, 1.3, 0.7, 1.2])  # peak 1.2 rad/s, 5 rad/s^2
    phase = np.arange(7.0)

    def exact(t: float) -> tuple[np.ndarray, np.ndarray]:
        return HOME_Q_RAD + 0.3 * (np.sin(w * t + phase) - np.sin(phase)), 0.3 * w * np.cos(w * t + phase)

    h = 1.0 / CTRL_HZ
    t0 = np.floor(t / h + 1e-9) * h
    (p0, v0), (p1, v1), s = exact(t0), exact(t0 + h), (t - t0) / h
    q = (2 * s**3 - 3 * s**2 + 1) * p0 + (s**3 - 2 * s**2 + s) * h * v0
    q += (3 * s**2 - 2 * s**3) * p1 + (s**3 - s**2) * h * v1
    qd = ((6 * s**2 - 6 * s) * (p0 - p1) + (3 * s**2 - 4 * s + 1) * h * v0 + (3 * s**2 - 2 * s) * h * v1) / h
    return q, qd


def test_servos_track_smooth_reference():
    model = mujoco_model()
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = _reference(0.0)
    worst = 0.0
    for k in range(round(1.5 / model.opt.timestep)):
        q_ref, qd_ref = _reference(k * model.opt.timestep)
        if k * model.opt.timestep > 0.1:
            worst = max(worst, float(np.abs(data.qpos - q_ref).max()))
        data.ctrl[:] = servo_command(q_ref, qd_ref)
        mujoco.mj_step(model, data)
    assert worst < TRACKING_TOL_RAD, worst
    assert _warnings(data) == 0


def test_link0_ignores_the_table_it_stands_on():
    from robots.cell import CellSpec, build_cell

    cell = build_cell(CellSpec())
    data = cell.new_data()
    assert cell.model.body("panda_link0").id > 0 and cell.model.site("panda_hand_tcp").id >= 0
    assert data.ncon == 0  # link0's capsule dips below the table top but ignores the scene


def test_panda_spec_is_fresh():
    assert panda_spec() is not panda_spec()
