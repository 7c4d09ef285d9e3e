"""Perception coverage, checked before a run: does the perceiving camera see every place from which
a person could reach the robot within the protective separation distance?

A person standing at a floor point p is *in reach* when, at some moment of the task's nominal
plan, the horizontal distance from p to a link capsule of the arm (its axis projected on the
floor, less its radius) is at most S_p,max + `PERSON_RADIUS_M`. S_p,max is ISO/TS 15066's
protective separation distance at the plan's worst case (`protective_distance_m`): ISO 13855's
1.6 m/s human approach over T_r + T_s, the arm's fastest point over T_r, half its braking travel,
and C + Z_d + Z_r (T_r: the monitor's reaction, the perception latency and one control period;
T_s: braking from the plan's fastest joint speeds at the datasheet limits).

A person at p is *seen* when their torso or their head (`SEEN_HEIGHTS_M` above the floor) lies
in the camera's field of view, within its depth range, with no furniture, table or floor in
between (`mujoco.mj_multiRay` against the scene geoms; glass, the robot and people do not hide:
the arm passes, people move, and the RGB image sees through glass). A camera on the robot is
checked at every sampled configuration of the plan, a static one once.

Not in reach of anyone: places inside or under furniture (nobody stands in the work table), and the
regions a scenario declares `guarded` (kept free of people by fences or walls outside the
simulation). What remains in reach and unseen is a blind spot: a person there could be within
S_p of the arm before the camera could report them. The floor is sampled on a `GRID_M` grid;
world frame, metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from control.ssm import protective_separation
from planner.geometry import RobotCapsuleKinematics
from planner.geometry.fixed_surfaces import FixedSurfaces
from planner.task import WaypointFollower
from robots.cell.cameras import camera_id
from robots.cell.environment import FLOOR_Z_M
from robots.cell.visibility import KeypointVisibility
from robots.collision_groups import GROUP_SCENE

__all__ = ["GRID_M", "PERSON_RADIUS_M", "SEEN_HEIGHTS_M", "Coverage", "check_coverage", "require_coverage"]

GRID_M = 0.1  # floor sampling [m]
MAX_RANGE_M = 10.0  # farthest a camera sees a person (the depth renderer's range) [m]
PERSON_RADIUS_M = 0.25  # a standing person's body around their floor point: half a shoulder width [m]
SEEN_HEIGHTS_M = (1.0, 1.6)  # torso and head of a 1.75 m adult above the floor [m]
# a floor point under or inside furniture (a fixed box between these heights above it) is no
# place to stand: nobody stands in the work table or under its top
_STANDING_LOW_M, _STANDING_HIGH_M = 0.3, 1.7
_PLAN_STRIDE = 3  # every third control tick of the nominal plan


@dataclass(frozen=True)
class Coverage:
    """What the camera `camera` sees of the floor in reach (see the module docstring).

    protective_distance_m: S_p,max [m]; in_reach_m2: floor in reach [m^2];
    blind_xy_m: (N, 2) centres of the grid cells in reach and unseen [m];
    blind_gap_m: (N,) their horizontal distance to the arm's nearest capsule surface [m]."""

    camera: str
    protective_distance_m: float
    in_reach_m2: float
    blind_xy_m: np.ndarray
    blind_gap_m: np.ndarray

    @property
    def blind_m2(self) -> float:
        return float(len(self.blind_xy_m) * GRID_M * GRID_M)

    @property
    def complete(self) -> bool:
        return len(self.blind_xy_m) == 0

    def describe(self) -> str:
        """One sentence naming the blind region (its extent and its place nearest the arm)."""
        if self.complete:
            return (
                f"camera {self.camera} sees all {self.in_reach_m2:.1f} m^2 of floor within "
                f"S_p ({self.protective_distance_m:.2f} m) of the robot's task"
            )
        lo, hi = self.blind_xy_m.min(axis=0), self.blind_xy_m.max(axis=0)
        k = int(np.argmin(self.blind_gap_m))
        x, y = self.blind_xy_m[k]
        return (
            f"camera {self.camera} does not see {self.blind_m2:.2f} m^2 of the floor from which a "
            f"person can come within S_p ({self.protective_distance_m:.2f} m) of the robot's task: "
            f"x {lo[0]:.2f}..{hi[0]:.2f} m, y {lo[1]:.2f}..{hi[1]:.2f} m; the nearest such place, "
            f"({x:.2f}, {y:.2f}) m, is {max(float(self.blind_gap_m[k]), 0.0):.2f} m from the arm"
        )


