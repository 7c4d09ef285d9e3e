"""Turns motion steps into timeline segments, one builder per intention.

Each builder starts from the control row the previous step ended in (continuity) and appends
segments. Hand moves are minimum-jerk with duration ``T = 1.875 D / v_peak`` for the palm's
travel D, so their peak palm speed is the step's ``speed_mps`` (the trunk lean that makes far
targets reachable rides on the same profile). Walks turn in place towards the goal (peak turn
rate ``TURN_PEAK_RATE_RADPS``), walk with a smooth start and stop, and optionally turn to face a
point. Hands raised at the start of an idle, inspect or walk step are lowered first.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from robots.human.anthropometry import BodyDimensions
from robots.human.keypoints import Keypoint
from robots.human.motion import controls as c
from robots.human.motion.gait import WalkProfile, arm_swing_amplitude_rad, stride_length_m
from robots.human.motion.intentions import Intention
from robots.human.motion.minimum_jerk import min_jerk_duration
from robots.human.motion.skeleton import palm_points, skeleton_keypoints
from robots.human.motion.step import MotionStep
from robots.human.motion.timeline import Oscillation, Segment

__all__ = ["Composer"]

MIN_HAND_MOVE_S = 0.35
TURN_PEAK_RATE_RADPS = 2.5
MIN_TURN_S = 0.4
LOWER_SPEED_MPS = 0.8  # palm peak speed when lowering a hand to rest
SLOW_HAND_SPEED_MPS = 0.35  # lifting, pushing, setting down
MAX_LEAN_RAD = 0.6
REACH_MARGIN = 0.92  # targets are reached at <= 92 % of the straight-arm reach
GRASP_CLOSE_S = 0.4
PLACE_RELEASE_S = 0.3
PLACE_ABOVE_M = 0.10
PLACE_WITHDRAW_M = 0.08
PUSH_EXTRA_LEAN_RAD = 0.12
HANDOVER_DISTANCE_M = 0.55
HANDOVER_BELOW_SHOULDER_M = 0.35
POINT_REACH_FRACTION = 0.9
WAVE_AMPLITUDE_M = 0.10
WAVE_FREQ_HZ = 1.5
WAVE_OFFSET = (0.10, 0.12, 0.30)  # (forward, outward, up) from the shoulder, scaled by H / 1.75
SWAY_AMPLITUDE_M = 0.008
SWAY_FREQ_HZ = (0.15, 0.35)
BREATH_LEAN_RAD = 0.01
BREATH_FREQ_HZ = (0.2, 0.3)
SWAY_RAMP_S = 0.5
MAX_HEAD_YAW_RAD = 1.2
MAX_HEAD_PITCH_RAD = 0.9


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class Composer:
    """Builds the segments of a sequence of steps.

    Args:
        dims: body dimensions.
        floor_z_m: floor height [m].
        row: initial control row ``(NUM_CHANNELS,)``.
        rng: generator for the random parts (postural sway).
    """

    def __init__(
        self, dims: BodyDimensions, floor_z_m: float, row: np.ndarray, rng: np.random.Generator
    ) -> None:
        self.dims = dims
        self.floor_z_m = floor_z_m
        self.row = row.copy()
        self.rng = rng
        self.t_s = 0.0
        self.segments: list[Segment] = []
        self._builders: dict[Intention, Callable[[MotionStep], None]] = {
            Intention.IDLE: self._idle,
            Intention.REACH: self._reach,
            Intention.GRASP: self._grasp,
            Intention.HANDOVER: self._handover,
            Intention.PUSH: self._push,
            Intention.PLACE: self._place,
            Intention.POINT: self._point,
            Intention.INSPECT: self._inspect,
            Intention.APPROACH: self._walk,
            Intention.RETREAT: self._walk,
            Intention.WALK_BY: self._walk,
            Intention.WAVE: self._wave,
        }

    # --- primitives --------------------------------------------------------------------------
    def add(self, step: MotionStep) -> None:
        """Append the segments of one step."""
        self._builders[step.intention](step)

    def _fk(self, rows: np.ndarray) -> np.ndarray:
        return skeleton_keypoints(np.atleast_2d(rows), self.dims, self.floor_z_m)

    def _push_segment(self, end: np.ndarray, duration_s: float, intention: Intention, **kw: object) -> None:
        seg = Segment(self.t_s, float(duration_s), self.row.copy(), end.copy(), intention, **kw)
        self.segments.append(seg)
        self.t_s = seg.t1_s
        self.row = end.copy()

    def _hold(self, duration_s: float, intention: Intention, oscillation: Oscillation | None = None) -> None:
        if duration_s > 0.0:
            self._push_segment(self.row, duration_s, intention, profile="hold", oscillation=oscillation)

    def _shoulder(self, row: np.ndarray, hand: str) -> np.ndarray:
        i = Keypoint.LEFT_SHOULDER if hand == "left" else Keypoint.RIGHT_SHOULDER
        return self._fk(row)[0, i]

    def _lean_to_reach(self, row: np.ndarray, hand: str, targets: list[np.ndarray]) -> float:
        """Smallest trunk lean [rad] that brings every target within REACH_MARGIN of the arm."""
        grid = np.linspace(0.0, MAX_LEAN_RAD, 61)
        rows = np.repeat(row[None, :], grid.size, axis=0)
        rows[:, c.LEAN] = grid
        i = Keypoint.LEFT_SHOULDER if hand == "left" else Keypoint.RIGHT_SHOULDER
        shoulders = self._fk(rows)[:, i]  # (G, 3)
        dist = np.max([np.linalg.norm(shoulders - t, axis=-1) for t in targets], axis=0)  # (G,)
        ok = np.nonzero(dist <= REACH_MARGIN * self.dims.arm_reach_m)[0]
        return float(grid[ok[0]] if ok.size else grid[np.argmin(dist)])

    def _raised_lean(self, row: np.ndarray) -> float:
        """Lean needed by a hand that stays raised (weight > 0.5), else 0."""
        lean = 0.0
        for hand in ("left", "right"):
            if row[c.WEIGHT[hand]] > 0.5:
                lean = max(lean, self._lean_to_reach(row, hand, [row[c.HAND_SLICE[hand]]]))
        return lean

    def _move_hand(
        self,
        hand: str,
        target: np.ndarray,
        speed_mps: float,
        intention: Intention,
        lean: float | None = None,
        head: tuple[float, float] | None = None,
    ) -> None:
        """Minimum-jerk palm move to ``target`` (weight -> 1); lean and head ride along."""
        end = self.row.copy()
        end[c.HAND_SLICE[hand]] = target
        end[c.WEIGHT[hand]] = 1.0
        if lean is not None:
            end[c.LEAN] = lean
        if head is not None:
            end[c.HEAD_PITCH], end[c.HEAD_YAW] = head
        if self.row[c.WEIGHT[hand]] <= 0.0:
            self.row[c.HAND_SLICE[hand]] = target  # from rest: blend straight towards the target
        side = 0 if hand == "left" else 1
        p0 = palm_points(self._fk(self.row), self.dims)[0, side]
        p1 = palm_points(self._fk(end), self.dims)[0, side]
        duration = min_jerk_duration(float(np.linalg.norm(p1 - p0)), speed_mps, MIN_HAND_MOVE_S)
        self._push_segment(end, duration, intention)

    def _lower_hands(
        self, intention: Intention, lean: float = 0.0, head: tuple[float, float] = (0.0, 0.0)
    ) -> None:
        """Both hands to rest, trunk to ``lean``, head to ``head``, if anything changes."""
        end = self.row.copy()
        end[[c.W_L, c.W_R]] = 0.0
        end[c.LEAN] = lean
        end[c.HEAD_PITCH], end[c.HEAD_YAW] = head
        if np.allclose(end, self.row):
            return
        palms0 = palm_points(self._fk(self.row), self.dims)[0]
        palms1 = palm_points(self._fk(end), self.dims)[0]
        travel = float(np.max(np.linalg.norm(palms1 - palms0, axis=-1)))
        self._push_segment(end, min_jerk_duration(travel, LOWER_SPEED_MPS, MIN_HAND_MOVE_S), intention)

    def _lower_hand(self, hand: str, speed_mps: float, intention: Intention) -> None:
        """One hand to rest; trunk to the lean the other (raised) hand needs; head level."""
        end = self.row.copy()
        end[c.WEIGHT[hand]] = 0.0
        end[c.LEAN] = self._raised_lean(end)
        end[c.HEAD_PITCH] = end[c.HEAD_YAW] = 0.0
        side = 0 if hand == "left" else 1
        p0 = palm_points(self._fk(self.row), self.dims)[0, side]
        p1 = palm_points(self._fk(end), self.dims)[0, side]
        self._push_segment(
            end, min_jerk_duration(float(np.linalg.norm(p1 - p0)), speed_mps, MIN_HAND_MOVE_S), intention
        )

    def _look_at(self, row: np.ndarray, target: np.ndarray) -> tuple[float, float]:
        """(head pitch, head yaw) [rad] relative to the trunk that look from the eyes at ``target``."""
        kp = self._fk(row)[0]
        eyes = 0.5 * (kp[Keypoint.LEFT_EYE] + kp[Keypoint.RIGHT_EYE])
        d = target - eyes
        bearing = math.atan2(d[1], d[0]) - row[c.HEADING]
        yaw = float(np.clip(_wrap(bearing), -MAX_HEAD_YAW_RAD, MAX_HEAD_YAW_RAD))
        down = math.atan2(-d[2], math.hypot(d[0], d[1]))
        pitch = float(np.clip(down - row[c.LEAN], -MAX_HEAD_PITCH_RAD, MAX_HEAD_PITCH_RAD))
        return pitch, yaw

    # --- builders ----------------------------------------------------------------------------
    def _idle(self, step: MotionStep) -> None:
        self._lower_hands(Intention.IDLE)
        rng = self.rng
        osc = Oscillation(
            channels=(c.SWAY_X, c.SWAY_Y, c.LEAN),
            amplitudes=np.array([SWAY_AMPLITUDE_M, SWAY_AMPLITUDE_M, BREATH_LEAN_RAD])
            * rng.uniform(0.5, 1.0, 3),
            freqs_hz=np.array(
                [rng.uniform(*SWAY_FREQ_HZ), rng.uniform(*SWAY_FREQ_HZ), rng.uniform(*BREATH_FREQ_HZ)]
            ),
            phases_rad=rng.uniform(0.0, 2.0 * np.pi, 3),
            ramp_s=SWAY_RAMP_S,
        )
        self._hold(float(step.duration_s), Intention.IDLE, osc)

    def _reach(self, step: MotionStep) -> None:
        target = np.asarray(step.target_m)
        lean = self._lean_to_reach(self.row, step.hand, [target])
        self._move_hand(step.hand, target, step.speed_mps, step.intention, lean=lean)
        self._hold(step.hold_s, step.intention)

    def _grasp(self, step: MotionStep) -> None:
        target = np.asarray(step.target_m)
        lifted = target + np.array([0.0, 0.0, step.lift_m])
        lean = self._lean_to_reach(self.row, step.hand, [target, lifted])
        self._move_hand(step.hand, target, step.speed_mps, step.intention, lean=lean)
        self._hold(GRASP_CLOSE_S, step.intention)
        if step.lift_m > 0.0:
            self._move_hand(step.hand, lifted, min(step.speed_mps, SLOW_HAND_SPEED_MPS), step.intention)
        self._hold(step.hold_s, step.intention)

    def _handover(self, step: MotionStep) -> None:
        if step.target_m is not None:
            target = np.asarray(step.target_m)
        else:
            xy = self.row[[c.X, c.Y]]
            dist = float(np.linalg.norm(xy))
            toward = -xy / max(dist, 1e-9)
            reach_xy = xy + toward * min(HANDOVER_DISTANCE_M, max(dist - 0.3, 0.2))
            z = self._shoulder(self.row, step.hand)[2] - HANDOVER_BELOW_SHOULDER_M
            target = np.array([reach_xy[0], reach_xy[1], z])
        lean = self._lean_to_reach(self.row, step.hand, [target])
        self._move_hand(step.hand, target, step.speed_mps, step.intention, lean=lean)
        self._hold(step.hold_s, step.intention)

    def _push(self, step: MotionStep) -> None:
        contact = np.asarray(step.target_m)
        if step.push_direction is not None:
            direction = np.asarray(step.push_direction) / np.linalg.norm(step.push_direction)
        else:
            direction = np.array([math.cos(self.row[c.HEADING]), math.sin(self.row[c.HEADING]), 0.0])
        end_point = contact + step.push_m * direction
        lean0 = self._lean_to_reach(self.row, step.hand, [contact])
        self._move_hand(step.hand, contact, step.speed_mps, step.intention, lean=lean0)
        lean1 = min(
            max(lean0 + PUSH_EXTRA_LEAN_RAD, self._lean_to_reach(self.row, step.hand, [end_point])),
            MAX_LEAN_RAD,
        )
        self._move_hand(
            step.hand, end_point, min(step.speed_mps, SLOW_HAND_SPEED_MPS), step.intention, lean=lean1
        )
        self._hold(step.hold_s, step.intention)

    def _place(self, step: MotionStep) -> None:
        target = np.asarray(step.target_m)
        above = target + np.array([0.0, 0.0, PLACE_ABOVE_M])
        withdrawn = target + np.array([0.0, 0.0, PLACE_WITHDRAW_M])
        lean = self._lean_to_reach(self.row, step.hand, [above, target])
        slow = min(step.speed_mps, SLOW_HAND_SPEED_MPS)
        self._move_hand(step.hand, above, step.speed_mps, step.intention, lean=lean)
        self._move_hand(step.hand, target, slow, step.intention)
        self._hold(PLACE_RELEASE_S, step.intention)
        self._move_hand(step.hand, withdrawn, slow, step.intention)
        self._hold(step.hold_s, step.intention)
        self._lower_hand(step.hand, step.speed_mps, step.intention)

    def _point(self, step: MotionStep) -> None:
        target = np.asarray(step.target_m)
        shoulder = self._shoulder(self.row, step.hand)
        d = target - shoulder
        point_at = shoulder + POINT_REACH_FRACTION * self.dims.arm_reach_m * d / max(np.linalg.norm(d), 1e-9)
        head = self._look_at(self.row, target)
        self._move_hand(step.hand, point_at, step.speed_mps, step.intention, head=head)
        self._hold(step.hold_s, step.intention)
        self._lower_hand(step.hand, step.speed_mps, step.intention)

    def _inspect(self, step: MotionStep) -> None:
        leaned = self.row.copy()
        leaned[c.LEAN] = step.lean_rad
        head = self._look_at(leaned, np.asarray(step.target_m))
        self._lower_hands(step.intention, lean=step.lean_rad, head=head)
        self._hold(step.hold_s, step.intention)
        self._lower_hands(step.intention)

    def _turn(self, heading: float, intention: Intention) -> None:
        delta = _wrap(heading - self.row[c.HEADING])
        if abs(delta) < 1e-3:
            return
        end = self.row.copy()
        end[c.HEADING] = self.row[c.HEADING] + delta
        duration = max(1.875 * abs(delta) / TURN_PEAK_RATE_RADPS, MIN_TURN_S)
        self._push_segment(end, duration, intention)

    def _walk(self, step: MotionStep) -> None:
        self._lower_hands(step.intention)
        start = self.row[[c.X, c.Y]].copy()
        goal = np.asarray(step.to_xy_m)
        d = goal - start
        distance = float(np.linalg.norm(d))
        if distance > 0.01:
            self._turn(math.atan2(d[1], d[0]), step.intention)
            walk = WalkProfile(distance, step.speed_mps)
            stride = stride_length_m(walk.cruise_speed_mps, self.dims.height_m)
            self.row[c.STRIDE] = stride
            self.row[c.SWING] = arm_swing_amplitude_rad(
                walk.cruise_speed_mps, self.dims.height_m, self.dims.arm_reach_m
            )
            end = self.row.copy()
            end[[c.X, c.Y]] = goal
            end[c.PHASE] = self.row[c.PHASE] + distance / stride
            self._push_segment(end, walk.duration_s, step.intention, profile="walk", walk=walk)
            self.row[c.AMP] = 0.0
        if step.face_xy_m is not None:
            f = np.asarray(step.face_xy_m) - goal
            if np.linalg.norm(f) > 1e-6:
                self._turn(math.atan2(f[1], f[0]), step.intention)

    def _wave(self, step: MotionStep) -> None:
        shoulder = self._shoulder(self.row, step.hand)
        psi = self.row[c.HEADING]
        fwd = np.array([math.cos(psi), math.sin(psi), 0.0])
        out = np.array([-math.sin(psi), math.cos(psi), 0.0]) * (1.0 if step.hand == "left" else -1.0)
        scale = self.dims.height_m / 1.75
        a_f, a_o, a_u = WAVE_OFFSET
        center = shoulder + scale * (a_f * fwd + a_o * out + np.array([0.0, 0.0, a_u]))
        self._move_hand(step.hand, center, step.speed_mps, step.intention)
        hand = c.HAND_SLICE[step.hand]
        osc = Oscillation(
            channels=(hand.start, hand.start + 1),
            amplitudes=WAVE_AMPLITUDE_M * np.abs(out[:2]),
            freqs_hz=np.full(2, WAVE_FREQ_HZ),
            phases_rad=np.where(out[:2] >= 0.0, 0.0, np.pi),
            ramp_s=1.0 / WAVE_FREQ_HZ / 2.0,
        )
        self._hold(float(step.duration_s), step.intention, osc)
        self._lower_hand(step.hand, step.speed_mps, step.intention)
