"""The QP's joint limits, each alone (`control.qp.joint_limits`), and their intersection."""

from __future__ import annotations

import numpy as np

from control.qp import JointAccelerationLimit, JointPositionLimit, JointVelocityLimit, joint_velocity_bounds

DT = 1.0 / 30.0
A = np.full(7, 15.0)  # [rad/s^2]
Q_MIN, Q_MAX = np.full(7, -2.0), np.full(7, 2.0)


def test_velocity_limit_is_the_datasheet_speed_whatever_the_state():
    limit = JointVelocityLimit(np.full(7, 2.5))
    lb, ub = limit.bounds(np.full(7, 1.9), np.full(7, -2.0), DT)
    np.testing.assert_array_equal(lb, -2.5)
    np.testing.assert_array_equal(ub, 2.5)


def test_acceleration_limit_is_one_ticks_change_around_the_commanded_speed():
    lb, ub = JointAccelerationLimit(A).bounds(np.zeros(7), np.full(7, 1.0), DT)
    np.testing.assert_allclose(lb, 0.5)
    np.testing.assert_allclose(ub, 1.5)


def test_position_limit_lets_a_tick_at_the_bound_then_braking_stop_at_the_margin():
    """At the upper bound s(D): one tick at s plus braking at qdd_max covers exactly D."""
    limit = JointPositionLimit(Q_MIN, Q_MAX, A, 0.05)
    q = np.full(7, 1.5)
    lb, ub = limit.bounds(q, np.zeros(7), DT)
    distance = (2.0 - 0.05) - 1.5
    np.testing.assert_allclose(ub * DT + ub**2 / (2 * A), distance)
    assert np.all(lb < 0.0) and np.all(ub > 0.0)
    # inside the margin at rest: it must move back out, at no more than one tick's acceleration
    # gives (D / dt, -1.2 rad/s, would conflict with the acceleration limit's -0.5)
    lb, ub = limit.bounds(np.full(7, 1.99), np.zeros(7), DT)
    np.testing.assert_allclose(ub, -A * DT)
    assert np.all(lb < ub)


def test_the_bounds_are_the_intersection_of_the_three():
    q, qd = np.linspace(-1.9, 1.9, 7), np.linspace(-2.0, 2.0, 7)
    qd_max = np.full(7, 2.2)
    position = JointPositionLimit(Q_MIN, Q_MAX, A, 0.05)
    limits = (JointVelocityLimit(qd_max), JointAccelerationLimit(A), position)
    each = [limit.bounds(q, qd, DT) for limit in limits]
    lb, ub = joint_velocity_bounds(
        q_rad=q, qd_radps=qd, dt_s=DT, q_min_rad=Q_MIN, q_max_rad=Q_MAX,
        qd_max_radps=qd_max, qdd_max_radps2=A, position_margin_rad=0.05,
    )  # fmt: skip
    np.testing.assert_array_equal(lb, np.max([b[0] for b in each], axis=0))
    np.testing.assert_array_equal(ub, np.min([b[1] for b in each], axis=0))
    # the joints near a limit and moving toward it are bound by the position limit, not the others
    assert ub[-1] < min(each[0][1][-1], each[1][1][-1])
