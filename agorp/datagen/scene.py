"""Sampling one sequence's scene: people, camera, robot motion and furniture, with severity control.

``SceneSampler(template, config).sample(sequence_id) -> SequenceScene`` draws everything that
decides geometry (nothing about appearance) from the sequence's geometry stream, seeded by
``(config.seed, sequence_id)``, so the rendering and the keypoints-only modes get the same scene:

1. **target person**: body shape (height 1.5-1.95 m, 3 % proportion variation) and a
   ``random_sequence`` of ``TARGET_STEPS`` intention steps; the window of ``sequence_length``
   frames at ``rate_hz`` is centred on a random instant of a step drawn uniformly (so the 12
   intentions are about equally represented); the person must stay inside the room and
   ``TABLE_CLEARANCE_M`` off the robot's table;
2. **camera** (``camera_pose``): a robot-base or cell camera that keeps at least ``MIN_IN_VIEW``
   joints in the image in every frame (best of ``CAMERA_TRIES`` draws);
3. **aimed bucket**, drawn from ``BUCKET_WEIGHTS`` (a good share moderate and severe);
4. **robot**: a smooth random arm move (``robot_motion``) that touches neither a person, the
   table nor the camera; of up to ``ROBOT_TRIES`` draws the first whose occlusion of the target
   fits the aimed bucket, else the nearest (the arm is an occluder too);
5. **severity control**: up to ``OCCLUDER_CANDIDATES`` layouts of one or two occluders
   (furniture or a second person, standing or walking across) on the line of sight; each valid
   layout is scored by ray casting every frame (``KeypointVisibility``, the same test the
   annotations use), layouts the arm would touch are dropped, and the one whose mean occluded
   fraction falls in (or nearest to) the aimed bucket wins (none is added if the arm alone fits).
   A glass partition stands across the line of sight in ``GLASS_PROB`` of the sequences (depth
   invalid, RGB sees through it, keypoints stay visible), and unused furniture is placed off the
   line of sight as clutter with ``CLUTTER_PROB`` each; a background person appears with
   ``BACKGROUND_PERSON_PROB`` when no person occludes.

   With ``occlusion_profile = "onset"`` (``GenerationConfig``) the aimed bucket is ``"onset"``
   instead: the arm's move aims at light occlusion, and the occluder is a second person walking
   onto the line of sight, arriving within ``ONSET_ARRIVAL`` of the window and standing there;
   of up to ``OCCLUDER_CANDIDATES`` such people the one whose per-frame occluded fractions come
   nearest to the onset (``_onset_distance``: the first ``ONSET_LEAD_FRAMES`` frames at most light,
   the last ``ONSET_TAIL_SHARE`` of them severe) wins.

Validity rules (floor plan, ``placement``): furniture keeps ``PERSON_CLEARANCE_M`` from every
person's pelvis path, ``CAMERA_CLEARANCE_M`` from the camera, ``FURNITURE_GAP_M`` from other
furniture and the robot's table (clutter, whose layout is not checked against the arm's motion,
stays out of the robot's keep-out disc), and stays inside the room; the second person keeps
``PEOPLE_SEPARATION_M`` from the target in every frame, ``OTHER_CAMERA_DISTANCE_M`` from the
camera and ``OTHER_ROBOT_DISTANCE_M`` (``BACKGROUND_ROBOT_DISTANCE_M`` for a background person)
from the robot base. The mannequins
are kinematic and would otherwise pass through furniture and each other.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from agorp.datagen.camera_pose import CameraPose, sample_camera_pose
from agorp.datagen.config import ONSET_LEAD_FRAMES, GenerationConfig
from agorp.datagen.placement import (
    ROBOT_KEEP_OUT_RADIUS_M,
    ROOM_HALF_EXTENT_M,
    WORK_TABLE_FOOTPRINT,
    Footprint,
    point_segment_distance,
)
from agorp.datagen.projection import camera_points, project
from agorp.datagen.robot_motion import RobotTrajectory, sample_robot_trajectory
from agorp.datagen.severity import SEVERITY_BOUNDS, SEVERITY_BUCKETS
from agorp.datagen.streams import stream_rng
from agorp.datagen.template import OTHER, TARGET, SceneTemplate
from robots.cell import GeomKind
from robots.human import BodyDimensions, Keypoint
from robots.human.motion import (
    HumanStart,
    Intention,
    MotionSequence,
    MotionStep,
    SamplingContext,
    random_sequence,
    random_step,
)

__all__ = [
    "BUCKET_WEIGHTS",
    "Placement",
    "SceneSampler",
    "SequenceScene",
    "apply_scene",
    "pose_frame",
    "sample_target_motion",
]

BUCKET_WEIGHTS: dict[str, float] = {"unoccluded": 0.22, "light": 0.20, "moderate": 0.29, "severe": 0.29}
TARGET_STEPS = 3
TARGET_TRIES = 20
CAMERA_TRIES = 12
ROBOT_TRIES = 8
MIN_IN_VIEW = 11  # joints of 17 that must project into the image in every frame
OCCLUDER_CANDIDATES = 12
CANDIDATE_TRIES = 48
GLASS_PROB = 0.3
CLUTTER_PROB = 0.4
BACKGROUND_PERSON_PROB = 0.25
PERSON_CLEARANCE_M = 0.4
CAMERA_CLEARANCE_M = 0.3
FURNITURE_GAP_M = 0.1
PEOPLE_SEPARATION_M = 0.6
OTHER_ROBOT_DISTANCE_M = 0.7  # an occluding person: the robot's actual motion is checked too
BACKGROUND_ROBOT_DISTANCE_M = 1.1  # clutter and background people (no contact check): beyond reach
OTHER_CAMERA_DISTANCE_M = 1.0  # closer, the second person's torso fills the image
TABLE_CLEARANCE_M = 0.15
LOS_CORRIDOR_M = 0.5  # clutter keeps this far from the line of sight
ROBOT_CAMERA_CLEARANCE_M = 0.06
# Lateral spread [m] of occluders about the line of sight per aimed bucket (smaller: more overlap).
LATERAL_SIGMA_M = {"light": 0.45, "moderate": 0.3, "severe": 0.15}
TWO_OCCLUDER_PROB = {"light": 0.1, "moderate": 0.3, "severe": 0.5}
OTHER_STANDING_INTENTIONS = (
    Intention.IDLE,
    Intention.WAVE,
    Intention.POINT,
    Intention.INSPECT,
    Intention.REACH,
    Intention.GRASP,
)
PERSON = "person"  # the second mannequin as an occluder candidate
ONSET = "onset"  # the aimed "bucket" of an onset sequence (GenerationConfig.occlusion_profile)
ONSET_ARRIVAL = (0.4, 0.6)  # share of the window at which the onset's occluder reaches the line of sight
ONSET_TAIL_SHARE = 0.3  # share of an onset sequence's frames, at its end, that must be severe


@dataclass(frozen=True)
class Placement:
    """Furniture ``name`` standing at ``xy_m`` [m, world] with yaw ``yaw_rad`` [rad]."""

    name: str
    xy_m: tuple[float, float]
    yaw_rad: float


@dataclass(frozen=True, eq=False)
class SequenceScene:
    """Everything geometric about one sequence (arrays are per frame, L = sequence length).

    Attributes:
        sequence_id: the sequence.
        times_s: (L,) motion time of each frame [s] (the frame's stamp).
        target_dims: the target's body dimensions.
        target_keypoints_m: (L, 17, 3) target COCO keypoints [m, world].
        intentions: (L,) int64 ``Intention`` of the target per frame.
        target_pose: capsule poses of the target per frame: positions (L, P, 3) [m], quaternions (L, P, 4).
        other_dims, other_keypoints_m, other_pose: the second person (None when absent), as the target.
        camera: the camera pose.
        robot: the arm's move; ``robot_q_rad`` (L, 7) [rad] its joint positions per frame.
        furniture: the placed furniture (the rest is parked).
        aimed_bucket: the severity bucket the occluder placement aimed for (``"onset"``: in view,
            then hidden).
        other_role: ``"occluder"``, ``"background"`` or ``""`` (no second person).
    """

    sequence_id: int
    times_s: np.ndarray
    target_dims: BodyDimensions
    target_keypoints_m: np.ndarray
    target_pose: tuple[np.ndarray, np.ndarray]
    intentions: np.ndarray
    other_dims: BodyDimensions | None
    other_keypoints_m: np.ndarray | None
    other_pose: tuple[np.ndarray, np.ndarray] | None
    camera: CameraPose
    robot: RobotTrajectory
    robot_q_rad: np.ndarray
    furniture: tuple[Placement, ...]
    aimed_bucket: str
    other_role: str


def apply_scene(template: SceneTemplate, scene: SequenceScene) -> None:
    """Set the model for ``scene``: body shapes, furniture (placed or parked), camera."""
    template.set_body_shape(TARGET, scene.target_dims)
    if scene.other_dims is not None:
        template.set_body_shape(OTHER, scene.other_dims)
    placed = {p.name: p for p in scene.furniture}
    for name in template.furniture_body:
        if name in placed:
            template.place_furniture(name, placed[name].xy_m, placed[name].yaw_rad)
        else:
            template.park_furniture(name)
    template.set_camera(
        np.asarray(scene.camera.position_m), np.asarray(scene.camera.look_at_m), scene.camera.fovy_deg
    )


def pose_frame(template: SceneTemplate, data: mujoco.MjData, scene: SequenceScene, k: int) -> None:
    """Pose the people and the arm for frame ``k`` of ``scene`` and update the kinematics."""
    template.pose_human(data, TARGET, scene.target_pose[0][k], scene.target_pose[1][k])
    if scene.other_pose is None:
        template.park_human(data, OTHER)
    else:
        template.pose_human(data, OTHER, scene.other_pose[0][k], scene.other_pose[1][k])
    template.set_robot(data, scene.robot_q_rad[k])
    template.update(data)


def _pelvis_xy(keypoints_m: np.ndarray) -> np.ndarray:
    """(L, 2) ground point under the hip midpoint per frame [m]."""
    return 0.5 * (keypoints_m[:, Keypoint.LEFT_HIP, :2] + keypoints_m[:, Keypoint.RIGHT_HIP, :2])


def _in_room(xy: np.ndarray, margin_m: float = 0.0) -> bool:
    return bool(np.all(np.abs(xy) <= ROOM_HALF_EXTENT_M - margin_m))


def _bucket_distance(fraction: float | None, bucket: str) -> float:
    """0 if ``fraction`` lies in ``bucket``, else its distance to the bucket's bounds (inf if None)."""
    if fraction is None:
        return np.inf
    lo, hi = SEVERITY_BOUNDS[bucket]
    if lo < fraction <= hi:
        return 0.0
    return max(lo - fraction, fraction - hi, 0.0) + 1e-6  # the lower bound is exclusive


def _onset_distance(hidden_counts: np.ndarray) -> float:
    """0 if a sequence's per-frame hidden joint counts (L,) of 17 follow an onset: the first
    ``ONSET_LEAD_FRAMES`` frames at most light, the last ``ONSET_TAIL_SHARE`` of the frames severe;
    else the summed shortfall in occluded fraction."""
    fraction = np.asarray(hidden_counts, dtype=float) / 17.0
    tail = max(1, round(ONSET_TAIL_SHARE * len(fraction)))
    lead_excess = np.maximum(fraction[:ONSET_LEAD_FRAMES] - SEVERITY_BOUNDS["light"][1], 0.0)
    severe_from = SEVERITY_BOUNDS["severe"][0]  # exclusive
    tail_short = np.where(fraction[-tail:] > severe_from, 0.0, severe_from - fraction[-tail:] + 1e-6)
    return float(lead_excess.sum() + tail_short.sum())


def sample_target_motion(
    rng: np.random.Generator, sequence_length: int, rate_hz: float
) -> tuple[np.ndarray, BodyDimensions, np.ndarray, np.ndarray]:
    """The target person's motion as every dataset sequence draws it, before any rendering.

    A body of height 1.5-1.95 m performs a random sequence of ``TARGET_STEPS`` intentions; a
    window of ``sequence_length`` frames at ``rate_hz`` is centred on a random time within one
    of its steps, redrawn (at most ``TARGET_TRIES`` times) until the pelvis stays in the room and
    clear of the work table. Returns (times [s] (L,), body dimensions, world keypoints [m]
    (L, 17, 3) in the robot base frame, per-frame intention labels (L,)).
    """
    window = (sequence_length - 1) / rate_hz
    best = None
    for _ in range(TARGET_TRIES):
        dims = BodyDimensions.from_height(float(rng.uniform(1.5, 1.95)), rng=rng, variation=0.03)
        motion = random_sequence(rng, TARGET_STEPS, dims=dims)
        span = motion.spans[int(rng.integers(len(motion.spans)))]
        t_mid = float(rng.uniform(span.t_start_s, span.t_end_s))
        t0 = float(np.clip(t_mid - 0.5 * window, 0.0, max(motion.duration_s - window, 0.0)))
        times = t0 + np.arange(sequence_length) / rate_hz
        best = (times, dims, motion.keypoints(times), motion.intention(times))
        pelvis = _pelvis_xy(best[2])
        if (
            _in_room(pelvis, 0.4)
            and WORK_TABLE_FOOTPRINT.distance_to_points(pelvis).min() >= TABLE_CLEARANCE_M
        ):
            break
    return best


@dataclass
class _Draft:
    """A scene under construction (mutable while the sampler works)."""

    times_s: np.ndarray
    dims: BodyDimensions
    keypoints: np.ndarray
    intentions: np.ndarray
    pose: tuple[np.ndarray, np.ndarray] | None = None
    camera: CameraPose | None = None
    robot: RobotTrajectory | None = None
    robot_q: np.ndarray | None = None
    other: _Other | None = None
    other_role: str = ""

    @property
    def other_keypoints(self) -> np.ndarray | None:
        return None if self.other is None else self.other.keypoints


@dataclass(frozen=True, eq=False)
class _Other:
    """A second person: body shape, keypoints (L, 17, 3) and capsule poses per frame."""

    dims: BodyDimensions
    keypoints: np.ndarray
    pose: tuple[np.ndarray, np.ndarray]


class SceneSampler:
    """Draws ``SequenceScene``s on a worker's template (see the module docstring).

    Args:
        template: the worker's scene template (its model is modified while sampling).
        config: the dataset's generation config (seed, sequence length, rate, image size).
    """

    def __init__(self, template: SceneTemplate, config: GenerationConfig) -> None:
        self.template = template
        self.config = config
        self._data = template.new_data()
        model = template.model
        kinds = template.cell.geom_kind
        self._robot_geoms = np.flatnonzero(kinds == GeomKind.ROBOT)
        robot_capsules = [g for g in self._robot_geoms if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE]
        self._robot_capsules = np.asarray(robot_capsules, dtype=np.int64)
        self._is_robot = np.zeros(model.ngeom, dtype=bool)
        self._is_robot[self._robot_geoms] = True
        self._is_obstacle = np.zeros(model.ngeom, dtype=bool)  # what the arm must not touch
        self._is_obstacle[template.human_geoms[TARGET]] = True
        self._is_obstacle[template.human_geoms[OTHER]] = True
        self._is_obstacle[np.flatnonzero(kinds == GeomKind.SCENE)] = True

    @property
    def window_s(self) -> float:
        """Time from the first to the last frame of a sequence [s]."""
        return (self.config.sequence_length - 1) / self.config.rate_hz

    def sample(self, sequence_id: int) -> SequenceScene:
        """The scene of ``sequence_id`` (deterministic in ``(config.seed, sequence_id)``)."""
        rng = stream_rng(self.config.seed, sequence_id, "geometry")
        draft = self._target(rng)
        self.template.set_body_shape(TARGET, draft.dims)
        draft.pose = self.template.part_poses(TARGET, draft.keypoints)
        for name in self.template.furniture_body:
            self.template.park_furniture(name)
        draft.camera = self._camera(rng, draft)
        onset = self.config.occlusion_profile == "onset"
        if onset:
            bucket = ONSET
            self._robot(rng, draft, "light")
        else:
            bucket = SEVERITY_BUCKETS[
                int(rng.choice(len(SEVERITY_BUCKETS), p=[BUCKET_WEIGHTS[b] for b in SEVERITY_BUCKETS]))
            ]
            self._robot(rng, draft, bucket)
        furniture: list[Placement] = []
        cam_xy = np.asarray(draft.camera.position_m[:2])
        centre_xy = _pelvis_xy(draft.keypoints).mean(axis=0)
        if rng.random() < GLASS_PROB:
            glass = self._line_of_sight_furniture(
                rng, draft, "glass_partition", cam_xy, centre_xy, 0.3, furniture
            )
            if glass is not None and self._mean_occluded_fraction(draft, [glass], None) is not None:
                furniture.append(glass)  # (None: the arm would touch it)
        if onset:
            self._onset_occluder(rng, draft, cam_xy, centre_xy, furniture)
        elif bucket != "unoccluded":
            furniture = self._occluders(rng, draft, bucket, cam_xy, centre_xy, furniture)
        furniture = self._clutter(rng, draft, cam_xy, centre_xy, furniture)
        if draft.other is None and rng.random() < BACKGROUND_PERSON_PROB:
            self._background_person(rng, draft, cam_xy, centre_xy, furniture)
        other = draft.other
        return SequenceScene(
            sequence_id=int(sequence_id),
            times_s=draft.times_s,
            target_dims=draft.dims,
            target_keypoints_m=draft.keypoints,
            target_pose=draft.pose,
            intentions=draft.intentions,
            other_dims=None if other is None else other.dims,
            other_keypoints_m=None if other is None else other.keypoints,
            other_pose=None if other is None else other.pose,
            camera=draft.camera,
            robot=draft.robot,
            robot_q_rad=draft.robot_q,
            furniture=tuple(furniture),
            aimed_bucket=bucket,
            other_role=draft.other_role,
        )

    # --- 1. the target ------------------------------------------------------------------------
    def _target(self, rng: np.random.Generator) -> _Draft:
        times, dims, keypoints, intentions = sample_target_motion(
            rng, self.config.sequence_length, self.config.rate_hz
        )
        return _Draft(times, dims, keypoints, intentions)

    # --- 2. the camera ------------------------------------------------------------------------
    def _in_view_counts(self, draft: _Draft) -> np.ndarray:
        """(L,) joints projecting into the image per frame for the template's current camera."""
        t = self.template
        t.update(self._data)
        T, K = t.T_world_camera(self._data), t.K()
        p = camera_points(T, draft.keypoints.reshape(-1, 3))
        uv = project(K, p)
        inside = (
            (p[:, 2] > 0.05)
            & (uv[:, 0] >= -0.5)
            & (uv[:, 0] <= t.width - 0.5)
            & (uv[:, 1] >= -0.5)
            & (uv[:, 1] <= t.height - 0.5)
        )
        return inside.reshape(len(draft.times_s), -1).sum(axis=1)

    def _camera(self, rng: np.random.Generator, draft: _Draft) -> CameraPose:
        centre = draft.keypoints.reshape(-1, 3).mean(axis=0)
        best, best_count = None, -1
        for _ in range(CAMERA_TRIES):
            pose = sample_camera_pose(
                rng, centre, fovy_range_deg=(self.config.fovy_min_deg, self.config.fovy_max_deg)
            )
            self.template.set_camera(np.asarray(pose.position_m), np.asarray(pose.look_at_m), pose.fovy_deg)
            count = int(self._in_view_counts(draft).min())
            if count > best_count:
                best, best_count = pose, count
            if count >= MIN_IN_VIEW:
                break
        self.template.set_camera(np.asarray(best.position_m), np.asarray(best.look_at_m), best.fovy_deg)
        return best

    # --- 3. the robot -------------------------------------------------------------------------
    def _robot_clear(self, draft: _Draft, q: np.ndarray) -> bool:
        """Whether the arm touches nothing (people, table, furniture) and keeps off the camera."""
        t, data = self.template, self._data
        cam = np.asarray(draft.camera.position_m)
        t.park_human(data, OTHER)
        pos, quat = draft.pose
        for k in range(len(draft.times_s)):
            t.pose_human(data, TARGET, pos[k], quat[k])
            t.set_robot(data, q[k])
            t.update(data)
            if self._robot_touches(t.contacts(data)):
                return False
            if (
                draft.camera.family == "robot_base"
                and self._camera_to_robot_m(data, cam) < ROBOT_CAMERA_CLEARANCE_M
            ):
                return False
        return True

    def _camera_to_robot_m(self, data: mujoco.MjData, point: np.ndarray) -> float:
        """Distance from ``point`` (3,) [m] to the robot's collision capsules (which contain its meshes)."""
        model = self.template.model
        g = self._robot_capsules
        centre = data.geom_xpos[g]  # (G, 3)
        axis = data.geom_xmat[g].reshape(-1, 3, 3)[:, :, 2]
        half = model.geom_size[g, 1]
        along = np.clip(np.einsum("gk,gk->g", point - centre, axis), -half, half)
        closest = centre + along[:, None] * axis
        return float((np.linalg.norm(point - closest, axis=1) - model.geom_size[g, 0]).min())

    def _robot(self, rng: np.random.Generator, draft: _Draft, bucket: str) -> None:
        """The arm's move: of up to ``ROBOT_TRIES`` draws that touch nothing, the first whose
        occlusion of the target alone fits ``bucket``, else the nearest (the arm is an occluder too)."""
        rel = draft.times_s - draft.times_s[0]
        best: tuple[float, RobotTrajectory, np.ndarray] | None = None
        for _ in range(ROBOT_TRIES):
            traj = sample_robot_trajectory(rng, self.window_s)
            q = traj.q(rel)
            draft.robot, draft.robot_q = traj, q
            if not self._robot_clear(draft, q):
                continue
            score = _bucket_distance(self._mean_occluded_fraction(draft, [], None), bucket)
            if best is None or score < best[0]:
                best = (score, traj, q)
            if score == 0.0:
                break
        if best is not None:  # else keep the last draw (it touches something: rare, see the report)
            draft.robot, draft.robot_q = best[1], best[2]

    # --- 4. occluders -------------------------------------------------------------------------
    def _furniture_ok(
        self,
        draft: _Draft,
        footprint: Footprint,
        cam_xy: np.ndarray,
        placed: list[Placement],
        checked_against_robot: bool,
    ) -> bool:
        """Floor-plan validity of one piece of furniture (see the module docstring).

        ``checked_against_robot``: its layout is scored with the arm's contacts, so it only has to
        keep off the robot's table; otherwise it stays out of the robot's keep-out disc.
        """
        people = [_pelvis_xy(draft.keypoints)]
        if draft.other_keypoints is not None:
            people.append(_pelvis_xy(draft.other_keypoints))
        if any(footprint.distance_to_points(p).min() < PERSON_CLEARANCE_M for p in people):
            return False
        if footprint.distance_to_points(cam_xy)[0] < CAMERA_CLEARANCE_M:
            return False
        if checked_against_robot:
            if footprint.distance_to(WORK_TABLE_FOOTPRINT) < FURNITURE_GAP_M:
                return False
        elif footprint.distance_to_points(np.zeros(2))[0] < ROBOT_KEEP_OUT_RADIUS_M:
            return False
        if not _in_room(footprint.corners()):
            return False
        items = self.template.furniture
        return all(
            footprint.distance_to(items[p.name].footprint(p.xy_m, p.yaw_rad)) >= FURNITURE_GAP_M
            for p in placed
        )

    def _line_of_sight_furniture(
        self,
        rng: np.random.Generator,
        draft: _Draft,
        name: str,
        cam_xy: np.ndarray,
        centre_xy: np.ndarray,
        lateral_sigma_m: float,
        placed: list[Placement],
    ) -> Placement | None:
        """Furniture ``name`` on the camera-person line (one draw), or None if it does not fit."""
        los = cam_xy - centre_xy
        dist = float(np.linalg.norm(los))
        if dist < 1.0:
            return None
        u = los / dist
        n = np.array([-u[1], u[0]])
        s = rng.uniform(0.5, max(0.55, min(2.2, dist - 0.45)))
        xy = centre_xy + s * u + rng.normal(0.0, lateral_sigma_m) * n
        yaw = math.atan2(n[1], n[0]) + rng.uniform(-0.4, 0.4) + (math.pi if rng.random() < 0.5 else 0.0)
        if self.template.furniture[name].kind == "shelf" and rng.random() < 0.3:
            yaw += 0.5 * math.pi  # side-on: its full-height upright faces the camera
        placement = Placement(name, (float(xy[0]), float(xy[1])), float(yaw))
        footprint = self.template.furniture[name].footprint(placement.xy_m, placement.yaw_rad)
        return placement if self._furniture_ok(draft, footprint, cam_xy, placed, True) else None

    def _other_on_line(
        self,
        rng: np.random.Generator,
        draft: _Draft,
        cam_xy: np.ndarray,
        centre_xy: np.ndarray,
        sigma: float,
        furniture: list[Placement],
        walk_in: bool = False,
    ) -> _Other | None:
        """A second person standing on or walking across the line of sight (`walk_in`: walking onto
        it, arriving within ``ONSET_ARRIVAL`` of the window, then standing there), or None if none
        fits."""
        los = cam_xy - centre_xy
        dist = float(np.linalg.norm(los))
        near = PEOPLE_SEPARATION_M + 0.1  # from the target towards the camera [m]
        far = min(2.5, dist - OTHER_CAMERA_DISTANCE_M)
        if far <= near:
            return None
        u = los / dist
        n = np.array([-u[1], u[0]])
        point = centre_xy + rng.uniform(near, far) * u + rng.normal(0.0, sigma) * n
        dims = BodyDimensions.from_height(float(rng.uniform(1.5, 1.95)), rng=rng, variation=0.03)
        if np.linalg.norm(point) < OTHER_ROBOT_DISTANCE_M or not _in_room(point, 0.4):
            return None  # cheap checks before building the motion
        rel = draft.times_s - draft.times_s[0]
        if walk_in or rng.random() < 0.5:  # walking onto (walk_in) or across the line of sight
            direction = n if rng.random() < 0.5 else -n
            speed = float(rng.uniform(0.6, 1.3))
            if walk_in:  # arrives at the point and stays
                arrive_s = float(rng.uniform(*ONSET_ARRIVAL)) * rel[-1]
                start = point - direction * speed * arrive_s
                goal = point
            else:  # crosses the point at mid-window
                start = point - direction * 0.5 * speed * rel[-1]
                goal = point + direction * (0.5 * speed * rel[-1] + 1.5)
            heading = math.atan2(direction[1], direction[0])
            steps = [MotionStep(Intention.WALK_BY, to_xy_m=(float(goal[0]), float(goal[1])), speed_mps=speed)]
        else:
            start, heading = point, float(rng.uniform(-math.pi, math.pi))
            intention = OTHER_STANDING_INTENTIONS[int(rng.integers(len(OTHER_STANDING_INTENTIONS)))]
            ctx = SamplingContext(xy_m=(float(start[0]), float(start[1])), heading_rad=heading)
            steps = [random_step(intention, rng, ctx)]
        steps.append(MotionStep(Intention.IDLE, duration_s=5.0))
        motion = MotionSequence(
            dims, HumanStart((float(start[0]), float(start[1])), heading), steps, seed=rng
        )
        keypoints = motion.keypoints(rel)
        if not self._other_ok(draft, keypoints, cam_xy, furniture, OTHER_ROBOT_DISTANCE_M):
            return None
        return _Other(dims, keypoints, self.template.part_poses(OTHER, keypoints, dims))

    def _other_ok(
        self,
        draft: _Draft,
        keypoints: np.ndarray,
        cam_xy: np.ndarray,
        furniture: list[Placement],
        robot_distance_m: float,
    ) -> bool:
        """Whether a second person's keypoints (L, 17, 3) keep clear of everything (see the module doc)."""
        pelvis = _pelvis_xy(keypoints)
        items = self.template.furniture
        for p in furniture:
            if (
                items[p.name].footprint(p.xy_m, p.yaw_rad).distance_to_points(pelvis).min()
                < PERSON_CLEARANCE_M
            ):
                return False
        if not _in_room(pelvis, 0.4):
            return False
        if np.linalg.norm(pelvis - _pelvis_xy(draft.keypoints), axis=1).min() < PEOPLE_SEPARATION_M:
            return False
        if np.linalg.norm(pelvis, axis=1).min() < robot_distance_m:
            return False
        if WORK_TABLE_FOOTPRINT.distance_to_points(pelvis).min() < TABLE_CLEARANCE_M:
            return False
        return np.linalg.norm(pelvis - cam_xy, axis=1).min() >= OTHER_CAMERA_DISTANCE_M

    def _mean_occluded_fraction(
        self, draft: _Draft, furniture: list[Placement], other: _Other | None
    ) -> float | None:
        """Mean over frames of the fraction of target joints not visible (v != 2) for a layout, or
        None if the arm touches the layout's furniture or person in some frame."""
        hidden = self._hidden_counts(draft, furniture, other)
        return None if hidden is None else int(hidden.sum()) / (17.0 * len(draft.times_s))

    def _hidden_counts(
        self, draft: _Draft, furniture: list[Placement], other: _Other | None
    ) -> np.ndarray | None:
        """Per frame, the target joints not visible (v != 2) for a layout (L,), or None if the arm
        touches the layout's furniture or person in some frame."""
        t, data = self.template, self._data
        if other is not None:
            t.set_body_shape(OTHER, other.dims)
        placed = {p.name: p for p in furniture}
        for name in t.furniture_body:
            if name in placed:
                t.place_furniture(name, placed[name].xy_m, placed[name].yaw_rad)
            else:
                t.park_furniture(name)
        vis = t.visibility()
        hidden = np.zeros(len(draft.times_s), dtype=np.int64)
        pos, quat = draft.pose
        for k in range(len(draft.times_s)):
            t.pose_human(data, TARGET, pos[k], quat[k])
            if other is None:
                t.park_human(data, OTHER)
            else:
                t.pose_human(data, OTHER, other.pose[0][k], other.pose[1][k])
            t.set_robot(data, draft.robot_q[k])
            t.update(data)
            if self._robot_touches(t.contacts(data)):
                return None
            hidden[k] = np.count_nonzero(~vis.visible(data, draft.keypoints[k], TARGET))
        return hidden

    def _robot_touches(self, contacts: list[tuple[int, int]]) -> bool:
        """Whether a contact pairs a robot geom with a person or the scene."""
        robot, obstacle = self._is_robot, self._is_obstacle
        return any((robot[a] and obstacle[b]) or (robot[b] and obstacle[a]) for a, b in contacts)

    def _occluders(
        self,
        rng: np.random.Generator,
        draft: _Draft,
        bucket: str,
        cam_xy: np.ndarray,
        centre_xy: np.ndarray,
        base: list[Placement],
    ) -> list[Placement]:
        sigma = LATERAL_SIGMA_M[bucket]
        names = [n for n in self.template.furniture if n != "glass_partition"]
        baseline = _bucket_distance(self._mean_occluded_fraction(draft, base, None), bucket)
        if baseline == 0.0:  # the arm (and glass frame) already occlude as aimed
            return base
        best: tuple[float, list[Placement], _Other | None] = (baseline, base, None)
        candidates = 0
        for _ in range(CANDIDATE_TRIES):
            if candidates >= OCCLUDER_CANDIDATES:
                break
            count = 2 if rng.random() < TWO_OCCLUDER_PROB[bucket] else 1
            pool = [*names, PERSON]
            chosen = [pool.pop(int(rng.integers(len(pool)))) for _ in range(count)]
            furniture, other, ok = list(base), None, True
            if PERSON in chosen:  # place the person first: furniture must then keep clear of them
                other = self._other_on_line(rng, draft, cam_xy, centre_xy, sigma, furniture)
                ok = other is not None
            for name in chosen:
                if not ok or name == PERSON:
                    continue
                saved, draft.other = draft.other, other  # furniture keeps clear of this person too
                placement = self._line_of_sight_furniture(
                    rng, draft, name, cam_xy, centre_xy, sigma, furniture
                )
                draft.other = saved
                ok = placement is not None
                if ok:
                    furniture.append(placement)
            if not ok:
                continue
            f = self._mean_occluded_fraction(draft, furniture, other)
            if f is None:
                continue
            candidates += 1
            score = _bucket_distance(f, bucket)
            if score < best[0]:
                best = (score, furniture, other)
            if score == 0.0:
                break
        _, furniture, other = best
        if other is not None:
            draft.other, draft.other_role = other, "occluder"
        return furniture

    def _onset_occluder(
        self,
        rng: np.random.Generator,
        draft: _Draft,
        cam_xy: np.ndarray,
        centre_xy: np.ndarray,
        furniture: list[Placement],
    ) -> None:
        """The second person of an onset sequence (see the module docstring): of up to
        ``OCCLUDER_CANDIDATES`` walking onto the line of sight, the nearest to the onset; none if
        none fits."""
        best: tuple[float, _Other | None] = (np.inf, None)
        candidates = 0
        for _ in range(CANDIDATE_TRIES):
            if candidates >= OCCLUDER_CANDIDATES:
                break
            other = self._other_on_line(
                rng, draft, cam_xy, centre_xy, LATERAL_SIGMA_M["severe"], furniture, walk_in=True
            )
            hidden = None if other is None else self._hidden_counts(draft, furniture, other)
            if hidden is None:
                continue
            candidates += 1
            score = _onset_distance(hidden)
            if score < best[0]:
                best = (score, other)
            if score == 0.0:
                break
        if best[1] is not None:
            draft.other, draft.other_role = best[1], "occluder"

    # --- 5. clutter and a background person ---------------------------------------------------
    def _clutter(
        self,
        rng: np.random.Generator,
        draft: _Draft,
        cam_xy: np.ndarray,
        centre_xy: np.ndarray,
        placed: list[Placement],
    ) -> list[Placement]:
        furniture = list(placed)
        used = {p.name for p in furniture}
        for name in self.template.furniture:
            if name in used or rng.random() >= CLUTTER_PROB:
                continue
            for _ in range(6):
                xy = rng.uniform(-ROOM_HALF_EXTENT_M + 0.5, ROOM_HALF_EXTENT_M - 0.5, 2)
                placement = Placement(
                    name, (float(xy[0]), float(xy[1])), float(rng.uniform(-math.pi, math.pi))
                )
                footprint = self.template.furniture[name].footprint(placement.xy_m, placement.yaw_rad)
                if footprint.distance_to_segment(cam_xy, centre_xy) < LOS_CORRIDOR_M:
                    continue
                if self._furniture_ok(draft, footprint, cam_xy, furniture, False):
                    furniture.append(placement)
                    break
        return furniture

    def _background_person(
        self,
        rng: np.random.Generator,
        draft: _Draft,
        cam_xy: np.ndarray,
        centre_xy: np.ndarray,
        furniture: list[Placement],
    ) -> None:
        for _ in range(4):
            xy = rng.uniform(-ROOM_HALF_EXTENT_M + 0.6, ROOM_HALF_EXTENT_M - 0.6, 2)
            dims = BodyDimensions.from_height(float(rng.uniform(1.5, 1.95)), rng=rng, variation=0.03)
            start = HumanStart((float(xy[0]), float(xy[1])), float(rng.uniform(-math.pi, math.pi)))
            motion = random_sequence(rng, 2, dims=dims, start=start)
            keypoints = motion.keypoints(draft.times_s - draft.times_s[0])
            pelvis = _pelvis_xy(keypoints)
            if point_segment_distance(pelvis, cam_xy, centre_xy).min() < 2.0 * LOS_CORRIDOR_M:
                continue
            if self._other_ok(draft, keypoints, cam_xy, furniture, BACKGROUND_ROBOT_DISTANCE_M):
                draft.other = _Other(dims, keypoints, self.template.part_poses(OTHER, keypoints, dims))
                draft.other_role = "background"
                return
