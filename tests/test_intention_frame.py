"""The intention TCN in the robot base frame: calibration per frame, person-frame features."""

import dataclasses
import math

import numpy as np
import pytest
import torch

from agorp.model.camera_window import camera_window, joints_in_base
from agorp.model.config import IntentionConfig, get_config
from agorp.model.coordinates import px_to_norm
from agorp.model.intention_tcn import IntentionTCN
from agorp.model.oatt import JointObservations
from agorp.model.temporal_model import TemporalModel
from agorp.runtime.calibration import CameraCalibration

K = np.array([[250.0, 0.0, 159.5], [0.0, 250.0, 119.5], [0.0, 0.0, 1.0]])
SIZE = (240, 320)


def _pose(yaw: float, position) -> np.ndarray:
    """Camera looking horizontally along base-frame yaw `yaw` from `position` (OpenCV axes)."""
    forward = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    down = np.array([0.0, 0.0, -1.0])
    right = np.cross(down, forward)
    T = np.eye(4)
    T[:3, :3] = np.stack([right, down, forward], axis=1)
    T[:3, 3] = position
    return T


def test_joints_in_base_match_the_calibration_back_projection():
    rng = np.random.default_rng(0)
    uv = rng.uniform([0, 0], [320, 240], size=(2, 3, 17, 2))  # (B, T, K, 2) px
    z = rng.uniform(0.8, 4.0, size=(2, 3, 17))
    poses = np.stack([[_pose(0.3 * b + 0.1 * t, [-1.0, 0.2 * t, 1.2]) for t in range(3)] for b in range(2)])
    Ks = np.broadcast_to(K, (2, 3, 3, 3))
    camera = camera_window(torch.from_numpy(Ks.copy()), torch.from_numpy(poses), SIZE)
    got = joints_in_base(px_to_norm(torch.from_numpy(uv), SIZE).float(), torch.from_numpy(z).float(), camera)
    for b in range(2):
        for t in range(3):
            expected = CameraCalibration(K, poses[b, t]).pixel_to_world(uv[b, t], z[b, t])
            np.testing.assert_allclose(got[b, t].numpy(), expected, atol=2e-5)


def _skeleton(hip_xy, heading) -> np.ndarray:
    """(17, 3) base-frame joints of an upright figure at `hip_xy` facing `heading` [rad]."""
    rng = np.random.default_rng(1)
    local = rng.uniform([-0.2, -0.25, 0.0], [0.2, 0.25, 1.7], size=(17, 3))
    local[5], local[6], local[11], local[12] = (
        [0, 0.2, 1.45],
        [0, -0.2, 1.45],
        [0, 0.1, 0.95],
        [0, -0.1, 0.95],
    )
    c, s = math.cos(heading), math.sin(heading)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    return local @ R.T + np.array([hip_xy[0], hip_xy[1], 0.0])


def test_base_features_are_the_person_frame_and_see_the_robot():
    person = _skeleton((1.5, 0.5), heading=2.0)
    f = IntentionTCN.base_features(torch.from_numpy(person[None, None]).float())[0, 0].numpy()
    assert f.shape == (55,)
    # the whole scene turned about the base's z axis: the same features
    turn = 0.9
    R = np.array([[math.cos(turn), -math.sin(turn), 0], [math.sin(turn), math.cos(turn), 0], [0, 0, 1]])
    f_turned = IntentionTCN.base_features(torch.from_numpy((person @ R.T)[None, None]).float())[0, 0].numpy()
    np.testing.assert_allclose(f_turned, f, atol=1e-5)
    # the mid-hip at the origin of the person frame; the base 1.58 m away, horizontally
    hip = 0.5 * (f[33:36] + f[36:39])
    np.testing.assert_allclose(hip, 0.0, atol=1e-6)
    assert f[-1] == pytest.approx(math.hypot(1.5, 0.5), abs=1e-5)
    # facing the base (heading toward the origin): the base lies straight ahead (+x, y = 0)
    toward = _skeleton((1.5, 0.0), heading=math.pi)
    g = IntentionTCN.base_features(torch.from_numpy(toward[None, None]).float())[0, 0].numpy()
    assert g[51] == pytest.approx(1.5, abs=1e-5) and g[52] == pytest.approx(0.0, abs=1e-5)


