"""Reachable occupancy: every sampled bounded-speed, bounded-acceleration motion of the body stays
inside its part capsules over [stamp, now + horizon]; degraded joints only grow the volumes."""

import zlib

import numpy as np
import pytest

from agorp.estimate import HumanEstimate
from planner.prediction import (
    OCCUPANCY_PARTS,
    InvalidEstimate,
    OccupancyParameters,
    ReachableOccupancy,
    SweptVolumes,
)
from robots.human import BODY_PART_NAMES, BodyDimensions, Keypoint
from robots.human.motion.intentions import Intention

PARAMS = OccupancyParameters()
A_MAX = np.asarray(PARAMS.a_max_mps2)


def standing_keypoints(offset=(1.0, 0.0, -0.8)) -> np.ndarray:
    """A rough upright skeleton (17, 3) [m] facing -x, feet at z = offset[2]."""
    h = BodyDimensions.from_height(1.75)
    kp = np.zeros((17, 3))
    k = Keypoint
    rows = {
        k.NOSE: (-0.1, 0.0, h.eye_height_m - 0.05),
        k.LEFT_EYE: (-0.08, 0.03, h.eye_height_m),
        k.RIGHT_EYE: (-0.08, -0.03, h.eye_height_m),
        k.LEFT_EAR: (0.0, 0.07, h.eye_height_m - 0.02),
        k.RIGHT_EAR: (0.0, -0.07, h.eye_height_m - 0.02),
        k.LEFT_SHOULDER: (0.0, 0.2, h.shoulder_height_m),
        k.RIGHT_SHOULDER: (0.0, -0.2, h.shoulder_height_m),
        k.LEFT_ELBOW: (0.0, 0.22, h.shoulder_height_m - h.upper_arm_m),
        k.RIGHT_ELBOW: (-0.2, -0.22, h.shoulder_height_m - 0.2),
        k.LEFT_WRIST: (0.0, 0.22, h.shoulder_height_m - h.upper_arm_m - h.forearm_m),
        k.RIGHT_WRIST: (-0.4, -0.22, h.shoulder_height_m - 0.25),
        k.LEFT_HIP: (0.0, 0.09, h.hip_height_m),
        k.RIGHT_HIP: (0.0, -0.09, h.hip_height_m),
        k.LEFT_KNEE: (0.0, 0.09, h.knee_height_m),
        k.RIGHT_KNEE: (0.0, -0.09, h.knee_height_m),
        k.LEFT_ANKLE: (0.0, 0.09, h.ankle_height_m),
        k.RIGHT_ANKLE: (0.0, -0.09, h.ankle_height_m),
    }
    for i, xyz in rows.items():
        kp[i] = xyz
    return kp + np.asarray(offset)


def make_estimate(kp, vel=None, conf=None, occluded=None, stamp_s=0.0, intention=Intention.IDLE, track_id=1):
    probs = np.full(12, 0.01)
    probs[intention] = 1.0 - 0.11
    return HumanEstimate(
        stamp_s,
        kp,
        np.ones(17) if conf is None else conf,
        np.zeros(17, bool) if occluded is None else occluded,
        np.zeros((17, 3)) if vel is None else vel,
        probs,
        track_id,
    )


def _in_ball(rng, n, radius):
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return d * (radius * rng.uniform(size=(n, 1)) ** (1 / 3))


def _clip_speed(v, v_max):
    s = np.linalg.norm(v, axis=-1, keepdims=True)
    return v * np.minimum(1.0, v_max / np.maximum(s, 1e-12))


def _segment_distance(p, a, b):
    ab = b - a
    denom = np.einsum("...j,...j->...", ab, ab)
    s = np.clip(np.einsum("...j,...j->...", p - a, ab) / np.where(denom > 0, denom, 1.0), 0, 1)
    return np.linalg.norm(p - a - s[..., None] * ab, axis=-1)


