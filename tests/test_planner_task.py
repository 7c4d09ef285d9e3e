"""Nominal task: IK reaches its targets, the Ruckig follower stays within its limits and finishes."""

import numpy as np
import pinocchio as pin
import pytest

from planner.errors import IkNotConverged
from planner.ik import TCP_FRAME, solve_tcp_ik
from planner.task import FollowerStatus, WaypointFollower, plan_pick_and_place
from robots.panda import HOME_Q_RAD, PANDA_LIMITS, pinocchio_model

PICK, PLACE = np.array([0.45, -0.35, 0.05]), np.array([0.45, 0.35, 0.05])


def _tcp(q):
    model = pinocchio_model()
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[model.getFrameId(TCP_FRAME)]


def test_ik_reaches_random_reachable_poses():
    """Local IK from a seed 0.15 rad (per joint, random sign) away from a random configuration."""
    rng = np.random.default_rng(0)
    for _ in range(30):
        q_true = rng.uniform(PANDA_LIMITS.q_min_rad + 0.4, PANDA_LIMITS.q_max_rad - 0.4)
        target = _tcp(q_true)
        q = solve_tcp_ik(target, q_true + rng.choice([-0.15, 0.15], size=7))
        reached = _tcp(q)
        assert np.linalg.norm(reached.translation - target.translation) < 1e-4
        assert np.linalg.norm(pin.log3(reached.rotation.T @ target.rotation)) < 1e-3
        assert np.all(q >= PANDA_LIMITS.q_min_rad) and np.all(q <= PANDA_LIMITS.q_max_rad)


def test_ik_covers_the_table_workspace_from_home():
    """Every TCP position of the task workspace over the table, pointing down as in the ready
    pose, from home."""
    R_down = _tcp(HOME_Q_RAD).rotation
    for x in np.linspace(0.35, 0.6, 4):
        for y in np.linspace(-0.35, 0.35, 5):
            for z in (0.02, 0.15, 0.3):
                q = solve_tcp_ik(pin.SE3(R_down, np.array([x, y, z])), HOME_Q_RAD)
                np.testing.assert_allclose(_tcp(q).translation, [x, y, z], atol=1e-4)


def test_ik_out_of_reach_raises():
    with pytest.raises(IkNotConverged, match="IK did not converge"):
        solve_tcp_ik(pin.SE3(np.eye(3), np.array([2.0, 0.0, 0.3])), HOME_Q_RAD)


def test_waypoints_realise_the_cartesian_plan():
    task = plan_pick_and_place(HOME_Q_RAD, PICK, PLACE, approach_height_m=0.15, dwell_s=0.4, cycles=2)
    names = [w.name for w in task.waypoints]
    assert names == ["above_pick", "pick", "lift", "above_place", "place", "retract"] * 2 + ["home"]
    for w in task.waypoints:
        np.testing.assert_allclose(_tcp(w.q_rad).translation, w.p_world_m, atol=1e-4)
    assert sum(w.completes_cycle for w in task.waypoints) == 2


def test_follower_respects_limits_and_finishes():
    period = 1 / 30
    task = plan_pick_and_place(HOME_Q_RAD, PICK, PLACE, approach_height_m=0.15, dwell_s=0.4, cycles=2)
    follower = WaypointFollower.at_speed_scale(task, HOME_Q_RAD, period_s=period, speed_scale=0.5)
    v, a, j = (
        PANDA_LIMITS.qd_max_radps * 0.5,
        PANDA_LIMITS.qdd_max_radps2 * 0.25,
        PANDA_LIMITS.qddd_max_radps3 * 0.125,
    )
    setpoints, reached = [], []
    for k in range(3000):
        setpoint, event = follower.step((k + 1) * period)
        setpoints.append(setpoint)
        if event.reached:
            reached.append(event.reached)
        if follower.status is FollowerStatus.DONE:
            break
    assert follower.status is FollowerStatus.DONE and follower.cycles_completed == 2
    assert reached == [w.name for w in task.waypoints]
    qd = np.array([s.qd_radps for s in setpoints])
    qdd = np.array([s.qdd_radps2 for s in setpoints])
    q = np.array([s.q_rad for s in setpoints])
    assert np.all(np.abs(qd) <= v + 1e-9) and np.all(np.abs(qdd) <= a + 1e-9)
    assert np.all(q >= PANDA_LIMITS.q_min_rad) and np.all(q <= PANDA_LIMITS.q_max_rad)
    jerk = np.diff(qdd, axis=0) / period  # mean jerk over a tick is bounded by the limit
    assert np.all(np.abs(jerk) <= j + 1e-6)
    np.testing.assert_allclose(setpoints[-1].q_rad, HOME_Q_RAD, atol=1e-9)
