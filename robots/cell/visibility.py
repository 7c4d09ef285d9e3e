"""Which of a person's keypoints one camera sees, by ray casting on the current MuJoCo state.

``KeypointVisibility(cell, camera).visible(data, keypoints_world_m, human)`` -> (17,) bool. A
keypoint is visible when

1. it lies in front of the camera (z-depth above the renderer's near plane) and projects inside
   the image: the camera's ``fovy`` (``model.cam_fovy``) and image size (``model.cam_resolution``,
   which ``build_cell`` sets from ``CameraSpec.width_px/height_px``; square pixels), the same
   pinhole as ``camera_intrinsics``; and
2. the first geom hit by the ray from the camera centre toward it (``mujoco.mj_multiRay``, all 17
   rays in one call) is not closer than the keypoint's range minus ``tolerance_m``.

What occludes is what the RGB image shows in front of the joint: furniture and the floor, other
people's capsules and the robot as the renderer draws it (its visual meshes by default, see
``robot_geometry``, as in ``RgbdRenderer``). What does not:

- glass (geom group ``GLASS_GEOM_GROUP``): an RGB keypoint detector sees through a clear pane
  (the depth channel does not, but this is about the image);
- the person's own body: self-occlusion is *not* modelled. A keypoint lies inside or on its own
  capsules, so every ray would otherwise hit the person first; single-view detectors also infer
  self-occluded joints well from the body's own shape (COCO labels them), unlike joints hidden by
  another object;
- the robot's collision capsules (group ``GROUP_COLLISION``), hidden in camera images.

The rays run on a private copy of the model whose geom groups mark the queried person's capsules
as excluded (group 5, which no geom of the cell uses); geom and camera poses come from ``data``,
so the state must be current: ``mj_forward``, or ``mj_kinematics`` *and* ``mj_camlight`` after
posing the mannequins (``mj_kinematics`` alone leaves ``cam_xpos`` stale: a robot-mounted camera
would look from where it was). Cost: one
``mj_multiRay`` over the cell per call: ~50 us per person on this 2-core machine for a cell of ~80
geoms (~30 us of it in ``mj_multiRay``), ~15 us when no keypoint is in view.

The test is about the joint itself, not the body around it: a mannequin standing inside furniture
(the kinematic mannequin passes through it) can show its capsule surface in the image while its
joint centre is hidden behind the furniture's face, and is then reported hidden.
"""

from __future__ import annotations

import copy
from typing import Literal

import mujoco
import numpy as np

from robots.cell import _validation as check
from robots.cell.cameras import camera_id
from robots.cell.cell import Cell
from robots.cell.errors import InvalidCellConfig
from robots.cell.glass import GLASS_GEOM_GROUP
from robots.collision_groups import GROUP_COLLISION, GROUP_HUMAN, GROUP_SCENE, GROUP_VISUAL

__all__ = ["DEFAULT_OCCLUSION_TOLERANCE_M", "KeypointVisibility"]

DEFAULT_OCCLUSION_TOLERANCE_M = 0.03  # a hit within 3 cm in front of the joint does not hide it
_EXCLUDED_GROUP = 5  # the queried person's own capsules go here; no cell geom uses group 5
_ROBOT_GROUPS: dict[str, tuple[int, ...]] = {
    "visual": (GROUP_VISUAL,),  # as RgbdRenderer(robot_geometry="visual"), the default
    "capsules": (GROUP_COLLISION,),
    "hidden": (),
}
_NUM_KEYPOINTS = 17


