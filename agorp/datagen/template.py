"""The scene template a worker builds once and re-dresses for every sequence.

One ``robots.cell`` cell holds everything a sequence may use: the Panda on its work table, the
furniture (``FURNITURE``: shelves, workbenches, tool cabinets in two sizes each, a glass
partition), two mannequins (the annotated ``TARGET`` and an occluding ``OTHER`` person), one
world-mounted RGB-D camera and, added here, the room (four walls and a ceiling, so the background
is not black and has depth) and the texture bank of ``agorp.datagen.appearance``. Per sequence the
template moves furniture into place or parks it under the floor (static bodies: ``body_pos`` /
``body_quat``), resizes the mannequins' capsules to the sequence's body shapes, points the camera
and sets colours; nothing carries over from one sequence to the next, because every sequence sets
every one of these values.

Body shapes: a mannequin's capsule sizes (``geom_size``) follow ``BodyDimensions`` like
``robots.human.add_mannequin`` sizes them, with the bounding data MuJoCo's ray casts and renderer
use (``geom_rbound``, ``geom_aabb`` and the body's one-leaf ``bvh_aabb``) kept consistent; a test
checks ray casts and renders against a model compiled for those dimensions. Furniture is moved,
never resized (a multi-geom body's bounding-volume tree would go stale).

``visibility()`` returns a ``robots.cell.KeypointVisibility`` made after the last change of the
camera's field of view or a body shape: it keeps a private copy of the model, so it must be
re-made whenever geometry sizes or the FoV change.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from types import MappingProxyType

import mujoco
import numpy as np

from agorp.datagen.placement import Footprint
from agorp.datagen.textures import add_texture_bank
from robots.cell import (
    FLOOR_GEOM_NAME,
    FLOOR_Z_M,
    WORK_TABLE_NAME,
    CameraSpec,
    Cell,
    CellSpec,
    GeomKind,
    GeomOwner,
    HumanSpec,
    KeypointVisibility,
    OccluderSpec,
    T_world_camera,
    build_cell,
    camera_intrinsics,
    look_at_quat,
)
from robots.cell.occluders import OCCLUDER_KINDS
from robots.collision_groups import GROUP_SCENE
from robots.human import BodyDimensions, body_part_lengths, body_part_segments, segment_poses

__all__ = [
    "CAMERA_NAME",
    "FURNITURE",
    "OTHER",
    "ROOM_BODY_NAME",
    "TARGET",
    "FurnitureItem",
    "SceneTemplate",
]

TARGET = "target"
OTHER = "other"
CAMERA_NAME = "datagen_rgbd"
ROOM_BODY_NAME = "datagen_room"
ROOM_WALL_M = 5.2  # walls at |x|, |y| = 5.2 m (inner faces), inside the 6 m floor
ROOM_HEIGHT_M = 3.0  # ceiling above the floor [m]
PARK_Z_M = FLOOR_Z_M - 10.0  # parked furniture stands under the floor, hidden from every camera
_HIDDEN_GROUP = 5  # no renderer or ray cast of the cell enables group 5
_DEFAULT_DIMS = BodyDimensions.from_height(1.75)


@dataclass(frozen=True)
class FurnitureItem:
    """One piece of furniture in the template: body ``name``, ``robots.cell`` ``kind``, size [m]."""

    name: str
    kind: str
    size_m: tuple[float, float, float] | None = None

    @property
    def resolved_size_m(self) -> tuple[float, float, float]:
        """(length, depth, height) [m]."""
        return self.size_m or OCCLUDER_KINDS[self.kind].default_size_m

    def footprint(self, xy_m: tuple[float, float], yaw_rad: float) -> Footprint:
        """Its floor footprint at ``xy_m`` [m] with yaw ``yaw_rad`` [rad] (posts and frames included)."""
        length, depth, _ = self.resolved_size_m
        return Footprint(
            (float(xy_m[0]), float(xy_m[1])), float(yaw_rad), (0.5 * length, 0.5 * max(depth, 0.05))
        )


FURNITURE: tuple[FurnitureItem, ...] = (
    FurnitureItem("shelf", "shelf"),
    FurnitureItem("shelf_low", "shelf", (1.2, 0.45, 1.25)),
    FurnitureItem("workbench", "workbench"),
    FurnitureItem("workbench_small", "workbench", (1.2, 0.6, 0.8)),
    FurnitureItem("tool_cabinet", "tool_cabinet"),
    FurnitureItem("tool_cabinet_tall", "tool_cabinet", (0.8, 0.5, 1.35)),
    FurnitureItem("glass_partition", "glass_partition"),
)


def _add_room(spec: mujoco.MjSpec) -> None:
    """Walls and ceiling as one static body after every other body (so existing ids are kept)."""
    body = spec.worldbody.add_body(name=ROOM_BODY_NAME, pos=[0.0, 0.0, FLOOR_Z_M])
    t, w, h = 0.1, ROOM_WALL_M, ROOM_HEIGHT_M
    boxes = {
        "wall_px": ((w + t, 0.0, 0.5 * h), (t, w + 2 * t, 0.5 * h)),
        "wall_nx": ((-w - t, 0.0, 0.5 * h), (t, w + 2 * t, 0.5 * h)),
        "wall_py": ((0.0, w + t, 0.5 * h), (w + 2 * t, t, 0.5 * h)),
        "wall_ny": ((0.0, -w - t, 0.5 * h), (w + 2 * t, t, 0.5 * h)),
        "ceiling": ((0.0, 0.0, h + t), (w + 2 * t, w + 2 * t, t)),
    }
    for part, (pos, half) in boxes.items():
        body.add_geom(
            name=f"{ROOM_BODY_NAME}/{part}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=list(pos),
            size=list(half),
            rgba=[0.8, 0.8, 0.78, 1.0],
            contype=0,
            conaffinity=0,
            group=GROUP_SCENE,
        )


def _recompiled(cell: Cell) -> Cell:
    """``cell`` with the room and the texture bank added and its spec recompiled (ids kept)."""
    old = cell.model
    add_texture_bank(cell.spec)
    _add_room(cell.spec)
    model = cell.spec.compile()
    for obj, count in ((mujoco.mjtObj.mjOBJ_GEOM, old.ngeom), (mujoco.mjtObj.mjOBJ_BODY, old.nbody)):
        for i in range(count):
            if mujoco.mj_id2name(model, obj, i) != mujoco.mj_id2name(old, obj, i):
                raise RuntimeError(f"recompiling the template renumbered {obj.name} {i}")
    room_body = model.body(ROOM_BODY_NAME).id
    room_geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == room_body]
    geom_kind = np.zeros(model.ngeom, dtype=np.int8)
    geom_kind[: old.ngeom] = cell.geom_kind
    geom_kind[room_geoms] = GeomKind.SCENE
    geom_kind.setflags(write=False)
    owner = dict(cell.geom_owner)
    owner.update({g: GeomOwner(GeomKind.SCENE, ROOM_BODY_NAME, "") for g in room_geoms})
    return dataclasses.replace(
        cell,
        model=model,
        mannequins=MappingProxyType({n: b.layout.bind(model) for n, b in cell.mannequins.items()}),
        scene_geom_ids=cell.scene_geom_ids | frozenset(room_geoms),
        geom_kind=geom_kind,
        geom_owner=MappingProxyType(owner),
    )


class SceneTemplate:
    """The worker's reusable cell (see the module docstring).

    Args:
        width, height: image size [px] of the camera.
    """

    def __init__(self, width: int, height: int) -> None:
        self.width, self.height = int(width), int(height)
        cell = build_cell(
            CellSpec(
                occluders=tuple(
                    OccluderSpec(f.kind, (0.0, 0.0), 0.0, f.size_m, name=f.name) for f in FURNITURE
                ),
                humans=(HumanSpec(TARGET, _DEFAULT_DIMS), HumanSpec(OTHER, _DEFAULT_DIMS)),
                cameras=(
                    CameraSpec(
                        CAMERA_NAME,
                        position_m=(2.0, 0.0, 1.0),
                        look_at_m=(0.0, 0.0, 0.0),
                        width_px=self.width,
                        height_px=self.height,
                    ),
                ),
            )
        )
        self.cell = _recompiled(cell)
        model = self.model
        self.camera_id = model.camera(CAMERA_NAME).id
        self.furniture = MappingProxyType({f.name: f for f in FURNITURE})
        self.furniture_body = MappingProxyType({f.name: model.body(f.name).id for f in FURNITURE})
        self.furniture_geoms = MappingProxyType(
            {
                name: np.flatnonzero(model.geom_bodyid == body).astype(np.int64)
                for name, body in self.furniture_body.items()
            }
        )
        self.work_table_geoms = np.flatnonzero(model.geom_bodyid == model.body(WORK_TABLE_NAME).id)
        self.room_geoms = np.flatnonzero(model.geom_bodyid == model.body(ROOM_BODY_NAME).id)
        self.floor_geom = model.geom(FLOOR_GEOM_NAME).id
        self.glass_geoms = np.asarray(sorted(self.cell.glass_geom_ids), dtype=np.int64)
        self.human_geoms = MappingProxyType(
            {name: np.asarray(b.geom_ids, dtype=np.int64) for name, b in self.cell.mannequins.items()}
        )
        self.part_names = tuple(p.name for p in self.cell.mannequins[TARGET].layout.parts)
        self._dims: dict[str, BodyDimensions] = {TARGET: _DEFAULT_DIMS, OTHER: _DEFAULT_DIMS}
        self._park_pos = {
            name: np.array([model.body_pos[model.body(n).id] for n in b.layout.body_names])
            for name, b in self.cell.mannequins.items()
        }
        self._base_groups = model.geom_group.copy()
        self.base_geom_rgba = model.geom_rgba.copy()  # (ngeom, 4) as built: appearance starts from these
        self.base_geom_matid = model.geom_matid.copy()  # (ngeom,)
        self._visibility: KeypointVisibility | None = None
        for name in self.furniture_body:
            self.park_furniture(name)

    @property
    def model(self) -> mujoco.MjModel:
        """The compiled model (modified in place per sequence)."""
        return self.cell.model

    def new_data(self) -> mujoco.MjData:
        """Fresh state: the arm at its ready pose, both mannequins parked under the floor."""
        return self.cell.new_data()

    # --- furniture ---------------------------------------------------------------------------
    def park_furniture(self, name: str) -> None:
        """Move furniture ``name`` under the floor (out of every view and ray)."""
        body = self.furniture_body[name]
        self.model.body_pos[body] = (0.0, 0.0, PARK_Z_M)
        self.model.body_quat[body] = (1.0, 0.0, 0.0, 0.0)

    def place_furniture(self, name: str, xy_m: tuple[float, float], yaw_rad: float) -> None:
        """Stand furniture ``name`` on the floor at ``xy_m`` [m, world] with yaw ``yaw_rad`` [rad]."""
        body = self.furniture_body[name]
        self.model.body_pos[body] = (float(xy_m[0]), float(xy_m[1]), FLOOR_Z_M)
        half = 0.5 * float(yaw_rad)
        self.model.body_quat[body] = (np.cos(half), 0.0, 0.0, np.sin(half))

    # --- people ------------------------------------------------------------------------------
    def set_body_shape(self, human: str, dims: BodyDimensions) -> None:
        """Size ``human``'s capsules for ``dims`` (physical radii, as ``add_mannequin`` does)."""
        model = self.model
        geoms = self.human_geoms[human]
        parts = self.cell.mannequins[human].layout.parts
        lengths = body_part_lengths(dims, parts)
        radii = np.array([p.body_radius_m(dims) for p in parts])
        half = 0.5 * lengths
        model.geom_size[geoms, 0] = radii
        model.geom_size[geoms, 1] = half
        model.geom_rbound[geoms] = radii + half
        aabb = np.zeros((len(geoms), 6))
        aabb[:, 3], aabb[:, 4], aabb[:, 5] = radii, radii, radii + half
        model.geom_aabb[geoms] = aabb
        for g, box in zip(geoms, aabb, strict=True):
            body = model.geom_bodyid[g]
            if model.body_bvhnum[body] != 1:
                raise RuntimeError(f"mannequin body {model.body(body).name!r} is not a one-geom body")
            model.bvh_aabb[model.body_bvhadr[body]] = box
        self._dims[human] = dims
        self._visibility = None

    def dims(self, human: str) -> BodyDimensions:
        """The body dimensions ``human`` was last sized for."""
        return self._dims[human]

    def part_segments(self, human: str, keypoints_world_m: np.ndarray) -> np.ndarray:
        """(P, 2, 3) capsule segments [m, world] of ``human`` at keypoints (17, 3)."""
        return body_part_segments(
            keypoints_world_m, self._dims[human], self.cell.mannequins[human].layout.parts
        )

    def part_radii(self, human: str) -> np.ndarray:
        """(P,) capsule radii [m] of ``human``."""
        parts = self.cell.mannequins[human].layout.parts
        return np.array([p.body_radius_m(self._dims[human]) for p in parts])

    def part_poses(
        self, human: str, keypoints_world_m: np.ndarray, dims: BodyDimensions | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Mocap poses of ``human``'s capsules at keypoints (..., 17, 3) [m, world]: positions
        (..., P, 3) [m] and quaternions (..., P, 4) (w, x, y, z); ``dims`` default: its current shape."""
        dims = self._dims[human] if dims is None else dims
        parts = self.cell.mannequins[human].layout.parts
        return segment_poses(body_part_segments(keypoints_world_m, dims, parts))

    def pose_human(self, data: mujoco.MjData, human: str, pos: np.ndarray, quat: np.ndarray) -> None:
        """Write one frame of ``human``'s capsule poses, (P, 3) [m] and (P, 4), into ``data``."""
        self.cell.mannequins[human].apply(data, pos, quat)

    def park_human(self, data: mujoco.MjData, human: str) -> None:
        """Put ``human`` back under the floor."""
        binding = self.cell.mannequins[human]
        data.mocap_pos[binding.mocap_ids] = self._park_pos[human]
        data.mocap_quat[binding.mocap_ids] = (1.0, 0.0, 0.0, 0.0)

    # --- robot and camera --------------------------------------------------------------------
    def set_robot(self, data: mujoco.MjData, q_rad: np.ndarray) -> None:
        """Arm joint positions (7,) [rad] (kinematic: no physics step follows)."""
        data.qpos[self.cell.robot_qpos_adr] = q_rad

    def set_camera(self, position_m: np.ndarray, look_at_m: np.ndarray, fovy_deg: float) -> None:
        """Point the camera from ``position_m`` at ``look_at_m`` [m, world], vertical FoV [deg]."""
        model = self.model
        model.cam_pos[self.camera_id] = position_m
        model.cam_quat[self.camera_id] = look_at_quat(tuple(position_m), tuple(look_at_m))
        if model.cam_fovy[self.camera_id] != fovy_deg:
            model.cam_fovy[self.camera_id] = fovy_deg
            self._visibility = None

    def K(self) -> np.ndarray:
        """(3, 3) camera intrinsics [px] at the template's image size (as ``RgbdRenderer``)."""
        return camera_intrinsics(float(self.model.cam_fovy[self.camera_id]), self.width, self.height)

    def T_world_camera(self, data: mujoco.MjData) -> np.ndarray:
        """(4, 4) OpenCV camera pose in the world for the state in ``data`` (after ``update``)."""
        return T_world_camera(self.model, data, self.camera_id)

    def update(self, data: mujoco.MjData) -> None:
        """Recompute geom, body and camera poses (``mj_kinematics`` + ``mj_camlight``)."""
        mujoco.mj_kinematics(self.model, data)
        mujoco.mj_camlight(self.model, data)

    def contacts(self, data: mujoco.MjData) -> list[tuple[int, int]]:
        """Geom id pairs in contact in the current pose (runs ``mj_collision``; call ``update`` first)."""
        mujoco.mj_collision(self.model, data)
        return [(int(data.contact[i].geom1), int(data.contact[i].geom2)) for i in range(data.ncon)]

    def visibility(self) -> KeypointVisibility:
        """A ``KeypointVisibility`` for the camera that reflects the current sizes and FoV."""
        if self._visibility is None:
            self._visibility = KeypointVisibility(self.cell, CAMERA_NAME, robot_geometry="visual")
        return self._visibility

    @contextmanager
    def only_drawn(self, geom_ids: np.ndarray) -> Iterator[None]:
        """Within the block every geom but ``geom_ids`` is in a group no renderer or ray cast enables
        (e.g. to render one person alone, or one body part)."""
        groups = self.model.geom_group
        keep = self._base_groups.copy()
        hidden = np.ones(len(keep), dtype=bool)
        hidden[np.asarray(geom_ids, dtype=np.int64)] = False
        keep[hidden] = _HIDDEN_GROUP
        groups[:] = keep
        try:
            yield
        finally:
            groups[:] = self._base_groups
