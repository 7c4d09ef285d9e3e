"""Pinhole projection of keypoints and body capsules into a camera image.

Conventions (the dataset contract): the camera frame is OpenCV (x right, y down, z forward) [m];
``T_world_camera`` (4, 4) maps camera points to the world; ``u = fx X / Z + cx``,
``v = fy Y / Z + cy`` [px] with pixel centres at integer coordinates, so the image spans
``[-0.5, W - 0.5] x [-0.5, H - 0.5]`` in (u, v).

Capsule silhouettes: a capsule is the convex hull of its two end balls and ``X / Z`` is
quasi-linear in front of the camera, so the extreme image coordinates of a capsule are those of
its end balls; a ball's extent has a closed form (tangent planes through the camera centre). This
gives exact silhouette boxes (the head box) without rendering, and ``capsule_mask`` samples the
silhouette at every pixel centre by ray-capsule distance: the exact amodal mask of the mannequin,
which is made of capsules only, in both the rendering and the keypoints-only mode.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "ball_extents",
    "camera_points",
    "capsule_boxes",
    "capsule_mask",
    "pixel_rays",
    "project",
    "union_box",
]


def camera_points(T_world_camera: np.ndarray, points_world_m: np.ndarray) -> np.ndarray:
    """(N, 3) points in the OpenCV camera frame [m] from world points (N, 3)."""
    T = np.asarray(T_world_camera, dtype=float)
    p = np.asarray(points_world_m, dtype=float).reshape(-1, 3)
    return (p - T[:3, 3]) @ T[:3, :3]


def project(K: np.ndarray, points_camera_m: np.ndarray) -> np.ndarray:
    """(N, 2) pixel coordinates (u, v) of camera-frame points (N, 3) (z > 0 for a meaningful value)."""
    p = np.asarray(points_camera_m, dtype=float).reshape(-1, 3)
    K = np.asarray(K, dtype=float)
    z = p[:, 2]
    u = K[0, 0] * p[:, 0] / z + K[0, 1] * p[:, 1] / z + K[0, 2]
    v = K[1, 1] * p[:, 1] / z + K[1, 2]
    return np.stack([u, v], axis=1)


def _tangent_ratios(c_lat: np.ndarray, c_z: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Min and max of lateral / z over balls (centre lateral ``c_lat``, depth ``c_z``, radius ``r``).

    The planes ``lateral = t z`` tangent to the ball satisfy ``(c_lat - t c_z)^2 = r^2 (1 + t^2)``.
    Requires ``c_z > r`` (ball in front of the camera).
    """
    a = c_z * c_z - r * r
    disc = np.sqrt(np.maximum(c_lat * c_lat + a, 0.0))
    return (c_lat * c_z - r * disc) / a, (c_lat * c_z + r * disc) / a


def ball_extents(K: np.ndarray, centers_camera_m: np.ndarray, radii_m: np.ndarray) -> np.ndarray:
    """(N, 4) image boxes ``[u0, v0, u1, v1]`` [px] of balls (N, 3) [m, camera frame], radii (N,).

    A ball not entirely in front of the camera (``z <= r``) gets an infinite box.
    """
    c = np.asarray(centers_camera_m, dtype=float).reshape(-1, 3)
    r = np.broadcast_to(np.asarray(radii_m, dtype=float), (c.shape[0],))
    K = np.asarray(K, dtype=float)
    out = np.empty((c.shape[0], 4))
    front = c[:, 2] > r * (1.0 + 1e-9)
    out[~front] = (-np.inf, -np.inf, np.inf, np.inf)
    cf, rf = c[front], r[front]
    x0, x1 = _tangent_ratios(cf[:, 0], cf[:, 2], rf)
    y0, y1 = _tangent_ratios(cf[:, 1], cf[:, 2], rf)
    out[front] = np.stack(
        [K[0, 0] * x0 + K[0, 2], K[1, 1] * y0 + K[1, 2], K[0, 0] * x1 + K[0, 2], K[1, 1] * y1 + K[1, 2]],
        axis=1,
    )
    return out