def test_a_robot_base_tcn_needs_the_calibration():
    config = get_config("tiny")
    config = dataclasses.replace(config, intention=dataclasses.replace(config.intention, frame="robot_base"))
    model = TemporalModel(config).eval()
    assert model.needs_camera
    b, t = 1, config.sequence_length
    g = torch.Generator().manual_seed(0)
    obs = JointObservations(
        torch.rand(b, t, 17, 2, generator=g),
        torch.rand(b, t, 17, generator=g),
        torch.rand(b, t, 17, generator=g),
        1.0 + torch.rand(b, t, 17, generator=g),
    )
    with pytest.raises(ValueError, match="calibration"):
        model(obs)
    camera = camera_window(
        torch.from_numpy(np.broadcast_to(K, (b, t, 3, 3)).copy()),
        torch.from_numpy(np.broadcast_to(_pose(0.0, [-2, 0, 1.2]), (b, t, 4, 4)).copy()),
        SIZE,
    )
    out = model(obs, camera)
    assert out.intention_probs.shape == (b, t, 12) and torch.isfinite(out.intention_probs).all()


def test_intention_frame_is_validated():
    from agorp.errors import AgorpInputError

    with pytest.raises(AgorpInputError, match="frame"):
        IntentionConfig(frame="world")


def test_canonical_zoom_shows_any_lens_as_the_canonical_one():
    from agorp.model.camera_window import canonical_zoom

    # the same person seen through a 75 deg and a 50 deg lens: zoomed to fy = H they coincide
    X = np.random.default_rng(2).uniform([-0.4, -0.9, 1.8], [0.4, 0.9, 2.2], size=(17, 3))
    views = []
    for fovy in (75.0, 50.0):
        f = 120.0 / math.tan(math.radians(fovy / 2))
        Kf = np.array([[f, 0.0, 159.5], [0.0, f, 119.5], [0.0, 0.0, 1.0]])
        uv = X[:, :2] / X[:, 2:] * f + [159.5, 119.5]
        camera = camera_window(torch.from_numpy(Kf[None, None]), None, SIZE)
        scale, centre = canonical_zoom(camera, 1.0)
        uv_n = px_to_norm(torch.from_numpy(uv[None, None]), SIZE).float()
        views.append(centre + (uv_n - centre) * scale)
    torch.testing.assert_close(views[0], views[1], atol=1e-5, rtol=0)


def test_a_zoomed_temporal_model_passes_kept_joints_through_unchanged():
    config = get_config("tiny")
    config = dataclasses.replace(
        config, oatt=dataclasses.replace(config.oatt, kept_joints="pass", canonical_focal=1.0)
    )
    model = TemporalModel(config).eval()
    assert model.needs_camera
    t = config.sequence_length
    g = torch.Generator().manual_seed(3)
    obs = JointObservations(
        torch.rand(1, t, 17, 2, generator=g),
        torch.ones(1, t, 17),
        torch.zeros(1, t, 17),
        torch.full((1, t, 17), 2.0),
    )
    wide = np.array([[156.0, 0.0, 159.5], [0.0, 156.0, 119.5], [0.0, 0.0, 1.0]])
    camera = camera_window(torch.from_numpy(np.broadcast_to(wide, (1, t, 3, 3)).copy()), None, SIZE)
    out = model(obs, camera)
    torch.testing.assert_close(
        out.uv_norm, obs.uv_norm, atol=1e-6, rtol=0
    )  # kept: the peak, back in frame coordinates
    with pytest.raises(ValueError, match="calibration"):
        model(obs)
