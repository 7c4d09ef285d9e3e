"""The separation limits of the `safe` controller's velocity QP: one object per kind of row, each
computing its rows from the tick's shared geometry (`TickGeometry`), as pink's and mink's limits
do. The controller's law lists them (`control.command_laws.VelocityQp.limits`) and stacks their
rows (`LimitRows`) into the QP's G x <= h, next to the joint limits of `control.qp`.

Every row says: the speed of a robot point (Jacobian J, (3, 7)) along a unit direction n is at
most `speed_limit` [m/s], and, for a velocity damper, at most its damper term at `distance`
(`control.qp.build_qp`; a distance of 1e3 m turns the damper off for that row). Frames: world;
distances [m], speeds [m/s], times [s].
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

import numba
import numpy as np

from control.ssm import SsmParameters, pfl_speed_limit_toward, speed_limit_toward
from planner.geometry import RobotCapsuleKinematics
from planner.geometry.capsule_pairs import capsule_pairs
from planner.geometry.robot_capsules import point_jacobian_into
from planner.prediction import SweptVolumes
from planner.prediction.swept_volumes import readonly
from robots.interface import JointSetpoint

__all__ = [
    "IsoSeparationLimit",
    "LimitRows",
    "PairRows",
    "PreemptionLimit",
    "ReachableSetLimit",
    "Selection",
    "TickGeometry",
    "VelocityDamper",
]

_NO_DAMPER_M = 1e3  # the distance a row carries when the damper must not apply to it
# Row keys (`LimitRows.key`): rows with one key constrain the same robot point along the same
# direction (the same g_k), so they merge into one. A pair's key is its (link, volume) index in
# its `PairRows` plus that set's base; a cone row's is derived from its pair's.
CURRENT_KEYS, REACH_KEYS, PREEMPTION_KEYS = 0, 1 << 32, 2 << 32
_CONE_KEYS = 1 << 40


class Selection(NamedTuple):
    """Pairs chosen from a `PairRows`: normals (K,3), witness-point Jacobians (K,3,7), distances
    (K,) [m], volume indices (K,) and row keys (K,)."""

    normal: np.ndarray
    J: np.ndarray
    distance_m: np.ndarray
    volume: np.ndarray
    key: np.ndarray


class PairRows:
    """Every robot link capsule against every capsule of one set of human volumes (`capsule_pairs`),
    with the witness-point Jacobians computed lazily and once per pair, for the QP rows; `key_base`
    makes its row keys distinct from another set's."""

    def __init__(
        self, kinematics: RobotCapsuleKinematics, volumes: SweptVolumes, key_base: int = CURRENT_KEYS
    ) -> None:
        self._kin = kinematics
        self._key_base = key_base
        n_vol = len(volumes.radius_m)
        self._pairs = (
            capsule_pairs(
                kinematics.endpoints_world_m,
                kinematics.radii_m,
                volumes.a_world_m,
                volumes.b_world_m,
                volumes.radius_m,
            )
            if n_vol
            else None
        )
        self.distance_m = (
            self._pairs.distance_m if self._pairs is not None else np.zeros((len(kinematics.radii_m), 0))
        )  # (L, V) [m]
        # witness-point Jacobians, computed on a pair's first selection
        self._jac = np.empty((*self.distance_m.shape, 3, kinematics.nv))  # (L, V, 3, nv)
        self._have_jac = np.zeros(self.distance_m.shape, dtype=np.bool_)  # (L, V)

    def select(self, distance_m: np.ndarray, keep: np.ndarray, cap: int) -> Selection:
        """The pairs where `keep` (L,V) holds, at most `cap`, closest (by `distance_m`) first."""
        if self._pairs is None:
            empty = np.zeros(0, dtype=np.int64)
            return Selection(np.zeros((0, 3)), np.zeros((0, 3, 7)), np.zeros(0), empty, empty)
        return Selection(
            *_select_pairs(
                distance_m, keep, cap, self._pairs.normal_world, self._pairs.p_robot_world_m,
                self._kin.frame_jacobians(), self._kin.frame_origins_view_m, self._jac, self._have_jac,
                self._key_base,
            )
        )  # fmt: skip


