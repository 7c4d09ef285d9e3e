"""The depth camera's measurement for the recovered joints, where it sees the person.

The OATT regresses each joint's camera depth, for a kept joint as a residual on the depth
measured at its peak. Out of its training cameras that residual is not small: through the cells'
75 deg cameras it put kept joints 1-2 m behind the person (``agorp.perception.frame_check``).
The sensor measures those joints; this module uses the measurement wherever it belongs to the
person, and the person's measured depth elsewhere:

1. *Candidates*: joints the OATT kept, with a valid measured depth and an occlusion probability
   under ``max_occlusion`` (a peak on an occluder in front measures the occluder); if fewer than
   ``min_joints`` pass, every kept joint with a valid depth (on another camera the occlusion head
   can be unsure of the whole person).
2. *The person's depth* ``z_p``: the weighted mode of the candidates' depths plus
   ``surface_offset_m`` (the camera sees the skin, the keypoint is the joint centre behind it):
   the median of the cluster (candidates within ``cluster_m`` of one of them) of the largest
   weight, each candidate weighing 1 - its occlusion probability, twice that on the torso
   (shoulders and hips). A median of all candidates would follow the background whenever half of
   the peaks fall beside a thin person.
3. *Measured joints*: candidates within ``body_half_depth_m`` of ``z_p``; their depth is the
   measurement plus the offset. A candidate farther away measures the background behind an edge
   or an occluder.
4. *Every other joint* (masked by the OATT, occluded, or not measured): ``z_p`` plus the OATT's
   depth of that joint relative to its measured joints' median, clipped to ``max_relative_m``
   (the body's shape from the model, its distance from the sensor). For the knees and ankles,
   where the camera's pose is known (``T_world_camera``), two priors of a standing or walking
   person replace that: their depth is where their pixel's ray meets the horizontal plane at
   their height above the floor (:data:`FLOOR_HEIGHT_M`, ``floor_z_m``; :func:`floor_plane_depths`),
   and the clip is centred on the relative depth an upright body gives them: a joint at height h
   above the torso centre (:data:`UPRIGHT_HEIGHT_M`) lies h x up_z deeper than it, up_z the
   world's up along the camera's axis (< 0 looking down). From the cells' cameras, 32 deg down, a
   standing person's ankles lie about 0.6 m deeper than their measured upper body, past a clip at
   0 +- 0.3 m (the legs of a person behind the robot's table were placed 0.4 m toward the
   camera). The clip bounds the floor prior's error for a person kneeling or on a step. The legs
   only: the heights of the wrists (reaching) and hips (bending) vary, and these priors there
   made the validation errors worse (README). Where the ray does not descend to the plane, the
   OATT's relative depth is clipped around the upright one; without a pose, around 0.

With fewer than ``min_joints`` candidates or fewer than 2 measured joints, the OATT's depth
stands (nothing reliable to fuse). All depths are camera z [m], OpenCV frame.

:func:`distrust_implausible_bones` then looks at the skeleton in 3-D: while a bone is outside
``agorp.estimate.BONE_LENGTH_RANGE_M``, one of its joints is *distrusted* (an unmeasured one
before a measured one, then the one in most such bones, then the one farthest in depth from the
person) and placed at the person's depth on its pixel's ray. The caller reports a distrusted
joint as occluded with confidence 0, so the loop treats it as a degraded joint instead of
stopping on a skeleton the model got wrong in depth.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated

import numpy as np
from pydantic import Field

from agorp.errors import invalid_input
from agorp.estimate import BONE_LENGTH_RANGE_M, NUM_KEYPOINTS, SKELETON_BONES, TORSO_JOINTS
from robots.config_model import PositiveFraction, config_model
from robots.human.floor import FLOOR_Z_M

__all__ = [
    "DEFAULT_FUSION",
    "FLOOR_HEIGHT_M",
    "UPRIGHT_HEIGHT_M",
    "DepthFusion",
    "FusedDepth",
    "distrust_implausible_bones",
    "floor_plane_depths",
    "fuse_depth",
    "fuse_window",
]


_SubMetre = Annotated[float, Field(ge=0.0, lt=1.0, allow_inf_nan=False)]  # [0, 1) m

# each COCO joint's height above the torso centre (the mean of shoulders and hips) [m, world up]:
# medians over every fifth training frame of img16k (seed 7, 2,560 frames; 10th-90th percentile
# within 0.07 m but for the wrists, -0.34 to -0.06, and the ankles, -1.19 to -0.96)
UPRIGHT_HEIGHT_M = np.array(
    [
        0.41,
        0.44,
        0.44,
        0.44,
        0.44,
        0.25,
        0.25,
        -0.07,
        -0.07,
        -0.3,
        -0.29,
        -0.25,
        -0.25,
        -0.66,
        -0.66,
        -1.07,
        -1.07,
    ]
)


# the knees' and ankles' height above the floor of a standing or walking person [m]: medians over
# img16k's training frames (ankles 0.069, 5th-95th percentile 0.060-0.079; knees 0.48, 0.43-0.55);
# NaN for the joints whose height varies with reaching and bending
FLOOR_HEIGHT_M = np.full(NUM_KEYPOINTS, np.nan)
FLOOR_HEIGHT_M[[13, 14]] = 0.48
FLOOR_HEIGHT_M[[15, 16]] = 0.07
_LEGS = np.isfinite(FLOOR_HEIGHT_M)


@config_model(invalid_input)
class DepthFusion:
    """Parameters (module docstring). ``surface_offset_m``, ``max_occlusion`` and ``cluster_m``
    were chosen on the validation split of a 55-80 deg camera set (README, "The loop on AGORP").

    Bounds: ``surface_offset_m``, ``max_relative_m``, ``cluster_m`` in [0, 1) m,
    ``body_half_depth_m`` in (0, 1.5] m, ``max_occlusion`` in (0, 1], ``min_joints`` in 2..17.
    ``floor_z_m``: the floor's height in the frame of the camera poses (the robot base) [m], where
    people stand; None: no floor prior for the legs."""

    surface_offset_m: _SubMetre = 0.06
    max_occlusion: PositiveFraction = 0.3
    body_half_depth_m: Annotated[float, Field(gt=0.0, le=1.5, allow_inf_nan=False)] = 0.5
    max_relative_m: _SubMetre = 0.3
    min_joints: Annotated[int, Field(ge=2, le=NUM_KEYPOINTS)] = 3
    cluster_m: _SubMetre = 0.2
    floor_z_m: Annotated[float, Field(allow_inf_nan=False)] | None = FLOOR_Z_M


DEFAULT_FUSION = DepthFusion()


@dataclass(frozen=True)
class FusedDepth:
    """``depth_m`` (..., 17) fused camera z [m]; ``measured`` (..., 17) True where it is the
    sensor's own measurement; ``person_depth_m`` (...,) the person's depth z_p, NaN where the
    OATT's depth stood."""

    depth_m: np.ndarray
    measured: np.ndarray
    person_depth_m: np.ndarray


