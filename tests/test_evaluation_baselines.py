"""Temporal baselines: hold-last and constant-velocity fill as specified, causally; the Kalman
filter equals the least-squares line fit when its process noise is zero, recovers a
constant-velocity track across a gap within the derived error, and fillers beat the single-frame
detector on synthetic constant-velocity tracks."""

from __future__ import annotations

import numpy as np
import pytest
from test_evaluation_synthetic import K, make_split, noisy_detections

from agorp.evaluation.baselines import ConstantVelocity, HoldLast, SingleFrame
from agorp.evaluation.kalman import ConstantVelocityKalman, KalmanConfig, KalmanFiller
from agorp.evaluation.runner import evaluate_predictions
from agorp.evaluation.tracks import TrackDetections, tracks_from_predictions

DT = 1 / 15


def track_of(values: np.ndarray, conf: np.ndarray, stamps=None, depth=None) -> TrackDetections:
    """A track whose 17 joints all follow ``values`` (T, 2) with confidences ``conf`` (T,)."""
    t = len(values)
    stamps = np.arange(t) * DT if stamps is None else np.asarray(stamps)
    return TrackDetections(
        image_ids=np.arange(t),
        stamps_s=stamps,
        keypoints_2d=np.repeat(np.asarray(values, dtype=float)[:, None], 17, axis=1),
        keypoint_scores=np.repeat(np.asarray(conf, dtype=float)[:, None], 17, axis=1),
        scores=np.ones(t),
        depth_m=None if depth is None else np.repeat(np.asarray(depth, dtype=float)[:, None], 17, axis=1),
        K=np.repeat(K[None], t, axis=0),
    )


VALUES = np.array([[0.0, 0.0], [1.0, 2.0], [3.0, 6.0], [50.0, 50.0], [60.0, 60.0], [6.0, 12.0]])
CONF = np.array([0.9, 0.9, 0.9, 0.1, 0.2, 0.8])


def test_hold_last_takes_the_last_confident_position():
    out = HoldLast(0.5).fill(track_of(VALUES, CONF)).keypoints_2d[:, 0]
    np.testing.assert_array_equal(out, [[0, 0], [1, 2], [3, 6], [3, 6], [3, 6], [6, 12]])
    # never confident yet: the detection is kept
    out = HoldLast(0.5).fill(track_of(VALUES, [0.1, 0.9, 0.9, 0.1, 0.1, 0.1])).keypoints_2d[:, 0]
    np.testing.assert_array_equal(out, [[0, 0], [1, 2], [3, 6], [3, 6], [3, 6], [3, 6]])


def test_constant_velocity_extrapolates_from_the_last_two_confident_positions():
    stamps = [0.0, 0.1, 0.3, 0.4, 0.6, 0.7]  # uneven steps
    out = ConstantVelocity(0.5).fill(track_of(VALUES, CONF, stamps)).keypoints_2d[:, 0]
    rate = (np.array([3.0, 6.0]) - [1.0, 2.0]) / 0.2  # from t = 0.1 and t = 0.3
    np.testing.assert_allclose(out[3], [3, 6] + rate * 0.1)
    np.testing.assert_allclose(out[4], [3, 6] + rate * 0.3)
    np.testing.assert_array_equal(out[[0, 1, 2, 5]], VALUES[[0, 1, 2, 5]])
    # one confident position: hold it
    out = ConstantVelocity(0.5).fill(track_of(VALUES, [0.9, 0.1, 0.1, 0.1, 0.1, 0.1])).keypoints_2d[:, 0]
    np.testing.assert_array_equal(out, np.repeat([[0.0, 0.0]], 6, axis=0))


def test_fillers_are_causal_and_fill_depth_with_invalid_as_unconfident():
    depth = np.array([3.0, 3.1, 3.2, 0.0, 2.0, 3.5])  # frame 3 invalid; frame 4 unconfident
    for filler in (HoldLast(0.5), ConstantVelocity(0.5), KalmanFiller(KalmanConfig(threshold=0.5))):
        base = filler.fill(track_of(VALUES, CONF, depth=depth))
        future = VALUES.copy()
        future[5] = [-100.0, 100.0]
        changed = filler.fill(track_of(future, CONF, depth=depth))
        np.testing.assert_array_equal(base.keypoints_2d[:5], changed.keypoints_2d[:5])
        assert base.depth_m[3, 0] > 3.1 and base.depth_m[4, 0] > 3.1  # filled from 3.0 .. 3.2
    out = HoldLast(0.5).fill(track_of(VALUES, np.full(6, 0.9), depth=depth)).depth_m[:, 0]
    np.testing.assert_array_equal(out, [3.0, 3.1, 3.2, 3.2, 2.0, 3.5])  # confident joint, invalid depth
    assert SingleFrame().fill(track_of(VALUES, CONF)).keypoints_2d[3, 0, 0] == 50.0