@numba.njit(cache=True)
def _select_pairs(
    distance_m, keep, cap, normal_world, p_robot_world_m, frame_jacobians, origins_m, jac, have_jac, key_base
):
    """`PairRows.select`: the (link, volume) pairs where `keep` (L, V) holds, at most `cap`, by
    `distance_m` (L, V) (stable: ties in row-major order), with their normals (K, 3), witness-point
    Jacobians (K, 3, nv) (computed into `jac` (L, V, 3, nv) where `have_jac` is unset), distances
    (K,), volume indices (K,) and keys `key_base + link V + volume` (K,)."""
    L, V = distance_m.shape
    flat = np.flatnonzero(keep)  # row-major, as np.nonzero
    candidate = np.empty(len(flat))
    for c in range(len(flat)):
        candidate[c] = distance_m[flat[c] // V, flat[c] % V]
    order = np.argsort(candidate, kind="mergesort")[:cap]
    K, nv = len(order), jac.shape[3]
    normal, J, distance = np.empty((K, 3)), np.empty((K, 3, nv)), np.empty(K)
    volume, key = np.empty(K, dtype=np.int64), np.empty(K, dtype=np.int64)
    for r in range(K):
        f = flat[order[r]]
        link, vol = f // V, f % V
        if not have_jac[link, vol]:
            point = p_robot_world_m[link, vol]
            point_jacobian_into(frame_jacobians[link], origins_m[link], point, jac[link, vol])
            have_jac[link, vol] = True
        normal[r] = normal_world[link, vol]
        J[r] = jac[link, vol]
        distance[r] = candidate[order[r]]
        volume[r] = vol
        key[r] = key_base + f
    return normal, J, distance, volume, key


@dataclass(frozen=True)
class TickGeometry:
    """What every limit of one tick reads.

    command: the commanded state now (the QP's operating point).
    current, reach: the people's occupancy now (grown over the estimate's age) and over the
        horizon T_r + T_s; `rows` are the pairs with `current`, `reach_rows` with `reach`, and
        `d_reach` (L, V) the distances to `reach` [m].
    stopping_s: T_s, the braking time from `command` [s]; reaction_time_s: T_r with the
        perception latency [s].
    permissible: (normals (K,3), J (K,3,7), volume indices (K,)) -> the speed [m/s] the QP may
        plan toward each pair's body part (PFL; zeros under SSM).
    predictions: the intention predictor's paths (`planner.prediction.IntentionPredictor`).
    """

    kinematics: RobotCapsuleKinematics
    command: JointSetpoint
    period_s: float
    current: SweptVolumes
    reach: SweptVolumes
    rows: PairRows
    reach_rows: PairRows
    d_reach: np.ndarray
    stopping_s: float
    reaction_time_s: float
    permissible: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]
    predictions: tuple = ()

    @staticmethod
    def build(kinematics, command, period_s, current, reach, rows, **kw) -> TickGeometry:
        """With `rows` (the pairs with `current`): the reachable set's pairs from the same
        capsule_pairs call when the two sets share their axes (the position-only model, whose
        volumes differ by radius only), else their own."""
        if np.array_equal(reach.a_world_m, current.a_world_m) and np.array_equal(
            reach.b_world_m, current.b_world_m
        ):
            reach_rows, d_reach = rows, rows.distance_m - (reach.radius_m - current.radius_m)[None, :]
        else:  # the acceleration model (trust_velocity) moves the axes
            reach_rows = PairRows(kinematics, reach, REACH_KEYS)
            d_reach = reach_rows.distance_m
        return TickGeometry(kinematics, command, period_s, current, reach, rows, reach_rows, d_reach, **kw)


