"""Offscreen RGB-D + segmentation rendering of the cell's cameras.

``RgbdRenderer`` owns an OpenGL context (``gl_backend`` or ``$MUJOCO_GL``; EGL on a headless host,
which works on the CPU with Mesa llvmpipe) and must be closed: use it as a context manager or call
``close()`` (an unclosed renderer warns with ``ResourceWarning`` when collected).

One ``render(data, camera)`` draws the scene twice, three times when glass is in view:

1. colour pass: RGB and depth. Glass is drawn transparent (alpha blended, no depth write), so RGB
   and depth show what is behind it;
2. segmentation pass (flat id colours, glass opaque): the geom id of the first surface hit. Pixels
   whose first surface is glass get depth 0 (a depth sensor sees nothing valid on glass);
3. only if glass is in view and ``segment_through_glass``: a segmentation pass without the glass
   group, so the segmentation shows the first *opaque* geom (what RGB shows behind the pane).

Depth is the z-depth along the optical axis (OpenCV camera frame, not the ray length) [m], float32,
0 where invalid: glass, nothing hit, or outside ``depth_range_m``. Shadows, reflections, skybox and
fog, post-processing and multisampling are off (DESIGN.md: a 480x640 frame in ~10 ms, not ~150 ms).
"""

from __future__ import annotations

import importlib
import os
import warnings
from dataclasses import dataclass
from typing import Literal

import mujoco
import numpy as np

from robots.cell import _validation as check
from robots.cell.cameras import T_world_camera, camera_id, camera_intrinsics
from robots.cell.errors import CellError, InvalidCellConfig
from robots.cell.glass import GLASS_GEOM_GROUP, glass_geom_ids
from robots.collision_groups import GROUP_COLLISION, GROUP_HUMAN, GROUP_SCENE, GROUP_VISUAL

__all__ = ["RendererUnavailable", "RgbdFrame", "RgbdRenderer", "RobotGeometry"]

RobotGeometry = Literal["visual", "capsules", "hidden"]
_ROBOT_GROUPS: dict[str, tuple[int, ...]] = {
    "visual": (GROUP_VISUAL,),  # the URDF meshes
    "capsules": (GROUP_COLLISION,),  # the fitted collision capsules: far fewer triangles
    "hidden": (),
}
_NO_GEOM = -1
# OpenGL backends by MUJOCO_GL name. Imported when the first renderer is made, so a process that
# imported mujoco before setting MUJOCO_GL still gets the backend it asks for.
_GL_BACKENDS: dict[str, str] = {"egl": "mujoco.egl", "osmesa": "mujoco.osmesa", "glfw": "mujoco.glfw"}


def _gl_context_class(backend: str | None) -> type:
    """GLContext class of ``backend``, else of ``$MUJOCO_GL``, else EGL when there is no display."""
    name = (backend or os.environ.get("MUJOCO_GL", "")).lower().strip()
    if not name:
        name = "glfw" if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY") else "egl"
    if name not in _GL_BACKENDS:
        raise InvalidCellConfig(
            "gl_backend", f"unknown OpenGL backend {name!r}; valid: {sorted(_GL_BACKENDS)}"
        )
    return importlib.import_module(_GL_BACKENDS[name]).GLContext


class RendererUnavailable(CellError):
    """No OpenGL context could be created (no EGL/OSMesa, or ``MUJOCO_GL`` unset on a headless host)."""


@dataclass(frozen=True, eq=False)
class RgbdFrame:
    """One rendered RGB-D frame (arrays are read-only).

    Attributes:
        rgb: (H, W, 3) uint8 colour image.
        depth_m: (H, W) float32 z-depth along the optical axis [m]; 0 = invalid.
        segmentation: (H, W) int32 geom id of the first opaque geom per pixel (through glass when
            rendered with ``segment_through_glass``); -1 = no geom (background).
        glass_mask: (H, W) bool, True where the first surface hit is glass (depth 0 there).
        K: (3, 3) intrinsics (OpenCV convention, see ``camera_intrinsics``).
        T_world_camera: (4, 4) maps OpenCV camera-frame points to the world.
        stamp_s: simulation time the frame was sensed at [s].
        camera_name: the camera it was rendered from.
    """

    rgb: np.ndarray
    depth_m: np.ndarray
    segmentation: np.ndarray
    glass_mask: np.ndarray
    K: np.ndarray
    T_world_camera: np.ndarray
    stamp_s: float
    camera_name: str


