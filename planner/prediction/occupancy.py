"""Reachable occupancy of a person over a time interval (SaRA, Thumm & Althoff).

Reference: J. Thumm and M. Althoff, "Provably safe deep reinforcement learning for robotic
manipulation in human environments", ICRA 2022, and the SaRA shield
(JakobThumm/sara-shield, ``human_reach``; parameters from its ``mujoco_mocap.yaml``).

For one :class:`agorp.estimate.HumanEstimate` sensed at ``t0 = stamp_s``, evaluated at ``now_s``
for a ``horizon_s``, every body part gets ONE capsule that contains every point the part can
occupy at any time in ``[t0, now_s + horizon_s]``, i.e. over ``dt = (now_s - t0) + horizon_s``
(the perception latency is inside ``dt``).

Body parts (:data:`OCCUPANCY_PARTS`, the ``BODY_PARTS`` names and DIN radii): each part's
endpoints are *affine* combinations of COCO keypoints (a keypoint, or the midpoint of two), so a
bound on the keypoints' speed and acceleration is a bound on the endpoints' (triangle
inequality). The head is a ball at the ear midpoint (DIN 0.434 m / 2 = 0.217 m covers a
95th-percentile head around it); the hand is a ball at the wrist of radius 0.206 m (the DIN
33402-2 95th-percentile hand length SaRA uses, as a *radius* because the wrist, not the hand
centre, is tracked and the hand may flex in any direction); the foot is a ball at the ankle of
radius 0.283 m (foot length 0.152 H at H = 1.86 m, Drillis & Contini; our assumption). The
derived points of ``robots.human.body_parts`` (fingertip along the forearm, toe along the hip
heading, head axis from the nose) assume a pose and are not used for safety.

Endpoint models, for endpoint ``e`` measured at ``m_e`` (true position within ``Z_e``):

* position-only (always valid): ``x_e(t) in B(m_e, rho_e)``, ``rho_e = Z_e + v_max dt``;
* acceleration (only if the endpoint is confident, not occluded and its velocity ``v_e`` is
  known to within ``sigma_v``): ``x_e(t) in B(m_e + v_e t, Z_e + sigma_v t + a_e t^2 / 2)``,
  whose union over ``t in [0, dt]`` lies in the ball of radius
  ``rho_e = Z_e + sigma_v dt + a_e dt^2 / 2`` around the centre path ``m_e + v_e t``.

``Z_e = Z_d`` (+ ``degraded_extra_m`` for a degraded endpoint: confidence < ``min_confidence`` or
occluded; a degraded endpoint always uses the position-only model). Each endpoint takes the
acceleration model only where it is allowed and ``rho_acc + |v| dt / 2 < rho_pos``.

Part capsule (containment): at time ``t`` the part's material lies within ``r`` (DIN thickness / 2)
of the segment ``[x_p(t), x_d(t)]``. A segment point ``s x_p + (1 - s) x_d`` lies within
``s rho_p + (1 - s) rho_d <= max(rho_p, rho_d)`` of ``s c_p(t) + (1 - s) c_d(t)`` (``c`` the
centre paths, ``w_e = v_e dt`` or 0), which is bilinear in ``(s, t / dt)`` and so inside the hull
of the four vertices ``m_p, m_d, m_p + w_p, m_d + w_d``. The distance to a segment ``S`` is convex,
so its maximum over the hull is at a vertex. Hence, for any segment ``S``, the capsule
``(S, R)`` with ``R = r + max(rho_p, rho_d) + max_vertex dist(vertex, S)`` contains the part's whole
swept set. We try four segments (the two time-midlines and the two diagonals of the
quadrilateral) and keep the smallest ``R``; then we keep the smaller-volume of that capsule and
the position-only capsule ``([m_p, m_d], r + max rho_pos)`` (the acceleration capsule only where its
radius is not larger either, so a part's radius never exceeds its position-only radius). Both are
sound; SaRA likewise accepts the tightest of its sound models.

Parameters and sources (see :class:`OccupancyParameters`): ``v_max`` 2.0 m/s for every joint,
``a_max`` 50 m/s^2 arms and hands, 20 torso (hips), 25 head (SaRA ``mujoco_mocap.yaml``
``joint_v_max``/``joint_a_max``); 50 m/s^2 for knees and ankles (SaRA has no leg values: our
conservative choice); ``sigma_v`` 0.1 m/s (SaRA ``measurement_error_vel``); ``Z_d`` 0.05 m
(``control.ssm.SsmParameters.human_uncertainty_m``); degraded: +0.15 m, confidence < 0.5.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Annotated, Any

import numba
import numpy as np
from pydantic import BeforeValidator, Field

from agorp.estimate import HumanEstimate
from planner.prediction.errors import InvalidEstimate, InvalidOccupancyParameter
from planner.prediction.swept_volumes import SweptVolumes, readonly
from robots.config_model import NonNegativeFloat, PositiveFloat, Probability, config_model, named_field
from robots.human import BODY_PARTS, COCO_KEYPOINTS, NUM_KEYPOINTS, Keypoint

__all__ = [
    "DEFAULT_A_MAX_MPS2",
    "OCCUPANCY_PARTS",
    "OccupancyParameters",
    "OccupancyPart",
    "ReachableOccupancy",
    "capsule_volume_m3",
]

K = Keypoint
_DIN_RADIUS_M = {p.name: p.radius_m for p in BODY_PARTS}
HAND_BALL_RADIUS_M = 0.206  # DIN 33402-2 95th-percentile hand length (SaRA's hand value)
FOOT_BALL_RADIUS_M = 0.283  # foot length 0.152 H at H = 1.86 m (Drillis & Contini): assumption


@dataclass(frozen=True)
class OccupancyPart:
    """A body part as two affine keypoint combinations and a thickness radius.

    Attributes:
        name: ``BODY_PART_NAMES`` name.
        proximal: keypoints averaged for the proximal endpoint.
        distal: keypoints averaged for the distal endpoint.
        radius_m: half the 95th-percentile thickness [m] (see the module docstring).
    """

    name: str
    proximal: tuple[int, ...]
    distal: tuple[int, ...]
    radius_m: float


def _side(side: str, kp: str) -> int:
    return int(K[f"{side.upper()}_{kp}"])


OCCUPANCY_PARTS: tuple[OccupancyPart, ...] = (
    OccupancyPart("head", (K.LEFT_EAR, K.RIGHT_EAR), (K.LEFT_EAR, K.RIGHT_EAR), _DIN_RADIUS_M["head"]),
    OccupancyPart(
        "torso", (K.LEFT_HIP, K.RIGHT_HIP), (K.LEFT_SHOULDER, K.RIGHT_SHOULDER), _DIN_RADIUS_M["torso"]
    ),
    *(
        OccupancyPart(
            f"{side}_{name}",
            (_side(side, prox),),
            (_side(side, dist),),
            radius or _DIN_RADIUS_M[f"{side}_{name}"],
        )
        for name, prox, dist, radius in (
            ("upper_arm", "SHOULDER", "ELBOW", None),
            ("forearm", "ELBOW", "WRIST", None),
            ("hand", "WRIST", "WRIST", HAND_BALL_RADIUS_M),
            ("thigh", "HIP", "KNEE", None),
            ("shank", "KNEE", "ANKLE", None),
            ("foot", "ANKLE", "ANKLE", FOOT_BALL_RADIUS_M),
        )
        for side in ("left", "right")
    ),
)

# SaRA mujoco_mocap.yaml joint_a_max: torso/neck 20, head 25, shoulders, elbows, hands 50.
_A_MAX_BY_KEYPOINT = {
    "nose": 25.0,
    "eye": 25.0,
    "ear": 25.0,
    "shoulder": 50.0,
    "elbow": 50.0,
    "wrist": 50.0,
    "hip": 20.0,
    "knee": 50.0,  # no SaRA value for legs: conservative
    "ankle": 50.0,  # no SaRA value for legs: conservative
}
DEFAULT_A_MAX_MPS2: tuple[float, ...] = tuple(
    _A_MAX_BY_KEYPOINT[n.removeprefix("left_").removeprefix("right_")] for n in COCO_KEYPOINTS
)


def capsule_volume_m3(radius_m: np.ndarray, length_m: np.ndarray) -> np.ndarray:
    """Capsule volume [m^3]: ``pi r^2 L + 4/3 pi r^3`` (broadcasts)."""
    return np.pi * radius_m**2 * length_m + 4.0 / 3.0 * np.pi * radius_m**3


def _number_sequence(value: Any) -> Any:
    """A numpy array, list or tuple as a tuple of Python numbers (numpy scalars unwrapped)."""
    if isinstance(value, np.ndarray):
        return tuple(value.tolist())
    if isinstance(value, list | tuple):
        return tuple(x.item() if isinstance(x, np.generic) else x for x in value)
    return value


# One bound per COCO keypoint, stored as a tuple of floats (a strict float field takes an int as a float).
_KeypointBounds = Annotated[
    tuple[PositiveFloat, ...],
    BeforeValidator(_number_sequence),
    Field(min_length=NUM_KEYPOINTS, max_length=NUM_KEYPOINTS),
]


@config_model(named_field(InvalidOccupancyParameter, owner=False))
class OccupancyParameters:
    """Bounds of the reachable-occupancy model (validated on construction; sources in the module doc).

    Attributes:
        v_max_mps: speed bound of every keypoint [m/s].
        a_max_mps2: (17,) acceleration bound per COCO keypoint [m/s^2] (any sequence; stored as a
            tuple of floats).
        position_uncertainty_m: Z_d, bound on the keypoint position error [m].
        velocity_uncertainty_mps: bound on the keypoint velocity error [m/s].
        min_confidence: below this confidence a keypoint is degraded.
        degraded_extra_m: extra position uncertainty of a degraded (or occluded) keypoint [m].
    """

    v_max_mps: NonNegativeFloat = 2.0
    a_max_mps2: _KeypointBounds = field(default=DEFAULT_A_MAX_MPS2)
    position_uncertainty_m: NonNegativeFloat = 0.05
    velocity_uncertainty_mps: NonNegativeFloat = 0.1
    min_confidence: Probability = 0.5
    degraded_extra_m: NonNegativeFloat = 0.15


def _max_vertex_distance(verts: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Largest distance (P, C) [m] of ``verts`` (P, V, 3) to each segment ``a``-``b`` (P, C, 3)."""
    ab = b - a  # (P, C, 3)
    ap = verts[:, None, :, :] - a[:, :, None, :]  # (P, C, V, 3)
    denom = np.einsum("pcj,pcj->pc", ab, ab)
    s = np.einsum("pcvj,pcj->pcv", ap, ab) / np.where(denom > 0.0, denom, 1.0)[:, :, None]
    np.clip(s, 0.0, 1.0, out=s)
    diff = ap - s[..., None] * ab[:, :, None, :]
    return np.sqrt(np.einsum("pcvj,pcvj->pcv", diff, diff).max(axis=2))