@dataclass(frozen=True)
class LimitRows:
    """K rows (see the module docstring), the robot points within S_p of a body part no contact is
    permitted with (W, 3, 7) (the loop holds when none of them can move usefully), and how many
    rows the PFL floor relaxed."""

    normal: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    J: np.ndarray = field(default_factory=lambda: np.zeros((0, 3, 7)))
    distance_m: np.ndarray = field(default_factory=lambda: np.zeros(0))
    speed_limit_mps: np.ndarray = field(default_factory=lambda: np.zeros(0))
    within_sp: np.ndarray = field(default_factory=lambda: np.zeros((0, 3, 7)))
    relaxed: int = 0
    key: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    def __len__(self) -> int:
        return len(self.speed_limit_mps)

    @staticmethod
    def concat(blocks) -> LimitRows:
        blocks = [b for b in blocks if len(b) or len(b.within_sp)]
        if not blocks:
            return LimitRows()
        return LimitRows(
            np.concatenate([b.normal for b in blocks]),
            np.concatenate([b.J for b in blocks]),
            np.concatenate([b.distance_m for b in blocks]),
            np.concatenate([b.speed_limit_mps for b in blocks]),
            np.concatenate([b.within_sp for b in blocks]),
            sum(b.relaxed for b in blocks),
            np.concatenate([b.key for b in blocks]),
        )

    def merged(self) -> LimitRows:
        """One row per key, in the order of first appearance: the smallest speed limit and the
        smallest damper distance of the rows that share it. The same constraint set (each row's
        right-hand side is the smaller of its speed limit and the damper's, which grows with the
        distance, and `build_qp` relaxes every row to the same braking command's speed)."""
        rows, speed, distance = _merge_by_key(self.key, self.speed_limit_mps, self.distance_m)
        if len(rows) == len(self.key):
            return self
        return LimitRows(
            self.normal[rows], self.J[rows], distance, speed, self.within_sp, self.relaxed, self.key[rows]
        )


@numba.njit(cache=True)
def _merge_by_key(key, speed_mps, distance_m):
    """`LimitRows.merged`: per distinct key, in the order of its first row, that row's index and
    the smallest speed and distance of its rows (NaN wins, as np.minimum)."""
    order = np.argsort(key, kind="mergesort")  # stable: a group's first entry is its first row
    first = np.empty(len(key), dtype=np.int64)
    speed, distance = np.empty(len(key)), np.empty(len(key))
    groups = -1
    for pos in range(len(order)):
        i = order[pos]
        if pos == 0 or key[i] != key[order[pos - 1]]:
            groups += 1
            first[groups], speed[groups], distance[groups] = i, speed_mps[i], distance_m[i]
        else:
            s, d = speed_mps[i], distance_m[i]
            if s < speed[groups] or np.isnan(s):
                speed[groups] = s
            if d < distance[groups] or np.isnan(d):
                distance[groups] = d
    n = groups + 1
    by_first = np.argsort(first[:n])
    return first[:n][by_first], speed[:n][by_first], distance[:n][by_first]