class KeypointVisibility:
    """Visibility of COCO keypoints from one camera of a cell (see the module docstring).

    Args:
        cell: the compiled cell.
        camera_name: one of ``cell.camera_names`` (any camera of the model is accepted).
        width_px, height_px: image size [px]; default the camera's resolution in the model.
        tolerance_m: a surface hit less than this in front of the keypoint [m] does not hide it
            (absorbs the keypoint sitting on the surface of the body it is hidden against).
        robot_geometry: what of the robot occludes, as drawn by ``RgbdRenderer``: ``"visual"``
            meshes (default), ``"capsules"``, or ``"hidden"``.

    Raises:
        InvalidCellConfig: unknown camera or robot geometry, bad image size or tolerance.
    """

    def __init__(
        self,
        cell: Cell,
        camera_name: str,
        *,
        width_px: int | None = None,
        height_px: int | None = None,
        tolerance_m: float = DEFAULT_OCCLUSION_TOLERANCE_M,
        robot_geometry: Literal["visual", "capsules", "hidden"] = "visual",
    ) -> None:
        model = cell.model
        self._cam = camera_id(model, camera_name)
        self.camera_name = model.camera(self._cam).name
        res_w, res_h = (int(v) for v in model.cam_resolution[self._cam])
        self.width_px = check.positive_int("width_px", res_w if width_px is None else width_px)
        self.height_px = check.positive_int("height_px", res_h if height_px is None else height_px)
        self.tolerance_m = check.finite_scalar("tolerance_m", tolerance_m)
        if self.tolerance_m < 0.0:
            raise InvalidCellConfig("tolerance_m", f"must be >= 0, got {tolerance_m}")
        if robot_geometry not in _ROBOT_GROUPS:
            raise InvalidCellConfig(
                "robot_geometry", f"got {robot_geometry!r}; valid: {sorted(_ROBOT_GROUPS)}"
            )
        # Half extents of the image plane at unit depth: |x/z| <= W / (2 f), f = (H/2) / tan(fovy/2),
        # pixel edges (not centres), so a point on the border pixel counts as inside.
        tan_half = float(np.tan(0.5 * np.deg2rad(model.cam_fovy[self._cam])))
        self._half_y = tan_half
        self._half_x = tan_half * self.width_px / self.height_px
        self._znear_m = float(model.vis.map.znear * model.stat.extent)  # the renderer's near clip

        groups = {GROUP_SCENE, GROUP_HUMAN, *_ROBOT_GROUPS[robot_geometry]} - {GLASS_GEOM_GROUP}
        self._geomgroup = np.array([1 if g in groups else 0 for g in range(6)], dtype=np.uint8)
        self._model = copy.deepcopy(model)  # private: its geom groups are rewritten per person
        base = np.array(model.geom_group, dtype=np.int32)
        self._groups: dict[str, np.ndarray] = {}
        for name, binding in cell.mannequins.items():
            g = base.copy()
            g[list(binding.geom_ids)] = _EXCLUDED_GROUP
            self._groups[name] = g
        self._dirs = np.zeros((_NUM_KEYPOINTS, 3))
        self._geomid = np.zeros(_NUM_KEYPOINTS, dtype=np.int32)
        self._dist = np.zeros(_NUM_KEYPOINTS)
        self._current: str | None = None

    @property
    def human_names(self) -> tuple[str, ...]:
        """The people whose keypoints this can be asked about."""
        return tuple(self._groups)

    def in_view(self, data: mujoco.MjData, points_world_m: np.ndarray) -> np.ndarray:
        """(N,) bool: in front of the camera and inside the image, ignoring occlusion (False for
        non-finite points)."""
        p = np.asarray(points_world_m, dtype=float).reshape(-1, 3)
        return self._in_view(data, p - data.cam_xpos[self._cam])

    def _in_view(self, data: mujoco.MjData, offset: np.ndarray) -> np.ndarray:
        local = offset @ data.cam_xmat[self._cam].reshape(3, 3)  # (N, 3) MuJoCo camera frame (looks along -z)
        z = -local[:, 2]  # depth along the optical axis [m]; NaN compares False below
        np.abs(local, out=local)
        return (z > self._znear_m) & (local[:, 0] <= self._half_x * z) & (local[:, 1] <= self._half_y * z)

    def visible(self, data: mujoco.MjData, keypoints_world_m: np.ndarray, human_name: str) -> np.ndarray:
        """(17,) bool: which keypoints of ``human_name`` (17, 3) [m, world] the camera sees in the
        state ``data`` (geom and camera poses current, see the module docstring). Non-finite
        keypoints are not visible.

        Raises ``InvalidCellConfig`` for an unknown person or a wrong shape (a wiring error).
        """
        groups = self._groups.get(human_name)
        if groups is None:
            raise InvalidCellConfig(
                "human_name", f"unknown person {human_name!r}; valid: {sorted(self._groups)}"
            )
        kp = np.asarray(keypoints_world_m, dtype=float)
        if kp.shape != (_NUM_KEYPOINTS, 3):
            raise InvalidCellConfig("keypoints_world_m", f"expected shape (17, 3), got {kp.shape}")
        origin = data.cam_xpos[self._cam]
        offset = kp - origin  # (17, 3)
        candidates = self._in_view(data, offset)
        if not candidates.any():
            return candidates
        if self._current != human_name:
            self._model.geom_group[:] = groups
            self._current = human_name
        range_m = np.sqrt(np.einsum("ij,ij->i", offset, offset))  # (17,)
        dirs = np.divide(offset, range_m[:, None], out=self._dirs, where=candidates[:, None])
        dirs[~candidates] = (0.0, 0.0, 1.0)  # cast anyway (one call for all), results ignored
        mujoco.mj_multiRay(
            self._model,
            data,
            origin,
            dirs.reshape(-1),
            self._geomgroup,
            1,  # static geoms (furniture, floor) occlude
            -1,
            self._geomid,
            self._dist,
            None,
            _NUM_KEYPOINTS,
            float(range_m[candidates].max()),  # cutoff: farther geoms cannot hide anything
        )
        # no hit within the cutoff: geomid -1, dist -1
        return candidates & ((self._geomid < 0) | (self._dist >= range_m - self.tolerance_m))

    def visibility_fraction(
        self, data: mujoco.MjData, keypoints_world_m: np.ndarray, human_name: str
    ) -> float:
        """Fraction of the 17 keypoints that are visible (1 - the severity fraction f of DESIGN.md)."""
        return float(np.mean(self.visible(data, keypoints_world_m, human_name)))

    def occluder_ids(self, data: mujoco.MjData, keypoints_world_m: np.ndarray, human_name: str) -> np.ndarray:
        """(17,) int geom id that hides each keypoint, -1 where visible or merely out of view."""
        visible = self.visible(data, keypoints_world_m, human_name)
        in_view = self.in_view(data, keypoints_world_m)
        return np.where(in_view & ~visible, self._geomid, -1).astype(np.int64)
