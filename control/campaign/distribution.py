"""The campaign's scenario distribution: scenario `index` of campaign `seed`, drawn from a seeded,
documented distribution, as a scenario document (the YAML a user could write).

What one draw contains (all positions world frame [m], robot base at the origin, table top z = 0):

- **The cell**: the wall and fences of the bundled `shelf_occlusion` cell (people enter from
  the front: x >= 1.75 m, or |y| <= 1.0 m in front of the table, down to the 0.9 m gap at its
  edge, x >= 0.95 m); one front camera at x = -0.35 m, its height
  0.85-1.2 m, its y +-0.3 m and its aim point 1.4-2.0 m ahead drawn, 70-80 deg field of view.
- **Furniture**: 0-3 pieces (shelf, workbench, tool cabinet, glass partition, table): behind the
  fences, or in the front zone beyond 2.6 m; a glass partition also within it (glass hides no one).
- **The robot's task**: pick and place stations on the table (x 0.35-0.55, |y| 0.25-0.40, one on
  each side), 2 cycles, speed scale 0.4-0.7.
- **People**: 0-3, height 1.5-2.0 m, starting in the front zone at x >= 1.3 m, facing the robot; 2-5
  steps each, intentions drawn uniformly from all 12 (walks within the front zone; hand
  intentions with the library's plausible targets in front of the person); peak hand speeds up to
  ISO 13855's 2.0 m/s, walking speeds up to its 1.6 m/s.
- **Perception**: the emulated source through the front camera at the Orin budget's latency,
  keypoint noise 0.01-0.04 m, i.i.d. frame loss 0-10 %; with probability 0.6, 1-3 faults
  (`agorp.perception.faults`): dropout bursts of 0.1-1.0 s, latency spikes of +0.05-0.5 s, extra
  noise of 0.02-0.10 m, ghosts in the front zone, non-finite frames, a frozen stream of 0.2-1.0 s.
- `duration_s`: 20 s.

A draw that the scenario checks refuse (people starting too close, a walk into a fence, a camera
that leaves floor in reach unseen) is drawn again from the next attempt's generator, so the
result depends on (seed, index) alone. Units: SI.
"""

from __future__ import annotations

import math

import numpy as np

from agorp.perception.faults import FAULT_KINDS
from robots.human.motion import Intention, MotionStep, SamplingContext, random_step
from robots.human.motion.step import HAND_INTENTIONS

__all__ = ["CAMPAIGN_DURATION_S", "FRONT_ZONE", "GUARDED", "draw_scenario"]

CAMPAIGN_DURATION_S = 20.0
GUARDED = (  # the bundled cells' wall and fences
    {"min_xy_m": [-6.0, -6.0], "max_xy_m": [-0.25, 6.0], "note": "wall behind the robot's table"},
    {"min_xy_m": [-0.25, 0.45], "max_xy_m": [0.95, 6.0], "note": "fence on the table's left"},
    {"min_xy_m": [-0.25, -6.0], "max_xy_m": [0.95, -0.45], "note": "fence on the table's right"},
    {"min_xy_m": [0.95, 1.0], "max_xy_m": [1.75, 6.0], "note": "left fence, in front of the table"},
    {"min_xy_m": [0.95, -6.0], "max_xy_m": [1.75, -1.0], "note": "right fence, in front of the table"},
)
FRONT_ZONE = (((1.75, 3.2), (-2.4, 2.4)), ((1.0, 1.75), (-0.9, 0.9)))  # where people walk: x, y [m]
MAX_HAND_SPEED_MPS, MAX_WALK_SPEED_MPS = 2.0, 1.6  # ISO 13855
_FURNITURE_BEHIND_FENCES = (  # x and y ranges [m] of furniture places behind the wall or fences
    ((-1.2, -0.6), (0.9, 2.0)),
    ((-1.2, -0.6), (-2.0, -0.9)),
    ((0.0, 0.6), (1.0, 2.2)),
)


def _r(x: float) -> float:
    return round(float(x), 3)


def _camera(rng: np.random.Generator) -> dict:
    return {
        "name": "cam_front",
        "mount": "world",
        "position_m": [-0.35, _r(rng.uniform(-0.3, 0.3)), _r(rng.uniform(0.85, 1.2))],
        "look_at_m": [_r(rng.uniform(1.4, 2.0)), _r(rng.uniform(-0.2, 0.2)), 0.0],
        "fovy_deg": _r(rng.uniform(70.0, 80.0)),
    }


def _furniture(rng: np.random.Generator) -> list[dict]:
    pieces = []
    for _ in range(int(rng.integers(0, 4))):
        kind = str(rng.choice(["shelf", "workbench", "tool_cabinet", "glass_partition", "table"]))
        where = rng.integers(3)
        if kind == "glass_partition" and where == 0:
            xy = (rng.uniform(1.4, 2.6), rng.uniform(-1.5, 1.5))
        elif where == 1:
            xy = (rng.uniform(2.9, 3.6), rng.uniform(-2.0, 2.0))
        else:
            (x0, x1), (y0, y1) = _FURNITURE_BEHIND_FENCES[int(rng.integers(len(_FURNITURE_BEHIND_FENCES)))]
            xy = (rng.uniform(x0, x1), rng.uniform(y0, y1))
        yaw = rng.uniform(0.0, math.pi)
        pieces.append({"kind": kind, "xy_m": [_r(xy[0]), _r(xy[1])], "yaw_rad": _r(yaw)})
    return pieces


def _in_front(rng: np.random.Generator, min_x_m: float = 1.0) -> tuple[float, float]:
    """A point of the front zone (the open part of its far rectangle, or its near one), x >= min_x_m."""
    (x0, x1), (y0, y1) = FRONT_ZONE[0] if rng.random() < 0.7 else FRONT_ZONE[1]
    return float(rng.uniform(max(x0, min_x_m), x1)), float(rng.uniform(y0, y1))


