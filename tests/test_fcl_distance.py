"""RobotHumanDistance against exact brute-force capsule distances in numpy, and python-fcl's
conventions (witness points in the world frame, signed distance when overlapping)."""

import math

import fcl
import numpy as np
import pytest

from planner.geometry import InvalidGeometryInput, RobotCapsuleKinematics, RobotHumanDistance
from planner.geometry.fcl_distance import capsule_rotations
from planner.prediction import IntentionPredictor, SweptVolumes
from robots.panda import PANDA_LIMITS

TOL_M = 1e-6


def closest_segment_params(p0, p1, q0, q1):
    """Exact minimiser (s, t) in [0, 1]^2 of |p0 + s (p1 - p0) - q0 - t (q1 - q0)|: the convex
    quadratic's minimum is interior or on an edge; each edge is a clamped 1-D problem."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a, e, b, c, f = d1 @ d1, d2 @ d2, d1 @ d2, d1 @ r, d2 @ r
    cands = []
    den = a * e - b * b
    if den > 1e-14:
        s, t = (b * f - c * e) / den, (a * f - b * c) / den
        if 0 <= s <= 1 and 0 <= t <= 1:
            cands.append((s, t))
    for s in (0.0, 1.0):
        cands.append((s, float(np.clip((b * s + f) / e, 0, 1)) if e > 0 else 0.0))
    for t in (0.0, 1.0):
        cands.append((float(np.clip((b * t - c) / a, 0, 1)) if a > 0 else 0.0, t))
    return min(cands, key=lambda st: np.linalg.norm(p0 + st[0] * d1 - q0 - st[1] * d2))


def capsule_distance(a1, b1, r1, a2, b2, r2):
    s, t = closest_segment_params(a1, b1, a2, b2)
    c1, c2 = a1 + s * (b1 - a1), a2 + t * (b2 - a2)
    return float(np.linalg.norm(c2 - c1) - r1 - r2)


def point_segment(p, a, b):
    ab = b - a
    s = 0.0 if ab @ ab == 0 else float(np.clip((p - a) @ ab / (ab @ ab), 0, 1))
    return float(np.linalg.norm(p - a - s * ab))


def random_volumes(rng, n, centre=(0.5, 0.0, 0.4), spread=0.6, max_len=0.5):
    a = np.asarray(centre) + rng.uniform(-spread, spread, size=(n, 3))
    direction = rng.normal(size=(n, 3))
    length = rng.uniform(0, max_len, size=n)
    length[rng.uniform(size=n) < 0.2] = 0.0  # some spheres
    b = a + direction / np.linalg.norm(direction, axis=1, keepdims=True) * length[:, None]
    r = rng.uniform(0.03, 0.3, size=n)
    return SweptVolumes(
        a,
        b,
        r,
        np.zeros(n, dtype=np.int64),
        tuple(f"v{i}" for i in range(n)),
        np.zeros((n, 3)),
        np.zeros(n, dtype=bool),
        0.0,
        0.0,
        0.1,
    )


@pytest.fixture(scope="module")
def robot():
    kin = RobotCapsuleKinematics()
    return kin, RobotHumanDistance(kin.link_names, kin.radii_m)


def test_fcl_witness_points_are_world_frame_and_signed():
    R = capsule_rotations(np.array([[0.3, -0.5, 0.8]]))[0]
    g1, g2 = fcl.Capsule(0.1, 0.4), fcl.Capsule(0.05, 0.0)
    o1 = fcl.CollisionObject(g1, fcl.Transform(R, np.array([0.2, 0.1, 0.3])))
    o2 = fcl.CollisionObject(g2, fcl.Transform(np.eye(3), np.array([1.0, 0.0, 0.5])))
    res = fcl.DistanceResult()
    d = fcl.distance(o1, o2, fcl.DistanceRequest(enable_nearest_points=True), res)
    a1, b1 = np.array([0.2, 0.1, 0.3]) - 0.2 * R[:, 2], np.array([0.2, 0.1, 0.3]) + 0.2 * R[:, 2]
    p = np.array([1.0, 0.0, 0.5])
    assert d == pytest.approx(capsule_distance(a1, b1, 0.1, p, p, 0.05), abs=1e-9)
    assert point_segment(res.nearest_points[0], a1, b1) == pytest.approx(0.1, abs=1e-9)  # world frame
    assert np.linalg.norm(res.nearest_points[1] - p) == pytest.approx(0.05, abs=1e-9)
    o2.setTranslation(np.array([0.2, 0.1, 0.3]) + 0.12 * R[:, 0])  # overlap by 0.03 m
    res = fcl.DistanceResult()
    d = fcl.distance(o1, o2, fcl.DistanceRequest(enable_nearest_points=True), res)
    assert d == pytest.approx(-0.03, abs=1e-9)


def test_capsule_rotations_axis():
    axes = np.array([[0, 0, 1.0], [0, 0, -1.0], [1.0, 2.0, -3.0], [0, 0, 0], [1e-3, 0, -1.0]])
    R = capsule_rotations(axes)
    for Ri, u in zip(R, axes, strict=True):
        np.testing.assert_allclose(Ri.T @ Ri, np.eye(3), atol=1e-12)
        assert np.linalg.det(Ri) == pytest.approx(1.0)
        if np.linalg.norm(u) > 0:
            np.testing.assert_allclose(Ri[:, 2], u / np.linalg.norm(u), atol=1e-12)


def _check_report(report, ends, radii, volumes):
    for i in range(len(ends)):
        brute = [
            capsule_distance(ends[i, 0], ends[i, 1], radii[i], a, b, r)
            for a, b, r in zip(volumes.a_world_m, volumes.b_world_m, volumes.radius_m, strict=True)
        ]
        k = int(np.argmin(brute))
        assert report.distance_m[i] == pytest.approx(brute[k], abs=TOL_M)
        j = report.volume_index[i]
        assert brute[j] == pytest.approx(brute[k], abs=TOL_M)  # the nearest (ties allowed)
        pr, ph, n = report.p_robot_world_m[i], report.p_human_world_m[i], report.normal_world[i]
        assert point_segment(pr, ends[i, 0], ends[i, 1]) == pytest.approx(radii[i], abs=TOL_M)
        va, vb, vr = volumes.a_world_m[j], volumes.b_world_m[j], volumes.radius_m[j]
        assert point_segment(ph, va, vb) == pytest.approx(vr, abs=TOL_M)
        assert np.linalg.norm(n) == pytest.approx(1.0, abs=1e-9)
        np.testing.assert_allclose(ph - pr, report.distance_m[i] * n, atol=TOL_M)
        # The normal points from the robot axis towards the human axis.
        s, t = closest_segment_params(ends[i, 0], ends[i, 1], va, vb)
        c_r, c_h = ends[i, 0] + s * (ends[i, 1] - ends[i, 0]), va + t * (vb - va)
        if np.linalg.norm(c_h - c_r) > 1e-6:
            assert n @ (c_h - c_r) > 0.0


def test_matches_brute_force_over_random_configurations(robot):
    kin, dist = robot
    rng = np.random.default_rng(0)
    n_pen = 0
    for trial in range(25):
        kin.update(rng.uniform(PANDA_LIMITS.q_min_rad, PANDA_LIMITS.q_max_rad))
        volumes = random_volumes(rng, int(rng.integers(1, 30)), spread=0.4 if trial % 2 else 0.9)
        ends = kin.endpoints_world_m
        report = dist.query(ends, volumes)
        n_pen += int((report.distance_m < 0).sum())
        _check_report(report, ends, kin.radii_m, volumes)
        assert report.min_distance_m == pytest.approx(report.distance_m.min())
    assert n_pen > 20  # penetration cases were exercised


def test_deepest_penetration_is_reported(robot):
    kin, dist = robot
    kin.update(np.zeros(7))
    ends = kin.endpoints_world_m
    c = 0.5 * (ends[4, 0] + ends[4, 1])
    # Two volumes overlap link 4: a shallow one first, a deep one second.
    volumes = SweptVolumes(
        np.array([c + [0.0, 0.0, 0.0] + [kin.radii_m[4] + 0.05, 0, 0], c + [0.01, 0.0, 0.0]]),
        np.array([c + [kin.radii_m[4] + 0.05, 0, 0], c + [0.01, 0.0, 0.0]]),
        np.array([0.06, 0.2]),
        np.zeros(2, dtype=np.int64),
        ("shallow", "deep"),
        np.zeros((2, 3)),
        np.zeros(2, dtype=bool),
        0.0,
        0.0,
        0.1,
    )
    report = dist.query(ends, volumes)
    assert report.volume_index[4] == 1
    assert report.distance_m[4] < -0.2
    assert report.penetrating[4]
    _check_report(report, ends, kin.radii_m, volumes)


def test_no_volumes_and_max_distance(robot):
    kin, dist = robot
    kin.update(np.zeros(7))
    ends = kin.endpoints_world_m
    report = dist.query(ends, SweptVolumes.empty(0.0, 0.1))
    assert np.isinf(report.distance_m).all() and (report.volume_index == -1).all()
    assert math.isinf(report.min_distance_m) and report.closest_link == -1
    assert np.isnan(report.p_robot_world_m).all() and np.isnan(report.normal_world).all()
    far = random_volumes(np.random.default_rng(5), 5, centre=(5.0, 5.0, 0.0), spread=0.2)
    report = dist.query(ends, far, max_distance_m=1.0)
    assert (report.volume_index == -1).all()
    report = dist.query(ends, far)  # the pool shrinks and grows between calls
    assert (report.volume_index >= 0).all()
    _check_report(report, ends, kin.radii_m, far)


def test_rejects_predictions_and_bad_input(robot):
    kin, dist = robot
    kin.update(np.zeros(7))
    with pytest.raises(InvalidGeometryInput):
        dist.query(kin.endpoints_world_m, IntentionPredictor())  # not SweptVolumes
    with pytest.raises(InvalidGeometryInput):
        dist.query(np.zeros((3, 2, 3)), SweptVolumes.empty(0.0, 0.1))
    with pytest.raises(InvalidGeometryInput):
        RobotHumanDistance(kin.link_names, -kin.radii_m)