def _freeze(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


class RgbdRenderer:
    """Offscreen RGB, depth [m] and geom-id segmentation for the cameras of a model.

    Args:
        model: the compiled model; its offscreen buffer (``vis.global_.offwidth/offheight``) must
            hold ``width`` x ``height`` (``build_cell`` sizes it for the cell's cameras).
        width, height: image size [px].
        robot_geometry: what draws the robot: ``"visual"`` meshes (default), the collision
            ``"capsules"`` (fast), or ``"hidden"``.
        draw_humans: whether the people are drawn (False: the empty cell, e.g. a static
            camera's reference background).
        depth_range_m: (2,) valid depth interval [m]; depths outside are set to 0.
        segment_through_glass: whether the segmentation looks through glass (one extra pass when
            glass is in view).
        multisample: keep the model's multisample anti-aliasing (``vis.quality.offsamples``);
            off by default for speed and so that object edges do not blend in the images.
        gl_backend: ``"egl"``, ``"osmesa"`` or ``"glfw"``; default ``$MUJOCO_GL``, else EGL on a
            host without a display.
        max_geom: capacity of the visual scene.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        width: int = 640,
        height: int = 480,
        *,
        robot_geometry: RobotGeometry = "visual",
        draw_humans: bool = True,
        depth_range_m: tuple[float, float] = (0.05, 10.0),
        segment_through_glass: bool = True,
        multisample: bool = False,
        gl_backend: str | None = None,
        max_geom: int = 4000,
    ) -> None:
        self._mjr_context: mujoco.MjrContext | None = None
        self._gl_context = None
        self._width = check.positive_int("width", width)
        self._height = check.positive_int("height", height)
        if robot_geometry not in _ROBOT_GROUPS:
            raise InvalidCellConfig(
                "robot_geometry", f"got {robot_geometry!r}; valid: {sorted(_ROBOT_GROUPS)}"
            )
        near, far = check.finite_vector("depth_range_m", depth_range_m, 2)
        if not 0.0 <= near < far:
            raise InvalidCellConfig("depth_range_m", f"need 0 <= near < far, got {(near, far)}")
        buf_w, buf_h = model.vis.global_.offwidth, model.vis.global_.offheight
        if self._width > buf_w or self._height > buf_h:
            raise InvalidCellConfig(
                "width/height",
                f"{self._width}x{self._height} exceeds the model's offscreen buffer {buf_w}x{buf_h}; "
                "set spec.visual.global_.offwidth/offheight (build_cell does it for its cameras)",
            )
        self._model = model
        self._depth_range_m = (near, far)
        self._segment_through_glass = bool(segment_through_glass)

        groups = {GROUP_SCENE, GLASS_GEOM_GROUP, *_ROBOT_GROUPS[robot_geometry]}
        if draw_humans:
            groups.add(GROUP_HUMAN)
        self._option = mujoco.MjvOption()
        self._option.geomgroup[:] = [1 if g in groups else 0 for g in range(len(self._option.geomgroup))]
        self._option_no_glass = mujoco.MjvOption()
        self._option_no_glass.geomgroup[:] = self._option.geomgroup
        self._option_no_glass.geomgroup[GLASS_GEOM_GROUP] = 0

        self._scene = mujoco.MjvScene(model, maxgeom=check.positive_int("max_geom", max_geom))
        for flag in (
            mujoco.mjtRndFlag.mjRND_SHADOW,
            mujoco.mjtRndFlag.mjRND_REFLECTION,
            mujoco.mjtRndFlag.mjRND_SKYBOX,
            mujoco.mjtRndFlag.mjRND_FOG,
            mujoco.mjtRndFlag.mjRND_HAZE,
            mujoco.mjtRndFlag.mjRND_POST_PROCESSING,
        ):
            self._scene.flags[flag] = False
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._rect = mujoco.MjrRect(0, 0, self._width, self._height)

        is_glass = np.zeros(model.ngeom + 1, dtype=bool)  # index -1 (no geom) maps to the last entry
        is_glass[glass_geom_ids(model)] = True
        self._is_glass = is_glass
        self._rgb = np.empty((self._height, self._width, 3), dtype=np.uint8)
        self._ids = np.empty((self._height, self._width, 3), dtype=np.uint8)
        self._depth = np.empty((self._height, self._width), dtype=np.float32)

        gl_context_class = _gl_context_class(gl_backend)
        try:
            self._gl_context = gl_context_class(self._width, self._height)
            self._gl_context.make_current()
            # Multisampling (default 4x) doubles the cost of a software-rendered frame: off unless asked.
            samples = model.vis.quality.offsamples
            if not multisample:
                model.vis.quality.offsamples = 0
            try:
                self._mjr_context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100.value)
            finally:
                model.vis.quality.offsamples = samples
        except Exception as e:  # the GL backends raise assorted types (RuntimeError, OSError, ...)
            self.close()
            raise RendererUnavailable(
                f"cannot create an OpenGL context ({type(e).__name__}: {e}); "
                "try MUJOCO_GL=egl (Mesa llvmpipe works) or osmesa"
            ) from e
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._mjr_context)
        self._mjr_context.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
        # Reverse-Z depth buffer -> metric z-depth: z = d_coef / (buffer + c_coef) (as mujoco.Renderer).
        extent = model.stat.extent
        znear = np.float32(model.vis.map.znear * extent)
        zfar = np.float32(model.vis.map.zfar * extent)
        c_coef = -(zfar + znear) / (zfar - znear)
        d_coef = -(np.float32(2) * zfar * znear) / (zfar - znear)
        self._c_coef = float(np.float32(-0.5) * c_coef - np.float32(0.5))
        self._d_coef = float(np.float32(-0.5) * d_coef)

    @property
    def width(self) -> int:
        """Image width [px]."""
        return self._width

    @property
    def height(self) -> int:
        """Image height [px]."""
        return self._height

    @property
    def closed(self) -> bool:
        """Whether ``close()`` has been called."""
        return self._mjr_context is None

    def intrinsics(self, camera: str | int) -> np.ndarray:
        """(3, 3) K of ``camera`` at this renderer's image size."""
        return camera_intrinsics(
            float(self._model.cam_fovy[camera_id(self._model, camera)]), self._width, self._height
        )

    def render(self, data: mujoco.MjData, camera: str | int, stamp_s: float | None = None) -> RgbdFrame:
        """Render ``camera`` for the state in ``data`` (after ``mj_forward``/``mj_step``).

        Args:
            data: the state to draw.
            camera: camera name or id.
            stamp_s: sensing time [s]; default ``data.time``.
        """
        if self._mjr_context is None:
            raise CellError("RgbdRenderer.render called after close()")
        cam = camera_id(self._model, camera)
        self._gl_context.make_current()
        self._camera.fixedcamid = cam
        scene, flags = self._scene, self._scene.flags
        mujoco.mjv_updateScene(
            self._model, data, self._option, None, self._camera, mujoco.mjtCatBit.mjCAT_ALL, scene
        )
        flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = False
        flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = False
        mujoco.mjr_render(self._rect, scene, self._mjr_context)
        mujoco.mjr_readPixels(self._rgb, self._depth, self._rect, self._mjr_context)
        rgb = np.ascontiguousarray(self._rgb[::-1])
        depth = self._metric_depth()

        flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = True
        flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = True
        mujoco.mjr_render(self._rect, scene, self._mjr_context)
        mujoco.mjr_readPixels(self._ids, None, self._rect, self._mjr_context)
        seg = self._geom_ids()  # (H, W), first surface including glass
        glass = self._is_glass[seg]  # seg == -1 indexes the trailing False
        depth[glass] = 0.0
        if self._segment_through_glass and glass.any():
            mujoco.mjv_updateScene(
                self._model,
                data,
                self._option_no_glass,
                None,
                self._camera,
                mujoco.mjtCatBit.mjCAT_ALL,
                scene,
            )
            mujoco.mjr_render(self._rect, scene, self._mjr_context)
            mujoco.mjr_readPixels(self._ids, None, self._rect, self._mjr_context)
            seg = self._geom_ids()
        flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = False
        flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = False
        return RgbdFrame(
            rgb=_freeze(rgb),
            depth_m=_freeze(depth),
            segmentation=_freeze(seg),
            glass_mask=_freeze(glass),
            K=_freeze(self.intrinsics(cam)),
            T_world_camera=_freeze(T_world_camera(self._model, data, cam)),
            stamp_s=float(data.time if stamp_s is None else stamp_s),
            camera_name=self._model.camera(cam).name,
        )

    def _geom_ids(self) -> np.ndarray:
        """(H, W) int32 geom ids from the id-colour buffer (flipped to image rows top-down)."""
        scene = self._scene
        ids = self._ids[::-1]
        segid = ids[..., 0].astype(np.int32)  # 0 = background, else MjvGeom.segid + 1
        segid |= ids[..., 1].astype(np.int32) << 8
        if scene.ngeom >= 0xFFFF:
            segid |= ids[..., 2].astype(np.int32) << 16
        lut = np.full(scene.ngeom + 1, _NO_GEOM, dtype=np.int32)
        geom_type = int(mujoco.mjtObj.mjOBJ_GEOM)
        for i in range(scene.ngeom):
            g = scene.geoms[i]
            if g.segid >= 0 and g.objtype == geom_type:
                lut[g.segid + 1] = g.objid
        return lut[np.minimum(segid, scene.ngeom)]

    def _metric_depth(self) -> np.ndarray:
        """(H, W) float32 z-depth [m] from the reverse-Z buffer, 0 outside the valid range."""
        raw = self._depth[::-1].astype(np.float64)
        depth = (self._d_coef / (raw + self._c_coef)).astype(np.float32)
        near, far = self._depth_range_m
        depth[(raw <= 0.0) | (depth < near) | (depth > far)] = 0.0  # raw 0 = far plane = nothing hit
        return depth

    def close(self) -> None:
        """Free the GL resources (idempotent)."""
        if self._mjr_context is not None:
            if self._gl_context is not None:
                self._gl_context.make_current()
            self._mjr_context.free()
            self._mjr_context = None
        if self._gl_context is not None:
            self._gl_context.free()
            self._gl_context = None

    def __enter__(self) -> RgbdRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        if getattr(self, "_mjr_context", None) is not None:
            warnings.warn(
                "RgbdRenderer was not closed; call close() or use `with`", ResourceWarning, stacklevel=2
            )
            self.close()