def test_kalman_without_process_noise_is_the_least_squares_line():
    # q = 0 and a diffuse velocity prior: the posterior mean is the least-squares fit of the
    # confident samples, so the prediction across the gap is that line extrapolated.
    rng = np.random.default_rng(3)
    n_seen, gap = 8, 6
    t = np.arange(n_seen + gap) * DT
    truth = 100.0 + 60.0 * t
    meas = truth + rng.normal(0.0, 1.0, t.size)
    kf = ConstantVelocityKalman(1, accel_std=0.0, init_velocity_std=1e4)
    for k in range(t.size):
        if k:
            kf.predict(DT)
        if k < n_seen:
            kf.update(meas[k : k + 1], np.ones(1), np.ones(1, dtype=bool))
    slope, intercept = np.polyfit(t[:n_seen], meas[:n_seen], 1)
    assert kf.x[0, 0] == pytest.approx(intercept + slope * t[-1], abs=1e-4)
    assert kf.x[0, 1] == pytest.approx(slope, abs=1e-3)


def test_kalman_recovers_a_constant_velocity_track_across_a_gap():
    # N = 8 confident frames with N(0, s) noise, then a gap of G = 6 frames. The least-squares
    # extrapolation error at the gap's end has std s sqrt(1/N + (t_g - t_mean)^2 / S_tt) with
    # t_g - t_mean = (N - 1 + G - (N - 1) / 2) dt = 9.5 dt and S_tt = 42 dt^2: 1.508 s.
    n_seen, gap, s = 8, 6, 1.0
    bound = s * np.sqrt(1 / n_seen + 9.5**2 / 42)
    rng = np.random.default_rng(0)
    errors = []
    config = KalmanConfig(threshold=0.5, accel_std_px=0.0, meas_std_px=s, init_velocity_std_px=1e4)
    for _ in range(40):
        t = np.arange(n_seen + gap) * DT
        start, velocity = rng.uniform(50, 250, 2), rng.uniform(-80, 80, 2)
        truth = start + velocity * t[:, None]
        track = track_of(truth, np.where(np.arange(t.size) < n_seen, 1.0, 0.1))
        noisy = track.keypoints_2d + rng.normal(0.0, s, track.keypoints_2d.shape)
        filled = KalmanFiller(config).fill(track.with_keypoints(noisy, None))
        errors.append(filled.keypoints_2d[-1] - truth[-1])  # (17, 2) independent samples
    errors = np.concatenate(errors).ravel()
    assert np.sqrt(np.mean(errors**2)) == pytest.approx(bound, rel=0.1)
    # Without noise the extrapolation is exact up to the velocity prior's shrinkage, about
    # v R / (sigma_v0^2 S_tt) x (gap time) = 60 x 1 / (1e8 x 0.187) x 0.4 s ~ 1e-6 px.
    t = np.arange(n_seen + gap) * DT
    truth = np.array([100.0, 120.0]) + np.array([60.0, -30.0]) * t[:, None]
    track = track_of(truth, np.where(np.arange(t.size) < n_seen, 1.0, 0.1))
    exact = KalmanFiller(KalmanConfig(threshold=0.5, init_velocity_std_px=1e4, accel_std_px=0.0)).fill(track)
    np.testing.assert_allclose(exact.keypoints_2d[-1], np.repeat(truth[-1:], 17, axis=0), atol=1e-4)


def test_kalman_config_validation():
    with pytest.raises(ValueError, match="threshold"):
        KalmanConfig(threshold=0.0)
    with pytest.raises(ValueError, match="meas_std_px"):
        KalmanConfig(meas_std_px=0.0)
    with pytest.raises(ValueError, match="accel_std_px"):
        KalmanConfig(accel_std_px=-1.0)


def test_fillers_recover_hidden_joints_of_constant_velocity_tracks():
    split = make_split()
    tracks = tracks_from_predictions(split, noisy_detections(split))
    results = {}
    for filler in (
        SingleFrame(),
        HoldLast(0.5),
        ConstantVelocity(0.5),
        KalmanFiller(KalmanConfig(threshold=0.5)),
    ):
        preds = [p for tr in tracks.values() for p in filler.fill(tr).to_predictions()]
        results[filler.name] = evaluate_predictions(split, preds, filler.name)
    occluded = {k: r.overall.errors_px.occluded.mean for k, r in results.items()}
    severe_ap = {k: r.buckets["severe"].keypoints.ap for k, r in results.items()}
    assert occluded["single-frame"] == pytest.approx(30.0)  # the detector's displacement
    assert occluded["hold-last"] < occluded["single-frame"]
    assert (
        occluded["constant-velocity"] < occluded["hold-last"]
        and occluded["kalman-cv"] < occluded["hold-last"]
    )
    assert severe_ap["kalman-cv"] > severe_ap["single-frame"] and severe_ap["constant-velocity"] > 0.0
    errors_m = {k: r.overall.errors_m.occluded.mean for k, r in results.items()}
    assert errors_m["kalman-cv"] < errors_m["single-frame"]  # depth filled too (occluder at 0.5 m)
    # visible joints are left as detected by every filler
    assert len({round(r.overall.errors_px.visible.mean, 12) for r in results.values()}) == 1
