"""The verified shield: it rejects an unsafe command (the loop then runs the failsafe), and what it
verifies no sampled human motion within the ISO speeds can reach."""

from __future__ import annotations

import numpy as np
import pytest
from loop_driver import DT, LATENCY_S, SPEED_SCALE, Driver, estimate, standing_person

import control.command_laws as law_module
from control.controllers import SafeController
from control.shield import VerifiedShield
from planner.geometry import RobotCapsuleKinematics
from planner.geometry.capsule_pairs import capsule_pairs
from planner.prediction import OCCUPANCY_PARTS, ReachableOccupancy, SweptVolumes
from planner.prediction.occupancy import OccupancyParameters
from robots.interface import JointSetpoint
from robots.panda import HOME_Q_RAD, PANDA_LIMITS

SHIELD = VerifiedShield(PANDA_LIMITS.qdd_max_radps2, PANDA_LIMITS.qddd_max_radps3, interval_s=0.04)


def _moving(qd: np.ndarray, q: np.ndarray = HOME_Q_RAD) -> tuple[JointSetpoint, JointSetpoint]:
    command = JointSetpoint(0.0, q, qd, np.zeros(7))
    return command, JointSetpoint(DT, q + qd * DT, qd, np.zeros(7))


def _reach(keypoints: np.ndarray, horizon_s: float = 0.6):
    return ReachableOccupancy().volumes(estimate(-LATENCY_S, keypoints), 0.0, horizon_s)


def test_far_person_verifies_near_person_does_not():
    command, candidate = _moving(np.array([0.6, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]))  # swing about the base
    far = SHIELD.verify(command, candidate, _reach(standing_person(3.5)))
    near = SHIELD.verify(command, candidate, _reach(standing_person(0.9, 0.3)))
    assert far.verified and far.clearance_m > 0.3
    assert not near.verified and near.clearance_m <= 0.0 and near.reason
    assert SHIELD.verify(command, candidate, SweptVolumes.empty(0.0, 0.6)).verified


def test_pfl_clears_slow_contact_but_never_with_the_head():
    keypoints = standing_person(0.75, 0.0)
    keypoints[:, 2] -= 0.4  # a person crouching: the head within the arm's reach too
    slow_cmd, slow = _moving(np.full(7, 0.01))
    body_only = lambda n, J, vols: np.where(  # noqa: E731
        np.array([p != "head" for p in _reach(keypoints).part])[vols], 0.25, 0.0
    )
    verdict = SHIELD.verify(slow_cmd, slow, _reach(keypoints), body_only)
    ssm = SHIELD.verify(slow_cmd, slow, _reach(keypoints))
    assert not ssm.verified
    assert verdict.verified or verdict.part == "head"
    everything = SHIELD.verify(slow_cmd, slow, _reach(keypoints), lambda n, J, vols: np.full(len(vols), 0.25))
    assert everything.verified  # slow enough for any contact


def test_loop_runs_the_failsafe_when_the_qp_proposes_an_unsafe_command(task, monkeypatch):  # noqa: F811
    """The QP is perturbed to drive joint 1 toward a person standing beside the arm at 1 rad/s."""
    driver = Driver(
        SafeController(
            task,
            HOME_Q_RAD,
            period_s=DT,
            speed_scale=SPEED_SCALE,
            perception_latency_s=LATENCY_S,
            shield="ssm",
        )
    )
    person = standing_person(0.25, -1.05)
    outs = driver.run(20, lambda: (driver.fresh(person),))  # the robot yields or holds
    original = law_module.solve_qp

    def perturbed(problem, solver):
        outcome = original(problem, solver)
        return type(outcome)(**{**outcome.__dict__, "x_radps": np.array([-1.0, 0, 0, 0, 0, 0, 0])})

    monkeypatch.setattr(law_module, "solve_qp", perturbed)
    previous = driver.outputs[-1].setpoint
    outs = driver.run(15, lambda: (driver.fresh(person),))
    assert any(o.status == "failsafe" for o in outs), [o.status for o in outs]
    for out in outs:
        assert out.status in ("failsafe", "holding"), out.status  # never the perturbed command
        if out.status == "failsafe":
            assert not out.info["shield"]["verified"] and out.info["shield"]["reason"]
        # braking: no joint speeds up beyond Ruckig's jerk ramp
        overshoot = PANDA_LIMITS.qdd_max_radps2**2 / (2 * PANDA_LIMITS.qddd_max_radps3)
        assert np.all(np.abs(out.setpoint.qd_radps) <= np.abs(previous.qd_radps) + overshoot + 1e-9)
        previous = out.setpoint
    assert abs(outs[-1].setpoint.qd_radps[0]) < 0.05  # joint 1 never followed the -1 rad/s


