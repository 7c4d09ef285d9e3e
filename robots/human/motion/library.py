"""Random but plausible motion steps per intention, for synthetic data and scenario sweeps.

Everything here is seeded: the same generator state gives the same steps. Targets are sampled in
front of the person (towards the robot, whom they face after an approach) at table height
(the robot's table top is z = 0), so they are reachable with at most a moderate trunk lean;
walks keep the person between ``MIN_ROBOT_DISTANCE_M`` and ``MAX_ROBOT_DISTANCE_M`` of the robot
base. Hand peak speeds are drawn in 0.5-1.5 m/s and walking speeds in 0.6-1.4 m/s, so the
simulated person stays within the 2 m/s hand and 1.6 m/s walking speeds the safety model
assumes.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from robots.config_model import FiniteFloat, config_model, named_field, vector
from robots.human.anthropometry import BodyDimensions
from robots.human.errors import HumanParameterError
from robots.human.motion.intentions import Intention
from robots.human.motion.sequence import MotionSequence
from robots.human.motion.step import HAND_INTENTIONS, HumanStart, MotionStep

__all__ = [
    "MIN_ROBOT_DISTANCE_M",
    "MAX_ROBOT_DISTANCE_M",
    "HAND_SPEED_RANGE_MPS",
    "WALK_SPEED_RANGE_MPS",
    "SamplingContext",
    "random_step",
    "random_start",
    "random_sequence",
]

MIN_ROBOT_DISTANCE_M = 0.6
MAX_ROBOT_DISTANCE_M = 2.5
HAND_SPEED_RANGE_MPS = (0.5, 1.5)
WALK_SPEED_RANGE_MPS = (0.6, 1.4)
TABLE_Z_M = 0.0
_config = config_model(named_field(HumanParameterError, owner=False))
GroundXY = vector(2)  # [m]


@_config
class SamplingContext:
    """Where the person is when a step is sampled (world frame).

    Attributes:
        xy_m: ground point under the pelvis [m].
        heading_rad: body yaw [rad].
        table_z_m: height of the work surface targets lie on or above [m].
    """

    xy_m: GroundXY
    heading_rad: FiniteFloat
    table_z_m: FiniteFloat = TABLE_Z_M

    def after(self, step: MotionStep) -> SamplingContext:
        """The context after ``step`` (walks move and turn the person)."""
        if step.to_xy_m is None:
            return self
        d = np.asarray(step.to_xy_m) - np.asarray(self.xy_m)
        heading = math.atan2(d[1], d[0]) if np.linalg.norm(d) > 0.01 else self.heading_rad
        if step.face_xy_m is not None:
            f = np.asarray(step.face_xy_m) - np.asarray(step.to_xy_m)
            if np.linalg.norm(f) > 1e-6:
                heading = math.atan2(f[1], f[0])
        return replace(self, xy_m=step.to_xy_m, heading_rad=heading)


def _front_point(
    ctx: SamplingContext,
    rng: np.random.Generator,
    hand: str,
    r_range: tuple[float, float],
    z_range: tuple[float, float],
) -> tuple[float, float, float]:
    side = 1.0 if hand == "left" else -1.0
    bearing = ctx.heading_rad + side * rng.uniform(-0.2, 0.6)
    r = rng.uniform(*r_range)
    z = ctx.table_z_m + rng.uniform(*z_range)
    return (ctx.xy_m[0] + r * math.cos(bearing), ctx.xy_m[1] + r * math.sin(bearing), z)


def _ring_point(rng: np.random.Generator, angle: float, dist: float) -> tuple[float, float]:
    dist = float(np.clip(dist, MIN_ROBOT_DISTANCE_M, MAX_ROBOT_DISTANCE_M))
    return (dist * math.cos(angle), dist * math.sin(angle))


def random_step(intention: Intention, rng: np.random.Generator, context: SamplingContext) -> MotionStep:
    """A plausible step of ``intention`` for a person in ``context`` (seeded by ``rng``)."""
    intention = Intention(intention)
    hand = "left" if rng.random() < 0.4 else "right"
    v_hand = float(rng.uniform(*HAND_SPEED_RANGE_MPS))
    v_walk = float(rng.uniform(*WALK_SPEED_RANGE_MPS))
    xy = np.asarray(context.xy_m)
    dist = float(np.linalg.norm(xy))
    angle = math.atan2(xy[1], xy[0])
    i = Intention
    if intention == i.IDLE:
        return MotionStep(i.IDLE, duration_s=float(rng.uniform(0.5, 3.0)))
    if intention in (i.REACH, i.GRASP, i.PLACE):
        target = _front_point(context, rng, hand, (0.25, 0.5), (0.02, 0.3))
        extra = {"lift_m": float(rng.uniform(0.03, 0.12))} if intention == i.GRASP else {}
        return MotionStep(
            intention,
            hand=hand,
            target_m=target,
            speed_mps=v_hand,
            hold_s=float(rng.uniform(0.2, 1.5)),
            **extra,
        )
    if intention == i.HANDOVER:
        return MotionStep(i.HANDOVER, hand=hand, speed_mps=v_hand, hold_s=float(rng.uniform(0.5, 2.5)))
    if intention == i.PUSH:
        target = _front_point(context, rng, hand, (0.25, 0.4), (0.05, 0.3))
        return MotionStep(
            i.PUSH,
            hand=hand,
            target_m=target,
            speed_mps=v_hand,
            push_m=float(rng.uniform(0.08, 0.22)),
            hold_s=0.3,
        )
    if intention == i.POINT:
        target = _front_point(context, rng, hand, (0.5, 1.8), (-0.2, 0.8))
        return MotionStep(
            i.POINT, hand=hand, target_m=target, speed_mps=v_hand, hold_s=float(rng.uniform(0.5, 2.0))
        )
    if intention == i.INSPECT:
        target = _front_point(context, rng, "right", (0.3, 0.7), (0.0, 0.1))
        return MotionStep(
            i.INSPECT,
            target_m=target,
            hold_s=float(rng.uniform(1.0, 3.0)),
            lean_rad=float(rng.uniform(0.2, 0.55)),
        )
    if intention == i.WAVE:
        return MotionStep(i.WAVE, hand=hand, speed_mps=v_hand, duration_s=float(rng.uniform(1.0, 2.5)))
    if intention == i.APPROACH:
        new = rng.uniform(MIN_ROBOT_DISTANCE_M, max(MIN_ROBOT_DISTANCE_M, dist - 0.3))
        to = _ring_point(rng, angle + rng.uniform(-0.4, 0.4), new)
        return MotionStep(i.APPROACH, to_xy_m=to, speed_mps=v_walk)
    if intention == i.RETREAT:
        new = rng.uniform(min(dist + 0.4, MAX_ROBOT_DISTANCE_M), MAX_ROBOT_DISTANCE_M)
        to = _ring_point(rng, angle + rng.uniform(-0.4, 0.4), new)
        return MotionStep(i.RETREAT, to_xy_m=to, speed_mps=v_walk)
    # WALK_BY: move around the robot along the ring.
    turn = rng.choice([-1.0, 1.0]) * rng.uniform(0.6, 1.2)
    to = _ring_point(rng, angle + turn, max(dist, 1.0) + rng.uniform(-0.2, 0.2))
    return MotionStep(i.WALK_BY, to_xy_m=to, speed_mps=v_walk)


def random_start(rng: np.random.Generator) -> HumanStart:
    """A start 0.8-2.0 m from the robot, on its front half (x > 0 side), facing it roughly."""
    angle = rng.uniform(-1.2, 1.2)
    dist = rng.uniform(0.8, 2.0)
    xy = (dist * math.cos(angle), dist * math.sin(angle))
    return HumanStart(xy_m=xy, heading_rad=angle + math.pi + rng.uniform(-0.3, 0.3))


def random_sequence(
    rng: np.random.Generator | int,
    n_steps: int,
    dims: BodyDimensions | None = None,
    start: HumanStart | None = None,
    intentions: tuple[Intention, ...] | None = None,
) -> MotionSequence:
    """A random sequence of ``n_steps`` steps (intentions drawn uniformly from ``intentions``).

    Args:
        rng: seed or generator; it draws the dimensions (if not given, height 1.5-1.95 m with
            2 % proportion variation), the start (if not given), the steps and the sway seed.
        n_steps: number of steps (1-100).
        dims: body dimensions, or None to draw them.
        start: start pose, or None to draw it.
        intentions: intentions to draw from (default: all 12).
    """
    gen = np.random.default_rng(rng)
    if not 1 <= int(n_steps) <= 100:
        raise HumanParameterError("n_steps", f"must be in [1, 100], got {n_steps!r}")
    pool = tuple(Intention) if intentions is None else tuple(Intention(i) for i in intentions)
    if not pool:
        raise HumanParameterError("intentions", "must name at least one intention")
    if dims is None:
        dims = BodyDimensions.from_height(float(gen.uniform(1.5, 1.95)), rng=gen, variation=0.02)
    if start is None:
        start = random_start(gen)
    ctx = SamplingContext(xy_m=start.xy_m, heading_rad=float(start.heading_rad))
    steps = []
    for _ in range(int(n_steps)):
        intention = pool[int(gen.integers(len(pool)))]
        if (
            intention in HAND_INTENTIONS
            and math.cos(ctx.heading_rad - math.atan2(-ctx.xy_m[1], -ctx.xy_m[0])) < 0.0
        ):
            # Facing away from the robot: a short approach turns the person back towards it.
            xy = np.asarray(ctx.xy_m)
            closer = xy * max(1.0 - 0.25 / np.linalg.norm(xy), MIN_ROBOT_DISTANCE_M / np.linalg.norm(xy))
            steps.append(MotionStep(Intention.APPROACH, to_xy_m=tuple(closer), speed_mps=0.8))
            ctx = ctx.after(steps[-1])
        step = random_step(intention, gen, ctx)
        steps.append(step)
        ctx = ctx.after(step)
    return MotionSequence(dims, start, steps, seed=gen)
