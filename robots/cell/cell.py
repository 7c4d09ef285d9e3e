"""The composed work cell: Panda on its table, furniture, mannequins, cameras, in one MjModel.

``build_cell(CellSpec) -> Cell`` starts from ``robots.panda.panda_spec()`` (root ``panda_link0``
at the world origin, the robot base; z up) and adds the floor (``FLOOR_Z_M``), lights, the robot's
work table (top at z = 0), the occluders, one mocap mannequin per human and the cameras, then
compiles. ``Cell`` keeps the compiled model and the index bookkeeping everything else needs:
robot qpos/dof/actuator indices in ``panda_joint1..7`` order, mannequin bindings, and which geom
belongs to the robot (which link), to which human (which body part) or to the scene.

Why not ``MjSpec.attach``: attaching the Panda with an empty prefix (needed to keep the contract's
names ``panda_joint1`` ...) makes MuJoCo 4.0.1 warn on every compile and append to
``MUJOCO_LOG.TXT`` in the working directory. Building on the Panda spec itself gives the same model
without that; the Panda spec sets only ``compiler.degree = False`` and ``autolimits``, which the
scene code is written for (radians, explicit limits).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from enum import IntEnum
from types import MappingProxyType
from typing import Annotated, Any, NamedTuple, Self

import mujoco
import numpy as np
from pydantic import BeforeValidator, Field, model_validator

from robots.cell._validation import Name
from robots.cell.cameras import WORLD_MOUNT, CameraSpec, add_camera
from robots.cell.environment import FLOOR_GEOM_NAME, FLOOR_Z_M, add_floor, add_lights
from robots.cell.errors import CellError, InvalidCellConfig
from robots.cell.furniture import WORK_TABLE_NAME, WORK_TABLE_SIZE_XY_M, WORK_TABLE_XY_M, add_work_table
from robots.cell.glass import glass_geom_ids
from robots.cell.occluders import OccluderSpec, add_occluder
from robots.config_model import (
    FieldError,
    PositiveFloat,
    PositiveInt,
    Probability,
    as_tuple,
    build,
    config_model,
    named_field,
    vector,
)
from robots.human.anthropometry import BodyDimensions
from robots.human.body_parts import NUM_BODY_PARTS
from robots.human.mannequin import DEFAULT_MANNEQUIN_RGBA, MannequinBinding, add_mannequin
from robots.panda.description import ARM_JOINT_NAMES, ROBOT_LINK_NAMES
from robots.panda.mujoco_model import panda_spec

__all__ = [
    "DEFAULT_TIMESTEP_S",
    "HUMAN_PARK_XY_M",
    "HUMAN_PARK_Z_M",
    "Cell",
    "CellBuildError",
    "CellSpec",
    "GeomKind",
    "GeomOwner",
    "HumanSpec",
    "build_cell",
]

DEFAULT_TIMESTEP_S = 1.0 / 1200.0
ROBOT_ROOT_BODY = "panda_link0"
HOME_KEYFRAME = "home"
# Where the mannequins wait until a motion moves them: under the floor (the floor plane hides them
# from every camera above it; mannequins do not collide with the scene), human k at
# (x, y + 3 k, HUMAN_PARK_Z_M) [m] plus add_mannequin's own spread of the parts.
HUMAN_PARK_XY_M = (-6.0, 0.0)
HUMAN_PARK_Z_M = FLOOR_Z_M - 3.0
_MIN_OFFSCREEN_PX = (640, 480)
_config = config_model(named_field(InvalidCellConfig))
Rgba = vector(4, Probability)  # entries in [0, 1]
PartRgba = Annotated[tuple[Rgba, ...], Field(min_length=NUM_BODY_PARTS, max_length=NUM_BODY_PARTS)]
Timestep = Annotated[float, Field(gt=0.0, le=0.01)]  # [s]; at most 10 ms for the stiff servos
TableXY = vector(2)  # [m]
TableSize = vector(2, PositiveFloat)  # [m]


class CellBuildError(CellError):
    """MuJoCo rejected the composed cell (the compiler's message is chained)."""


class GeomKind(IntEnum):
    """Who a geom belongs to (``Cell.geom_kind`` holds one per geom)."""

    OTHER = 0
    ROBOT = 1
    HUMAN = 2
    SCENE = 3


class GeomOwner(NamedTuple):
    """Owner of one geom: ``kind``; ``name`` = robot link / human name / scene body; ``part`` =
    human body part (``""`` for robot and scene geoms)."""

    kind: GeomKind
    name: str
    part: str


@_config
class HumanSpec:
    """One person in the cell: mannequin prefix ``name``, body dimensions, and the capsules' colour:
    one ``rgba`` for all, or ``part_rgba``, one per body part in ``BODY_PARTS`` order (what they
    wear, ``robots.human.outfit``), which takes precedence."""

    name: Name
    dims: BodyDimensions
    rgba: Rgba = DEFAULT_MANNEQUIN_RGBA
    part_rgba: PartRgba | None = None


def _human_specs(value: Any) -> Any:
    """``CellSpec.humans``: a ``(name, dims, rgba)`` tuple or list as a ``HumanSpec``, with its own error."""
    if not isinstance(value, tuple | list):
        return value
    humans = []
    for i, human in enumerate(value):
        if isinstance(human, tuple | list):
            try:
                human = build(HumanSpec, *human)
            except InvalidCellConfig as e:
                raise FieldError(str(i), str(e)) from None
        humans.append(human)
    return tuple(humans)


@_config
class CellSpec:
    """What is in the cell. The robot base is fixed at the world origin, on the work table.

    Attributes:
        occluders: furniture; unnamed ones become ``"<kind>_<index>"``.
        humans: ``HumanSpec`` or ``(name, BodyDimensions, rgba)`` tuples (converted).
        cameras: RGB-D cameras (world or robot-body mounted).
        timestep_s: physics step [s] (default 1/1200; at most 0.01 s for the stiff servos).
        solver_iterations, ls_iterations: Newton solver / line-search iteration caps (low for speed;
            the cell's contacts are few and soft).
        work_table_xy_m, work_table_size_xy_m: the robot's table footprint centre and size [m].
    """

    occluders: Annotated[tuple[OccluderSpec, ...], BeforeValidator(as_tuple)] = ()
    humans: Annotated[tuple[HumanSpec, ...], BeforeValidator(_human_specs)] = ()
    cameras: Annotated[tuple[CameraSpec, ...], BeforeValidator(as_tuple)] = ()
    timestep_s: Timestep = DEFAULT_TIMESTEP_S
    solver_iterations: PositiveInt = 20
    ls_iterations: PositiveInt = 10
    work_table_xy_m: TableXY = WORK_TABLE_XY_M
    work_table_size_xy_m: TableSize = WORK_TABLE_SIZE_XY_M

    @model_validator(mode="after")
    def _names_unique_and_mounts_on_the_robot(self) -> Self:
        reserved = {*ROBOT_LINK_NAMES, WORK_TABLE_NAME, FLOOR_GEOM_NAME, "world"}
        seen: dict[str, str] = {}
        for field, names in (
            ("occluders", self.occluder_names),
            ("humans", tuple(h.name for h in self.humans)),
            ("cameras", tuple(c.name for c in self.cameras)),
        ):
            for i, name in enumerate(names):
                where = f"{field}[{i}].name"
                if name in reserved:
                    raise FieldError(where, f"{name!r} is reserved (robot links, work table, floor)")
                if name in seen and (field != "cameras" or seen[name] == "cameras"):
                    raise FieldError(where, f"duplicate name {name!r} (also in CellSpec.{seen[name]})")
                seen.setdefault(name, field)
        mounts = sorted(ROBOT_LINK_NAMES)
        for i, cam in enumerate(self.cameras):
            if cam.mount != WORLD_MOUNT and cam.mount not in ROBOT_LINK_NAMES:
                raise FieldError(
                    f"cameras[{i}].mount", f"{cam.mount!r} is not 'world' or a robot body: {mounts}"
                )
        return self

    @property
    def occluder_names(self) -> tuple[str, ...]:
        """Body name of each occluder (its ``name`` or ``"<kind>_<index>"``)."""
        return tuple(o.name or f"{o.kind}_{i}" for i, o in enumerate(self.occluders))


@dataclass(frozen=True, eq=False)
class Cell:
    """A compiled cell and its index bookkeeping (read-only after ``build_cell``).

    Attributes:
        config: the ``CellSpec`` it was built from.
        spec: the ``mujoco.MjSpec`` that was compiled (edit + ``spec.compile()`` for variants).
        model: the compiled model.
        robot_qpos_adr, robot_dof_adr, robot_actuator_ids: (7,) int indices into ``qpos``,
            ``qvel``/``qacc`` and ``ctrl``, in ``panda_joint1..7`` order.
        robot_body_ids: ids of the Panda's bodies (``panda_link0`` subtree).
        mannequins: ``MannequinBinding`` by human name.
        robot_geom_ids, human_geom_ids, scene_geom_ids, glass_geom_ids: geom id sets (robot geoms
            include the visual meshes; glass geoms are also scene geoms).
        geom_kind: (ngeom,) int8 ``GeomKind`` per geom (for vectorised classification).
        geom_owner: ``GeomOwner`` per geom id (robot link / human + body part / scene body).
        camera_names: the cell's cameras, in ``CellSpec.cameras`` order.
        home_key_id: id of the ``home`` keyframe.
    """

    config: CellSpec
    spec: mujoco.MjSpec
    model: mujoco.MjModel
    robot_qpos_adr: np.ndarray
    robot_dof_adr: np.ndarray
    robot_actuator_ids: np.ndarray
    robot_body_ids: frozenset[int]
    mannequins: Mapping[str, MannequinBinding]
    robot_geom_ids: frozenset[int]
    human_geom_ids: frozenset[int]
    scene_geom_ids: frozenset[int]
    glass_geom_ids: frozenset[int]
    geom_kind: np.ndarray
    geom_owner: Mapping[int, GeomOwner]
    camera_names: tuple[str, ...]
    home_key_id: int

    def new_data(self, q_rad: Sequence[float] | np.ndarray | None = None) -> mujoco.MjData:
        """A fresh ``MjData`` at the ``home`` keyframe, or with the arm at ``q_rad`` (7,) [rad].

        Velocities are zero, the position servos hold the pose (``ctrl = q``), mannequins stand
        parked under the floor (``HUMAN_PARK_Z_M``); ``mj_forward`` has run.
        """
        data = mujoco.MjData(self.model)
        mujoco.mj_resetDataKeyframe(self.model, data, self.home_key_id)
        if q_rad is not None:
            q = np.asarray(q_rad, dtype=float)
            if q.shape != (len(ARM_JOINT_NAMES),) or not np.all(np.isfinite(q)):
                raise InvalidCellConfig("q_rad", f"expected 7 finite joint angles [rad], got {q_rad!r}")
            lo, hi = self.model.jnt_range[self.robot_joint_ids].T
            if np.any(q < lo) or np.any(q > hi):
                raise InvalidCellConfig("q_rad", f"outside the joint limits: {q.tolist()}")
            data.qpos[self.robot_qpos_adr] = q
            data.ctrl[self.robot_actuator_ids] = q
        mujoco.mj_forward(self.model, data)
        return data

    @property
    def robot_joint_ids(self) -> np.ndarray:
        """(7,) joint ids of ``panda_joint1..7``."""
        return np.array([self.model.joint(n).id for n in ARM_JOINT_NAMES], dtype=np.int64)

    def robot_q(self, data: mujoco.MjData) -> np.ndarray:
        """(7,) arm joint positions [rad] (a copy)."""
        return data.qpos[self.robot_qpos_adr].copy()

    def robot_qd(self, data: mujoco.MjData) -> np.ndarray:
        """(7,) arm joint velocities [rad/s] (a copy)."""
        return data.qvel[self.robot_dof_adr].copy()


NEAR_CLIP_M = 0.01  # every camera's near clip plane [m]: 1 cm, for a camera on the wrist
FAR_CLIP_M = 50.0  # and its far one [m], beyond any depth sensor's range


def _configure(spec: mujoco.MjSpec, config: CellSpec) -> None:
    spec.modelname = "hri_cell"
    spec.option.timestep = config.timestep_s
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.solver = mujoco.mjtSolver.mjSOL_NEWTON
    spec.option.iterations = config.solver_iterations
    spec.option.ls_iterations = config.ls_iterations
    width = max([_MIN_OFFSCREEN_PX[0], *(c.width_px for c in config.cameras)])
    height = max([_MIN_OFFSCREEN_PX[1], *(c.height_px for c in config.cameras)])
    spec.visual.global_.offwidth = width
    spec.visual.global_.offheight = height
    spec.visual.quality.shadowsize = 0  # shadows are off in our renders: no shadow map
    spec.visual.quality.offsamples = 0  # no multisampling: 2x faster software rendering, crisp masks


def build_cell(config: CellSpec) -> Cell:
    """Compose and compile the cell described by ``config`` (see the module docstring).

    Raises:
        InvalidCellConfig: an asset, camera or name is invalid.
        CellBuildError: MuJoCo's compiler rejected the result.
    """
    spec = panda_spec()
    root = spec.body(ROBOT_ROOT_BODY)
    if root is None or np.linalg.norm(np.asarray(root.pos)) > 1e-12:
        raise CellBuildError(f"robots.panda.panda_spec() must have {ROBOT_ROOT_BODY!r} at the origin")
    _configure(spec, config)
    add_floor(spec)
    add_lights(spec)
    add_work_table(spec, WORK_TABLE_NAME, config.work_table_xy_m, 0.0, config.work_table_size_xy_m)
    for occluder, name in zip(config.occluders, config.occluder_names, strict=True):
        add_occluder(spec, occluder, name)
    layouts = {}
    for k, human in enumerate(config.humans):
        layout = add_mannequin(spec, human.name, human.dims, human.part_rgba or human.rgba)
        for body_name in layout.body_names:
            body = spec.body(body_name)
            x, y, z = body.pos
            body.pos = [HUMAN_PARK_XY_M[0] + x, HUMAN_PARK_XY_M[1] + 3.0 * k + y, HUMAN_PARK_Z_M + z]
        layouts[human.name] = layout
    for cam in config.cameras:
        add_camera(spec, cam)
    try:
        model = spec.compile()
    except ValueError as e:
        raise CellBuildError(f"MuJoCo could not compile the cell: {e}") from e
    # MuJoCo's clip planes are fractions of the scene's extent: fixed in metres instead, so that
    # what a camera sees does not depend on how far the farthest object stands (a workbench
    # 1 km away made the near clip 2 m and hid the operator)
    model.vis.map.znear = NEAR_CLIP_M / model.stat.extent
    model.vis.map.zfar = FAR_CLIP_M / model.stat.extent
    return _index(config, spec, model, layouts)


def _index(config: CellSpec, spec: mujoco.MjSpec, model: mujoco.MjModel, layouts: Mapping) -> Cell:
    """Collect the indices of the compiled cell."""
    joint_ids = [model.joint(n).id for n in ARM_JOINT_NAMES]
    root_id = model.body(ROBOT_ROOT_BODY).id
    robot_bodies = frozenset(int(b) for b in np.flatnonzero(model.body_rootid == root_id))
    mannequins = {name: layout.bind(model) for name, layout in layouts.items()}

    geom_kind = np.zeros(model.ngeom, dtype=np.int8)
    owner: dict[int, GeomOwner] = {}
    scene_bodies = {model.body(n).id for n in (WORK_TABLE_NAME, *config.occluder_names)}
    for g in range(model.ngeom):
        body = int(model.geom_bodyid[g])
        if body in robot_bodies:
            owner[g] = GeomOwner(GeomKind.ROBOT, model.body(body).name, "")
        elif body in scene_bodies or model.geom(g).name == FLOOR_GEOM_NAME:
            owner[g] = GeomOwner(GeomKind.SCENE, model.body(body).name if body else FLOOR_GEOM_NAME, "")
    for human, binding in mannequins.items():
        for part, g in zip(binding.layout.parts, binding.geom_ids, strict=True):
            owner[int(g)] = GeomOwner(GeomKind.HUMAN, human, part.name)
    for g, o in owner.items():
        geom_kind[g] = o.kind
    geom_kind.setflags(write=False)

    def ids_of(kind: GeomKind) -> frozenset[int]:
        return frozenset(int(g) for g in np.flatnonzero(geom_kind == kind))

    key_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, HOME_KEYFRAME)
    if key_id < 0:
        raise CellBuildError(f"the Panda spec has no {HOME_KEYFRAME!r} keyframe")
    return Cell(
        config=config,
        spec=spec,
        model=model,
        robot_qpos_adr=_frozen(model.jnt_qposadr[joint_ids]),
        robot_dof_adr=_frozen(model.jnt_dofadr[joint_ids]),
        robot_actuator_ids=_frozen([model.actuator(n).id for n in ARM_JOINT_NAMES]),
        robot_body_ids=robot_bodies,
        mannequins=MappingProxyType(mannequins),
        robot_geom_ids=ids_of(GeomKind.ROBOT),
        human_geom_ids=ids_of(GeomKind.HUMAN),
        scene_geom_ids=ids_of(GeomKind.SCENE),
        glass_geom_ids=frozenset(int(g) for g in glass_geom_ids(model)),
        geom_kind=geom_kind,
        geom_owner=MappingProxyType(owner),
        camera_names=tuple(c.name for c in config.cameras),
        home_key_id=key_id,
    )


def _frozen(values: Sequence[int] | np.ndarray) -> np.ndarray:
    arr = np.asarray(values, dtype=np.int64).copy()
    arr.setflags(write=False)
    return arr