def capsule_boxes(K: np.ndarray, segments_camera_m: np.ndarray, radii_m: np.ndarray) -> np.ndarray:
    """(P, 4) silhouette boxes ``[u0, v0, u1, v1]`` [px] of capsules (P, 2, 3) [m, camera], radii (P,)."""
    seg = np.asarray(segments_camera_m, dtype=float).reshape(-1, 2, 3)
    r = np.asarray(radii_m, dtype=float).reshape(-1)
    ends = ball_extents(K, seg.reshape(-1, 3), np.repeat(r, 2)).reshape(-1, 2, 4)
    return np.concatenate([ends[:, :, :2].min(axis=1), ends[:, :, 2:].max(axis=1)], axis=1)


def union_box(boxes: np.ndarray) -> np.ndarray:
    """(4,) the box ``[u0, v0, u1, v1]`` enclosing boxes (N, 4)."""
    b = np.asarray(boxes, dtype=float).reshape(-1, 4)
    return np.concatenate([b[:, :2].min(axis=0), b[:, 2:].max(axis=0)])


def pixel_rays(K: np.ndarray, width: int, height: int) -> np.ndarray:
    """(H, W, 3) unit ray directions [camera frame] through every pixel centre."""
    K = np.asarray(K, dtype=float)
    u = (np.arange(width, dtype=float) - K[0, 2]) / K[0, 0]
    v = (np.arange(height, dtype=float) - K[1, 2]) / K[1, 1]
    rays = np.empty((height, width, 3))
    rays[..., 0] = u[None, :]
    rays[..., 1] = v[:, None]
    rays[..., 2] = 1.0
    rays /= np.linalg.norm(rays, axis=-1, keepdims=True)
    return rays


def capsule_mask(
    K: np.ndarray, rays: np.ndarray, segments_camera_m: np.ndarray, radii_m: np.ndarray
) -> np.ndarray:
    """(H, W) bool: pixels whose centre ray hits any capsule (the camera outside every capsule).

    ``rays`` are ``pixel_rays(K, W, H)``. A ray (the line through the camera centre and the pixel
    centre) hits a capsule when its distance to the capsule's segment is at most the radius, at
    the segment point closest to the ray, in front of the camera; each capsule is tested only over
    the pixels of its silhouette box. This is the exact amodal mask of a capsule body sampled at
    pixel centres, the rasteriser's coverage rule (a rendered capsule, a polygon inscribed in the
    true surface, covers a subset of it).
    """
    height, width = rays.shape[:2]
    seg = np.asarray(segments_camera_m, dtype=float).reshape(-1, 2, 3)
    r = np.asarray(radii_m, dtype=float).reshape(-1)
    boxes = capsule_boxes(K, seg, r)
    # a capsule reaching behind the camera plane has an unbounded silhouette box: test the whole image
    boxes = np.where(np.isfinite(boxes), boxes, np.array([-1.0, -1.0, width, height]))
    mask = np.zeros((height, width), dtype=bool)
    for (a, b), radius, box in zip(seg, r, boxes, strict=True):
        c0, r0 = max(0, int(np.ceil(box[0]))), max(0, int(np.ceil(box[1])))
        c1, r1 = min(width - 1, int(np.floor(box[2]))), min(height - 1, int(np.floor(box[3])))
        if c1 < c0 or r1 < r0:
            continue
        d = rays[r0 : r1 + 1, c0 : c1 + 1]  # (h, w, 3)
        e = b - a
        da, de = d @ a, d @ e  # (h, w): a and e along the ray
        # squared norms and dot product of the parts of a and e orthogonal to the ray
        aa = float(a @ a) - da * da
        ae = float(a @ e) - da * de
        ee = np.maximum(float(e @ e) - de * de, 1e-18)
        t = np.clip(-ae / ee, 0.0, 1.0)  # closest segment point to the ray
        dist2 = aa + t * (2.0 * ae + t * ee)
        mask[r0 : r1 + 1, c0 : c1 + 1] |= (dist2 <= radius * radius) & (da + t * de > 0.0)
    return mask
