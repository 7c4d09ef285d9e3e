"""RobotCapsuleKinematics: world capsules equal FK of the link capsules; point Jacobians equal
central finite differences of FK (a numerical reference independent of Pinocchio's Jacobians)."""

import numpy as np
import pinocchio as pin
import pytest

from planner.geometry import InvalidGeometryInput, RobotCapsuleKinematics
from robots.panda import PANDA_LIMITS, panda_capsules, pinocchio_model


@pytest.fixture(scope="module")
def kin():
    return RobotCapsuleKinematics()


def _q_samples(seed: int, n: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(PANDA_LIMITS.q_min_rad, PANDA_LIMITS.q_max_rad, size=(n, 7))


def _fk_points(model, data, q, frame_ids, p_link):
    pin.framesForwardKinematics(model, data, q)
    return np.stack([data.oMf[f].act(p) for f, p in zip(frame_ids, p_link, strict=True)])


def test_links_and_radii(kin):
    caps = panda_capsules()
    assert kin.link_names == tuple(c.link_name for c in caps)
    assert (
        len(kin.link_names) == 11 and "panda_hand" in kin.link_names and "panda_leftfinger" in kin.link_names
    )
    np.testing.assert_array_equal(kin.radii_m, [c.radius_m for c in caps])


def test_endpoints_equal_frame_placements(kin):
    model = pinocchio_model()
    data = model.createData()
    caps = panda_capsules()
    for q in _q_samples(0, 20):
        kin.update(q)
        pin.framesForwardKinematics(model, data, q)
        ends = kin.endpoints_world_m
        assert ends.shape == (11, 2, 3)
        for i, c in enumerate(caps):
            placement = data.oMf[model.getFrameId(c.link_name)]
            np.testing.assert_allclose(ends[i, 0], placement.act(c.a_link_m), atol=1e-12)
            np.testing.assert_allclose(ends[i, 1], placement.act(c.b_link_m), atol=1e-12)


def test_point_jacobian_matches_finite_differences(kin):
    model = pinocchio_model()
    data = model.createData()
    rng = np.random.default_rng(1)
    h = 1e-6
    worst = 0.0
    for q in _q_samples(2, 15):
        kin.update(q)
        ends = kin.endpoints_world_m
        for i in range(kin.num_links):
            # A material point of link i: a point on the capsule axis plus a random offset.
            s = rng.uniform()
            p = ends[i, 0] + s * (ends[i, 1] - ends[i, 0]) + rng.normal(scale=0.05, size=3)
            J = kin.point_jacobian(i, p)
            assert J.shape == (3, 7)
            fid = kin.frame_ids[i]
            pin.framesForwardKinematics(model, data, q)
            p_link = data.oMf[fid].actInv(p)
            J_fd = np.zeros((3, 7))
            for j in range(7):
                dq = np.zeros(7)
                dq[j] = h
                plus = _fk_points(model, data, q + dq, [fid], [p_link])[0]
                minus = _fk_points(model, data, q - dq, [fid], [p_link])[0]
                J_fd[:, j] = (plus - minus) / (2 * h)
            worst = max(worst, float(np.abs(J - J_fd).max()))
    assert worst < 1e-7, worst


def test_jacobian_predicts_motion_of_witness_point(kin):
    """First-order check: p(q + dq) - p(q) = J dq + O(|dq|^2)."""
    rng = np.random.default_rng(3)
    q = _q_samples(4, 1)[0]
    kin.update(q)
    ends = kin.endpoints_world_m
    dq = rng.normal(scale=1e-5, size=7)
    J = kin.point_jacobian(7, ends[7, 1])
    kin.update(q + dq)
    moved = kin.endpoints_world_m[7, 1]
    np.testing.assert_allclose(moved - ends[7, 1], J @ dq, atol=1e-9)


def test_invalid_inputs(kin):
    fresh = RobotCapsuleKinematics()
    with pytest.raises(InvalidGeometryInput):
        _ = fresh.endpoints_world_m
    with pytest.raises(InvalidGeometryInput):
        kin.update(np.full(7, np.nan))
    with pytest.raises(InvalidGeometryInput):
        kin.update(np.zeros(6))
    kin.update(np.zeros(7))
    with pytest.raises(InvalidGeometryInput):
        kin.point_jacobian(11, np.zeros(3))
    with pytest.raises(InvalidGeometryInput):
        kin.point_jacobian(0, np.array([np.inf, 0.0, 0.0]))


def test_batched_point_jacobians_match_one_by_one():
    import numpy as np

    from planner.geometry import RobotCapsuleKinematics
    from robots.panda import PANDA_LIMITS

    rng = np.random.default_rng(5)
    kin = RobotCapsuleKinematics()
    kin.update(rng.uniform(PANDA_LIMITS.q_min_rad, PANDA_LIMITS.q_max_rad))
    links = rng.integers(0, kin.num_links, size=25)
    points = rng.normal(size=(25, 3))
    batched = kin.point_jacobians(links, points)
    for k in range(25):
        np.testing.assert_allclose(batched[k], kin.point_jacobian(int(links[k]), points[k]), atol=1e-12)
