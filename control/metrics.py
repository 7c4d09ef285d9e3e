"""Per-run safety and task metrics, accumulated tick by tick and written as `metrics.json`.

Everything here is computed from the simulator's ground truth, never from what perception
reported, so the numbers judge the controller, not the perception it was given. All entries
except `wall_time_s` and `realtime_factor` (measurements of the machine) are deterministic:
the same scenario and seed give the same values to the last digit.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from agorp.estimate import HumanEstimate, torso_centre
from control.pfl.regions import CAPSULE_REGIONS

__all__ = [
    "CONTACT_SPEED_THRESHOLD_MPS",
    "PERCEIVED_MAX_AGE_S",
    "SHARED_WORKSPACE_RADIUS_M",
    "MetricsAccumulator",
    "perceived",
]

# A contact counts as a collision of concern above this robot speed at the contact point
# (the closed-loop safety criterion; slower touches are reported separately).
CONTACT_SPEED_THRESHOLD_MPS = 0.1

# The shared workspace: within the Panda's maximum reach (0.855 m, Franka datasheet) of its base.
SHARED_WORKSPACE_RADIUS_M = 0.855
# Window around a hand entering the shared workspace in which the robot's yielding is matched to it [s].
REACTION_WINDOW_S = 3.0
REACTION_AFTER_S = 1.0


# a person counts as perceived by an estimate sensed at most this long ago [s] (the monitor's
# staleness limit) whose torso centre is within this distance of theirs [m] (a person's width
# plus the model's gross errors; an estimate of someone else is farther)
PERCEIVED_MAX_AGE_S = 0.5
PERCEIVED_WITHIN_M = 1.0


def perceived(keypoints_world_m: np.ndarray, estimates: tuple[HumanEstimate, ...], now_s: float) -> bool:
    """Whether a person with true (17, 3) joints [m] has a fresh estimate among ``estimates`` (the
    controller's input at ``now_s`` [s]): sensed at most ``PERCEIVED_MAX_AGE_S`` ago, torso
    centres at most ``PERCEIVED_WITHIN_M`` apart."""
    centre = torso_centre(keypoints_world_m)
    return any(
        now_s - e.stamp_s <= PERCEIVED_MAX_AGE_S
        and float(np.linalg.norm(torso_centre(e.keypoints_world_m) - centre)) <= PERCEIVED_WITHIN_M
        for e in estimates
    )


@dataclass
class MetricsAccumulator:
    """Collects the run's metrics; `tick_period_s` [s] is the control period."""

    scenario: str
    seed: int
    controller: str
    tick_period_s: float
    min_separation_m: float = float("inf")
    min_ssm_margin_m: float = float("inf")
    ssm_violation_s: float = 0.0
    pfl_violation_s: float = 0.0
    unperceived_s: float = 0.0
    pfl_violation_by_part_s: dict[str, float] = field(default_factory=dict)
    shield: str | None = None
    shield_rejections: int = 0  # ticks whose command the verified shield rejected (failsafe ran)
    protective_stops: int = 0
    protective_stop_s: float = 0.0
    tasks_completed: int = 0
    tasks_required: int = 0
    task_completion_s: float | None = None
    contacts: list[dict] = field(default_factory=list)
    robot_scene_contacts: int = 0
    max_tcp_speed_mps: float = 0.0
    ticks: int = 0
    _yielding: bool = False
    _stopped: bool = False
    _hand_inside: bool = False
    _yield_starts: list[float] = field(default_factory=list)
    _hand_entries: list[float] = field(default_factory=list)
    stop_episodes: list[dict] = field(default_factory=list)  # start_s, end_s, reasons

    def reaction_lead_times_s(self) -> list[float | None]:
        """Per hand entry into the shared workspace: entry time minus the start of the latest
        yielding episode that began within `REACTION_WINDOW_S` before (or `REACTION_AFTER_S`
        after) it; positive means the robot yielded before the hand arrived, None that it did not
        yield around that entry."""
        leads: list[float | None] = []
        for entry in self._hand_entries:
            starts = [
                s for s in self._yield_starts if entry - REACTION_WINDOW_S <= s <= entry + REACTION_AFTER_S
            ]
            leads.append(entry - starts[0] if starts else None)
        return leads

    def add_tick(
        self,
        *,
        min_distance_m: float,
        ssm_margin_m: float,
        ssm_violation: bool,
        tcp_speed_mps: float,
        protective_stop: bool,
        stop_reasons: tuple[str, ...] = (),
        yielding: bool = False,
        hand_in_workspace: bool = False,
        stamp_s: float = 0.0,
        pfl_violation: bool = False,
        pfl_body_part: str | None = None,
        unperceived: bool = False,
    ) -> None:
        """Account for one control period starting at `stamp_s` [s]: `yielding` when the
        controller slowed or stopped the task for a person, `hand_in_workspace` when a wrist is
        inside the shared workspace; `stop_reasons` are the monitor's reasons for a protective
        stop ("code: detail"; an episode keeps the first message of each fault code, in order of
        appearance, since details such as a stream's age change every tick); `pfl_violation` when
        the robot approached a body part within S_p faster than it permits (`pfl_body_part`);
        `unperceived` when a person was within S_p while the controller had no fresh estimate of
        them (`perceived`)."""
        self.ticks += 1
        if yielding and not self._yielding:
            self._yield_starts.append(stamp_s)
        if hand_in_workspace and not self._hand_inside:
            self._hand_entries.append(stamp_s)
        self._yielding, self._hand_inside = yielding, hand_in_workspace
        self.min_separation_m = min(self.min_separation_m, min_distance_m)
        self.min_ssm_margin_m = min(self.min_ssm_margin_m, ssm_margin_m)
        self.max_tcp_speed_mps = max(self.max_tcp_speed_mps, tcp_speed_mps)
        if ssm_violation:
            self.ssm_violation_s += self.tick_period_s
        if unperceived:
            self.unperceived_s += self.tick_period_s
        if pfl_violation:
            self.pfl_violation_s += self.tick_period_s
            part = pfl_body_part or "unknown"
            self.pfl_violation_by_part_s[part] = (
                self.pfl_violation_by_part_s.get(part, 0.0) + self.tick_period_s
            )
        if protective_stop:
            self.protective_stop_s += self.tick_period_s
            if not self._stopped:
                self.protective_stops += 1
                self.stop_episodes.append({"start_s": stamp_s, "end_s": None, "reasons": []})
            episode = self.stop_episodes[-1]
            for reason in stop_reasons:  # the first message of each fault code ("code: detail")
                code = reason.split(":", 1)[0]
                if all(r.split(":", 1)[0] != code for r in episode["reasons"]):
                    episode["reasons"].append(reason)
        elif self._stopped and self.stop_episodes:
            self.stop_episodes[-1]["end_s"] = stamp_s
        self._stopped = protective_stop

    def add_task_cycle(self, stamp_s: float) -> None:
        self.tasks_completed += 1
        if self.tasks_completed == self.tasks_required:
            self.task_completion_s = stamp_s

    def as_dict(self, *, sim_duration_s: float, wall_time_s: float) -> dict:
        fast = [c for c in self.contacts if c["max_robot_speed_mps"] > CONTACT_SPEED_THRESHOLD_MPS]

        def finite_or_none(x: float) -> float | None:
            return None if x == float("inf") else x

        parts = sorted({c["body_part"] for c in self.contacts} | set(self.pfl_violation_by_part_s))
        by_part = {
            part: {
                "regions": list(CAPSULE_REGIONS.get(part, ())),
                "pfl_violation_s": self.pfl_violation_by_part_s.get(part, 0.0),
                "contacts": sum(c["body_part"] == part for c in self.contacts),
                "unsafe_contacts": sum(
                    c["body_part"] == part and c.get("unsafe", False) for c in self.contacts
                ),
            }
            for part in parts
        }
        return {
            "scenario": self.scenario,
            "seed": self.seed,
            "controller": self.controller,
            "shield": self.shield,
            "collisions": len(self.contacts),
            "collisions_above_0p1_mps": len(fast),
            "max_contact_speed_mps": max((c["max_robot_speed_mps"] for c in self.contacts), default=0.0),
            "contacts": self.contacts,
            "robot_scene_contacts": self.robot_scene_contacts,
            "min_separation_m": finite_or_none(self.min_separation_m),
            "min_ssm_margin_m": finite_or_none(self.min_ssm_margin_m),
            "ssm_violation_s": self.ssm_violation_s,
            "unsafe_contacts": sum(bool(c.get("unsafe", False)) for c in self.contacts),
            "pfl_violation_s": self.pfl_violation_s,
            "pfl_body_parts": by_part,
            "unperceived_s": self.unperceived_s,
            "shield_rejections": self.shield_rejections,
            "protective_stops": self.protective_stops,
            "protective_stop_s": self.protective_stop_s,
            "protective_stop_episodes": self.stop_episodes,
            "tasks_completed": self.tasks_completed,
            "tasks_required": self.tasks_required,
            "task_completion_s": self.task_completion_s,
            "max_tcp_speed_mps": self.max_tcp_speed_mps,
            "hand_entries_s": self._hand_entries,
            "reaction_lead_s": self.reaction_lead_times_s(),
            "ticks": self.ticks,
            "sim_duration_s": sim_duration_s,
            "wall_time_s": wall_time_s,
            "realtime_factor": sim_duration_s / wall_time_s if wall_time_s > 0 else None,
        }
