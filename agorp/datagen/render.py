"""Rendering one frame of a sequence: RGB, sensor depth and the target's modal (visible) mask.

``FrameRenderer(template).render(data, stamp_s, rng)`` draws the template's camera with
``robots.cell.RgbdRenderer``: the robot as its visual meshes, glass transparent to RGB and invalid
for depth, shadows off. The modal mask holds the pixels whose first opaque surface is one of the
target's capsules (through glass, as the RGB image shows it). The ideal depth goes through
``DepthSensorModel`` (``rng`` draws its dropouts and noise). The amodal mask is not rendered: it is
the exact capsule silhouette (``projection.capsule_mask``), the same in the keypoints-only mode.

RGB is stored without sensor noise: noise is cheap to add as a training augmentation, while in
the files it would make each 480x640 PNG ~6x larger (~380 kB instead of ~60 kB) and slower to write.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from agorp.datagen.depth_sensor import DepthSensorModel
from agorp.datagen.template import CAMERA_NAME, TARGET, SceneTemplate
from robots.cell import RgbdRenderer

__all__ = ["RENDER_DEPTH_RANGE_M", "FrameRenderer", "RenderedFrame"]

RENDER_DEPTH_RANGE_M = (0.05, 20.0)  # the renderer's own clip; the sensor model applies its range


@dataclass(frozen=True, eq=False)
class RenderedFrame:
    """One rendered frame.

    Attributes:
        rgb: (H, W, 3) uint8 colour image.
        depth_mm: (H, W) uint16 sensor depth [mm], 0 = invalid.
        ideal_depth_m: (H, W) float32 rendered z-depth [m] before the sensor model (0 = glass / none).
        glass_mask: (H, W) bool, glass is the first surface.
        visible_mask: (H, W) bool, modal target pixels.
        segmentation: (H, W) int32 geom id of the first opaque surface (-1 = none).
        K: (3, 3) intrinsics [px]; T_world_camera: (4, 4).
    """

    rgb: np.ndarray
    depth_mm: np.ndarray
    ideal_depth_m: np.ndarray
    glass_mask: np.ndarray
    visible_mask: np.ndarray
    segmentation: np.ndarray
    K: np.ndarray
    T_world_camera: np.ndarray


class FrameRenderer:
    """Renders frames of a template's camera; owns an OpenGL context: ``close()`` it (or ``with``).

    Args:
        template: the worker's scene template.
        sensor: the depth sensor model.
    """

    def __init__(self, template: SceneTemplate, sensor: DepthSensorModel | None = None) -> None:
        self.template = template
        self.sensor = sensor or DepthSensorModel()
        self._renderer = RgbdRenderer(
            template.model,
            template.width,
            template.height,
            robot_geometry="visual",
            depth_range_m=RENDER_DEPTH_RANGE_M,
        )
        is_target = np.zeros(template.model.ngeom + 1, dtype=bool)  # index -1 (background) -> last entry
        is_target[template.human_geoms[TARGET]] = True
        self._is_target = is_target

    @property
    def renderer(self) -> RgbdRenderer:
        """The underlying ``RgbdRenderer``."""
        return self._renderer

    def render(self, data: mujoco.MjData, stamp_s: float, rng: np.random.Generator) -> RenderedFrame:
        """Render the state in ``data`` (posed and updated); ``rng`` draws the depth sensor's noise."""
        frame = self._renderer.render(data, CAMERA_NAME, stamp_s)
        return RenderedFrame(
            rgb=np.asarray(frame.rgb),
            depth_mm=self.sensor.apply(frame.depth_m, float(frame.K[0, 0]), rng),
            ideal_depth_m=np.asarray(frame.depth_m),
            glass_mask=np.asarray(frame.glass_mask),
            visible_mask=self._is_target[frame.segmentation],
            segmentation=np.asarray(frame.segmentation),
            K=np.asarray(frame.K),
            T_world_camera=np.asarray(frame.T_world_camera),
        )

    def close(self) -> None:
        """Free the OpenGL context (idempotent)."""
        self._renderer.close()

    def __enter__(self) -> FrameRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
