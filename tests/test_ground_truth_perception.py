"""Ground-truth perception: latency on the frame grid, seeded dropouts, never stale-as-fresh."""

import numpy as np
import pytest

from agorp.perception import GroundTruthSource


class LinearWalker:
    """A test person moving at a constant 1 m/s along x (intention 8 = approach)."""

    def keypoints(self, t):
        t = np.asarray(t, float)
        kp = np.zeros((t.size, 17, 3))
        kp[..., 0] = t[:, None]
        return kp

    def intention(self, t):
        return np.full(np.asarray(t).size, 8)


def test_latency_and_stamps():
    source = GroundTruthSource([LinearWalker()], rate_hz=30.0, latency_s=0.1)
    assert source.observe(0.05) == ()  # nothing delivered before the first frame arrives
    (estimate,) = source.observe(1.0)
    expected_stamp = np.floor((1.0 - 0.1) * 30.0 + 1e-9) / 30.0
    assert estimate.stamp_s == pytest.approx(expected_stamp)
    np.testing.assert_allclose(estimate.keypoints_world_m[:, 0], expected_stamp)
    np.testing.assert_allclose(estimate.velocity_world_mps[:, 0], 1.0, atol=1e-9)
    assert estimate.intention_probs.argmax() == 8 and estimate.intention_probs.sum() == 1.0


def test_dropouts_keep_the_old_stamp_and_are_seeded():
    a = GroundTruthSource([LinearWalker()], rate_hz=30.0, latency_s=0.0, dropout_rate=0.5, seed=7)
    b = GroundTruthSource([LinearWalker()], rate_hz=30.0, latency_s=0.0, dropout_rate=0.5, seed=7)
    times = np.arange(1, 300) / 30.0
    stamps_a = [a.observe(t)[0].stamp_s for t in times]
    # queried only every 7th tick (as a slower loop would): the same frames, the same dropouts
    sparse = times[::7]
    stamps_b = [b.observe(t)[0].stamp_s for t in sparse]
    assert stamps_a[::7] == stamps_b
    stale = sum(s < t - 1e-9 for s, t in zip(stamps_a, times, strict=True))
    assert 100 < stale < 200  # about half the frames dropped, the older frame returned with its stamp
    assert all(s <= t + 1e-12 for s, t in zip(stamps_a, times, strict=True))


def test_noise_statistics():
    source = GroundTruthSource([LinearWalker()], rate_hz=30.0, latency_s=0.0, keypoint_noise_m=0.01, seed=1)
    errors = np.array(
        [
            source.observe(k / 30.0)[0].keypoints_world_m - LinearWalker().keypoints([k / 30.0])[0]
            for k in range(300)
        ]
    )
    assert np.std(errors) == pytest.approx(0.01, rel=0.1)


def test_bad_settings_raise():
    with pytest.raises(ValueError, match="dropout_rate"):
        GroundTruthSource([LinearWalker()], rate_hz=30.0, latency_s=0.0, dropout_rate=1.0)
