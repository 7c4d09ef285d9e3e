"""Pinocchio and MuJoCo models of the Panda agree: FK (positions and orientations) and Jacobians."""

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from robots.panda import (
    HAND_TCP_FRAME,
    LINK8_FRAME,
    PANDA_LIMITS,
    ROBOT_LINK_NAMES,
    mujoco_model,
    pinocchio_model,
)

N_SAMPLES = 200
TOL_M = 1e-4  # 0.1 mm; orientation tolerance 1e-4 on rotation-matrix entries


@pytest.fixture(scope="module")
def models():
    model = pinocchio_model()
    mj_model = mujoco_model()
    return model, model.createData(), mj_model, mujoco.MjData(mj_model)


def _samples(seed: int, n: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(PANDA_LIMITS.q_min_rad, PANDA_LIMITS.q_max_rad, size=(n, 7))


def test_fk_sites_and_bodies_agree(models):
    model, data, mj_model, mj_data = models
    frames = {name: model.getFrameId(name) for name in (*ROBOT_LINK_NAMES, LINK8_FRAME, HAND_TCP_FRAME)}
    worst_pos, worst_rot = 0.0, 0.0
    for q in _samples(0, N_SAMPLES):
        pin.framesForwardKinematics(model, data, q)
        mj_data.qpos[:] = q
        mujoco.mj_kinematics(mj_model, mj_data)
        for site in (LINK8_FRAME, HAND_TCP_FRAME):
            T = data.oMf[frames[site]]
            s = mj_data.site(site)
            worst_pos = max(worst_pos, np.abs(s.xpos - T.translation).max())
            worst_rot = max(worst_rot, np.abs(s.xmat.reshape(3, 3) - T.rotation).max())
        for body in ROBOT_LINK_NAMES:
            T = data.oMf[frames[body]]
            b = mj_data.body(body)
            worst_pos = max(worst_pos, np.abs(b.xpos - T.translation).max())
            worst_rot = max(worst_rot, np.abs(b.xmat.reshape(3, 3) - T.rotation).max())
    assert worst_pos < TOL_M, worst_pos
    assert worst_rot < TOL_M, worst_rot


def _pose(model: pin.Model, data: pin.Data, q: np.ndarray, fid: int) -> pin.SE3:
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[fid].copy()


def test_pinocchio_jacobian_matches_finite_differences(models):
    model, data, _, _ = models
    fid = model.getFrameId(HAND_TCP_FRAME)
    h = 1e-6
    for q in _samples(1, 20):
        J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)  # (6, 7)
        J_fd = np.zeros((6, 7))
        for k in range(7):
            dq = np.zeros(7)
            dq[k] = h
            Tp, Tm = _pose(model, data, q + dq, fid), _pose(model, data, q - dq, fid)
            J_fd[:3, k] = (Tp.translation - Tm.translation) / (2 * h)
            J_fd[3:, k] = pin.log3(Tp.rotation @ Tm.rotation.T) / (2 * h)
        np.testing.assert_allclose(J, J_fd, atol=1e-6)


def test_mujoco_site_jacobian_matches_pinocchio(models):
    model, data, mj_model, mj_data = models
    jacp, jacr = np.zeros((3, 7)), np.zeros((3, 7))
    for site in (LINK8_FRAME, HAND_TCP_FRAME):
        fid = model.getFrameId(site)
        for q in _samples(2, 20):
            mj_data.qpos[:] = q
            mujoco.mj_kinematics(mj_model, mj_data)
            mujoco.mj_comPos(mj_model, mj_data)
            mujoco.mj_jacSite(mj_model, mj_data, jacp, jacr, mj_data.site(site).id)
            J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
            np.testing.assert_allclose(jacp, J[:3], atol=1e-9)
            np.testing.assert_allclose(jacr, J[3:], atol=1e-9)


def test_pinocchio_model_is_a_copy():
    a = pinocchio_model()
    a.lowerPositionLimit[:] = 0.0
    b = pinocchio_model()
    np.testing.assert_allclose(b.lowerPositionLimit, PANDA_LIMITS.q_min_rad)
    assert b.nq == b.nv == 7
