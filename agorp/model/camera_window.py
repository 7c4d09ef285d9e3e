"""A window's camera calibration, for the temporal half to place recovered joints in the robot base frame.

The OATT recovers each joint as normalised image coordinates ``(u_n, v_n)`` (``agorp.model.coordinates``)
and camera depth ``z`` [m]. With the intrinsics expressed in normalised coordinates,
``K_n = S K`` where ``S = [[1/W, 0, 0.5/W], [0, 1/H, 0.5/H], [0, 0, 1]]`` (the same affine map as
``px_to_norm``), the camera-frame point is ``X = z K_n^-1 (u_n, v_n, 1)`` (zero skew, as
``agorp.runtime.calibration`` requires) (OpenCV: x right, y
down, z forward), and ``T_base_camera`` (4x4) carries it into the robot base frame (z up; in the
dataset and the cell the world origin is the robot base, ``panda_link0``). Per frame, so a camera
that moves with the robot is handled.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch

__all__ = ["CameraWindow", "camera_window", "joints_in_base"]


class CameraWindow(NamedTuple):
    """Per-frame calibration of a (B, T) window.

    Attributes:
        K_norm: (B, T, 3, 3) intrinsics in normalised image coordinates.
        T_base_camera: (B, T, 4, 4) camera pose in the robot base frame [m].
    """

    K_norm: torch.Tensor
    T_base_camera: torch.Tensor


def camera_window(
    K_px: torch.Tensor | np.ndarray, T_base_camera: torch.Tensor | np.ndarray, image_size: tuple[int, int]
) -> CameraWindow:
    """(..., 3, 3) pixel intrinsics of an ``image_size = (H, W)`` image and (..., 4, 4) poses ->
    :class:`CameraWindow` (float32; leading dimensions as given, e.g. (B, T))."""
    K = torch.as_tensor(K_px).double()
    T = torch.as_tensor(T_base_camera).double()
    h, w = image_size
    S = K.new_tensor([[1.0 / w, 0.0, 0.5 / w], [0.0, 1.0 / h, 0.5 / h], [0.0, 0.0, 1.0]])
    return CameraWindow((S @ K).float(), T.float())


def joints_in_base(uv_norm: torch.Tensor, depth_m: torch.Tensor, camera: CameraWindow) -> torch.Tensor:
    """(B, T, K, 2) normalised coordinates and (B, T, K) camera z [m] -> (B, T, K, 3) points in the
    robot base frame [m]."""
    K = camera.K_norm
    fx, fy = K[..., 0, 0, None], K[..., 1, 1, None]
    cx, cy = K[..., 0, 2, None], K[..., 1, 2, None]
    x = (uv_norm[..., 0] - cx) / fx * depth_m
    y = (uv_norm[..., 1] - cy) / fy * depth_m
    points = torch.stack([x, y, depth_m], dim=-1)  # (B, T, K, 3) camera frame
    R, t = camera.T_base_camera[..., :3, :3], camera.T_base_camera[..., :3, 3]
    return points @ R.transpose(-1, -2) + t[..., None, :]
