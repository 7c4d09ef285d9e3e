"""Cameras of the cell: specs, how they are added to the model, intrinsics and extrinsics.

Frames:
- MuJoCo camera frame: the camera looks along its -z axis, +y is image up, +x image right.
- OpenCV camera frame (what ``T_world_camera`` and ``K`` use): +x image right, +y image down,
  +z forward along the optical axis. ``R_world_cv = R_world_mujoco @ diag(1, -1, -1)``.
- Pixels (OpenCV): ``(u, v)`` = (column, row); integer coordinates are pixel centres, so the
  principal point of MuJoCo's symmetric frustum is ``((W - 1) / 2, (H - 1) / 2)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Annotated, Self

import mujoco
import numpy as np
from pydantic import Field, model_validator

from robots.cell import _validation as check
from robots.cell._validation import Name
from robots.cell.errors import InvalidCellConfig
from robots.config_model import FieldError, config_model, named_field, vector

__all__ = [
    "LOOK_ALONG_BODY_Z_QUAT",
    "WORLD_MOUNT",
    "CameraSpec",
    "T_world_camera",
    "add_camera",
    "camera_id",
    "camera_intrinsics",
    "look_at_quat",
]

WORLD_MOUNT = "world"
# Local camera orientation (w, x, y, z) that makes a body-mounted camera look along the body's +z
# axis (180 deg about x): e.g. a wrist camera on ``panda_hand`` looking along the approach axis.
LOOK_ALONG_BODY_Z_QUAT = (0.0, 1.0, 0.0, 0.0)
_MAX_IMAGE_PX = 4096
_CV_FROM_MUJOCO = np.diag([1.0, -1.0, -1.0])  # flips y and z: MuJoCo camera axes -> OpenCV axes
_config = config_model(named_field(InvalidCellConfig))
Point3 = vector(3)  # [m]
Quaternion = vector(4)  # (w, x, y, z)
FieldOfView = Annotated[float, Field(gt=0.0, lt=180.0)]  # [deg]
ImageSide = Annotated[int, Field(ge=1, le=_MAX_IMAGE_PX)]  # [px]


def look_at_quat(
    position_m: Sequence[float], look_at_m: Sequence[float], up: Sequence[float] = (0.0, 0.0, 1.0)
) -> tuple[float, float, float, float]:
    """Orientation (w, x, y, z) of a MuJoCo camera at ``position_m`` looking at ``look_at_m``.

    Image up is the projection of ``up`` (default world +z); looking straight along ``up``, image up
    falls back to world +x. Raises ``InvalidCellConfig`` if the two points coincide.
    """
    p = np.asarray(position_m, dtype=float)
    forward = np.asarray(look_at_m, dtype=float) - p  # (3,)
    dist = np.linalg.norm(forward)
    if dist < 1e-9:
        raise InvalidCellConfig("look_at_m", f"must differ from position_m, both are {p.tolist()}")
    forward /= dist
    right = np.cross(forward, np.asarray(up, dtype=float))
    if np.linalg.norm(right) < 1e-6:
        right = np.cross(forward, np.array([1.0, 0.0, 0.0]))
    right /= np.linalg.norm(right)
    image_up = np.cross(right, forward)
    R = np.column_stack([right, image_up, -forward])  # (3, 3) MuJoCo camera axes in the world
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, R.reshape(-1))
    return (float(quat[0]), float(quat[1]), float(quat[2]), float(quat[3]))


@_config
class CameraSpec:
    """A pinhole RGB-D camera.

    Attributes:
        name: camera name in the model.
        mount: ``"world"`` for a static camera, or the name of a robot body (``"panda_hand"``) that
            carries it.
        position_m: (3,) camera centre [m], in the world (world mount) or in the mount body frame.
        look_at_m: (3,) world point the optical axis passes through; required for world mounts,
            not allowed for body mounts.
        quat_wxyz: (4,) orientation of the MuJoCo camera frame (looks along -z, y up) in the mount
            body frame, for body mounts (default identity: looks along the body's -z; use
            ``LOOK_ALONG_BODY_Z_QUAT`` to look along +z). Not allowed for world mounts.
        fovy_deg: vertical field of view [deg], in (0, 180). Pixels are square.
        width_px, height_px: image size [px], 1 .. 4096.
    """

    name: Name
    mount: Name = WORLD_MOUNT
    position_m: Point3 = (2.0, 0.0, 1.0)
    look_at_m: Point3 | None = None
    quat_wxyz: Quaternion | None = None
    fovy_deg: FieldOfView = 58.0
    width_px: ImageSide = 640
    height_px: ImageSide = 480

    @model_validator(mode="after")
    def _oriented_by_the_mount(self) -> Self:
        """A world mount looks at ``look_at_m``; a body mount turns by ``quat_wxyz``, stored unit-norm."""
        if self.mount == WORLD_MOUNT:
            if self.look_at_m is None:
                raise FieldError("look_at_m", "a world-mounted camera needs a look-at point")
            if self.quat_wxyz is not None:
                raise FieldError("quat_wxyz", "world mounts are oriented by look_at_m only")
            if np.linalg.norm(np.subtract(self.look_at_m, self.position_m)) < 1e-6:
                raise FieldError("look_at_m", f"must differ from position_m {self.position_m}")
        else:
            if self.look_at_m is not None:
                raise FieldError("look_at_m", "body mounts are oriented by quat_wxyz, not look_at")
            quat = self.quat_wxyz or (1.0, 0.0, 0.0, 0.0)
            norm = float(np.linalg.norm(quat))
            if norm < 1e-9:
                raise FieldError("quat_wxyz", "must be a non-zero quaternion")
            object.__setattr__(self, "quat_wxyz", tuple(q / norm for q in quat))
        return self

    @property
    def K(self) -> np.ndarray:
        """(3, 3) intrinsic matrix of this camera (see ``camera_intrinsics``)."""
        return camera_intrinsics(self.fovy_deg, self.width_px, self.height_px)

    @property
    def local_quat_wxyz(self) -> tuple[float, float, float, float]:
        """Orientation of the MuJoCo camera frame in its parent frame (world or mount body)."""
        if self.mount == WORLD_MOUNT:
            return look_at_quat(self.position_m, self.look_at_m)
        return self.quat_wxyz


def add_camera(spec: mujoco.MjSpec, camera: CameraSpec) -> mujoco.MjsCamera:
    """Add ``camera`` to ``spec``, on the world body or on its mount body.

    Raises ``InvalidCellConfig`` (field ``CameraSpec.mount``) if the mount body does not exist, and
    (field ``CameraSpec.name``) if a camera of that name exists.
    """
    if spec.camera(camera.name) is not None:
        raise InvalidCellConfig("CameraSpec.name", f"a camera named {camera.name!r} already exists")
    if camera.mount == WORLD_MOUNT:
        parent = spec.worldbody
    else:
        parent = spec.body(camera.mount)
        if parent is None:
            names = sorted(b.name for b in spec.bodies if b.name)
            raise InvalidCellConfig("CameraSpec.mount", f"no body named {camera.mount!r}; bodies: {names}")
    return parent.add_camera(
        name=camera.name,
        pos=list(camera.position_m),
        quat=list(camera.local_quat_wxyz),
        fovy=camera.fovy_deg,
        resolution=[float(camera.width_px), float(camera.height_px)],
    )


def camera_intrinsics(fovy_deg: float, width_px: int, height_px: int) -> np.ndarray:
    """(3, 3) pinhole intrinsics ``K`` of a MuJoCo camera with vertical FoV ``fovy_deg`` [deg].

    ``f = (H / 2) / tan(fovy / 2)`` [px] for both axes (square pixels), principal point
    ``((W - 1) / 2, (H - 1) / 2)`` (OpenCV pixel-centre convention). ``[u, v, 1]^T ~ K p_camera``
    with ``p_camera`` in the OpenCV camera frame.
    """
    fovy = check.positive_scalar("fovy_deg", fovy_deg)
    if fovy >= 180.0:
        raise InvalidCellConfig("fovy_deg", f"must be < 180 deg, got {fovy}")
    w = check.positive_int("width_px", width_px)
    h = check.positive_int("height_px", height_px)
    f = 0.5 * h / np.tan(0.5 * np.deg2rad(fovy))
    return np.array([[f, 0.0, 0.5 * (w - 1)], [0.0, f, 0.5 * (h - 1)], [0.0, 0.0, 1.0]])


def camera_id(model: mujoco.MjModel, camera: str | int) -> int:
    """Id of ``camera`` (a name or an id) in ``model``; raises ``InvalidCellConfig`` listing the cameras."""
    if isinstance(camera, str):
        cam_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
    else:
        cam_id = int(camera) if 0 <= int(camera) < model.ncam else -1
    if cam_id < 0:
        names = [model.camera(i).name for i in range(model.ncam)]
        raise InvalidCellConfig("camera", f"no camera {camera!r} in the model; cameras: {names}")
    return cam_id


def T_world_camera(model: mujoco.MjModel, data: mujoco.MjData, camera: str | int) -> np.ndarray:
    """(4, 4) pose of the OpenCV camera frame in the world for the state in ``data``.

    Maps OpenCV camera-frame points (x right, y down, z forward) to world points:
    ``p_world = T[:3, :3] @ p_camera + T[:3, 3]``. Uses ``data.cam_xpos`` / ``data.cam_xmat``,
    so ``mj_forward`` (or ``mj_step``, ``mj_kinematics`` + ``mj_camlight``) must have run.
    """
    cam = camera_id(model, camera)
    T = np.eye(4)
    T[:3, :3] = data.cam_xmat[cam].reshape(3, 3) @ _CV_FROM_MUJOCO
    T[:3, 3] = data.cam_xpos[cam]
    return T
