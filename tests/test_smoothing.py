"""Ruckig velocity smoothing: limits on the output sequence, continuity into a protective stop,
braking time as Ruckig computes it, and no stop-and-go on steady or ramping targets."""

from __future__ import annotations

import math

import numpy as np
import pytest

from control.smoothing import SmoothingStatus, VelocitySmoother
from robots.panda import HOME_Q_RAD, PANDA_LIMITS

PERIOD_S = 1.0 / 30.0
QD_MAX = np.array(PANDA_LIMITS.qd_max_radps)
# Lower acceleration and jerk than the Panda's so that profiles span several ticks.
QDD_MAX = np.full(7, 4.0)
QDDD_MAX = np.full(7, 40.0)
TOL = 1e-9


def _smoother(qd=None) -> VelocitySmoother:
    return VelocitySmoother(PERIOD_S, QD_MAX, QDD_MAX, QDDD_MAX, np.array(HOME_Q_RAD), qd_radps=qd)


def _check_limits(setpoints) -> None:
    qd = np.array([s.qd_radps for s in setpoints])  # (n, 7)
    qdd = np.array([s.qdd_radps2 for s in setpoints])  # (n, 7)
    q = np.array([s.q_rad for s in setpoints])  # (n, 7)
    assert np.all(np.abs(qd) <= QD_MAX + TOL)
    assert np.all(np.abs(qdd) <= QDD_MAX + TOL)
    # |a(t2) - a(t1)| <= j_max (t2 - t1) for a jerk-limited trajectory.
    assert np.all(np.abs(np.diff(qdd, axis=0)) <= QDDD_MAX * PERIOD_S + 1e-6)
    # Positions integrate the motion: Taylor's remainder with |jerk| <= j_max bounds the step.
    taylor = q[:-1] + qd[:-1] * PERIOD_S + qdd[:-1] * PERIOD_S**2 / 2
    assert np.all(np.abs(q[1:] - taylor) <= QDDD_MAX * PERIOD_S**3 / 6 + 1e-9)


def test_follows_a_constant_target_velocity_within_limits():
    smoother = _smoother()
    target = np.array([0.5, -0.8, 1.0, 0.3, -1.2, 0.0, 2.0])
    steps = [smoother.track(target, np.zeros(7), (k + 1) * PERIOD_S) for k in range(60)]
    assert all(step.ok for step in steps)
    setpoints = [smoother.setpoint] + [s.setpoint for s in steps]
    _check_limits([s.setpoint for s in steps])
    np.testing.assert_allclose(steps[-1].setpoint.qd_radps, target, atol=1e-8)
    np.testing.assert_allclose(steps[-1].setpoint.qdd_radps2, 0.0, atol=1e-8)
    assert steps[-1].status is SmoothingStatus.TARGET_REACHED
    assert steps[-1].setpoint.stamp_s == pytest.approx(60 * PERIOD_S)
    assert len(setpoints) == 61


def test_no_stop_and_go_on_a_steady_target():
    smoother = _smoother()
    target = np.array([1.0, -1.0, 0.5, 0.5, 1.5, -0.5, 1.0])
    qd = np.array([smoother.track(target, np.zeros(7), k * PERIOD_S).setpoint.qd_radps for k in range(90)])
    # The approach is monotone per joint: never moving away from the target velocity.
    progress = np.abs(target - qd)  # (n, 7)
    assert np.all(np.diff(progress, axis=0) <= 1e-9)
    # Once there, it stays there.
    reached = np.argmax(np.all(progress < 1e-8, axis=1))
    assert reached > 0 and np.all(progress[reached:] < 1e-8)


