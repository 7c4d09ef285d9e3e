"""Robot-like camera poses: a camera on the robot's base or a static cell camera.

Two families, both world-mounted and static during a sequence (a camera on the base link of a
fixed Panda does not move):

- ``"robot_base"``: on the robot's table beside the base (0.18-0.40 m from the base axis,
  0.05-0.60 m above the table top), looking past the arm at the person, so the arm itself often
  occludes;
- ``"cell"``: on the cell's perimeter, 2.0-4.0 m from the person horizontally and 1.2-2.7 m above
  the floor (tripod to ceiling-mount heights), looking down at the person; with probability
  ``AWAY_SIDE_PROB`` within 100 deg of the robot-to-person direction (the line of sight then
  runs clear of the robot, so furniture fits between), otherwise from any side.

The look-at point is the person's mean body centre over the window plus Gaussian jitter (0.15 m),
so the person is not always centred; the vertical field of view is 42-62 deg (depth cameras: the
RealSense D435's depth stream has 58 deg, its colour stream 42 deg).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agorp.datagen.placement import ROBOT_KEEP_OUT_RADIUS_M, ROOM_HALF_EXTENT_M, WORK_TABLE_FOOTPRINT
from robots.cell import FLOOR_Z_M, TABLE_TOP_Z_M

__all__ = ["CAMERA_FAMILIES", "CameraPose", "sample_camera_pose"]

CAMERA_FAMILIES: dict[str, float] = {"robot_base": 0.35, "cell": 0.65}  # family -> probability
FOVY_RANGE_DEG = (42.0, 62.0)
LOOK_AT_JITTER_M = 0.15
AWAY_SIDE_PROB = 0.6


@dataclass(frozen=True)
class CameraPose:
    """A static camera: ``position_m`` and ``look_at_m`` (3,) [m, world], ``fovy_deg``, ``family``."""

    position_m: tuple[float, float, float]
    look_at_m: tuple[float, float, float]
    fovy_deg: float
    family: str


def sample_camera_pose(
    rng: np.random.Generator,
    body_centre_m: np.ndarray,
    family: str | None = None,
    fovy_range_deg: tuple[float, float] = FOVY_RANGE_DEG,
) -> CameraPose:
    """A camera looking at a person whose mean body centre is ``body_centre_m`` (3,) [m, world],
    with a vertical field of view drawn from ``fovy_range_deg`` [deg].

    ``family`` is drawn from ``CAMERA_FAMILIES`` when None. Cell cameras stay inside the room and
    outside the robot's keep-out zone (up to 20 draws; the last one is returned regardless).
    """
    centre = np.asarray(body_centre_m, dtype=float)
    if family is None:
        names = tuple(CAMERA_FAMILIES)
        family = names[int(rng.choice(len(names), p=np.array([CAMERA_FAMILIES[n] for n in names])))]
    if family not in CAMERA_FAMILIES:
        raise ValueError(f"unknown camera family {family!r}; valid: {sorted(CAMERA_FAMILIES)}")
    fovy = float(rng.uniform(*fovy_range_deg))
    look_at = centre + rng.normal(0.0, LOOK_AT_JITTER_M, 3)
    if family == "robot_base":
        bearing = np.arctan2(centre[1], centre[0]) + rng.uniform(-1.6, 1.6)
        r = rng.uniform(0.18, 0.40)
        position = np.array(
            [r * np.cos(bearing), r * np.sin(bearing), TABLE_TOP_Z_M + rng.uniform(0.05, 0.60)]
        )
        return CameraPose(tuple(position.tolist()), tuple(look_at.tolist()), fovy, family)
    away = np.arctan2(centre[1], centre[0])  # direction from the robot base to the person
    for _ in range(20):
        if rng.random() < AWAY_SIDE_PROB:  # beside or behind the person, seen from the robot's side
            bearing = away + rng.uniform(-np.deg2rad(100.0), np.deg2rad(100.0))
        else:
            bearing = rng.uniform(0.0, 2.0 * np.pi)
        r = rng.uniform(2.0, 4.0)
        xy = centre[:2] + r * np.array([np.cos(bearing), np.sin(bearing)])
        inside = bool(np.all(np.abs(xy) <= ROOM_HALF_EXTENT_M))
        clear = (
            np.linalg.norm(xy) >= ROBOT_KEEP_OUT_RADIUS_M
            and WORK_TABLE_FOOTPRINT.distance_to_points(xy)[0] > 0.2
        )
        if inside and clear:
            break
    position = np.array([xy[0], xy[1], FLOOR_Z_M + rng.uniform(1.2, 2.7)])
    return CameraPose(tuple(position.tolist()), tuple(look_at.tolist()), fovy, family)