def _plan(world, period_s: float) -> np.ndarray:
    """(K, 7) joint positions [rad] and the largest joint speed (7,) [rad/s] of the nominal plan."""
    scenario = world.scenario
    follower = WaypointFollower.at_speed_scale(
        world.task, world.q_start_rad, period_s=period_s, speed_scale=scenario.robot.task.speed_scale
    )
    qs, qd_max = [np.array(world.q_start_rad, dtype=float)], np.zeros(7)
    for k in range(1, int(round(scenario.duration_s / period_s)) + 1):
        setpoint, _ = follower.step(k * period_s)
        qd_max = np.maximum(qd_max, np.abs(setpoint.qd_radps))
        if k % _PLAN_STRIDE == 0:
            qs.append(np.array(setpoint.q_rad))
        if follower.status.value == "done":
            break
    return np.array(qs), qd_max


def _capsules(kinematics: RobotCapsuleKinematics, qs: np.ndarray) -> np.ndarray:
    """(K, L, 2, 3) link capsule endpoints [m] along the plan."""
    out = np.empty((len(qs), kinematics.num_links, 2, 3))
    for k, q in enumerate(qs):
        kinematics.update(q)
        out[k] = kinematics.endpoints_world_m
    return out


def protective_distance_m(world, period_s: float, endpoints: np.ndarray, qd_max: np.ndarray) -> float:
    """S_p,max [m] of the plan (see the module docstring)."""
    ssm = world.loop_params.ssm
    t_r = ssm.reaction_time_s + world.perception.latency_s + period_s
    qdd, jerk = world.braking_limits
    t_s = float(np.max(qd_max / qdd) + np.max(qdd / jerk))  # braking from the fastest joint speeds
    dt = _PLAN_STRIDE * period_s
    v_r = (
        float(np.max(np.linalg.norm(np.diff(endpoints, axis=0), axis=-1)) / dt) if len(endpoints) > 1 else 0.0
    )
    terms = protective_separation(
        distance_m=np.inf,  # a person anywhere in reach: ISO 13855's 1.6 m/s approach
        robot_speed_toward_mps=v_r,
        stopping_distance_m=0.5 * v_r * t_s,
        stopping_time_s=t_s,
        reaction_time_s=t_r,
        params=ssm,
    )
    return float(terms.S_p)


