"""Verify-then-execute (SaRA shield's design): FCL checks each tick's command before it runs.

Each tick the candidate (the smoothed command for the end of the tick) and its failsafe (Ruckig
braking to rest from that state, `control.braking`) give the robot's motion over
[now, now + dt + T_s]. That motion is cut at the tick's end and then every `interval_s`. Over one
interval each link capsule stays inside the convex hull of its axis at the interval's two ends,
grown by its radius plus delta = v_bar tau / 2, where v_bar bounds the speed of every point of
the link over the interval: sum over the joints that move it of (joint speed bound) x (distance
of the joint's origin to the link's farthest point); a point moving at most v_bar for tau stays
within v_bar tau / 2 of the chord between its two end positions. The joint speed bound over an
interval is the larger end speed plus the jerk-limited overshoot a_max^2 / (2 j_max).

That set is checked against each person's reachable occupancy (the loop's capsules over
[sense time, now + T_r + T_s], `planner.prediction`, which covers the whole horizon): a
closed-form capsule-capsule lower bound (`capsule_pairs`: the axis at the interval's start grown
by the larger end displacement) clears almost every pair; FCL decides the rest exactly
(`fcl.Convex` of the four axis ends against the person's `fcl.Capsule`, GJK).

Verdict: verified when no interval of any link can meet any volume; under PFL also when every
volume that can be met is of a body part a contact with is permitted and the link's speed
toward it (at the interval's ends, along FCL's witness direction) is within that part's
permissible speed. Not verified: the loop executes the previous tick's verified failsafe, which
is braking from the commanded state (`SafetyLoop`). Distances [m], times [s], world frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import fcl
import numpy as np

from control.braking import brake_samples
from planner.geometry import RobotCapsuleKinematics
from planner.geometry.capsule_pairs import capsule_pairs
from planner.geometry.fcl_distance import capsule_rotations
from planner.prediction import SweptVolumes
from robots.interface import JointSetpoint

__all__ = ["ShieldVerdict", "VerifiedShield"]

# the four triangles of the hull of a link axis at an interval's two ends (a0, b0, a1, b1)
_TETRAHEDRON_FACES = np.array([3, 0, 1, 2, 3, 0, 1, 3, 3, 0, 2, 3, 3, 1, 2, 3], dtype=np.int64)
_DEGENERATE_M = 1e-7  # the hull's four points are spread by at least this (FCL's GJK needs volume)


@dataclass(frozen=True)
class ShieldVerdict:
    """One tick's verification: `verified`; the closest pair (link, body part, person) and its
    clearance [m] (swept set to volume, FCL's distance where it was checked, else the closed-form
    lower bound; negative: they can meet); how many link intervals and
    how many FCL narrow-phase checks were needed; `reason` when not verified."""

    verified: bool
    clearance_m: float
    link: str | None
    part: str | None
    track_id: int | None
    intervals: int
    fcl_checks: int
    reason: str = ""

    def to_dict(self) -> dict:
        return {
            "verified": self.verified,
            "clearance_m": self.clearance_m if np.isfinite(self.clearance_m) else None,
            "link": self.link,
            "part": self.part,
            "track_id": self.track_id,
            "intervals": self.intervals,
            "fcl_checks": self.fcl_checks,
            "reason": self.reason,
        }


class VerifiedShield:
    """Checks a candidate command and its failsafe against the people's reachable occupancy.

    `max_acceleration_radps2`, `max_jerk_radps3` (7,) are the braking limits; `interval_s` the
    time step of the failsafe's intervals.
    """

    def __init__(
        self,
        max_acceleration_radps2: np.ndarray,
        max_jerk_radps3: np.ndarray,
        *,
        interval_s: float = 0.02,
        kinematics: RobotCapsuleKinematics | None = None,
    ) -> None:
        self._kin = kinematics or RobotCapsuleKinematics()
        self._a_max = np.asarray(max_acceleration_radps2, float)
        self._j_max = np.asarray(max_jerk_radps3, float)
        self._interval_s = float(interval_s)
        self._overshoot_radps = np.asarray(max_acceleration_radps2, float) ** 2 / (
            2.0 * np.asarray(max_jerk_radps3, float)
        )
        model = self._kin.model
        # joint j (1..7 in Pinocchio's numbering) moves link l when it is on the path to l's frame
        parents = [model.frames[f].parentJoint for f in self._kin.frame_ids]
        self._moves = np.array([[0 < j <= p for j in range(1, 8)] for p in parents], dtype=float)  # (L, 7)
        # each joint's origin is that of a link frame placed at the joint (the Panda's link1-7):
        # read from the link origins the capsule update computes anyway, else from Pinocchio
        at_joint: dict[int, int] = {}  # joint -> the first link frame placed at it
        for i, (parent, f) in enumerate(zip(parents, self._kin.frame_ids, strict=True)):
            if model.frames[f].placement.isIdentity():
                at_joint.setdefault(parent, i)
        self._joint_links = (
            np.array([at_joint[j] for j in range(1, 8)]) if all(j in at_joint for j in range(1, 8)) else None
        )
        self._radii = np.asarray(self._kin.radii_m)
        self._request = fcl.DistanceRequest()

    def _poses(self, q: np.ndarray):
        """At each configuration (T, 7): link axis ends (T, L, 2, 3) and lever bounds (T, L, 7) [m]."""
        n_links = len(self._radii)
        ends = np.zeros((len(q), n_links, 2, 3))
        origins = np.zeros((len(q), 7, 3))
        data = self._kin.data
        for k, qk in enumerate(q):
            self._kin.update(qk, jacobians=False)
            ends[k] = self._kin.endpoints_world_m
            if self._joint_links is not None:
                origins[k] = self._kin.frame_origins_view_m[self._joint_links]
            else:
                origins[k] = [data.oMi[j].translation for j in range(1, 8)]
        reach = np.linalg.norm(ends[:, :, :, None, :] - origins[:, None, None], axis=4).max(
            axis=2
        )  # (T, L, 7)
        return ends, (reach + self._radii[None, :, None]) * self._moves[None]

    def _axis_end_jacobians(self, q: np.ndarray, ends: np.ndarray, samples: np.ndarray, links: np.ndarray):
        """Jacobians (C, 2, 3, 7) of the two axis ends of link `links[c]` at sample `samples[c]`."""
        out = np.zeros((len(samples), 2, 3, 7))
        for k in np.unique(samples):
            self._kin.update(q[k])
            at = np.flatnonzero(samples == k)
            pts = ends[k, links[at]].reshape(-1, 3)
            out[at] = self._kin.point_jacobians(np.repeat(links[at], 2), pts).reshape(len(at), 2, 3, 7)
        return out

    def failsafe(self, start: JointSetpoint, step_s: float):
        """Ruckig braking to rest from `start` every `step_s` (`control.braking.brake_samples`)."""
        return brake_samples(
            start.q_rad,
            start.qd_radps,
            start.qdd_radps2,
            step_s,
            max_acceleration_radps2=self._a_max,
            max_jerk_radps3=self._j_max,
        )

    def trajectory(self, command: JointSetpoint, candidate: JointSetpoint):
        """Times (T,) [s] from `command`'s stamp, positions (T, 7), speeds (T, 7): the command now,
        the candidate at the tick's end, then its failsafe to rest."""
        t_fs, q_fs, qd_fs = self.failsafe(candidate, self._interval_s)
        dt = candidate.stamp_s - command.stamp_s
        times = np.concatenate([[0.0, dt], dt + t_fs])
        q = np.vstack([command.q_rad, candidate.q_rad, q_fs])
        qd = np.vstack([command.qd_radps, candidate.qd_radps, qd_fs])
        return times, q, qd

    def verify(
        self,
        command: JointSetpoint,
        candidate: JointSetpoint,
        volumes: SweptVolumes,
        contact_speed=None,
    ) -> ShieldVerdict:
        """Verify `candidate` (the setpoint for the tick's end) from `command` (now) against
        `volumes`. Under PFL, `contact_speed(normals (K, 3), J (K, 3, 7), volumes (K,))` gives the
        permissible speed [m/s] of robot points with Jacobians J moving along the normals into
        those volume indices (0: no contact permitted); None: SSM, no contact at all."""
        times, q, qd = self.trajectory(command, candidate)
        n_int, n_links = len(times) - 1, len(self._radii)
        if not len(volumes.radius_m):
            return ShieldVerdict(True, np.inf, None, None, None, n_int * n_links, 0)
        ends, levers = self._poses(q)
        tau = np.diff(times)  # (I,)
        omega = np.maximum(np.abs(qd[:-1]), np.abs(qd[1:])) + self._overshoot_radps  # (I, 7)
        speed = np.einsum("ilj,ij->il", np.maximum(levers[:-1], levers[1:]), omega)  # (I, L) [m/s]
        grow = self._radii[None] + 0.5 * speed * tau[:, None]  # (I, L): radius + delta
        shift = np.linalg.norm(ends[1:] - ends[:-1], axis=3).max(axis=2)  # (I, L)
        pairs = capsule_pairs(
            ends.reshape(-1, 2, 3),
            np.zeros(len(times) * n_links),
            volumes.a_world_m,
            volumes.b_world_m,
            volumes.radius_m,
        )
        axis_gap = pairs.distance_m.reshape(len(times), n_links, -1)  # (T, L, V): axis to volume surface
        normals = pairs.normal_world.reshape(len(times), n_links, -1, 3)  # (T, L, V, 3)
        # the hull of the two axes lies within `shift` of each: a lower bound on its distance
        bound = np.maximum(axis_gap[:-1], axis_gap[1:]) - shift[:, :, None] - grow[:, :, None]  # (I, L, V)
        close = np.argwhere(bound <= 0.0)
        if contact_speed is not None and len(close):
            close = self._pfl_pass(close, q, qd, ends, normals, contact_speed)
        # the closest pair: the smallest lower bound, unless FCL finds a pair closer still
        i0, link, v = np.unravel_index(int(np.argmin(bound)), bound.shape)
        best_clearance = float(bound[i0, link, v])
        checks = 0
        for i, pair_link, pair_v in close:
            checks += 1
            clearance = self._narrow(ends[i, pair_link], ends[i + 1, pair_link], volumes, pair_v)
            clearance -= grow[i, pair_link]
            if clearance < best_clearance:
                best_clearance, link, v = clearance, pair_link, pair_v
            if clearance <= 0.0:
                what = "faster than it permits" if contact_speed is not None else "(no contact permitted)"
                who = f"{self._kin.link_names[pair_link]} can reach {volumes.part[pair_v]}"
                reason = f"t+{times[i]:.3f} s: {who} {what}"
                return self._verdict(False, clearance, pair_link, pair_v, volumes, n_int, checks, reason)
        return self._verdict(True, best_clearance, link, v, volumes, n_int, checks)

    def _pfl_pass(self, close, q, qd, ends, normals, contact_speed):
        """The candidate pairs (i, link, volume) that PFL does not clear: those whose body part
        permits no contact, or toward which an axis end moves faster than the permissible speed
        at either end of the interval (along the pair's axis-to-axis direction; a rigid link's
        point velocity is affine along its axis, so the axis ends bound its points)."""
        i, link, v = close.T
        worst = np.full(len(close), -np.inf)
        J_worst = np.zeros((len(close), 3, 7))
        n_worst = np.zeros((len(close), 3))
        for k in (i, i + 1):  # the interval's start and end
            n = normals[k, link, v]  # (C, 3)
            J = self._axis_end_jacobians(q, ends, k, link)  # (C, 2, 3, 7)
            for axis_end in (0, 1):
                toward = np.einsum("ci,cij,cj->c", n, J[:, axis_end], qd[k])
                faster = toward > worst
                worst[faster], J_worst[faster], n_worst[faster] = (
                    toward[faster],
                    J[faster, axis_end],
                    n[faster],
                )
        limit = contact_speed(n_worst, J_worst, v)
        return close[~((limit > 0.0) & (worst <= limit))]

    def _verdict(self, ok, clearance, link, v, volumes, n_int, checks, reason="") -> ShieldVerdict:
        return ShieldVerdict(
            ok,
            float(clearance),
            None if link is None else self._kin.link_names[link],
            None if v is None else volumes.part[v],
            None if v is None else int(volumes.track_id[v]),
            n_int * len(self._radii),
            checks,
            reason,
        )

    def _narrow(self, axis0: np.ndarray, axis1: np.ndarray, volumes: SweptVolumes, v: int) -> float:
        """FCL distance [m] from the hull of a link axis at two instants ((2, 3) each) to the
        capsule of volume `v`."""
        points = np.vstack([axis0, axis1])
        spread = points - points.mean(axis=0)
        if np.linalg.matrix_rank(spread, tol=_DEGENERATE_M) < 3:  # flat hull: give it volume
            points = points + _DEGENERATE_M * np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [-1, -1, -1.0]])
        hull = fcl.CollisionObject(fcl.Convex(points, 4, _TETRAHEDRON_FACES), fcl.Transform())
        a, b = volumes.a_world_m[v], volumes.b_world_m[v]
        rotation = capsule_rotations((b - a)[None])[0]
        capsule = fcl.Capsule(float(volumes.radius_m[v]), float(np.linalg.norm(b - a)))
        human = fcl.CollisionObject(capsule, fcl.Transform(rotation, 0.5 * (a + b)))
        return float(fcl.distance(hull, human, self._request, fcl.DistanceResult()))
