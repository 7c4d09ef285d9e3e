"""What a perception source may read from the simulator at a frame time (`agorp.perception.SceneView`).

The loop builds one `LoopSceneView` per run and points it at each frame (`at`); a source asks for
what its kind of sensor gets: the true joints (ground truth, emulation), which joints the
perceiving camera sees (emulation: ray casts against the scene), or the camera's rendered RGB-D
frame with its calibration (the AGORP model), the robot's own pixels in it (a self-filter) and,
for a static camera, the depth of the empty cell it was commissioned with (a background filter).
Visibility is computed only when asked and kept for
the log; the renderer (an OpenGL context, the robot as its visual meshes as in the training
data) is made on the first render and closed with the view.
"""

from __future__ import annotations

import mujoco
import numpy as np

from robots.cell import Cell, KeypointVisibility, RgbdRenderer
from robots.cell.render import RgbdFrame

__all__ = ["LoopSceneView"]

_RENDER_DEPTH_RANGE_M = (0.05, 20.0)  # the renderer's clip; the depth sensor model applies its own range


class LoopSceneView:
    """The simulator state at one frame time, for `PerceptionSource.sense`."""

    def __init__(
        self,
        cell: Cell,
        data: mujoco.MjData,
        names: tuple[str, ...],
        visibility: KeypointVisibility | None,
        camera: str | None,
    ) -> None:
        self.names = tuple(names)
        self._cell, self._data = cell, data
        self._visibility, self._camera = visibility, camera
        self._renderer: RgbdRenderer | None = None
        self._background: np.ndarray | None = None
        self._robot_geoms = np.array(sorted(cell.robot_geom_ids), dtype=np.int32)
        self._t_s = 0.0
        self._truth: dict[str, np.ndarray] = {}
        self._intention: dict[str, int] = {}
        self.visible_masks: dict[str, np.ndarray] = {}

    def at(self, t_s: float, truth: dict[str, np.ndarray], intention: dict[str, int]) -> LoopSceneView:
        """Point the view at the frame sensed at `t_s` [s] (the data must be posed for it)."""
        mujoco.mj_camlight(self._cell.model, self._data)  # camera poses (mj_kinematics leaves them stale)
        self._t_s, self._truth, self._intention = t_s, truth, intention
        self.visible_masks = {}
        return self

    def true_keypoints(self, name: str) -> np.ndarray:
        return self._truth[name]

    def true_intention(self, name: str) -> int:
        return self._intention[name]

    def visible_joints(self, name: str) -> np.ndarray:
        if self._visibility is None:
            raise RuntimeError("LoopSceneView: this run has no visibility oracle (emulated source only)")
        if name not in self.visible_masks:
            self.visible_masks[name] = self._visibility.visible(self._data, self._truth[name], name)
        return self.visible_masks[name]

    def render(self, width_px: int, height_px: int) -> RgbdFrame:
        if self._camera is None:
            raise RuntimeError("LoopSceneView: this run has no perceiving camera")
        if self._renderer is None:
            self._renderer = RgbdRenderer(
                self._cell.model,
                width_px,
                height_px,
                robot_geometry="visual",
                depth_range_m=_RENDER_DEPTH_RANGE_M,
            )
        return self._renderer.render(self._data, self._camera, self._t_s)

    def robot_pixels(self, frame: RgbdFrame) -> np.ndarray:
        """(H, W) bool: where ``frame`` shows the robot, as a robot self-filter finds it (the
        arm's model posed at its joint state, projected with the camera's calibration; here the
        renderer's geom ids, which are that model: the robot's state is known, not perceived)."""
        return np.isin(frame.segmentation, self._robot_geoms)

    def background_depth(self, frame: RgbdFrame) -> np.ndarray | None:
        """(H, W) z-depth [m] of the empty cell (no people, no robot) from ``frame``'s camera, as
        recorded once at commissioning (0 where nothing is in range); None for a camera mounted
        on the robot, whose background moves with it."""
        camera = self._cell.model.camera(self._camera)
        if camera.bodyid[0] != 0:
            return None
        if self._background is None or self._background.shape != frame.depth_m.shape:
            height, width = frame.depth_m.shape
            with RgbdRenderer(
                self._cell.model,
                width,
                height,
                robot_geometry="hidden",
                draw_humans=False,
                depth_range_m=_RENDER_DEPTH_RANGE_M,
            ) as empty:
                self._background = np.asarray(empty.render(self._data, self._camera).depth_m)
        return self._background

    def close(self) -> None:
        """Free the renderer (idempotent)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