def _person_depth(surface: np.ndarray, weight: np.ndarray, cluster_m: float) -> float:
    """The weighted mode of the candidates' surface depths: the median of the largest-weight
    cluster (members within ``cluster_m`` of one candidate)."""
    near = np.abs(surface[:, None] - surface[None]) <= cluster_m
    best = int(np.argmax(near.astype(np.float64) @ weight))
    return float(np.median(surface[near[best]]))


def _fuse_frame(
    recovered: np.ndarray,
    kept: np.ndarray,
    measured: np.ndarray,
    occlusion: np.ndarray,
    p: DepthFusion,
    up_z: float = 0.0,
    floor_depth: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, float]:
    valid = kept & np.isfinite(measured) & (measured > 0.0)
    candidate = valid & (occlusion < p.max_occlusion)
    if np.count_nonzero(candidate) < p.min_joints:
        candidate = valid  # the occlusion head unsure everywhere (another camera): weights only
    if np.count_nonzero(candidate) < p.min_joints:
        return recovered, np.zeros(len(recovered), dtype=bool), np.nan
    surface = measured + p.surface_offset_m
    idx = np.flatnonzero(candidate)
    weight = (1.0 - np.clip(occlusion[idx], 0.0, 1.0)) * np.where(np.isin(idx, TORSO_JOINTS), 2.0, 1.0)
    person = _person_depth(surface[idx], weight + 1e-9, p.cluster_m)
    on_person = candidate & (np.abs(surface - person) <= p.body_half_depth_m)
    if np.count_nonzero(on_person) < 2:
        return recovered, np.zeros(len(recovered), dtype=bool), np.nan
    upright = np.where(_LEGS, (UPRIGHT_HEIGHT_M - np.median(UPRIGHT_HEIGHT_M[on_person])) * up_z, 0.0)
    relative = recovered - np.median(recovered[on_person])
    if floor_depth is not None:
        relative = np.where(np.isfinite(floor_depth), floor_depth - person, relative)
    relative = np.clip(relative, upright - p.max_relative_m, upright + p.max_relative_m)
    depth = np.where(on_person, surface, person + relative)
    return depth, on_person, person


