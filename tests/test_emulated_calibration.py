"""The emulated source calibrated to the AGORP model: the fitted file, and frames drawn from it."""

from __future__ import annotations

import json

import numpy as np
import pytest

from agorp.errors import AgorpInputError
from agorp.perception.emulated import EmulatedSource
from agorp.perception.emulated_calibration import (
    AGORP_CALIBRATION,
    BUCKETS,
    BucketErrors,
    EmulatedCalibration,
    load_calibration,
)


def _calibration(severe_noise=0.3, miss=0.0, confusion=None) -> EmulatedCalibration:
    buckets = {b: BucketErrors(0.05, 0.1, (0.6, 0.9), (0.1, 0.3), 0.0, 10) for b in BUCKETS if b != "severe"}
    buckets["severe"] = BucketErrors(0.08, severe_noise, (0.5, 0.8), (0.0, 0.2), miss, 10)
    return EmulatedCalibration(buckets, np.eye(12) if confusion is None else confusion, 0.5, "test")


def _frames(source, visible, n=400, intention=3):
    truth = np.zeros((17, 3)) + [1.0, 0.0, 1.0]
    out = []
    for k in range(n):
        source.capture(k / 30.0, 0, truth, np.zeros((17, 3)), intention, visible)
        est = source.observe(k / 30.0 + 1.0)
        if est and est[0].stamp_s == pytest.approx(k / 30.0):
            out.append(est[0])
    return out


def test_a_severe_frame_takes_the_severe_bucket_errors():
    visible = np.zeros(17, dtype=bool)
    visible[:5] = True  # 12 of 17 hidden: severe
    frames = _frames(EmulatedSource(latency_s=0.0, calibration=_calibration()), visible)
    err = np.stack([f.keypoints_world_m[:5] - [1.0, 0.0, 1.0] for f in frames])  # visible joints
    assert np.std(err) == pytest.approx(0.08, rel=0.1)
    conf = np.concatenate([f.confidence[:5] for f in frames])
    assert conf.min() >= 0.5 and conf.max() <= 0.8


def test_miss_rate_and_intention_confusion_are_drawn():
    visible = np.zeros(17, dtype=bool)
    visible[:5] = True
    confusion = np.zeros((12, 12))
    confusion[:, 7] = 0.25
    confusion[:, 2] = 0.75
    source = EmulatedSource(latency_s=0.0, calibration=_calibration(miss=0.3, confusion=confusion))
    frames = _frames(source, visible, n=600)
    assert len(frames) / 600 == pytest.approx(0.7, abs=0.06)
    reported = np.array([f.intention_probs.argmax() for f in frames])
    assert set(reported) <= {2, 7} and np.mean(reported == 2) == pytest.approx(0.75, abs=0.07)
    assert all(f.intention_probs.max() == pytest.approx(0.5) for f in frames)


def test_uncalibrated_frames_are_unchanged_by_the_calibration_code():
    visible = np.ones(17, dtype=bool)
    a = _frames(EmulatedSource(latency_s=0.0, seed=4), visible, n=50)
    b = _frames(EmulatedSource(latency_s=0.0, seed=4, calibration=None), visible, n=50)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x.keypoints_world_m, y.keypoints_world_m)


def test_shipped_calibration_loads_and_bad_files_are_named(tmp_path):
    if AGORP_CALIBRATION.is_file():
        calibration = load_calibration()
        assert set(calibration.buckets) == set(BUCKETS)
    bad = tmp_path / "bad.json"
    doc = _calibration().to_dict()
    doc["buckets"]["light"]["miss_rate"] = 1.5
    bad.write_text(json.dumps(doc))
    with pytest.raises(AgorpInputError, match="bad.json.*miss_rate"):
        load_calibration(bad)
    with pytest.raises(AgorpInputError, match="nope.json"):
        load_calibration(tmp_path / "nope.json")
