"""The shipped link capsules enclose the collision geometry tightly and equal a fresh fit."""

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from robots.panda import COLLISION_LINK_NAMES, InvalidCapsule, LinkCapsule, fit_panda_capsules, panda_capsules
from robots.panda.capsules import point_segment_distance_m
from robots.panda.meshes import link_collision_points

# Measured (capsules.json of this commit): volume / convex-hull volume per link. Elongated arm links
# fit at 1.38-1.55; the squat base (link0), link6, link7, hand and the finger boxes at 2.0-2.37.
ELONGATED = ("panda_link1", "panda_link2", "panda_link3", "panda_link4", "panda_link5")
MAX_RATIO_ELONGATED = 1.6
MAX_RATIO_ANY = 2.4


@pytest.fixture(scope="module")
def capsules():
    return {c.link_name: c for c in panda_capsules()}


def test_one_capsule_per_collision_link(capsules):
    assert tuple(capsules) == COLLISION_LINK_NAMES


@pytest.mark.parametrize("link", COLLISION_LINK_NAMES)
def test_capsule_encloses_and_touches_vertices(capsules, link):
    c = capsules[link]
    dist = point_segment_distance_m(link_collision_points(link), c.a_link_m, c.b_link_m)
    assert dist.max() <= c.radius_m + 1e-6
    assert dist.max() >= c.radius_m - 1e-3  # some vertex touches the surface: not needlessly fat


@pytest.mark.parametrize("link", COLLISION_LINK_NAMES)
def test_capsule_volume_ratio(capsules, link):
    ratio = capsules[link].volume_m3 / ConvexHull(link_collision_points(link)).volume
    assert ratio < (MAX_RATIO_ELONGATED if link in ELONGATED else MAX_RATIO_ANY), (link, ratio)


@pytest.mark.slow
def test_shipped_json_equals_fresh_fit(capsules):
    for fresh in fit_panda_capsules():
        shipped = capsules[fresh.link_name]
        np.testing.assert_allclose(shipped.a_link_m, fresh.a_link_m, atol=1e-6)
        np.testing.assert_allclose(shipped.b_link_m, fresh.b_link_m, atol=1e-6)
        assert abs(shipped.radius_m - fresh.radius_m) < 1e-6


def test_link_capsule_validates():
    with pytest.raises(InvalidCapsule):
        LinkCapsule("x", np.zeros(3), np.ones(3), -1.0)
    with pytest.raises(InvalidCapsule):
        LinkCapsule("x", np.zeros(2), np.ones(3), 0.1)