def fuse_depth(
    recovered_m: np.ndarray,
    kept: np.ndarray,
    measured_m: np.ndarray,
    occlusion: np.ndarray,
    params: DepthFusion = DEFAULT_FUSION,
    up_camera: np.ndarray | None = None,
    floor_depth_m: np.ndarray | None = None,
) -> FusedDepth:
    """Fuse (..., 17) recovered depths with the depths measured at the peaks (0 = invalid), given
    the OATT's keep decision and the occlusion probability at each peak, the world's up
    direction in the camera frame, (3,) or (..., 3) (None: unknown), and the (..., 17) depths at
    which the joints' rays meet their floor-height planes (:func:`floor_plane_depths`; NaN or None:
    none) (module docstring)."""
    recovered = np.asarray(recovered_m, dtype=np.float64)
    shape = recovered.shape
    flat = [np.asarray(a).reshape(-1, shape[-1]) for a in (recovered, kept, measured_m, occlusion)]
    up_z = np.zeros(len(flat[0]))
    if up_camera is not None:
        up_z = np.broadcast_to(np.asarray(up_camera, dtype=np.float64), (*shape[:-1], 3)).reshape(-1, 3)[:, 2]
    floor = None
    if floor_depth_m is not None:
        floor = np.asarray(floor_depth_m, dtype=np.float64).reshape(-1, shape[-1])
    depth = np.empty_like(flat[0])
    on_person = np.zeros(flat[0].shape, dtype=bool)
    person = np.full(len(depth), np.nan)
    for i, (z, k, m, o) in enumerate(zip(*flat, strict=True)):
        depth[i], on_person[i], person[i] = _fuse_frame(
            z,
            k.astype(bool),
            m.astype(np.float64),
            o.astype(np.float64),
            params,
            float(up_z[i]),
            None if floor is None else floor[i],
        )
    return FusedDepth(depth.reshape(shape), on_person.reshape(shape), person.reshape(shape[:-1]))