def _step_document(step, rng: np.random.Generator) -> dict:
    """A `MotionStep` as a scenario motion entry, its speed redrawn up to the ISO 13855 maxima."""
    doc = {"intention": step.intention.name.lower()}
    for name in ("hand", "target_m", "to_xy_m", "duration_s", "hold_s", "lift_m", "push_m", "lean_rad"):
        value = getattr(step, name)
        if isinstance(value, tuple):
            doc[name] = [_r(v) for v in value]
        elif value is not None:
            doc[name] = value if name == "hand" else _r(value)
    if step.speed_mps is not None:
        walking = step.intention in (Intention.APPROACH, Intention.RETREAT, Intention.WALK_BY)
        speed = rng.uniform(0.6, MAX_WALK_SPEED_MPS) if walking else rng.uniform(0.5, MAX_HAND_SPEED_MPS)
        doc["speed_mps"] = _r(speed)
    return doc


def _person(rng: np.random.Generator, index: int) -> dict:
    start = _in_front(rng, min_x_m=1.3)
    heading = math.atan2(-start[1], -start[0])  # facing the robot
    context = SamplingContext(xy_m=start, heading_rad=heading)
    motion = []
    for _ in range(int(rng.integers(2, 6))):
        intention = Intention(int(rng.integers(len(Intention))))
        if intention in (Intention.APPROACH, Intention.RETREAT, Intention.WALK_BY):
            to = _in_front(rng)
            if intention == Intention.APPROACH:  # toward the table's front edge
                to = (float(rng.uniform(1.0, 1.5)), float(rng.uniform(-0.6, 0.6)))
            step_doc = {"intention": intention.name.lower(), "to_xy_m": [_r(to[0]), _r(to[1])]}
            step_doc["speed_mps"] = _r(rng.uniform(0.6, MAX_WALK_SPEED_MPS))
            step = MotionStep(intention, to_xy_m=tuple(step_doc["to_xy_m"]), speed_mps=step_doc["speed_mps"])
        else:
            if intention in HAND_INTENTIONS:  # turn back toward the robot first
                context = SamplingContext(context.xy_m, math.atan2(-context.xy_m[1], -context.xy_m[0]))
            step = random_step(intention, rng, context)
            step_doc = _step_document(step, rng)
        motion.append(step_doc)
        context = context.after(step)
    return {
        "name": f"person_{index}",
        "height_m": _r(rng.uniform(1.5, 2.0)),
        "start": {"xy_m": [_r(start[0]), _r(start[1])]},
        "motion": motion,
    }


def _faults(rng: np.random.Generator) -> list[dict]:
    if rng.random() >= 0.6:
        return []
    faults = []
    for _ in range(int(rng.integers(1, 4))):
        kind = str(rng.choice(FAULT_KINDS))
        start = _r(rng.uniform(1.0, CAMPAIGN_DURATION_S - 2.0))
        fault = {"kind": kind, "start_s": start}
        if kind == "dropout":
            fault["duration_s"] = _r(rng.uniform(0.1, 1.0))
        elif kind == "latency":
            fault |= {"duration_s": _r(rng.uniform(0.2, 2.0)), "extra_latency_s": _r(rng.uniform(0.05, 0.5))}
        elif kind == "noise":
            fault |= {"duration_s": _r(rng.uniform(0.5, 3.0)), "noise_m": _r(rng.uniform(0.02, 0.10))}
        elif kind == "ghost":
            x, y = _in_front(rng)
            fault |= {"duration_s": _r(rng.uniform(0.2, 2.0)), "xy_m": [_r(x), _r(y)]}
        elif kind == "nonfinite":
            fault["duration_s"] = _r(rng.uniform(0.03, 0.1))
        else:
            fault["duration_s"] = _r(rng.uniform(0.2, 1.0))
        faults.append(fault)
    return faults


def draw_scenario(seed: int, index: int, attempt: int = 0) -> dict:
    """Scenario `index` of campaign `seed`, as drawn at `attempt` (module docstring)."""
    rng = np.random.default_rng([int(seed), int(index), int(attempt)])
    side = 1.0 if rng.random() < 0.5 else -1.0
    pick = [_r(rng.uniform(0.35, 0.55)), _r(side * rng.uniform(0.25, 0.40)), 0.05]
    place = [_r(rng.uniform(0.35, 0.55)), _r(-side * rng.uniform(0.25, 0.40)), 0.05]
    speed_scale = _r(rng.uniform(0.4, 0.7))
    camera = _camera(rng)
    occluders = _furniture(rng)
    humans = [_person(rng, i) for i in range(int(rng.integers(0, 4)))]
    perception = {
        "source": "emulated",
        "camera": "cam_front",
        "budget": "orin",
        "keypoint_noise_m": _r(rng.uniform(0.01, 0.04)),
        "dropout_rate": _r(rng.uniform(0.0, 0.1)),
        "faults": _faults(rng),
    }
    return {
        "format_version": 1,
        "name": f"campaign_{int(seed)}_{int(index):05d}",
        "description": f"campaign {seed}, scenario {index}, draw {attempt} (control.campaign.distribution)",
        "seed": int(np.random.SeedSequence([int(seed), int(index)]).generate_state(1)[0]),
        "duration_s": CAMPAIGN_DURATION_S,
        "robot": {"task": {"pick_m": pick, "place_m": place, "cycles": 2, "speed_scale": speed_scale}},
        "humans": humans,
        "occluders": occluders,
        "guarded": [dict(g) for g in GUARDED],
        "cameras": [camera],
        "perception": perception,
    }
