"""Camera calibration for the runtime: intrinsics ``K`` and the camera pose ``T_world_camera``.

Conventions (``shared/DESIGN.md``): the camera frame is OpenCV's (x right, y down, z forward [m]);
``T_world_camera`` (4x4) maps camera-frame points to the world frame (z up, origin at the robot
base): ``p_world = R p_camera + t``. Pixel coordinates have pixel centres at integers, so a
pixel ``(u, v)`` at camera depth ``z`` [m] back-projects to ``X = (u - cx) z / fx``,
``Y = (v - cy) z / fy``, ``Z = z`` (the dataset projects with ``u = fx X / Z + cx``).

Validation (:meth:`CameraCalibration.checked`, where a calibration comes from outside: a
user's ``K`` and pose): ``K`` is 3x3, finite, ``fx, fy > 0``, zero skew, last row ``(0, 0, 1)``;
``T_world_camera`` is 4x4, finite, last row ``(0, 0, 0, 1)``, and its rotation is orthonormal with
determinant +1 within ``RIGID_TOLERANCE`` (a scale, shear or reflection is not a camera pose).
Anything else raises :class:`~agorp.errors.AgorpInputError` naming the field. The plain
constructor checks nothing: it is for the per-frame calibration of a camera the simulator renders
(a robot-mounted camera moves every frame), whose ``K`` and pose are float64 (3, 3) and (4, 4)
arrays by construction.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agorp.errors import AgorpInputError

__all__ = ["CameraCalibration"]

RIGID_TOLERANCE = 1e-6  # max |R^T R - I| entry and |det R - 1| accepted for a rotation


def _matrix(owner: str, name: str, value, shape: tuple[int, int]) -> np.ndarray:
    try:
        array = np.array(value, dtype=np.float64, copy=True)
    except (TypeError, ValueError) as e:
        raise AgorpInputError(f"{owner}: {name} is not a numeric array ({e})") from e
    if array.shape != shape:
        raise AgorpInputError(f"{owner}: {name} must have shape {shape}, got {array.shape}")
    bad = np.argwhere(~np.isfinite(array))
    if bad.size:
        i, j = bad[0]
        raise AgorpInputError(f"{owner}: {name}[{i}, {j}] = {array[i, j]!r}: must be finite")
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class CameraCalibration:
    """Intrinsics and extrinsics of one camera (validated by :meth:`checked`, module docstring).

    Attributes:
        K: (3, 3) camera matrix of the image the pixel coordinates refer to [px].
        T_world_camera: (4, 4) rigid transform from the camera frame to the world frame [m].
        owner: who the calibration belongs to, used in error messages.
    """

    K: np.ndarray
    T_world_camera: np.ndarray
    owner: str = "calibration"

    @classmethod
    def checked(cls, K, T_world_camera, owner: str = "calibration") -> CameraCalibration:
        """The calibration of ``K`` and ``T_world_camera`` (any array-likes), checked as the module
        docstring says and stored as read-only float64 copies.

        Raises:
            AgorpInputError: naming ``owner`` and the field.
        """
        K = _matrix(owner, "camera_K", K, (3, 3))
        T = _matrix(owner, "T_world_camera", T_world_camera, (4, 4))
        if not (K[0, 0] > 0.0 and K[1, 1] > 0.0):
            raise AgorpInputError(f"{owner}: camera_K fx = {K[0, 0]!r}, fy = {K[1, 1]!r}: must be positive")
        if K[0, 1] != 0.0:
            raise AgorpInputError(f"{owner}: camera_K[0, 1] (skew) = {K[0, 1]!r}: must be 0")
        if not np.array_equal(K[1:, 0], [0.0, 0.0]) or not np.array_equal(K[2], [0.0, 0.0, 1.0]):
            raise AgorpInputError(
                f"{owner}: camera_K = {K.tolist()}: must be [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]"
            )
        if np.abs(T[3] - [0.0, 0.0, 0.0, 1.0]).max() > RIGID_TOLERANCE:
            raise AgorpInputError(f"{owner}: T_world_camera last row = {T[3].tolist()}: must be [0, 0, 0, 1]")
        R = T[:3, :3]
        orthonormal = np.abs(R.T @ R - np.eye(3)).max()
        det = float(np.linalg.det(R))
        if orthonormal > RIGID_TOLERANCE or abs(det - 1.0) > RIGID_TOLERANCE:
            raise AgorpInputError(
                f"{owner}: T_world_camera is not a rigid transform (max |R^T R - I| = {orthonormal:.3g}, "
                f"det R = {det:.6g}; need a rotation within {RIGID_TOLERANCE:g})"
            )
        return cls(K, T, owner)

    def back_project(self, uv_px: np.ndarray, depth_m: np.ndarray) -> np.ndarray:
        """(..., 2) pixels [px] and (...) camera depths z [m] -> (..., 3) camera-frame points [m]."""
        uv = np.asarray(uv_px, dtype=np.float64)
        z = np.asarray(depth_m, dtype=np.float64)
        K = self.K
        x = (uv[..., 0] - K[0, 2]) / K[0, 0] * z
        y = (uv[..., 1] - K[1, 2]) / K[1, 1] * z
        return np.stack([x, y, z], axis=-1)

    def camera_to_world(self, p_camera: np.ndarray) -> np.ndarray:
        """(..., 3) camera-frame points [m] -> (..., 3) world-frame points [m]."""
        R, t = self.T_world_camera[:3, :3], self.T_world_camera[:3, 3]
        return np.asarray(p_camera, dtype=np.float64) @ R.T + t

    def pixel_to_world(self, uv_px: np.ndarray, depth_m: np.ndarray) -> np.ndarray:
        """(..., 2) pixels and (...) camera depths [m] -> (..., 3) world-frame points [m]."""
        return self.camera_to_world(self.back_project(uv_px, depth_m))
