"""All-pairs capsule distances agree with FCL's nearest volume per link and with sampling."""

import numpy as np
import pytest

from planner.geometry import RobotCapsuleKinematics, RobotHumanDistance
from planner.geometry.capsule_pairs import capsule_pairs
from planner.prediction import SweptVolumes
from robots.panda import PANDA_LIMITS


def _volumes(rng, n):
    a = rng.uniform([-0.2, -0.8, -0.6], [1.2, 0.8, 1.0], size=(n, 3))
    b = a + rng.normal(0, 0.2, size=(n, 3)) * (rng.random((n, 1)) < 0.7)  # 30 % balls
    r = rng.uniform(0.03, 0.4, n)
    return SweptVolumes(
        a,
        b,
        r,
        np.zeros(n, int),
        tuple("p" for _ in range(n)),
        np.zeros((n, 3)),
        np.zeros(n, bool),
        0.0,
        0.0,
        0.0,
    )


def test_nearest_pair_per_link_matches_fcl():
    rng = np.random.default_rng(0)
    kin = RobotCapsuleKinematics()
    fcl_distance = RobotHumanDistance(kin.link_names, kin.radii_m)
    for _ in range(40):
        kin.update(rng.uniform(PANDA_LIMITS.q_min_rad, PANDA_LIMITS.q_max_rad))
        volumes = _volumes(rng, int(rng.integers(1, 20)))
        pairs = capsule_pairs(
            kin.endpoints_world_m, kin.radii_m, volumes.a_world_m, volumes.b_world_m, volumes.radius_m
        )
        report = fcl_distance.query(kin.endpoints_world_m, volumes)
        np.testing.assert_allclose(pairs.distance_m.min(axis=1), report.distance_m, atol=1e-6)
        # witness points are the given distance apart along the normal
        gap = pairs.p_human_world_m - pairs.p_robot_world_m
        np.testing.assert_allclose(gap, pairs.distance_m[..., None] * pairs.normal_world, atol=1e-9)
        np.testing.assert_allclose(np.linalg.norm(pairs.normal_world, axis=-1), 1.0, atol=1e-9)


@pytest.mark.slow
def test_ball_against_segment_by_sampling():
    rng = np.random.default_rng(1)
    for _ in range(200):
        ends = rng.normal(size=(1, 2, 3))
        point = rng.normal(size=(1, 3))
        pairs = capsule_pairs(ends, np.array([0.1]), point, point, np.array([0.2]))
        u = np.linspace(0, 1, 20001)[:, None]
        samples = ends[0, 0] + u * (ends[0, 1] - ends[0, 0])
        brute = np.min(np.linalg.norm(samples - point[0], axis=1)) - 0.3
        assert abs(pairs.distance_m[0, 0] - brute) < 1e-4