def _gap_to_arm(xy: np.ndarray, endpoints: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """(N,) horizontal distance [m] of floor points `xy` (N, 2) to the nearest capsule surface of
    the arm in any sampled configuration (endpoints (K, L, 2, 3), radii (L,))."""
    a = endpoints[:, :, 0, :2].reshape(-1, 2)
    b = endpoints[:, :, 1, :2].reshape(-1, 2)
    r = np.tile(radii, len(endpoints))
    ab = b - a  # (S, 2)
    length2 = np.maximum(np.einsum("sj,sj->s", ab, ab), 1e-12)  # (S,)
    t = np.einsum("nsj,sj->ns", xy[:, None, :] - a[None], ab) / length2
    closest = a[None] + np.clip(t, 0.0, 1.0)[..., None] * ab[None]  # (N, S, 2)
    return np.min(np.linalg.norm(xy[:, None, :] - closest, axis=-1) - r[None], axis=1)


def _under_or_in_furniture(xy: np.ndarray, surfaces: FixedSurfaces) -> np.ndarray:
    """(N,) whether the vertical segment over each floor point (N, 2), from `_STANDING_LOW_M` to
    `_STANDING_HIGH_M` above the floor, passes through one of the fixed boxes (slab test in each
    box's frame): inside furniture or under a table top, no place to stand."""
    out = np.zeros(len(xy), dtype=bool)
    if not len(surfaces.half_size_m):
        return out
    lo = np.column_stack([xy, np.full(len(xy), FLOOR_Z_M + _STANDING_LOW_M)])  # (N, 3)
    up = np.array([0.0, 0.0, _STANDING_HIGH_M - _STANDING_LOW_M])
    boxes = zip(surfaces.center_world_m, surfaces.rotation_world, surfaces.half_size_m, strict=True)
    for center, rot, half in boxes:
        p = (lo - center) @ rot  # (N, 3) segment start in the box frame
        d = up @ rot  # (3,) segment direction in the box frame (length included)
        t0, t1 = np.zeros(len(xy)), np.ones(len(xy))
        for axis in range(3):
            if abs(d[axis]) < 1e-12:
                inside = np.abs(p[:, axis]) <= half[axis]
                t0, t1 = np.where(inside, t0, 1.0), np.where(inside, t1, 0.0)
            else:
                a = (-half[axis] - p[:, axis]) / d[axis]
                b = (half[axis] - p[:, axis]) / d[axis]
                t0, t1 = np.maximum(t0, np.minimum(a, b)), np.minimum(t1, np.maximum(a, b))
        out |= t0 <= t1
    return out


def _guarded(xy: np.ndarray, regions) -> np.ndarray:
    """(N,) whether each floor point (N, 2) lies in one of the scenario's guarded regions."""
    inside = np.zeros(len(xy), dtype=bool)
    for region in regions:
        inside |= region.contains(xy)
    return inside


class _CameraView:
    """Whether world points are in the camera's view (`KeypointVisibility.in_view`: in front of it
    and inside the image), within `max_range_m`, and not hidden by the scene geoms."""

    def __init__(self, cell, camera: str, width_px: int, height_px: int, max_range_m: float) -> None:
        self._model = cell.model
        self._frustum = KeypointVisibility(cell, camera, width_px=width_px, height_px=height_px)
        self._cam = camera_id(cell.model, camera)
        self._max_range_m = max_range_m
        self._groups = np.array([1 if g == GROUP_SCENE else 0 for g in range(6)], dtype=np.uint8)

    def seen(self, data: mujoco.MjData, points: np.ndarray) -> np.ndarray:
        origin = data.cam_xpos[self._cam].copy()
        offset = points - origin
        dist = np.linalg.norm(offset, axis=1)
        seen = np.zeros(len(points), dtype=bool)
        idx = np.flatnonzero(self._frustum.in_view(data, points) & (dist <= self._max_range_m))
        if not idx.size:
            return seen
        dirs = offset[idx] / dist[idx, None]
        geom = np.zeros(idx.size, dtype=np.int32)
        hit = np.zeros(idx.size)
        mujoco.mj_multiRay(
            self._model, data, origin, dirs.reshape(-1), self._groups, 1, -1, geom, hit, None, idx.size,
            float(dist[idx].max()),
        )  # fmt: skip
        seen[idx] = (geom < 0) | (hit >= dist[idx] - 0.05)
        return seen


def check_coverage(world, period_s: float) -> Coverage | None:
    """The coverage of the scenario's perceiving camera (None: its perception uses no camera)."""
    name = world.perception_camera
    if name is None:
        return None
    scenario, cell = world.scenario, world.cell
    spec = next(c for c in scenario.cameras if c.name == name)
    kinematics = RobotCapsuleKinematics()
    qs, qd_max = _plan(world, period_s)
    endpoints = _capsules(kinematics, qs)
    s_p = protective_distance_m(world, period_s, endpoints, qd_max)
    reach = s_p + PERSON_RADIUS_M
    # the floor grid around everything the arm sweeps
    lo = endpoints[..., :2].reshape(-1, 2).min(axis=0) - reach - kinematics.radii_m.max()
    hi = endpoints[..., :2].reshape(-1, 2).max(axis=0) + reach + kinematics.radii_m.max()
    xs = np.arange(np.floor(lo[0] / GRID_M), np.ceil(hi[0] / GRID_M) + 1) * GRID_M
    ys = np.arange(np.floor(lo[1] / GRID_M), np.ceil(hi[1] / GRID_M) + 1) * GRID_M
    xy = np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1).reshape(-1, 2)
    gap = _gap_to_arm(xy, endpoints, kinematics.radii_m)
    furniture = _under_or_in_furniture(xy, FixedSurfaces.from_cell(cell))
    in_reach = (gap <= reach) & ~furniture & ~_guarded(xy, scenario.guarded)
    view = _CameraView(cell, name, spec.width_px, spec.height_px, MAX_RANGE_M)
    points = [np.column_stack([xy, np.full(len(xy), FLOOR_Z_M + h)]) for h in SEEN_HEIGHTS_M]
    configurations = qs if spec.mount != "world" else qs[:1]
    seen = np.ones(len(xy), dtype=bool)
    for q in configurations:  # a camera on the robot must see the place in every configuration
        data = cell.new_data(q)
        mujoco.mj_kinematics(cell.model, data)
        mujoco.mj_camlight(cell.model, data)
        seen &= np.logical_or.reduce([view.seen(data, p) for p in points])
    blind = in_reach & ~seen
    return Coverage(name, float(s_p), float(in_reach.sum() * GRID_M * GRID_M), xy[blind], gap[blind])


def require_coverage(world, period_s: float, allow_blind_spots: bool) -> Coverage | None:
    """`check_coverage`, refusing a blind spot (`ScenarioError` naming the camera and the region)
    unless `allow_blind_spots`."""
    from control.scenario.loader import ScenarioError

    coverage = check_coverage(world, period_s)
    if coverage is not None and not coverage.complete and not allow_blind_spots:
        raise ScenarioError(
            world.scenario.source,
            f"cameras ({coverage.camera})",
            f"{coverage.describe()}; declare the region `guarded` if a fence keeps people out of it, "
            "move the camera, or pass --allow-blind-spots",
        )
    return coverage
