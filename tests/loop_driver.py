"""Driving a safety controller tick by tick without a simulation (the fault tests' rig).

The controller's setpoint is fed back as the next measured `RobotState`; people are plausible
COCO skeletons (17, 3) in the world frame (z up, floor at z = -0.8 m, robot base at the origin).
The pick-and-place `task` the controllers follow is a fixture in ``conftest.py``.
"""

from __future__ import annotations

import numpy as np
import pytest

from agorp.estimate import NUM_INTENTIONS, HumanEstimate
from control.controllers import ControllerOutput, SafeController
from robots.interface import JointSetpoint, RobotState
from robots.panda import HOME_Q_RAD

DT = 1.0 / 30.0
LATENCY_S = 0.1
SPEED_SCALE = 0.5


def standing_person(x_m: float = 1.2, y_m: float = 0.0) -> np.ndarray:
    """(17, 3) COCO keypoints of a 1.7 m adult standing at (x, y), facing the robot (-x)."""
    # left is -y for a person facing -x
    kp = np.array(
        [
            [-0.10, 0.00, 0.78],  # nose
            [-0.08, -0.03, 0.81],  # left eye
            [-0.08, 0.03, 0.81],  # right eye
            [-0.02, -0.07, 0.79],  # left ear
            [-0.02, 0.07, 0.79],  # right ear
            [0.00, -0.19, 0.60],  # left shoulder
            [0.00, 0.19, 0.60],  # right shoulder
            [0.00, -0.22, 0.32],  # left elbow
            [0.00, 0.22, 0.32],  # right elbow
            [-0.02, -0.24, 0.06],  # left wrist
            [-0.02, 0.24, 0.06],  # right wrist
            [0.00, -0.10, 0.10],  # left hip
            [0.00, 0.10, 0.10],  # right hip
            [0.00, -0.10, -0.32],  # left knee
            [0.00, 0.10, -0.32],  # right knee
            [0.02, -0.10, -0.75],  # left ankle
            [0.02, 0.10, -0.75],  # right ankle
        ]
    )
    return kp + np.array([x_m, y_m, 0.0])


def estimate(
    stamp_s: float,
    keypoints: np.ndarray | None = None,
    *,
    confidence: np.ndarray | None = None,
    intention_probs: np.ndarray | None = None,
    track_id: int = 0,
    frame_index: int = -1,
) -> HumanEstimate:
    return HumanEstimate(
        stamp_s,
        standing_person() if keypoints is None else keypoints,
        np.ones(17) if confidence is None else confidence,
        np.zeros(17, dtype=bool),
        np.full((17, 3), np.nan),  # velocities unknown, as from a camera
        np.full(NUM_INTENTIONS, 1.0 / NUM_INTENTIONS) if intention_probs is None else intention_probs,
        track_id,
        "test",
        frame_index,
    )


class Driver:
    """Ticks a controller at 30 Hz, feeding each setpoint back as the next measured state."""

    def __init__(self, controller, t0_s: float = 0.0) -> None:
        self.controller = controller
        self.k = 0
        self.t0_s = t0_s
        sp = controller.commanded
        self.state = RobotState(t0_s, sp.q_rad.copy(), sp.qd_radps.copy())
        self.outputs: list[ControllerOutput] = []

    @property
    def now_s(self) -> float:
        return self.t0_s + self.k * DT

    def fresh(self, keypoints: np.ndarray | None = None, **kw) -> HumanEstimate:
        """An estimate sensed one perception latency ago."""
        return estimate(self.now_s - LATENCY_S, keypoints, **kw)

    def tick(self, humans=(), state: RobotState | None = None) -> ControllerOutput:
        now = self.now_s
        out = self.controller.step(now, self.state if state is None else state, tuple(humans))
        assert isinstance(out, ControllerOutput)
        assert isinstance(out.setpoint, JointSetpoint)
        assert out.setpoint.stamp_s == pytest.approx(now + DT)
        sp = out.setpoint
        self.state = RobotState(sp.stamp_s, sp.q_rad.copy(), sp.qd_radps.copy())
        self.outputs.append(out)
        self.k += 1
        return out

    def run(self, n: int, humans=(), state=None) -> list[ControllerOutput]:
        return [
            self.tick(humans() if callable(humans) else humans, state() if callable(state) else state)
            for _ in range(n)
        ]


def make(task, controller_cls=SafeController, speed_scale: float = SPEED_SCALE):
    return controller_cls(
        task, HOME_Q_RAD, period_s=DT, speed_scale=speed_scale, perception_latency_s=LATENCY_S
    )


def warmed_up(task, controller_cls=SafeController) -> Driver:
    """A controller that has been moving the task for 1 s with nobody around."""
    driver = Driver(make(task, controller_cls))
    outs = driver.run(30)
    assert not any(o.protective_stop for o in outs)
    assert np.max(np.abs(driver.state.qd_radps)) > 0.2, "the robot should be moving before the fault"
    return driver
