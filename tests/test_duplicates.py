"""One body seen twice (agorp.runtime.duplicates): the measured joints decide."""

import numpy as np

from agorp.runtime.duplicates import Body, body_of, is_same_body

# a person boxed at x 100-148, y 40-170 px, 2.0 m from the camera
PERSON = Body(np.array([100.0, 40.0, 48.0, 130.0]), 2.0)


def _joints(u_px: float, depth_m: float, rng_seed: int = 0):
    """17 joints spread over a 40 x 120 px body whose left edge is at ``u_px``, all measured."""
    rng = np.random.default_rng(rng_seed)
    uv = np.column_stack([u_px + rng.uniform(0, 40, 17), rng.uniform(45, 165, 17)])
    depth = depth_m + rng.uniform(-0.1, 0.1, 17)
    return uv, depth, np.ones(17, bool)


def test_a_second_crop_of_the_same_body_is_a_duplicate():
    uv, depth, measured = _joints(104.0, 2.05)
    assert is_same_body(uv, depth, measured, PERSON)


def test_a_person_behind_or_in_front_is_not_a_duplicate():
    for depth_m in (2.5, 1.6):  # 0.5 m behind, 0.4 m in front, in the same pixels
        uv, depth, measured = _joints(104.0, depth_m)
        assert not is_same_body(uv, depth, measured, PERSON)


def test_a_person_beside_at_the_same_depth_is_not_a_duplicate():
    uv, depth, measured = _joints(130.0, 2.0)  # half of the body outside the first person's box
    assert not is_same_body(uv, depth, measured, PERSON)


def test_only_measured_joints_count():
    uv, depth, measured = _joints(104.0, 2.0)
    depth[:10] = 5.0  # the regressed depth of unmeasured joints is no evidence either way
    measured[:10] = False
    assert is_same_body(uv, depth, measured, PERSON)
    assert not is_same_body(uv, depth, np.zeros(17, bool), PERSON)  # nothing measured: no verdict


def test_a_body_is_the_median_depth_of_its_measured_joints():
    depth = np.full(17, 9.0)
    depth[:5] = [1.9, 2.0, 2.1, 2.0, 2.2]
    measured = np.zeros(17, bool)
    measured[:5] = True
    body = body_of(np.array([0.0, 0.0, 10.0, 10.0]), depth, measured)
    assert body.depth_m == 2.0
    assert body_of(np.zeros(4), depth, np.zeros(17, bool)) is None
