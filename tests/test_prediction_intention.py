"""Intention prediction: a reaching hand is predicted ahead along its path and stops within reach;
idle or slow people are predicted not to move; predictions are never safety volumes."""

import numpy as np
import pytest
from test_prediction_occupancy import make_estimate, standing_keypoints

from planner.geometry import InvalidGeometryInput, RobotCapsuleKinematics, RobotHumanDistance
from planner.prediction import IntentionPrediction, IntentionPredictor, PredictionParameters
from planner.prediction.intention import min_jerk_stop_fraction
from robots.human import Keypoint
from robots.human.motion.intentions import Intention


def test_min_jerk_stop_profile():
    t = np.linspace(0.0, 0.4, 41)
    f = min_jerk_stop_fraction(t, 0.4)
    assert f[0] == 0.0 and f[-1] == pytest.approx(1.0)
    assert (np.diff(f) >= 0).all()
    # Initial speed of the normalised profile: d f / d t at 0 is 1.875 / T (peak of min-jerk).
    assert (f[1] - f[0]) / (t[1] - t[0]) == pytest.approx(1.875 / 0.4, rel=1e-2)
    assert min_jerk_stop_fraction(np.array([1.0]), 0.4)[0] == pytest.approx(1.0)


def test_reaching_hand_predicted_ahead_along_its_path():
    kp = standing_keypoints()
    vel = np.zeros((17, 3))
    vel[Keypoint.RIGHT_WRIST] = [-0.8, 0.0, 0.1]  # towards the robot (at the origin, -x)
    vel[Keypoint.LEFT_WRIST] = [0.05, 0.0, 0.0]
    est = make_estimate(kp, vel, intention=Intention.REACH, stamp_s=1.0)
    pred = IntentionPredictor().predict(est, now_s=1.0, horizon_s=0.5)
    assert pred.moving and pred.active_part == "right_hand" and pred.intention == Intention.REACH
    wrist = kp[Keypoint.RIGHT_WRIST]
    direction = vel[Keypoint.RIGHT_WRIST] / np.linalg.norm(vel[Keypoint.RIGHT_WRIST])
    ahead = (pred.path_world_m - wrist) @ direction
    assert (np.diff(ahead) >= -1e-12).all() and ahead[-1] > 0.1
    expected = np.linalg.norm(vel[Keypoint.RIGHT_WRIST]) * 0.4 / 1.875
    np.testing.assert_allclose(pred.goal_world_m, wrist + expected * direction, atol=1e-9)
    shoulder = kp[Keypoint.RIGHT_SHOULDER]
    assert (np.linalg.norm(pred.path_world_m - shoulder, axis=1) <= 0.825 + 1e-9).all()
    assert pred.a_world_m.shape == (7, 3) and (pred.radius_m == 0.206).all()
    np.testing.assert_allclose(pred.times_s[[0, -1]], [1.0, 1.5])


def test_fast_hand_is_clipped_to_arm_reach():
    kp = standing_keypoints()
    vel = np.zeros((17, 3))
    vel[Keypoint.RIGHT_WRIST] = [-6.0, 0.0, 0.0]
    pred = IntentionPredictor().predict(make_estimate(kp, vel, intention=Intention.HANDOVER), 0.0, 0.6)
    reach = np.linalg.norm(pred.path_world_m - kp[Keypoint.RIGHT_SHOULDER], axis=1)
    assert reach.max() == pytest.approx(0.825)


@pytest.mark.parametrize("intention", [Intention.IDLE, Intention.WAVE, Intention.INSPECT])
def test_non_reaching_intentions_predict_no_motion(intention):
    kp = standing_keypoints()
    vel = np.zeros((17, 3))
    vel[Keypoint.RIGHT_WRIST] = [-0.8, 0.0, 0.0]
    pred = IntentionPredictor().predict(make_estimate(kp, vel, intention=intention), 0.0, 0.5)
    assert not pred.moving and pred.active_part == ""
    np.testing.assert_allclose(pred.path_world_m, np.repeat(pred.path_world_m[:1], 8, axis=0))


def test_slow_hand_and_uncertain_intention_predict_no_motion():
    kp = standing_keypoints()
    vel = np.zeros((17, 3))
    vel[Keypoint.RIGHT_WRIST] = [-0.05, 0.0, 0.0]
    assert not IntentionPredictor().predict(make_estimate(kp, vel, intention=Intention.REACH), 0, 0.5).moving
    vel[Keypoint.RIGHT_WRIST] = [-0.8, 0.0, 0.0]
    strict = IntentionPredictor(PredictionParameters(min_probability=0.95))
    assert not strict.predict(make_estimate(kp, vel, intention=Intention.REACH), 0.0, 0.5).moving


def test_approach_moves_the_body_horizontally():
    kp = standing_keypoints()
    vel = np.tile([-1.0, 0.2, 0.3], (17, 1))
    pred = IntentionPredictor().predict(make_estimate(kp, vel, intention=Intention.APPROACH), 0.0, 0.5)
    assert pred.moving and pred.active_part == "torso"
    mid_hip = 0.5 * (kp[Keypoint.LEFT_HIP] + kp[Keypoint.RIGHT_HIP])
    np.testing.assert_allclose(pred.goal_world_m, mid_hip + 0.5 * np.array([-1.0, 0.2, 0.0]))


def test_predictions_are_never_safety_volumes():
    kp = standing_keypoints()
    pred = IntentionPredictor().predict(make_estimate(kp, intention=Intention.REACH), 0.0, 0.5)
    assert isinstance(pred, IntentionPrediction)
    kin = RobotCapsuleKinematics()
    kin.update(np.zeros(7))
    with pytest.raises(InvalidGeometryInput, match="SweptVolumes"):
        RobotHumanDistance(kin.link_names, kin.radii_m).query(kin.endpoints_world_m, pred)