def simulate_and_check(rng, true_kp, true_v, est, now_s, horizon_s, mode, n_steps=40):
    """Integrate one bounded trajectory of all keypoints and check containment of body samples."""
    vols = ReachableOccupancy().volumes(est, now_s, horizon_s)
    dt_total = now_s - est.stamp_s + horizon_s
    h = dt_total / n_steps
    x, v = true_kp.copy(), true_v.copy()
    direction = rng.normal(size=(17, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    worst = -np.inf
    for step in range(n_steps + 1):
        # Body material at this instant: points within the part radius of each part segment.
        for i, part in enumerate(OCCUPANCY_PARTS):
            xp = x[list(part.proximal)].mean(axis=0)
            xd = x[list(part.distal)].mean(axis=0)
            s = rng.uniform(size=(16, 1))
            pts = xp + s * (xd - xp) + _in_ball(rng, 16, part.radius_m)
            pts[0], pts[1] = xp, xd
            excess = _segment_distance(pts, vols.a_world_m[i], vols.b_world_m[i]) - vols.radius_m[i]
            worst = max(worst, float(excess.max()))
        if step == n_steps:
            break
        if mode == "bang":  # constant maximal acceleration in a fixed direction
            a = direction * A_MAX[:, None]
        elif mode == "random":
            a = _in_ball(rng, 17, 1.0) * A_MAX[:, None]
        else:  # "switch": maximal acceleration, direction flips halfway
            a = direction * A_MAX[:, None] * (1 if step < n_steps // 2 else -1)
        v_new = _clip_speed(v + a * h, PARAMS.v_max_mps)
        x = x + 0.5 * (v + v_new) * h
        v = v_new
    return worst, vols


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["bang", "random", "switch"])
@pytest.mark.parametrize("latency_s,horizon_s", [(0.0, 0.02), (0.02, 0.05), (0.03, 0.1), (0.05, 0.3)])
def test_swept_volume_contains_bounded_trajectories(mode, latency_s, horizon_s):
    rng = np.random.default_rng(zlib.crc32(f"{mode}-{latency_s}-{horizon_s}".encode()))
    worst = -np.inf
    used_acceleration = False
    for trial in range(6):
        true_kp = standing_keypoints() + rng.normal(scale=0.05, size=(17, 3))
        true_v = _clip_speed(rng.normal(scale=0.8, size=(17, 3)), PARAMS.v_max_mps)
        meas_kp = true_kp + _in_ball(rng, 17, PARAMS.position_uncertainty_m)
        meas_v = true_v + _in_ball(rng, 17, PARAMS.velocity_uncertainty_mps)
        occluded = rng.uniform(size=17) < (0.2 if trial % 2 else 0.0)
        conf = np.where(rng.uniform(size=17) < 0.1, 0.3, 0.9)
        # Degraded joints' positions may be off by up to Z_d + degraded_extra_m.
        degraded = occluded | (conf < PARAMS.min_confidence)
        meas_kp[degraded] = true_kp[degraded] + _in_ball(
            rng, int(degraded.sum()), PARAMS.position_uncertainty_m + PARAMS.degraded_extra_m
        )
        meas_v[rng.uniform(size=17) < 0.1] = np.nan  # some velocities unknown
        est = make_estimate(meas_kp, meas_v, conf, occluded, stamp_s=10.0)
        w, vols = simulate_and_check(rng, true_kp, true_v, est, 10.0 + latency_s, horizon_s, mode)
        worst = max(worst, w)
        pos_only = ReachableOccupancy(OccupancyParameters(velocity_uncertainty_mps=1e6)).volumes(
            est, 10.0 + latency_s, horizon_s
        )
        used_acceleration |= bool((vols.radius_m < pos_only.radius_m - 1e-9).any())
    assert worst <= 1e-9, f"a body point left its capsule by {worst} m"
    if latency_s + horizon_s <= 0.08:
        assert used_acceleration  # the acceleration model was exercised, not only position-only


def test_radius_formula_position_only():
    kp = standing_keypoints()
    est = make_estimate(kp, vel=np.full((17, 3), np.nan))
    vols = ReachableOccupancy().volumes(est, now_s=0.1, horizon_s=0.2)
    dt = 0.3
    expected = np.array([p.radius_m for p in OCCUPANCY_PARTS]) + PARAMS.position_uncertainty_m + 2.0 * dt
    np.testing.assert_allclose(vols.radius_m, expected)
    np.testing.assert_allclose(vols.velocity_world_mps, 0.0)
    assert not vols.velocity_known.any()
    i = vols.part.index("left_forearm")
    np.testing.assert_allclose(vols.a_world_m[i], kp[Keypoint.LEFT_ELBOW])
    np.testing.assert_allclose(vols.b_world_m[i], kp[Keypoint.LEFT_WRIST])
    assert vols.part == BODY_PART_NAMES
    assert vols.stamp_s == 0.0 and vols.now_s == 0.1 and vols.valid_until_s == pytest.approx(0.3)


def test_position_only_shortcut_equals_the_general_construction():
    """Without any known velocity `volumes` skips the acceleration candidates; the general path,
    reached with velocities too fast for the acceleration model to win, gives the same capsules
    to the last bit."""
    kp = standing_keypoints()
    rng = np.random.default_rng(3)
    kp = kp + rng.normal(0.0, 0.02, kp.shape)
    conf = rng.uniform(0.2, 1.0, 17)
    occ = ReachableOccupancy()
    shortcut = occ.volumes(make_estimate(kp, vel=np.full((17, 3), np.nan), conf=conf), 0.1, 0.4)
    fast = np.tile([50.0, 0.0, 0.0], (17, 1))  # |v| dt / 2 beyond the position-only radius
    general = occ.volumes(make_estimate(kp, vel=fast, conf=conf), 0.1, 0.4)
    for name in ("a_world_m", "b_world_m", "radius_m"):
        np.testing.assert_array_equal(getattr(shortcut, name), getattr(general, name))
    assert not shortcut.velocity_known.any()


def test_degraded_joint_never_shrinks_volumes():
    rng = np.random.default_rng(3)
    occ = ReachableOccupancy()
    for _ in range(50):
        kp = standing_keypoints() + rng.normal(scale=0.05, size=(17, 3))
        vel = rng.normal(scale=0.5, size=(17, 3))
        horizon = float(rng.uniform(0.0, 0.3))
        base = occ.volumes(make_estimate(kp, vel), 0.02, horizon)
        j = int(rng.integers(17))
        occluded = np.zeros(17, bool)
        occluded[j] = True
        conf = np.ones(17)
        conf[j] = 0.2
        for est in (make_estimate(kp, vel, occluded=occluded), make_estimate(kp, vel, conf=conf)):
            worse = occ.volumes(est, 0.02, horizon)
            assert (worse.radius_m >= base.radius_m - 1e-12).all()
            uses = np.array([j in p.proximal or j in p.distal for p in OCCUPANCY_PARTS])
            assert (worse.radius_m[uses] >= base.radius_m[uses] + PARAMS.degraded_extra_m - 1e-12).all()
            assert not worse.velocity_known[uses].any()


def test_part_velocity_is_mean_of_endpoints():
    kp = standing_keypoints()
    vel = np.zeros((17, 3))
    vel[Keypoint.LEFT_ELBOW] = [0.2, 0.0, 0.0]
    vel[Keypoint.LEFT_WRIST] = [0.6, 0.0, 0.0]
    vols = ReachableOccupancy().volumes(make_estimate(kp, vel), 0.0, 0.1)
    i = vols.part.index("left_forearm")
    np.testing.assert_allclose(vols.velocity_world_mps[i], [0.4, 0.0, 0.0])
    assert vols.velocity_known[i]


def test_invalid_estimates_raise_typed_errors():
    occ = ReachableOccupancy()
    kp = standing_keypoints()
    bad = kp.copy()
    bad[3, 1] = np.nan
    with pytest.raises(InvalidEstimate, match="keypoints_world_m"):
        occ.volumes(make_estimate(bad), 0.0, 0.1)
    conf = np.ones(17)
    conf[0] = np.inf
    with pytest.raises(InvalidEstimate, match="confidence"):
        occ.volumes(make_estimate(kp, conf=conf), 0.0, 0.1)
    with pytest.raises(InvalidEstimate, match="stamp_s"):
        occ.volumes(make_estimate(kp, stamp_s=1.0), 0.5, 0.1)
    with pytest.raises(InvalidEstimate, match="horizon_s"):
        occ.volumes(make_estimate(kp), 0.0, -0.1)
    with pytest.raises(Exception, match="a_max_mps2"):
        OccupancyParameters(a_max_mps2=(1.0,) * 16)


def test_concat_two_people_and_empty():
    occ = ReachableOccupancy()
    a = make_estimate(standing_keypoints(), track_id=1, stamp_s=0.0)
    b = make_estimate(standing_keypoints((1.5, 0.5, -0.8)), track_id=2, stamp_s=-0.01)
    both = occ.volumes_of([a, b], 0.02, 0.2)
    assert len(both) == 28 and both.stamp_s == -0.01
    np.testing.assert_array_equal(both.track_id, [1] * 14 + [2] * 14)
    assert len(occ.volumes_of([], 0.02, 0.2)) == 0
    with pytest.raises(InvalidEstimate):
        SweptVolumes.concat([occ.volumes(a, 0.02, 0.2), occ.volumes(b, 0.02, 0.3)])
    assert not both.a_world_m.flags.writeable
