"""A window's camera calibration, for the temporal half to place recovered joints in the robot base frame.

The OATT recovers each joint as normalised image coordinates ``(u_n, v_n)`` (``agorp.model.coordinates``)
and camera depth ``z`` [m]. With the intrinsics expressed in normalised coordinates,
``K_n = S K`` where ``S = [[1/W, 0, 0.5/W], [0, 1/H, 0.5/H], [0, 0, 1]]`` (the same affine map as
``px_to_norm``), the camera-frame point (OpenCV: x right, y down, z forward) is
``X = z K_n^-1 (u_n, v_n, 1)`` (zero skew, as ``agorp.runtime.calibration`` requires), and
``T_base_camera`` (4x4) carries it into the robot base frame (z up; in the dataset and the cell the
world origin is the robot base, ``panda_link0``). Per frame, so a camera that moves with the robot
is handled. The intrinsics alone also give the canonical-camera zoom (:func:`canonical_zoom`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch

__all__ = ["CameraWindow", "camera_window", "canonical_zoom", "joints_in_base"]


class CameraWindow(NamedTuple):
    """Per-frame calibration of a (B, T) window.

    Attributes:
        K_norm: (B, T, 3, 3) intrinsics in normalised image coordinates.
        T_base_camera: (B, T, 4, 4) camera pose in the robot base frame [m]; None where only the
            intrinsics are known (enough for :func:`canonical_zoom`, not for :func:`joints_in_base`).
    """

    K_norm: torch.Tensor
    T_base_camera: torch.Tensor | None

    def to(self, device: torch.device | str) -> CameraWindow:
        """The same window on ``device``."""
        return CameraWindow(
            self.K_norm.to(device), None if self.T_base_camera is None else self.T_base_camera.to(device)
        )


def camera_window(
    K_px: torch.Tensor | np.ndarray,
    T_base_camera: torch.Tensor | np.ndarray | None,
    image_size: tuple[int, int],
) -> CameraWindow:
    """(..., 3, 3) pixel intrinsics of an ``image_size = (H, W)`` image and (..., 4, 4) poses (or
    None) -> :class:`CameraWindow` (float32; leading dimensions as given, e.g. (B, T))."""

    def tensor(x: torch.Tensor | np.ndarray) -> torch.Tensor:
        return torch.from_numpy(np.array(x, dtype=np.float64)) if isinstance(x, np.ndarray) else x.double()

    K = tensor(K_px)
    h, w = image_size
    S = K.new_tensor([[1.0 / w, 0.0, 0.5 / w], [0.0, 1.0 / h, 0.5 / h], [0.0, 0.0, 1.0]])
    T = None if T_base_camera is None else tensor(T_base_camera).float()
    return CameraWindow((S @ K).float(), T)


def canonical_zoom(camera: CameraWindow, canonical_focal: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Scale (B, T, 1, 1) and centre (B, T, 1, 2) of the zoom that shows each frame as a camera of
    focal length ``fy = canonical_focal * H`` would: ``uv' = c + (uv - c) s`` in normalised
    coordinates, ``c`` the principal point, ``s = canonical_focal / (fy / H)``. A pinhole image
    under a change of focal length is exactly this scaling (same rays, same depths)."""
    K = camera.K_norm
    scale = canonical_focal / K[..., 1, 1]
    centre = torch.stack([K[..., 0, 2], K[..., 1, 2]], dim=-1)
    return scale[..., None, None], centre[..., None, :]


def joints_in_base(uv_norm: torch.Tensor, depth_m: torch.Tensor, camera: CameraWindow) -> torch.Tensor:
    """(B, T, K, 2) normalised coordinates and (B, T, K) camera z [m] -> (B, T, K, 3) points in the
    robot base frame [m]."""
    if camera.T_base_camera is None:
        raise ValueError("joints_in_base: the window's camera poses (T_base_camera) are not known")
    K = camera.K_norm
    fx, fy = K[..., 0, 0, None], K[..., 1, 1, None]
    cx, cy = K[..., 0, 2, None], K[..., 1, 2, None]
    x = (uv_norm[..., 0] - cx) / fx * depth_m
    y = (uv_norm[..., 1] - cy) / fy * depth_m
    points = torch.stack([x, y, depth_m], dim=-1)  # (B, T, K, 3) camera frame
    R, t = camera.T_base_camera[..., :3, :3], camera.T_base_camera[..., :3, 3]
    return points @ R.transpose(-1, -2) + t[..., None, :]