def test_ramping_target_with_its_acceleration_does_not_stall():
    """Fed the QP's velocity and acceleration, the output accelerates continuously; it does not
    come to rest in acceleration each tick (MoveIt's stall with a zero target acceleration)."""
    smoother = _smoother()
    ramp = np.full(7, 1.0)  # [rad/s^2]
    qdd = []
    for k in range(60):
        t = (k + 1) * PERIOD_S
        qdd.append(smoother.track(np.minimum(ramp * t, 1.5), ramp * (ramp * t < 1.5), t).setpoint.qdd_radps2)
    qdd = np.array(qdd)
    middle = qdd[10:40]  # ramp settled, target not yet saturated (1.5 rad/s at 1.5 s = tick 45)
    np.testing.assert_allclose(middle, 1.0, atol=1e-6)


def test_switch_to_brake_is_continuous_and_stops_in_the_time_ruckig_says():
    smoother = _smoother()
    target = np.array([1.5, -1.0, 1.0, 0.5, -1.5, 2.0, 1.0])
    steps = [smoother.track(target, np.zeros(7), (k + 1) * PERIOD_S) for k in range(8)]  # still accelerating
    assert np.any(np.abs(steps[-1].setpoint.qdd_radps2) > 0.5)
    profile = smoother.braking_profile()
    n_ticks = math.ceil(profile.duration_s / PERIOD_S - 1e-9)
    braking = [smoother.brake((9 + k) * PERIOD_S) for k in range(n_ticks + 3)]
    _check_limits([s.setpoint for s in steps + braking])  # continuous across the switch
    assert braking[0].status is SmoothingStatus.BRAKING
    np.testing.assert_allclose(braking[n_ticks - 1].setpoint.qd_radps, 0.0, atol=1e-8)
    np.testing.assert_allclose(braking[n_ticks - 1].setpoint.q_rad, profile.q_stop_rad, atol=1e-8)
    if n_ticks >= 2:
        assert np.any(np.abs(braking[n_ticks - 2].setpoint.qd_radps) > 1e-6)  # not earlier
    assert all(b.status is SmoothingStatus.STOPPED for b in braking[n_ticks:])
    np.testing.assert_allclose(braking[-1].setpoint.q_rad, profile.q_stop_rad, atol=1e-8)


def test_targets_beyond_the_limits_are_clipped():
    smoother = _smoother()
    steps = [smoother.track(np.full(7, 10.0), np.full(7, 100.0), k * PERIOD_S) for k in range(60)]
    _check_limits([s.setpoint for s in steps])
    np.testing.assert_allclose(steps[-1].setpoint.qd_radps, QD_MAX, atol=1e-6)


def test_random_targets_keep_the_output_within_the_limits():
    """Targets near the velocity limit with accelerations pointing outward: the target
    acceleration is shaped so that the output never exceeds the velocity limit."""
    rng = np.random.default_rng(5)
    smoother = _smoother()
    steps = []
    for k in range(300):
        target_qd = rng.uniform(-1.2, 1.2, 7) * QD_MAX
        target_qdd = rng.uniform(-1.5, 1.5, 7) * QDD_MAX
        steps.append(smoother.track(target_qd, target_qdd, k * PERIOD_S))
    assert all(s.ok for s in steps)
    _check_limits([s.setpoint for s in steps])


def test_invalid_target_is_a_typed_error_with_the_last_setpoint():
    smoother = _smoother()
    good = smoother.track(np.full(7, 0.5), np.zeros(7), PERIOD_S)
    bad = smoother.track(np.full(7, np.nan), np.zeros(7), 2 * PERIOD_S)
    assert bad.status is SmoothingStatus.ERROR and not bad.ok
    assert bad.setpoint is good.setpoint
    # The smoother goes on from the last valid state.
    assert smoother.brake(3 * PERIOD_S).ok


def test_constructor_validates():
    with pytest.raises(ValueError):
        VelocitySmoother(0.0, QD_MAX, QDD_MAX, QDDD_MAX, np.zeros(7))
    with pytest.raises(ValueError):
        VelocitySmoother(PERIOD_S, QD_MAX, -QDD_MAX, QDDD_MAX, np.zeros(7))
    with pytest.raises(ValueError):
        VelocitySmoother(PERIOD_S, QD_MAX, QDD_MAX, QDDD_MAX, np.zeros(6))
