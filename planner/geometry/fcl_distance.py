"""Per-link nearest human volume with witness points, on python-fcl.

:class:`RobotHumanDistance` keeps one ``fcl.CollisionObject`` (an ``fcl.Capsule``) per robot link
and a pool of capsule objects for the human volumes in a ``fcl.DynamicAABBTreeCollisionManager``
(the broad phase). A query moves the existing objects (new radius, length and transform, then
``manager.update()``); nothing is rebuilt per tick except when the number of volumes grows.

FCL conventions this module relies on (python-fcl 0.7 / FCL 0.7; ``tests/test_fcl_distance.py``
checks each of them):

* ``fcl.Capsule(radius, lz)`` is centred on its frame origin with its axis along local z
  (from ``-lz/2`` to ``+lz/2``); ``lz = 0`` is a sphere. We place it with
  ``fcl.Transform(R, centre)``, ``R[:, 2]`` the unit axis ``(b - a) / |b - a|``.
* ``DistanceResult.nearest_points`` are in the **world** frame, ordered like the objects of the
  narrow-phase call (``o1``, ``o2``); the broad-phase manager may call it with the human object
  first, so the order is resolved by geometry identity, never assumed.
* Capsule-capsule distance (``enable_signed_distance=False``, the default) is FCL's closed-form
  segment-segment solution: exact to rounding, and **negative when the capsules overlap**
  (``|c_h - c_r| - r_r - r_h`` with ``c`` the closest axis points: minus the penetration depth).
  The witness points are then ``p_r = c_r + r_r n`` and ``p_h = c_h - r_h n`` with
  ``n = (c_h - c_r) / |c_h - c_r|``, so ``p_h - p_r = d n`` holds for either sign of ``d``.
  The signed-distance (libccd EPA) path is approximate (1e-6 m) and is not used.

With overlapping capsules the reported volume is the *deepest* overlap (most negative distance):
once the broad phase finds a distance <= 0 the link is checked against every volume.

The unit normal from robot to human is ``n = (p_h - p_r) / d`` where ``|d| > 1e-9`` m, else the
outward normal of the robot capsule at ``p_r`` (``p_r`` minus its projection on the robot axis),
else (axes intersect) the direction between the capsule centres, else +z.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import fcl
import numpy as np

from planner.geometry.errors import InvalidGeometryInput
from planner.prediction.swept_volumes import SweptVolumes

__all__ = ["RobotHumanDistance", "SeparationReport", "capsule_rotations"]

_NORMAL_EPS_M = 1e-9
_FLIP_Z = np.diag([1.0, -1.0, -1.0])  # rotation by pi about x: maps +z to -z


@dataclass(frozen=True)
class SeparationReport:
    """For every robot link, its nearest human volume (world frame, metres).

    Attributes:
        distance_m: (L,) signed capsule-capsule distance [m]: > 0 apart, < 0 overlapping (minus
            the penetration depth), ``inf`` where no volume is within ``max_distance_m``.
        p_robot_world_m: (L, 3) witness point on the robot capsule surface [m] (NaN if none).
        p_human_world_m: (L, 3) witness point on the human capsule surface [m] (NaN if none).
        normal_world: (L, 3) unit vector from robot to human (``p_h - p_r = d * n``), NaN if none.
        volume_index: (L,) index into the queried ``SweptVolumes`` (-1 where none).
        link_names: (L,) robot link names.
    """

    distance_m: np.ndarray  # (L,)
    p_robot_world_m: np.ndarray  # (L, 3)
    p_human_world_m: np.ndarray  # (L, 3)
    normal_world: np.ndarray  # (L, 3)
    volume_index: np.ndarray  # (L,) int
    link_names: tuple[str, ...]  # (L,)

    @property
    def min_distance_m(self) -> float:
        """Smallest distance over all links [m] (``inf`` if no volume is in range)."""
        return float(self.distance_m.min()) if len(self.distance_m) else math.inf

    @property
    def closest_link(self) -> int:
        """Index of the link with the smallest distance (-1 when no volume is in range)."""
        if len(self.distance_m) == 0 or not np.isfinite(self.distance_m).any():
            return -1
        return int(np.argmin(self.distance_m))

    @property
    def penetrating(self) -> np.ndarray:
        """(L,) bool: the link capsule overlaps its nearest volume (``distance_m <= 0``)."""
        return self.distance_m <= 0.0


def capsule_rotations(axes: np.ndarray) -> np.ndarray:
    """Rotations (N, 3, 3) with third column the unit axes (N, 3) (zero axes give the identity)."""
    u = np.asarray(axes, dtype=float)
    n = len(u)
    R = np.tile(np.eye(3), (n, 1, 1))
    norm = np.linalg.norm(u, axis=1)
    ok = norm > 1e-12
    u = np.where(ok[:, None], u / np.where(ok, norm, 1.0)[:, None], np.array([0.0, 0.0, 1.0]))
    x, y, z = u[:, 0], u[:, 1], u[:, 2]
    regular = z > -1.0 + 1e-9
    k = 1.0 / np.where(regular, 1.0 + z, 1.0)  # Rodrigues rotation taking +z to u
    R[:, 0, 0] = 1.0 - x * x * k
    R[:, 0, 1] = -x * y * k
    R[:, 1, 0] = -x * y * k
    R[:, 1, 1] = 1.0 - y * y * k
    R[:, 0, 2], R[:, 1, 2], R[:, 2, 2] = x, y, z
    R[:, 2, 0], R[:, 2, 1] = -x, -y
    R[~regular] = _FLIP_Z
    return R


def _distance_callback(o1: fcl.CollisionObject, o2: fcl.CollisionObject, data: fcl.DistanceData):
    """Broad-phase callback: keep the closest pair, never ask to stop (FCL's
    ``defaultDistanceCallback`` stops at the first overlap). The tree itself still prunes every
    AABB once the best distance is <= 0, so overlaps are finished by an exhaustive pass."""
    fcl.distance(o1, o2, data.request, data.result)
    return False, data.result.min_distance


class RobotHumanDistance:
    """Nearest human volume and witness points for each robot link capsule.

    Args:
        link_names: (L,) robot capsule names, in the order of the endpoints given to :meth:`query`.
        robot_radii_m: (L,) robot capsule radii [m] (e.g. ``RobotCapsuleKinematics.radii_m``).
    """

    def __init__(self, link_names: Sequence[str], robot_radii_m: np.ndarray):
        self.link_names = tuple(link_names)
        radii = np.asarray(robot_radii_m, dtype=float)
        if radii.shape != (len(self.link_names),) or not (np.isfinite(radii).all() and (radii > 0).all()):
            raise InvalidGeometryInput(
                "robot_radii_m", f"must be {len(self.link_names)} finite radii > 0, got {robot_radii_m!r}"
            )
        self.robot_radii_m = radii
        self._robot_geoms = [fcl.Capsule(float(r), 0.0) for r in radii]
        self._robot_objs = [fcl.CollisionObject(g, fcl.Transform()) for g in self._robot_geoms]
        self._human_geoms: list[fcl.Capsule] = []
        self._human_objs: list[fcl.CollisionObject] = []
        self._human_index: dict[int, int] = {}  # id(geometry) -> pool index
        self._registered = 0
        self._manager = fcl.DynamicAABBTreeCollisionManager()
        self._manager.setup()
        self._request = fcl.DistanceRequest(enable_nearest_points=True, enable_signed_distance=False)

    def _grow_pool(self, n: int) -> None:
        while len(self._human_geoms) < n:
            geom = fcl.Capsule(0.1, 0.0)
            self._human_index[id(geom)] = len(self._human_geoms)
            self._human_geoms.append(geom)
            self._human_objs.append(fcl.CollisionObject(geom, fcl.Transform()))

    @staticmethod
    def _place(geoms, objs, a: np.ndarray, b: np.ndarray, radii: np.ndarray) -> None:
        axis = b - a  # (N, 3)
        length = np.linalg.norm(axis, axis=1)
        centre = 0.5 * (a + b)
        R = capsule_rotations(axis)
        for i, (geom, obj) in enumerate(zip(geoms, objs, strict=False)):
            geom.radius = float(radii[i])
            geom.lz = float(length[i])
            geom.computeLocalAABB()
            obj.setTransform(fcl.Transform(R[i], centre[i]))  # also recomputes the world AABB

    def _set_human(self, volumes: SweptVolumes) -> None:
        v = len(volumes)
        self._grow_pool(v)
        a, b, r = volumes.a_world_m, volumes.b_world_m, volumes.radius_m
        self._place(self._human_geoms[:v], self._human_objs[:v], a, b, r)
        if v != self._registered:
            for obj in self._human_objs[v : self._registered]:
                self._manager.unregisterObject(obj)
            if v > self._registered:
                self._manager.registerObjects(self._human_objs[self._registered : v])
            self._registered = v
            self._manager.setup()
        self._manager.update()

    def query(
        self,
        endpoints_world_m: np.ndarray,
        volumes: SweptVolumes,
        max_distance_m: float = math.inf,
    ) -> SeparationReport:
        """Nearest volume of ``volumes`` to each robot capsule ``endpoints_world_m`` (L, 2, 3) [m].

        Volumes farther than ``max_distance_m`` from a link are not reported (the link gets
        ``inf`` and index -1), which lets the broad phase prune more.
        """
        if not isinstance(volumes, SweptVolumes):
            raise InvalidGeometryInput(
                "volumes", f"must be SweptVolumes (worst-case occupancy), got {type(volumes).__name__}"
            )
        ends = np.asarray(endpoints_world_m, dtype=float)
        n_links = len(self.link_names)
        if ends.shape != (n_links, 2, 3) or not np.isfinite(ends).all():
            raise InvalidGeometryInput(
                "endpoints_world_m", f"must be finite ({n_links}, 2, 3), got {ends.shape}"
            )
        if not (np.isfinite(volumes.a_world_m).all() and np.isfinite(volumes.b_world_m).all()):
            raise InvalidGeometryInput("volumes", "capsule endpoints must be finite")
        if not (np.isfinite(volumes.radius_m).all() and (volumes.radius_m >= 0).all()):
            raise InvalidGeometryInput("volumes", "radii must be finite and >= 0")
        self._place(self._robot_geoms, self._robot_objs, ends[:, 0], ends[:, 1], self.robot_radii_m)
        self._set_human(volumes)

        distance = np.full(n_links, math.inf)
        p_robot = np.full((n_links, 3), np.nan)
        p_human = np.full((n_links, 3), np.nan)
        index = np.full(n_links, -1, dtype=np.int64)
        if len(volumes) > 0:
            start = float(max_distance_m) if math.isfinite(max_distance_m) else np.finfo(float).max
            for i, (geom, obj) in enumerate(zip(self._robot_geoms, self._robot_objs, strict=True)):
                data = fcl.DistanceData(self._request, fcl.DistanceResult(start))
                self._manager.distance(obj, data, _distance_callback)
                result = data.result
                if result.min_distance <= 0.0:
                    # The tree prunes every AABB once the best distance is <= 0, so it cannot find
                    # the deepest overlap: check every volume exactly (rare: already violated).
                    for human in self._human_objs[: len(volumes)]:
                        fcl.distance(obj, human, self._request, result)
                if result.o1 is None:
                    continue
                robot_first = result.o1 is geom
                human_geom = result.o2 if robot_first else result.o1
                index[i] = self._human_index[id(human_geom)]
                distance[i] = result.min_distance
                pr, ph = result.nearest_points if robot_first else result.nearest_points[::-1]
                p_robot[i], p_human[i] = pr, ph
        normal = self._normals(ends, distance, p_robot, p_human, index, volumes)
        return SeparationReport(distance, p_robot, p_human, normal, index, self.link_names)

    def _normals(self, ends, distance, p_robot, p_human, index, volumes) -> np.ndarray:
        """Unit normals robot -> human (L, 3); see the module docstring for the fallbacks."""
        found = index >= 0
        normal = np.full((len(distance), 3), np.nan)
        if not found.any():
            return normal
        d = np.where(found, distance, 1.0)
        n = (p_human - p_robot) / np.where(np.abs(d) > _NORMAL_EPS_M, d, np.nan)[:, None]
        # Fallback 1: outward normal of the robot capsule at the robot witness point.
        a, b = ends[:, 0], ends[:, 1]
        ab = b - a
        denom = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
        s = np.clip(np.einsum("ij,ij->i", p_robot - a, ab) / denom, 0.0, 1.0)
        radial = p_robot - (a + s[:, None] * ab)
        # Fallback 2: centre of the robot capsule to the centre of the human capsule.
        hi = np.where(found, index, 0)
        centres = 0.5 * (volumes.a_world_m[hi] + volumes.b_world_m[hi]) - 0.5 * (a + b)
        for fallback in (radial, centres, np.broadcast_to([0.0, 0.0, 1.0], radial.shape)):
            bad = found & ~(np.isfinite(n).all(axis=1) & (np.linalg.norm(np.nan_to_num(n), axis=1) > 0.5))
            if not bad.any():
                break
            norm = np.linalg.norm(fallback, axis=1, keepdims=True)
            usable = bad & (norm[:, 0] > 1e-12)
            n[usable] = fallback[usable] / norm[usable]
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        n[~found] = np.nan
        return n