@numba.njit(cache=True)
def _position_only_capsules(keypoints_m, degraded, weights, thickness_m, z_m, degraded_extra_m, travel_m):
    """Every part's position-only capsule: axis ends (P, 3) x 2 (the weighted keypoints) and
    radius (P,) = thickness + Z (+ extra where an endpoint uses a degraded keypoint) + v_max dt."""
    n_parts = len(thickness_m)
    ends = np.zeros((2 * n_parts, 3))
    rho = np.empty(2 * n_parts)
    for e in range(2 * n_parts):
        bad = False
        for k in range(keypoints_m.shape[0]):
            if weights[e, k] > 0.0:
                ends[e] += weights[e, k] * keypoints_m[k]
                bad |= degraded[k]
        rho[e] = (z_m + degraded_extra_m * bad) + travel_m
    radius = np.empty(n_parts)
    for i in range(n_parts):
        radius[i] = thickness_m[i] + max(rho[i], rho[n_parts + i])
    return ends[:n_parts].copy(), ends[n_parts:].copy(), radius


class ReachableOccupancy:
    """Builds :class:`SweptVolumes` from ``HumanEstimate`` s (vectorised over the body parts).

    Args:
        params: model bounds (default :class:`OccupancyParameters`).
        parts: body parts (default :data:`OCCUPANCY_PARTS`).
    """

    def __init__(
        self, params: OccupancyParameters | None = None, parts: tuple[OccupancyPart, ...] = OCCUPANCY_PARTS
    ):
        self.params = OccupancyParameters() if params is None else params
        self.parts = tuple(parts)
        p = len(self.parts)
        weights = np.zeros((2 * p, NUM_KEYPOINTS))  # (E, 17), rows 0..P-1 proximal, P..2P-1 distal
        for i, part in enumerate(self.parts):
            for row, kps in ((i, part.proximal), (p + i, part.distal)):
                weights[row, list(kps)] = 1.0 / len(kps)
        self._W = weights
        self._U = (weights > 0.0).astype(float)  # (E, 17) which keypoints each endpoint uses
        self._a_max_e = weights @ np.asarray(self.params.a_max_mps2)  # (E,)
        self._thickness_m = np.array([part.radius_m for part in self.parts])  # (P,)
        self._names = tuple(part.name for part in self.parts)

    @property
    def part_names(self) -> tuple[str, ...]:
        return self._names

    def _validate(self, estimate: HumanEstimate, now_s: float, horizon_s: float) -> None:
        tid = estimate.track_id
        if not math.isfinite(estimate.stamp_s):
            raise InvalidEstimate(tid, "stamp_s", f"must be finite, got {estimate.stamp_s}")
        if not np.isfinite(estimate.keypoints_world_m).all():
            raise InvalidEstimate(tid, "keypoints_world_m", "contains non-finite values")
        if not np.isfinite(estimate.confidence).all():
            raise InvalidEstimate(tid, "confidence", "contains non-finite values")
        if not (np.isscalar(now_s) and math.isfinite(now_s)):
            raise InvalidEstimate(tid, "now_s", f"must be finite, got {now_s!r}")
        if not (np.isscalar(horizon_s) and math.isfinite(horizon_s) and horizon_s >= 0.0):
            raise InvalidEstimate(tid, "horizon_s", f"must be finite and >= 0, got {horizon_s!r}")
        if now_s < estimate.stamp_s:
            raise InvalidEstimate(tid, "stamp_s", f"sensed at {estimate.stamp_s} s, after now_s = {now_s} s")

    def endpoint_radii(self, estimate: HumanEstimate, dt_s: float) -> dict[str, np.ndarray]:
        """Per-endpoint model terms (E = 2P; rows 0..P-1 proximal, P..2P-1 distal), no validation.

        Returns ``m`` (E, 3) positions, ``w`` (E, 3) centre-path displacement over ``dt_s``,
        ``rho`` (E,) ball radius, ``rho_pos`` (E,) position-only radius, ``degraded`` (E,) bool,
        ``velocity_known`` (E,) bool, ``velocity`` (E, 3) (zeros where unknown).
        """
        prm = self.params
        v_kp = estimate.velocity_world_mps
        v_known_kp = np.isfinite(v_kp).all(axis=1)  # (17,)
        features = np.empty((NUM_KEYPOINTS, 8))  # positions, velocities, degraded, unknown velocity
        features[:, :3] = estimate.keypoints_world_m
        features[:, 3:6] = v_kp
        features[~v_known_kp, 3:6] = 0.0
        features[:, 6] = (estimate.confidence < prm.min_confidence) | estimate.occluded
        features[:, 7] = ~v_known_kp
        mixed = self._W @ features  # (E, 8): affine combinations; flags > 0 where any keypoint has them
        flags = self._U @ features[:, 6:]  # (E, 2) counts of degraded / unknown-velocity keypoints
        degraded = flags[:, 0] > 0.0
        v_known = (flags[:, 1] == 0.0) & ~degraded
        velocity = mixed[:, 3:6] * v_known[:, None]
        z = prm.position_uncertainty_m + prm.degraded_extra_m * degraded  # (E,)
        rho_pos = z + prm.v_max_mps * dt_s
        rho_acc = z + prm.velocity_uncertainty_mps * dt_s + 0.5 * dt_s * dt_s * self._a_max_e
        w_full = velocity * dt_s  # (E, 3)
        speed_dt = np.sqrt(np.einsum("ij,ij->i", w_full, w_full))
        use_acc = v_known & (rho_acc + 0.5 * speed_dt < rho_pos)
        return {
            "m": mixed[:, :3],
            "w": w_full * use_acc[:, None],
            "rho": np.where(use_acc, rho_acc, rho_pos),
            "rho_pos": rho_pos,
            "degraded": degraded,
            "velocity_known": v_known,
            "velocity": velocity,
        }

    def volumes(self, estimate: HumanEstimate, now_s: float, horizon_s: float) -> SweptVolumes:
        """One capsule per body part containing the part over ``[stamp_s, now_s + horizon_s]``.

        Raises ``InvalidEstimate`` for non-finite positions or confidences, non-finite times, a
        negative horizon, or an estimate stamped after ``now_s``.
        """
        self._validate(estimate, now_s, horizon_s)
        dt = (float(now_s) - estimate.stamp_s) + float(horizon_s)
        p = len(self.parts)
        if not np.isfinite(estimate.velocity_world_mps).any():
            # no velocity, so no endpoint has the acceleration model: every part is its
            # position-only capsule (the general construction below degenerates to it; tested equal)
            prm = self.params
            a, b, radius = _position_only_capsules(
                estimate.keypoints_world_m, (estimate.confidence < prm.min_confidence) | estimate.occluded,
                self._W, self._thickness_m, prm.position_uncertainty_m, prm.degraded_extra_m,
                prm.v_max_mps * dt,
            )  # fmt: skip
            unknown = np.zeros(p, dtype=bool)
            return self._swept(estimate, a, b, radius, np.zeros((p, 3)), unknown, now_s, horizon_s)
        e = self.endpoint_radii(estimate, dt)
        m, w, rho, rho_pos = e["m"], e["w"], e["rho"], e["rho_pos"]
        mp, md, wp, wd = m[:p], m[p:], w[:p], w[p:]
        r_pos = self._thickness_m + np.maximum(rho_pos[:p], rho_pos[p:])
        if not e["velocity_known"].any():
            # no endpoint has the acceleration model: every part is its position-only capsule
            # (the candidates below would all degenerate to it; tested equal)
            return self._swept(
                estimate, mp, md, r_pos, np.zeros((p, 3)), np.zeros(p, dtype=bool), now_s, horizon_s
            )
        # Vertices of the centre-path quadrilateral (P, 4, 3) and four candidate axes (P, 4, 3) x 2:
        # the time-midline, the motion axis through the part's middle, and the two diagonals.
        verts = np.empty((p, 4, 3))
        verts[:, 0], verts[:, 1], verts[:, 2], verts[:, 3] = mp, md, mp + wp, md + wd
        mid = 0.5 * (mp + md)
        cand_a = np.empty((p, 4, 3))
        cand_b = np.empty((p, 4, 3))
        cand_a[:, 0], cand_b[:, 0] = mp + 0.5 * wp, md + 0.5 * wd
        cand_a[:, 1], cand_b[:, 1] = mid, mid + 0.5 * (wp + wd)
        cand_a[:, 2], cand_b[:, 2] = mp, verts[:, 3]
        cand_a[:, 3], cand_b[:, 3] = md, verts[:, 2]
        spread = _max_vertex_distance(verts, cand_a, cand_b)  # (P, 4)
        best = np.argmin(spread, axis=1)
        rows = np.arange(p)
        a_acc, b_acc = cand_a[rows, best], cand_b[rows, best]
        r_acc = self._thickness_m + np.maximum(rho[:p], rho[p:]) + spread[rows, best]
        r_pos = self._thickness_m + np.maximum(rho_pos[:p], rho_pos[p:])
        ab_acc, ab_pos = b_acc - a_acc, md - mp
        vol_acc = capsule_volume_m3(r_acc, np.sqrt(np.einsum("ij,ij->i", ab_acc, ab_acc)))
        vol_pos = capsule_volume_m3(r_pos, np.sqrt(np.einsum("ij,ij->i", ab_pos, ab_pos)))
        take_acc = (vol_acc < vol_pos) & (r_acc <= r_pos)  # never a larger radius than position-only
        a = np.where(take_acc[:, None], a_acc, mp)
        b = np.where(take_acc[:, None], b_acc, md)
        radius = np.where(take_acc, r_acc, r_pos)
        known = e["velocity_known"][:p] & e["velocity_known"][p:]
        velocity = 0.5 * (e["velocity"][:p] + e["velocity"][p:]) * known[:, None]
        return self._swept(estimate, a, b, radius, velocity, known, now_s, horizon_s)

    def _swept(self, estimate, a, b, radius, velocity, known, now_s, horizon_s) -> SweptVolumes:
        return SweptVolumes(
            a_world_m=readonly(a),
            b_world_m=readonly(b),
            radius_m=readonly(radius),
            track_id=readonly(np.full(len(radius), estimate.track_id, dtype=np.int64)),
            part=self._names,
            velocity_world_mps=readonly(velocity),
            velocity_known=readonly(known),
            stamp_s=estimate.stamp_s,
            now_s=float(now_s),
            horizon_s=float(horizon_s),
        )

    def volumes_of(self, estimates: list[HumanEstimate], now_s: float, horizon_s: float) -> SweptVolumes:
        """Volumes of several people in one set (``SweptVolumes.empty`` for none)."""
        if not estimates:
            return SweptVolumes.empty(now_s, horizon_s)
        return SweptVolumes.concat([self.volumes(est, now_s, horizon_s) for est in estimates])