def distrust_implausible_bones(
    uv_px: np.ndarray, depth_m: np.ndarray, K: np.ndarray, measured: np.ndarray, person_depth_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """One frame's (17, 2) pixels, (17,) camera z [m] (NaN / <= 0: no depth) and (3, 3) camera
    matrix: returns the depths with distrusted joints moved to ``person_depth_m`` (where it is
    finite) and the (17,) distrusted mask (module docstring)."""
    depth = np.asarray(depth_m, dtype=np.float64).copy()
    rays = np.linalg.solve(np.asarray(K, dtype=np.float64), np.c_[uv_px, np.ones(len(depth))].T).T
    rays /= rays[:, 2:3]  # z = 1: a point at depth z is ray * z
    trusted = np.isfinite(depth) & (depth > 0.0)
    distrusted = np.zeros(len(depth), dtype=bool)
    reference = (
        person_depth_m
        if np.isfinite(person_depth_m)
        else float(np.median(depth[trusted] if trusted.any() else [np.nan]))
    )
    lo, hi = BONE_LENGTH_RANGE_M
    while True:
        points = rays * depth[:, None]
        bad = np.zeros(len(depth), dtype=np.int64)
        for a, b in SKELETON_BONES:
            if trusted[a] and trusted[b] and not lo <= np.linalg.norm(points[a] - points[b]) <= hi:
                bad[a] += 1
                bad[b] += 1
        if not bad.any():
            return depth, distrusted
        candidates = np.flatnonzero(bad)
        key = [
            (not measured[j], bad[j], abs(depth[j] - reference) if np.isfinite(reference) else 0.0)
            for j in candidates
        ]
        j = int(candidates[max(range(len(candidates)), key=key.__getitem__)])
        trusted[j], distrusted[j] = False, True
        if np.isfinite(person_depth_m):
            depth[j] = person_depth_m


def floor_plane_depths(
    uv_px: np.ndarray, K: np.ndarray, T_world_camera: np.ndarray, plane_z_m: np.ndarray
) -> np.ndarray:
    """(T, 17, 2) pixels, (T, 3, 3) camera matrices, (T, 4, 4) camera poses and (17,) world
    heights [m] -> the (T, 17) camera z [m] at which each pixel's ray meets the horizontal plane
    at its joint's height; NaN where the ray does not descend to it (or the height is NaN)."""
    uv = np.asarray(uv_px, dtype=np.float64)
    pixels = np.concatenate([uv, np.ones((*uv.shape[:-1], 1))], axis=-1)
    rays = np.linalg.solve(K[:, None], pixels[..., None])[..., 0]
    rays /= rays[..., 2:3]  # z = 1: the point at camera depth z is ray * z
    descent = np.einsum("tj,tkj->tk", T_world_camera[:, 2, :3], rays)  # world z per metre of depth
    drop = plane_z_m[None, :] - T_world_camera[:, 2, 3][:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        z = drop / descent
    return np.where((descent < -1e-6) & (z > 0.0), z, np.nan)


def fuse_window(
    uv_px: np.ndarray,
    recovered_m: np.ndarray,
    kept: np.ndarray,
    measured_m: np.ndarray,
    occlusion: np.ndarray,
    K: np.ndarray,
    params: DepthFusion = DEFAULT_FUSION,
    T_world_camera: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A window of T frames: (T, 17, 2) recovered pixels, (T, 17) recovered depths, keep
    decisions, measured depths and occlusion probabilities, (3, 3) or (T, 3, 3) camera matrices
    and (4, 4) or (T, 4, 4) camera poses (None: unknown, no prior for the legs) -> the (T, 17) fused
    depths [m], the (T, 17) distrusted mask and the (T, 17) mask of joints at the sensor's own
    measurement (not distrusted) (module docstring)."""
    Ks = np.broadcast_to(np.asarray(K, dtype=np.float64), (np.shape(recovered_m)[0], 3, 3))
    up = floor = None
    if T_world_camera is not None:
        T = np.broadcast_to(np.asarray(T_world_camera, dtype=np.float64), (len(Ks), 4, 4))
        up = T[:, 2, :3]  # R^T (0, 0, 1): world up in the camera frame
        if params.floor_z_m is not None:
            floor = floor_plane_depths(uv_px, Ks, T, params.floor_z_m + FLOOR_HEIGHT_M)
    fused = fuse_depth(recovered_m, kept, measured_m, occlusion, params, up, floor)
    depth, distrusted = np.empty_like(fused.depth_m), np.zeros(fused.depth_m.shape, dtype=bool)
    for t in range(len(depth)):
        depth[t], distrusted[t] = distrust_implausible_bones(
            uv_px[t], fused.depth_m[t], Ks[t], fused.measured[t], float(fused.person_depth_m[t])
        )
    return depth, distrusted, fused.measured & ~distrusted
