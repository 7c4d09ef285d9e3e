"""Fault injection on the safety loop: every bad input ends in a braked protective stop, never an
exception out of `step`.

The controllers are driven tick by tick at 30 Hz with synthetic inputs (no simulation): the
returned setpoint is fed back as the next measured `RobotState`, and people are plausible COCO
skeletons in the world frame (z up, floor at z = -0.8 m, robot base at the origin).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from loop_driver import DT, LATENCY_S, SPEED_SCALE, Driver, estimate, make, standing_person, warmed_up

from agorp.estimate import NUM_INTENTIONS, HumanEstimate
from control.controllers import ControllerOutput, SafeController, SsmStopController
from control.loop import LoopParams
from control.monitor import FaultCode, MonitorParams, SafetyMonitor
from robots.interface import JointSetpoint, RobotState
from robots.panda import HOME_Q_RAD, PANDA_LIMITS

MAX_AGE_S = 0.5  # MonitorParams.max_perception_age_s (default)
RELEASE_HOLD_S = 0.5  # MonitorParams.release_hold_s (default)
REST_RADPS = 1e-9
# Ruckig's jerk-limited switch to braking may carry a joint's speed on by at most a^2 / (2 j)
OVERSHOOT_RADPS = PANDA_LIMITS.qdd_max_radps2**2 / (2.0 * PANDA_LIMITS.qddd_max_radps3) + 1e-9

CONTROLLER_CLASSES = pytest.mark.parametrize(
    "controller_cls", [SafeController, SsmStopController], ids=["safe", "ssm-stop"]
)


# ---------------------------------------------------------------------------------- checks
def has_reason(out: ControllerOutput, code: FaultCode) -> bool:
    return any(r.startswith(f"{code.value}:") for r in out.reasons)


def assert_protective_stop(out: ControllerOutput, code: FaultCode) -> None:
    assert out.protective_stop, out
    assert out.status == "protective_stop", out.status
    assert has_reason(out, code), out.reasons


def assert_within_limits(sp: JointSetpoint) -> None:
    L = PANDA_LIMITS
    for v in (sp.q_rad, sp.qd_radps, sp.qdd_radps2):
        assert v.shape == (7,) and np.all(np.isfinite(v))
    assert np.all(sp.q_rad >= L.q_min_rad) and np.all(sp.q_rad <= L.q_max_rad), sp.q_rad
    assert np.all(np.abs(sp.qd_radps) <= L.qd_max_radps + 1e-9), sp.qd_radps
    assert np.all(np.abs(sp.qdd_radps2) <= L.qdd_max_radps2 + 1e-9), sp.qdd_radps2


def assert_brakes_to_rest(outs: list[ControllerOutput], previous: JointSetpoint, code: FaultCode) -> None:
    """Every tick in protective stop naming `code`, within the joint limits, the speed never
    growing (beyond the jerk ramp), at rest within 0.5 s and then staying there."""
    prev = previous
    for out in outs:
        assert_protective_stop(out, code)
        sp = out.setpoint
        assert_within_limits(sp)
        assert np.all(np.abs(sp.q_rad - prev.q_rad) <= PANDA_LIMITS.qd_max_radps * DT + 1e-9)
        assert np.all(np.abs(sp.qd_radps) <= np.abs(prev.qd_radps) + OVERSHOOT_RADPS)
        prev = sp
    rest_ticks = int(np.ceil(0.5 / DT))
    assert len(outs) > rest_ticks + 2
    for out in outs[rest_ticks:]:
        assert np.max(np.abs(out.setpoint.qd_radps)) < REST_RADPS, out.setpoint.qd_radps
        assert np.max(np.abs(out.setpoint.qdd_radps2)) < 1e-6
    np.testing.assert_allclose(outs[-1].setpoint.q_rad, outs[rest_ticks].setpoint.q_rad, atol=1e-9)


def assert_released_and_moving(driver: Driver, humans=()) -> None:
    outs = driver.run(30, humans)
    for out in outs:
        assert not out.protective_stop and out.status != "protective_stop" and out.reasons == ()
        assert_within_limits(out.setpoint)
    assert max(np.max(np.abs(o.setpoint.qd_radps)) for o in outs) > 0.05, "the robot should move again"


# ---------------------------------------------------------------------------------- nominal
@CONTROLLER_CLASSES
def test_no_people_waits_for_perception_then_moves(task, controller_cls):
    driver = Driver(make(task, controller_cls))
    outs = driver.run(45)
    first_delivery_s = LATENCY_S + DT
    for k, out in enumerate(outs):
        now = k * DT
        assert not out.protective_stop and out.reasons == (), (now, out.reasons)
        assert_within_limits(out.setpoint)
        if now < first_delivery_s - 1e-6:
            assert out.status == "waiting_for_perception", (now, out.status)
            assert np.max(np.abs(out.setpoint.qd_radps)) < REST_RADPS
        else:
            assert out.status in ("moving", "dwelling"), (now, out.status)
    assert max(np.max(np.abs(o.setpoint.qd_radps)) for o in outs) > 0.2
    assert np.linalg.norm(outs[-1].setpoint.q_rad - HOME_Q_RAD) > 0.05


@CONTROLLER_CLASSES
def test_a_source_that_confirms_people_over_frames_is_waited_for(task, controller_cls):
    """A source that delivers a person only after seeing them in 3 frames at 15 Hz: the robot waits
    those 2 frames longer, since until then "no one delivered" is not "no one there"."""
    confirmation_s = 2 / 15
    controller = controller_cls(
        task, HOME_Q_RAD, period_s=DT, speed_scale=SPEED_SCALE, perception_latency_s=LATENCY_S,
        perception_confirmation_s=confirmation_s,
    )  # fmt: skip
    outs = Driver(controller).run(45)
    first_delivery_s = LATENCY_S + confirmation_s + DT
    waiting = [k * DT for k, out in enumerate(outs) if out.status == "waiting_for_perception"]
    assert waiting and max(waiting) < first_delivery_s - 1e-6 <= max(waiting) + DT
    assert all(np.max(np.abs(out.setpoint.qd_radps)) < REST_RADPS for out in outs[: len(waiting)])
    assert max(np.max(np.abs(o.setpoint.qd_radps)) for o in outs) > 0.2
    with pytest.raises(ValueError, match="perception_confirmation_s"):
        controller_cls(
            task, HOME_Q_RAD, period_s=DT, speed_scale=SPEED_SCALE, perception_latency_s=LATENCY_S,
            perception_confirmation_s=-0.1,
        )  # fmt: skip


@CONTROLLER_CLASSES
def test_far_person_with_unknown_velocities_is_no_fault(task, controller_cls):
    """A plausible person 3 m away, velocities NaN (unknown): not a fault, the robot moves."""
    driver = Driver(make(task, controller_cls))
    driver.run(5)
    outs = driver.run(40, lambda: (driver.fresh(standing_person(3.0)),))
    assert not any(o.protective_stop for o in outs), [o.reasons for o in outs if o.reasons]
    assert max(np.max(np.abs(o.setpoint.qd_radps)) for o in outs) > 0.2


# ---------------------------------------------------------------------------------- 1. NaN
def _nan_keypoint(d: Driver) -> HumanEstimate:
    kp = standing_person()
    kp[9] = np.nan  # left wrist
    return d.fresh(kp)


def _inf_keypoint(d: Driver) -> HumanEstimate:
    kp = standing_person()
    kp[0, 2] = np.inf
    return d.fresh(kp)


def _nan_confidence(d: Driver) -> HumanEstimate:
    c = np.ones(17)
    c[5] = np.nan
    return d.fresh(confidence=c)


def _nan_intention(d: Driver) -> HumanEstimate:
    return d.fresh(intention_probs=np.full(NUM_INTENTIONS, np.nan))


def _nan_stamp(d: Driver) -> HumanEstimate:
    return estimate(np.nan, standing_person())


@CONTROLLER_CLASSES
@pytest.mark.parametrize(
    "bad",
    [_nan_keypoint, _inf_keypoint, _nan_confidence, _nan_intention, _nan_stamp],
    ids=["nan_keypoint", "inf_keypoint", "nan_confidence", "nan_intention", "nan_stamp"],
)
def test_nonfinite_perception_stops(task, controller_cls, bad):
    driver = warmed_up(task, controller_cls)
    previous = driver.outputs[-1].setpoint
    outs = driver.run(25, lambda: (bad(driver),))
    assert_brakes_to_rest(outs, previous, FaultCode.NONFINITE_PERCEPTION)


# ---------------------------------------------------------------------------------- 2. stale
@CONTROLLER_CLASSES
@pytest.mark.parametrize("frozen", ["repeated", "vanished", "republished"])
def test_frozen_perception_stops_then_recovers(task, controller_cls, frozen):
    """The newest frame repeated with its stamp, no frame at all, or the newest frame republished
    under fresh stamps (a stalled pipeline: its `frame_index` does not advance) all age alike."""
    # a person standing 1.9 m in front from the first frame on: the safe controller yields
    # without a stop (ssm-stop may stop and restart on separation)
    driver = Driver(make(task, controller_cls))
    outs = driver.run(30, lambda: (driver.fresh(standing_person(1.9)),) if driver.now_s >= LATENCY_S else ())
    if controller_cls is SafeController:
        assert not any(o.protective_stop for o in outs), [o.reasons for o in outs if o.reasons]
    # the last frame, sensed half a tick off the tick grid so that no tick sees it exactly
    # max_perception_age_s old
    last = estimate(driver.now_s - LATENCY_S - 0.5 * DT, standing_person(1.9), frame_index=1000)
    driver.tick((last,))
    previous = driver.outputs[-1].setpoint
    humans = {
        "repeated": (last,),
        "vanished": (),
        "republished": lambda: (dataclasses.replace(last, stamp_s=driver.now_s - LATENCY_S),),
    }[frozen]
    # the same frame (same stamp) for up to max_perception_age_s: not yet a fault
    while driver.now_s - last.stamp_s <= MAX_AGE_S:
        (out,) = driver.run(1, humans)
        assert not has_reason(out, FaultCode.STALE_PERCEPTION), (driver.now_s, out.reasons)
        previous = out.setpoint
    if controller_cls is SafeController:  # still no stop until then (as the frame ages, its
        # head's reachable set grows toward the arm and the verified shield may brake for it)
        assert not out.protective_stop
    # one tick later it is older than that: protective stop, braking to rest
    stale_outs = driver.run(25, humans)
    assert driver.t0_s + (driver.k - 25) * DT - last.stamp_s > MAX_AGE_S
    first = stale_outs[0]
    assert_protective_stop(first, FaultCode.STALE_PERCEPTION)
    assert_brakes_to_rest(stale_outs, previous, FaultCode.STALE_PERCEPTION)

    # fresh frames resume (same track), the person now 3 m away: released after release_hold_s
    clear_from_s = driver.now_s
    while driver.now_s - clear_from_s < RELEASE_HOLD_S - 1e-6:
        out = driver.tick((driver.fresh(standing_person(3.0)),))
        assert out.protective_stop and out.status == "protective_stop", (driver.now_s, out)
        assert np.max(np.abs(out.setpoint.qd_radps)) < REST_RADPS
    assert_released_and_moving(driver, lambda: (driver.fresh(standing_person(3.0)),))


def test_far_person_leaving_the_stream_is_dropped_not_stale(task):
    """A person last seen beyond exit_distance_m who is no longer reported has left: no fault."""
    driver = warmed_up(task)
    driver.run(5, lambda: (driver.fresh(standing_person(3.0)),))
    outs = driver.run(30)
    assert not any(o.protective_stop for o in outs), [o.reasons for o in outs if o.reasons]


# ---------------------------------------------------------------------------------- 3. QP
QP_MARGIN_RAD = 0.05  # QpInputs.position_margin_rad (default)


def _fast_toward_upper_limit(controller, distance_to_margin_rad: float, qd0_radps: float) -> Driver:
    """The commanded state: joint 1 `distance_to_margin_rad` below q_max - QP margin, moving up at
    `qd0_radps`, the other joints at home and at rest."""
    q = HOME_Q_RAD.copy()
    q[0] = PANDA_LIMITS.q_max_rad[0] - QP_MARGIN_RAD - distance_to_margin_rad
    qd = np.zeros(7)
    qd[0] = qd0_radps
    t0 = 1.0
    controller.restart_command_from(JointSetpoint(t0, q, qd, np.zeros(7)))
    return Driver(controller, t0)


def test_qp_infeasible_fast_toward_joint_limit(task):
    """1.5 rad/s toward q_max[0] with 0.0473 rad to the QP's margin: one tick at the slowest speed
    the QP's acceleration limit allows (1.5 - 0.8 * 15 / 30 = 1.1 rad/s) then braking at 12 rad/s^2
    cannot stop before the margin (largest stoppable speed 0.74 rad/s): the joint bounds are
    empty. Ruckig brakes at the full 15 rad/s^2 and comes to rest within the datasheet limit."""
    driver = _fast_toward_upper_limit(make(task), 0.0473, 1.5)
    prev = driver.controller.commanded
    outs = driver.run(60)
    assert_protective_stop(outs[0], FaultCode.QP_INFEASIBLE)
    assert outs[0].info["qp_status"] == "infeasible"
    assert "empty joint bounds at [0]" in outs[0].reasons[0]
    stopped = [o for o in outs if o.protective_stop]
    for out in stopped:  # braking: within the limits, never speeding up beyond the jerk ramp
        assert_within_limits(out.setpoint)
        assert np.all(np.abs(out.setpoint.qd_radps) <= np.abs(prev.qd_radps) + OVERSHOOT_RADPS)
        prev = out.setpoint
    assert max(o.setpoint.q_rad[0] for o in outs) < PANDA_LIMITS.q_max_rad[0]
    # at rest inside the QP's margin the joint may move back out: the stop is released
    assert not outs[-1].protective_stop


def test_qp_infeasible_fast_toward_joint_limit_recovers_when_braked_outside_margin(task):
    """As above with 0.08 rad to the margin (stoppable speed 1.04 < 1.1 rad/s: infeasible); the
    full-deceleration brake stops 0.0765 rad later, outside the margin, so the QP is feasible at
    rest and the stop is released after release_hold_s."""
    driver = _fast_toward_upper_limit(make(task), 0.08, 1.5)
    prev = driver.controller.commanded
    outs = []
    while not outs or outs[-1].protective_stop:
        outs.append(driver.tick())
        assert len(outs) < 60, "the stop should be released"
    stopped, released = outs[:-1], outs[-1]
    assert_protective_stop(stopped[0], FaultCode.QP_INFEASIBLE)
    for out in stopped:
        assert out.status == "protective_stop" and has_reason(out, FaultCode.QP_INFEASIBLE)
        assert_within_limits(out.setpoint)
        assert np.all(np.abs(out.setpoint.qd_radps) <= np.abs(prev.qd_radps) + OVERSHOOT_RADPS)
        prev = out.setpoint
    # feasible again once braked slow enough (and at rest outside the margin), hence fault-free
    # from then on: released release_hold_s after the first feasible tick, by then at rest
    feasible = [k for k, o in enumerate(stopped) if o.info["qp_status"] == "solved"]
    assert feasible and feasible == list(range(feasible[0], len(stopped)))
    assert 1 <= feasible[0] <= 5
    assert len(stopped) - feasible[0] == round(RELEASE_HOLD_S / DT)
    assert np.max(np.abs(stopped[-1].setpoint.qd_radps)) < REST_RADPS
    assert stopped[-1].setpoint.q_rad[0] < PANDA_LIMITS.q_max_rad[0] - QP_MARGIN_RAD
    assert released.status != "protective_stop" and released.reasons == ()
    assert_released_and_moving(driver)


@pytest.mark.parametrize("start", ["braked_into_margin", "started_at_rest_0.02_from_limit"])
def test_qp_infeasible_stop_inside_margin_is_eventually_released(task, start):
    if start == "braked_into_margin":  # comes to rest at q_max[0] - 0.0208
        driver = _fast_toward_upper_limit(make(task), 0.0473, 1.5)
    else:
        q = HOME_Q_RAD.copy()
        q[0] = PANDA_LIMITS.q_max_rad[0] - 0.02
        driver = Driver(
            SafeController(task, q, period_s=DT, speed_scale=SPEED_SCALE, perception_latency_s=LATENCY_S)
        )
    driver.run(30)
    assert_released_and_moving(driver)


def test_qp_infeasible_joint_driven_into_its_limit(task):
    """The commanded state has joint 4 moving at 1 rad/s toward q_max, 0.03 rad short of the QP's
    margin: no velocity within one tick's deceleration meets the braking-aware position bound.
    (Person rows alone never make the QP infeasible: they are relaxed to what braking gives.)"""
    # a release hold longer than the check below: at rest the QP is feasible again
    driver = Driver(
        SafeController(
            task, HOME_Q_RAD, period_s=DT, speed_scale=SPEED_SCALE, perception_latency_s=LATENCY_S,
            params=LoopParams(monitor=MonitorParams(release_hold_s=2.0)),
        )
    )  # fmt: skip
    driver.run(30)
    loop = driver.controller
    q = driver.state.q_rad.copy()
    q[3] = PANDA_LIMITS.q_max_rad[3] - 0.05 - 0.03
    qd = np.zeros(7)
    qd[3] = 1.0
    loop.restart_command_from(JointSetpoint(driver.now_s, q, qd, np.zeros(7)))
    driver.state = RobotState(driver.now_s, q, qd)
    previous = loop.commanded
    outs = driver.run(18, lambda: (driver.fresh(standing_person(1.9)),))
    assert_protective_stop(outs[0], FaultCode.QP_INFEASIBLE)
    assert outs[0].info["qp_status"] == "infeasible"
    assert_brakes_to_rest(outs, previous, FaultCode.QP_INFEASIBLE)


# ---------------------------------------------------------------------------------- 4. joint limits
@CONTROLLER_CLASSES
@pytest.mark.parametrize(
    ("joint", "side"), [(0, "max"), (1, "min"), (3, "max"), (5, "min"), (6, "max")], ids=str
)
def test_measured_joint_beyond_its_limit_stops(task, controller_cls, joint, side):
    driver = warmed_up(task, controller_cls)
    previous = driver.outputs[-1].setpoint

    def beyond() -> RobotState:
        q = driver.state.q_rad.copy()
        if side == "max":
            q[joint] = PANDA_LIMITS.q_max_rad[joint] + 0.02
        else:
            q[joint] = PANDA_LIMITS.q_min_rad[joint] - 0.02
        return RobotState(driver.state.stamp_s, q, driver.state.qd_radps)

    outs = driver.run(25, state=beyond)
    assert_brakes_to_rest(outs, previous, FaultCode.JOINT_LIMIT)
    assert f"panda_joint{joint + 1} " in outs[0].reasons[0]


def test_joint_within_limit_tolerance_is_no_fault():
    """joint_limit_tolerance_rad = 0.01: 5 mrad past the datasheet limit is accepted, 20 mrad is not
    (the monitor alone: in the loop a measured joint there would also be far from its command)."""
    monitor = SafetyMonitor(
        MonitorParams(), PANDA_LIMITS.q_min_rad, PANDA_LIMITS.q_max_rad, PANDA_LIMITS.qd_max_radps
    )
    q = HOME_Q_RAD.copy()
    q[0] = PANDA_LIMITS.q_max_rad[0] + 0.005
    assert monitor.check_robot(q, np.zeros(7), q) == []
    q[0] = PANDA_LIMITS.q_max_rad[0] + 0.02
    assert [f.code for f in monitor.check_robot(q, np.zeros(7), q)] == [FaultCode.JOINT_LIMIT]


def test_overspeed_and_tracking_error_are_faults():
    monitor = SafetyMonitor(
        MonitorParams(), PANDA_LIMITS.q_min_rad, PANDA_LIMITS.q_max_rad, PANDA_LIMITS.qd_max_radps
    )
    fast = np.zeros(7)
    fast[3] = PANDA_LIMITS.qd_max_radps[3] * 1.2
    assert [f.code for f in monitor.check_robot(HOME_Q_RAD, fast, HOME_Q_RAD)] == [FaultCode.OVERSPEED]
    commanded = HOME_Q_RAD.copy()
    commanded[5] += 0.2
    assert [f.code for f in monitor.check_robot(HOME_Q_RAD, np.zeros(7), commanded)] == [
        FaultCode.TRACKING_ERROR
    ]


# ---------------------------------------------------------------------------------- 5. skeleton
def _long_forearm() -> np.ndarray:
    kp = standing_person()
    kp[9] = kp[7] + np.array([0.0, 0.0, 2.0])  # a 2 m left forearm
    return kp


def _outside_cell() -> np.ndarray:
    kp = standing_person()
    kp[0] = [20.0, 0.0, 0.78]
    return kp


@CONTROLLER_CLASSES
@pytest.mark.parametrize(
    "bad",
    [
        lambda d: d.fresh(_long_forearm()),
        lambda d: d.fresh(_outside_cell()),
        lambda d: d.fresh(confidence=np.full(17, 1.5)),
        lambda d: d.fresh(intention_probs=np.full(NUM_INTENTIONS, 0.5)),
    ],
    ids=["2m_forearm", "keypoint_20m_away", "confidence_1.5", "intention_sum_6"],
)
def test_impossible_skeleton_stops(task, controller_cls, bad):
    driver = warmed_up(task, controller_cls)
    previous = driver.outputs[-1].setpoint
    outs = driver.run(25, lambda: (bad(driver),))
    assert_brakes_to_rest(outs, previous, FaultCode.IMPOSSIBLE_SKELETON)


def test_long_forearm_is_reported_with_its_bone(task):
    driver = warmed_up(task)
    out = driver.tick((driver.fresh(_long_forearm()),))
    assert_protective_stop(out, FaultCode.IMPOSSIBLE_SKELETON)
    assert any("bone 7-9 is 2.000 m long" in r for r in out.reasons), out.reasons


def test_low_confidence_joints_are_not_checked_for_plausibility(task):
    """confidence_for_checks = 0.5: a 2 m forearm whose wrist has confidence 0.3 is not a fault."""
    driver = warmed_up(task)
    confidence = np.ones(17)
    confidence[9] = 0.3
    outs = driver.run(5, lambda: (driver.fresh(_long_forearm(), confidence=confidence),))
    assert not any(has_reason(o, FaultCode.IMPOSSIBLE_SKELETON) for o in outs)


# ---------------------------------------------------------------------------------- 6. internal error
def _boom(*args, **kwargs):
    raise RuntimeError("injected failure")


@CONTROLLER_CLASSES
@pytest.mark.parametrize("component", ["_kinematics.update", "_follower.step", "law.occupancy"])
def test_internal_error_becomes_controller_error_and_recovers(task, controller_cls, component, monkeypatch):
    driver = warmed_up(task, controller_cls)
    previous = driver.outputs[-1].setpoint
    owner, method = component.split(".")
    monkeypatch.setattr(getattr(driver.controller, owner), method, _boom)
    outs = driver.run(25, lambda: (driver.fresh(standing_person(3.0)),))
    assert_brakes_to_rest(outs, previous, FaultCode.CONTROLLER_ERROR)
    assert "controller_error: RuntimeError: injected failure" in outs[0].reasons
    monkeypatch.undo()
    clear_from_s = driver.now_s
    while driver.now_s - clear_from_s < RELEASE_HOLD_S - 1e-6:
        assert driver.tick((driver.fresh(standing_person(3.0)),)).protective_stop
    assert_released_and_moving(driver, lambda: (driver.fresh(standing_person(3.0)),))


def test_malformed_robot_state_becomes_controller_error(task):
    """A (6,) joint vector: the shape error inside the tick is caught, not raised."""
    driver = warmed_up(task)
    previous = driver.outputs[-1].setpoint
    bad = RobotState(0.0, HOME_Q_RAD[:6].copy(), np.zeros(6))
    outs = driver.run(25, state=bad)
    assert_brakes_to_rest(outs, previous, FaultCode.CONTROLLER_ERROR)


# ---------------------------------------------------------------------------------- 7. robot state
@CONTROLLER_CLASSES
@pytest.mark.parametrize(
    ("field", "index", "value"),
    [("q_rad", 2, np.nan), ("q_rad", 0, -np.inf), ("qd_radps", 4, np.inf), ("qd_radps", 6, np.nan)],
    ids=["q_nan", "q_-inf", "qd_inf", "qd_nan"],
)
def test_nonfinite_robot_state_stops(task, controller_cls, field, index, value):
    driver = warmed_up(task, controller_cls)
    previous = driver.outputs[-1].setpoint

    def corrupt() -> RobotState:
        s = driver.state
        arrays = {"q_rad": s.q_rad.copy(), "qd_radps": s.qd_radps.copy()}
        arrays[field][index] = value
        return RobotState(s.stamp_s, arrays["q_rad"], arrays["qd_radps"])

    outs = driver.run(25, state=corrupt)
    assert_brakes_to_rest(outs, previous, FaultCode.NONFINITE_ROBOT_STATE)


def test_current_occupancy_from_the_horizon_one_is_exact(task):
    """The loop derives the latency-only occupancy from the horizon one (position-only model)."""
    controller = make(task)
    confidence = np.where(np.arange(17) % 3 == 0, 0.2, 1.0)  # some joints degraded
    for e in (estimate(0.9), estimate(0.9, confidence=confidence)):
        reach = controller.law.volumes([e], 1.0, 0.35)
        direct = controller.law.volumes([e], 1.0, 0.0)
        derived = controller.law.current_from_reach(reach, 0.35)
        np.testing.assert_allclose(derived.radius_m, direct.radius_m, atol=1e-12)
        np.testing.assert_allclose(derived.a_world_m, direct.a_world_m, atol=1e-12)
        np.testing.assert_allclose(derived.b_world_m, direct.b_world_m, atol=1e-12)
