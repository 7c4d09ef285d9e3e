"""What a closed-loop run records each tick: the run log's messages (``control.log_messages``),
built from the loop's objects and written with `RunLogWriter`, and a contact's onset and summary."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from agorp.estimate import HumanEstimate
from control.controllers.base import ControllerOutput
from control.log_messages import (
    ContactOnsetMessage,
    EstimatesMessage,
    GroundTruthMessage,
    RobotCommandMessage,
    RobotStateMessage,
)
from control.runlog import RunLogWriter
from robots.human.motion import Intention
from robots.interface import RobotState

__all__ = ["RunRecorder", "contact_onset", "contact_summary"]


def contact_onset(event) -> ContactOnsetMessage:
    """A `ContactEvent`'s onset: when, who, where [m, world], how fast the robot was [m/s]."""
    return {
        "stamp_s": event.stamp_s,
        "human": event.human,
        "body_part": event.body_part,
        "robot_link": event.robot_link,
        "position_world_m": event.position_world_m.tolist(),
        "robot_speed_mps": event.robot_speed_mps,
    }


def contact_summary(event) -> dict:
    """A finished (or still open) contact for ``metrics.json``: its onset, end and extremes."""
    return {
        **contact_onset(event),
        "end_s": event.end_s,
        "max_robot_speed_mps": event.max_robot_speed_mps,
        "max_penetration_m": event.max_penetration_m,
        "body_parts": sorted(event.body_parts),
        "robot_links": sorted(event.robot_links),
    }


class RunRecorder:
    """Writes a run's log at ``path``: the scenario text and ``metadata`` first, then every tick."""

    def __init__(self, path: Path, *, scenario_text: str, metadata: dict[str, str]) -> None:
        self._log = RunLogWriter(path, scenario_text=scenario_text, metadata=metadata)
        self.path = self._log.path

    def tick(
        self,
        t: float,
        state: RobotState,
        tcp_world_m: np.ndarray,
        controller: str,
        out: ControllerOutput,
        humans: list[tuple[str, np.ndarray, int, np.ndarray | None]],
        source: str,
        estimates: tuple[HumanEstimate, ...],
        separation: dict,
    ) -> None:
        """One tick at ``t`` [s]: robot state and command, each human as (name, true joints (17, 3)
        [m], intention, visibility or None), the estimates of ``source``, the separation check's
        message and, if the command carries one, the shield's verdict."""
        robot: RobotStateMessage = {
            "stamp_s": t,
            "q_rad": state.q_rad,
            "qd_radps": state.qd_radps,
            "tcp_world_m": tcp_world_m,
            "collision_reflex": state.collision_reflex,
        }
        self._log.write("/robot/state", t, robot)
        command: RobotCommandMessage = {
            "stamp_s": out.setpoint.stamp_s,
            "q_rad": out.setpoint.q_rad,
            "qd_radps": out.setpoint.qd_radps,
            "qdd_radps2": out.setpoint.qdd_radps2,
            "controller": controller,
            "status": out.status,
            "waypoint": out.waypoint,
            "stop_reasons": list(out.reasons),
        }
        self._log.write("/robot/command", t, command)
        truth: GroundTruthMessage = {
            "stamp_s": t,
            "humans": [
                {
                    "name": name,
                    "keypoints_world_m": keypoints,
                    "intention": Intention(intention).name,
                    "visible_to_camera": visible,
                }
                for name, keypoints, intention, visible in humans
            ],
        }
        self._log.write("/human/ground_truth", t, truth)
        perceived: EstimatesMessage = {
            "stamp_s": t,
            "source": source,
            "estimates": [e.to_dict() for e in estimates],
        }
        self._log.write("/perception/estimates", t, perceived)
        self._log.write("/safety/separation", t, separation)
        if out.info and "shield" in out.info:
            self._log.write("/safety/shield", t, {"stamp_s": t, **out.info["shield"]})

    def contact(self, event, verdict: dict) -> None:
        """A contact's onset with the assessor's PFL verdict on it."""
        self._log.write("/sim/contacts", event.stamp_s, {**contact_onset(event), **verdict})

    def interrupted(self, at_s: float, signal: str) -> None:
        """The run was stopped by ``signal`` at ``at_s`` [s] (a replay runs up to there)."""
        self._log.add_metadata("interrupted", {"at_s": repr(at_s), "signal": signal})

    def close(self) -> None:
        self._log.close()