@numba.njit(cache=True)
def _tilted(normals: np.ndarray, angle_rad: float) -> np.ndarray:
    """Four unit vectors per unit normal, (C, 3) -> (C, 4, 3): tilted by `angle_rad` from the
    normal toward +-e1 and +-e2 (an orthonormal basis of the plane normal to it: e1 = n x h / |n x h|
    with h the x axis, or the y axis where n is within 26 deg of x; e2 = n x e1)."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    out = np.empty((len(normals), 4, 3))
    for k in range(len(normals)):
        n0, n1, n2 = normals[k, 0], normals[k, 1], normals[k, 2]
        if abs(n0) < 0.9:  # h = x: n x h = (0, n2, -n1)
            e0, e1, e2 = 0.0, n2, -n1
        else:  # h = y: n x h = (-n2, 0, n0)
            e0, e1, e2 = -n2, 0.0, n0
        norm = np.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
        e0, e1, e2 = e0 / norm, e1 / norm, e2 / norm
        f0, f1, f2 = n1 * e2 - n2 * e1, n2 * e0 - n0 * e2, n0 * e1 - n1 * e0  # n x e1
        for i, (u0, u1, u2) in enumerate(((e0, e1, e2), (-e0, -e1, -e2), (f0, f1, f2), (-f0, -f1, -f2))):
            out[k, i, 0] = c * n0 + s * u0
            out[k, i, 1] = c * n1 + s * u1
            out[k, i, 2] = c * n2 + s * u2
    return out


@dataclass(frozen=True)
class Cones:
    """For at most `max_pairs` pairs whose SSM limit is 0 (closest first), the speed along four
    directions tilted by `half_angle_rad` around n must fall by `deceleration_mps2` per tick until
    it is the pair's floor (its PFL speed, 0 under SSM): the robot may only move clearly away, or
    no faster than a permitted contact, never sideways past a body part whose true direction
    differs from the perceived one."""

    max_pairs: int
    half_angle_rad: float
    deceleration_mps2: float

    def rows(self, g: TickGeometry, n, J, limit, floor, key) -> LimitRows:
        """Rows for the pairs (normals n (K,3), Jacobians J (K,3,7), keys (K,)) whose `limit` (K,)
        is 0, with floors `floor` (K,) [m/s]."""
        inside = np.flatnonzero(limit <= 0.0)[: self.max_pairs]
        if not inside.size:
            return LimitRows()
        tilted, J_in, speed, keys = _cone_rows(
            _tilted(n[inside], self.half_angle_rad), J[inside], floor[inside], key[inside],
            g.command.qd_radps, self.deceleration_mps2 * g.period_s,
        )  # fmt: skip
        return LimitRows(tilted, J_in, np.full(len(tilted), _NO_DAMPER_M), speed, key=keys)


@numba.njit(cache=True)
def _cone_rows(tilted, J, floor, key, qd_radps, speed_drop_mps):
    """`Cones.rows` for C pairs: their four tilted directions (C, 4, 3), Jacobians (C, 3, 7),
    floors (C,) [m/s] and keys (C,), the commanded joint speeds (7,) [rad/s] and the speed to shed
    this tick [m/s] -> per row (4C): direction, Jacobian, speed limit max(speed now along it -
    the drop, floor), key. Sums in index order (the bits of numpy's einsum)."""
    C, nv = J.shape[0], J.shape[2]
    directions, J_rows = np.empty((4 * C, 3)), np.empty((4 * C, 3, nv))
    speed, keys = np.empty(4 * C), np.empty(4 * C, dtype=np.int64)
    for c in range(C):
        for a in range(4):
            r = 4 * c + a
            toward = 0.0
            for i in range(3):
                directions[r, i] = tilted[c, a, i]
                for j in range(nv):
                    J_rows[r, i, j] = J[c, i, j]
                    toward += tilted[c, a, i] * J[c, i, j] * qd_radps[j]
            speed[r] = max(toward - speed_drop_mps, floor[c])
            keys[r] = _CONE_KEYS + 4 * key[c] + a
    return directions, J_rows, speed, keys


@dataclass(frozen=True)
class ReachableSetLimit:
    """(a) SSM on the reachable occupancy: for every pair closer than `max_point_speed_mps` x
    (T_r + T_s / 2) (at most `max_pairs`, closest first) the speed toward it is at most
    (d - C - Z_r) / (T_r + T_s / 2), never below the pair's PFL speed; cones inside it."""

    ssm: SsmParameters
    max_point_speed_mps: float
    max_pairs: int
    cones: Cones

    def rows(self, g: TickGeometry) -> LimitRows:
        denominator = g.reaction_time_s + 0.5 * g.stopping_s
        n, J, d, vols, key = g.reach_rows.select(
            g.d_reach, g.d_reach < self.max_point_speed_mps * denominator, self.max_pairs
        )
        if not len(d):
            return LimitRows()
        limit = (
            np.maximum(d - self.ssm.intrusion_distance_m - self.ssm.robot_uncertainty_m, 0.0) / denominator
        )
        v_perm = g.permissible(n, J, vols)
        own = LimitRows(
            n,
            J,
            np.full(len(d), _NO_DAMPER_M),
            np.maximum(limit, v_perm),
            relaxed=int(np.count_nonzero(v_perm > limit)),
            key=key,
        )
        return LimitRows.concat([own, self.cones.rows(g, n, J, limit, v_perm, key)])


@dataclass(frozen=True)
class IsoSeparationLimit:
    """(b') ISO/TS 15066 SSM on the current occupancy: every pair closer than `check_distance_m`
    plus the travel at `max_point_speed_mps` over the horizon (at most `max_pairs`) limits the
    speed toward that body part to the inverted S_p (`control.ssm.speed_limit_toward`, with the
    rows' own reaction time and SSM terms, see `SafetyLoop`); under PFL to
    `control.ssm.pfl_speed_limit_toward`, which never falls below the pair's PFL speed and sheds
    any excess at `pfl_deceleration_mps2`; cones inside S_p. Reports the robot points within S_p
    of a body part no contact is permitted with."""

    ssm: SsmParameters
    human_reaction_time_s: float
    check_distance_m: float
    max_point_speed_mps: float
    max_pairs: int
    cones: Cones
    pfl_deceleration_mps2: float | None = None

    def rows(self, g: TickGeometry) -> LimitRows:
        horizon = self.human_reaction_time_s + g.stopping_s
        near = g.rows.distance_m < self.check_distance_m + self.max_point_speed_mps * horizon
        n, J, d, vols, key = g.rows.select(g.rows.distance_m, near, self.max_pairs)
        if not len(d):
            return LimitRows()
        distance = np.maximum(d, 0.0)
        limit = speed_limit_toward(
            distance_m=distance,
            stopping_time_s=g.stopping_s,
            reaction_time_s=self.human_reaction_time_s,
            params=self.ssm,
            robot_reaction_time_s=g.reaction_time_s,
        )
        v_perm = g.permissible(n, J, vols)
        if self.pfl_deceleration_mps2 is None:
            speed = limit
        else:
            speed = pfl_speed_limit_toward(
                limit,
                v_perm,
                distance_m=distance,
                stopping_time_s=g.stopping_s,
                robot_reaction_time_s=g.reaction_time_s,
                deceleration_mps2=self.pfl_deceleration_mps2,
            )
        own = LimitRows(
            n,
            J,
            np.full(len(d), _NO_DAMPER_M),
            speed,
            within_sp=J[(limit <= 0.0) & (v_perm <= 0.0)],
            relaxed=int(np.count_nonzero(v_perm > limit)),
            key=key,
        )
        return LimitRows.concat([own, self.cones.rows(g, n, J, limit, v_perm, key)])


@dataclass(frozen=True)
class VelocityDamper:
    """(b) Velocity damper on the current occupancy (Faverjon & Tournassoud) for every pair within
    `influence_m` (at most `max_pairs`); its distance never below `security_m`: it stops the
    approach but never demands a retreat, which could conflict between links (the damper's gain
    and distances are the QP's, `control.qp.QpInputs`)."""

    influence_m: float
    security_m: float
    max_pairs: int

    def rows(self, g: TickGeometry) -> LimitRows:
        n, J, d, _, key = g.rows.select(
            g.rows.distance_m, g.rows.distance_m < self.influence_m, self.max_pairs
        )
        if not len(d):
            return LimitRows()
        return LimitRows(n, J, np.maximum(d, self.security_m), np.full(len(d), _NO_DAMPER_M), key=key)


@dataclass(frozen=True)
class PreemptionLimit:
    """(c) Pre-emption on the predicted hand paths of moving people: the robot may approach a path
    at most at d / `time_s` (pairs closer than `max_point_speed_mps` x `time_s`, at most
    `max_pairs`); it can only restrict more."""

    time_s: float
    max_point_speed_mps: float
    max_pairs: int

    def rows(self, g: TickGeometry) -> LimitRows:
        moving = [pr for pr in g.predictions if pr.moving and len(pr.radius_m)]
        if not moving:
            return LimitRows()
        count = sum(len(pr.radius_m) for pr in moving)
        now = g.command.stamp_s
        path = SweptVolumes(
            readonly(np.concatenate([pr.a_world_m for pr in moving])),
            readonly(np.concatenate([pr.b_world_m for pr in moving])),
            readonly(np.concatenate([pr.radius_m for pr in moving])),
            readonly(np.concatenate([np.full(len(pr.radius_m), pr.track_id) for pr in moving])),
            tuple("predicted_path" for _ in range(count)),
            readonly(np.zeros((count, 3))),
            readonly(np.zeros(count, dtype=bool)),
            now,
            now,
            0.0,
        )
        rows = PairRows(g.kinematics, path, PREEMPTION_KEYS)
        keep = rows.distance_m < self.max_point_speed_mps * self.time_s
        n, J, d, _, key = rows.select(rows.distance_m, keep, self.max_pairs)
        if not len(d):
            return LimitRows()
        return LimitRows(n, J, np.full(len(d), _NO_DAMPER_M), np.maximum(d, 0.0) / self.time_s, key=key)