def _body_capsules(keypoints: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The 14 body-part capsules (axis ends, DIN radius) of keypoints (17, 3)."""
    a = np.array([keypoints[list(p.proximal)].mean(axis=0) for p in OCCUPANCY_PARTS])
    b = np.array([keypoints[list(p.distal)].mean(axis=0) for p in OCCUPANCY_PARTS])
    return a, b, np.array([p.radius_m for p in OCCUPANCY_PARTS])


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_monte_carlo_no_human_motion_within_iso_speeds_enters_the_verified_swept_volume(seed):
    """Sample 300 motions of a person 1.1-1.6 m away (each keypoint: a start error within Z_d,
    then any direction at up to 2.0 m/s, ISO 13855's near speed, changing every 50 ms) over the
    whole horizon; for every verified command, the robot's dense 5 ms trajectory (the candidate
    then its failsafe) never touches any sampled body capsule."""
    rng = np.random.default_rng(seed)
    kin = RobotCapsuleKinematics()
    params = OccupancyParameters()
    verified = 0
    for trial in range(300):
        x = rng.uniform(1.1, 1.6)
        angle = rng.uniform(-0.8, 0.8)
        measured = standing_person(x * np.cos(angle), x * np.sin(angle))
        qd = rng.uniform(-0.8, 0.8, 7) * PANDA_LIMITS.qd_max_radps * 0.5
        command, candidate = _moving(qd)
        times, _, _ = SHIELD.trajectory(command, candidate)
        horizon = float(times[-1])
        volumes = ReachableOccupancy(params).volumes(estimate(-LATENCY_S, measured), 0.0, horizon)
        if not SHIELD.verify(command, candidate, volumes).verified:
            continue
        verified += 1
        # the robot, densely: the tick's motion (linear, a constant joint velocity), then the
        # failsafe's own Ruckig trajectory every 5 ms
        tick_t = np.arange(0.0, DT, 0.005)
        brake_t, brake_q, _ = SHIELD.failsafe(candidate, 0.005)
        dense_t = np.concatenate([tick_t, DT + brake_t])
        dense_q = np.vstack([command.q_rad + np.outer(tick_t, qd), brake_q])
        # one sampled human motion, from the sense time (LATENCY_S ago) to the horizon's end
        human_t = np.arange(-LATENCY_S, horizon + 1e-9, 0.005)
        start = measured + rng.normal(size=(17, 3)) * params.position_uncertainty_m / 3.0
        velocity = np.zeros((17, 3))
        position = start.copy()
        path = []
        for k, _ in enumerate(human_t):
            if k % 10 == 0:  # a new direction and speed every 50 ms, at most 2 m/s
                direction = rng.normal(size=(17, 3))
                direction /= np.linalg.norm(direction, axis=1, keepdims=True)
                toward_robot = -position / np.linalg.norm(position, axis=1, keepdims=True)
                direction = 0.5 * direction + toward_robot  # mostly toward the robot
                direction /= np.linalg.norm(direction, axis=1, keepdims=True)
                velocity = direction * rng.uniform(0.5, 2.0)
            path.append(position.copy())
            position = position + velocity * 0.005
        path = np.array(path)
        for t_robot, qk in zip(dense_t, dense_q, strict=True):
            kin.update(qk)
            k = int(round((t_robot + LATENCY_S) / 0.005))
            a, b, r = _body_capsules(path[min(k, len(path) - 1)])
            gap = capsule_pairs(kin.endpoints_world_m, kin.radii_m, a, b, r).distance_m
            assert gap.min() > 0.0, (trial, t_robot)
    assert verified >= 30  # the test exercised the claim
