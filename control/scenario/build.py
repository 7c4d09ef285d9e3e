"""From a validated `Scenario` to the objects of a run: the cell, the humans' motions, the
robot's task plan and the perception source.

Each domain object validates itself again (its own rules, e.g. which motion fields an
intention takes); any such error is reported as a `ScenarioError` naming the scenario field.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from agorp.errors import AgorpInputError
from agorp.perception import PerceptionSource, SourceOptions, build_source
from agorp.perception.faults import FaultySource, PerceptionFault
from control.loop_params import LoopParams
from control.scenario.loader import ScenarioError
from control.scenario.schema import Scenario
from planner.errors import PlannerError
from planner.task import PickAndPlaceTask, plan_pick_and_place
from robots.cell import (
    CameraSpec,
    Cell,
    CellSpec,
    ContactMonitor,
    HumanSpec,
    KeypointVisibility,
    OccluderSpec,
    build_cell,
)
from robots.cell.errors import CellError
from robots.config_model import validated
from robots.human import BodyDimensions, HumanParameterError, Keypoint
from robots.human.motion import HumanStart, Intention, MotionSequence, MotionStep
from robots.human.outfit import Outfit, sample_outfit
from robots.panda import HOME_Q_RAD, PANDA_LIMITS, within_position_limits

__all__ = ["World", "build_world"]


@dataclass(frozen=True)
class World:
    """Everything a run needs, built once before the loop starts."""

    scenario: Scenario
    cell: Cell
    motions: dict[str, MotionSequence]
    task: PickAndPlaceTask
    q_start_rad: np.ndarray  # (7,)
    perception: PerceptionSource
    perception_camera: str | None  # the camera the emulated or agorp source looks through
    visibility: KeypointVisibility | None  # the emulated source's occlusion oracle
    contact_monitor: ContactMonitor
    loop_params: LoopParams  # controller.params
    braking_limits: tuple[np.ndarray, np.ndarray]  # max acceleration (7,) [rad/s^2], jerk (7,) [rad/s^3]


def _calibration_path(name: str | None) -> Path | None:
    if name is None:
        return None
    from agorp.perception.emulated_calibration import AGORP_CALIBRATION

    return AGORP_CALIBRATION if name == "agorp" else Path(name)


OUTFIT_STREAM = 1  # seed stream of the outfits drawn for people without one (the motions use none)


def _origin(scenario: Scenario) -> Path:
    return Path(scenario.source)


def _motion(scenario: Scenario, index: int) -> tuple[BodyDimensions, MotionSequence]:
    human = scenario.humans[index]
    where = f"humans[{index}]"
    try:
        dims = BodyDimensions.from_height(human.height_m)
    except HumanParameterError as e:
        raise ScenarioError(_origin(scenario), f"{where}.height_m", e.reason) from e
    try:
        start = HumanStart(tuple(human.start.xy_m), human.start.heading_rad)
    except HumanParameterError as e:
        raise ScenarioError(_origin(scenario), f"{where}.start.{e.field}", e.reason) from e
    steps = []
    for j, step in enumerate(human.motion):
        fields = step.model_dump(exclude_none=True)
        intention = Intention[fields.pop("intention").upper()]
        fields = {k: tuple(v) if isinstance(v, list) else v for k, v in fields.items()}
        try:
            steps.append(MotionStep(intention=intention, **fields))
        except HumanParameterError as e:
            raise ScenarioError(_origin(scenario), f"{where}.motion[{j}].{e.field}", e.reason) from e
    # each person's motion gets its own seed derived from the scenario seed
    seed = int(np.random.SeedSequence([scenario.seed, index]).generate_state(1)[0])
    try:
        motion = MotionSequence(dims, start, tuple(steps), seed=seed)
    except HumanParameterError as e:
        raise ScenarioError(_origin(scenario), f"{where}.motion", f"{e.field}: {e.reason}") from e
    return dims, motion


def _outfit(scenario: Scenario, index: int) -> Outfit:
    """What person ``index`` wears: the scenario's ``outfit``, else drawn from its seed (a stream of
    its own, so the motion's draws do not change)."""
    given = scenario.humans[index].outfit
    if given is not None:
        return Outfit(**given.model_dump())
    return sample_outfit(np.random.default_rng(np.random.SeedSequence([scenario.seed, index, OUTFIT_STREAM])))


def _faults(scenario: Scenario) -> tuple[PerceptionFault, ...]:
    """The scenario's perception faults; a ghost is a 1.75 m phantom standing at its place."""
    faults = []
    for i, f in enumerate(scenario.perception.faults):
        ghost = None
        if f.kind == "ghost":
            seed = int(np.random.SeedSequence([scenario.seed, 1000 + i]).generate_state(1)[0])
            step = MotionStep(intention=Intention.IDLE, duration_s=f.start_s + f.duration_s + 1.0)
            try:
                ghost = MotionSequence(
                    BodyDimensions.from_height(1.75), HumanStart(tuple(f.xy_m), None), (step,), seed=seed
                )
            except HumanParameterError as e:
                raise ScenarioError(_origin(scenario), f"perception.faults[{i}].{e.field}", e.reason) from e
        faults.append(
            PerceptionFault(
                f.kind, f.start_s, f.duration_s, f.extra_latency_s or 0.0, f.noise_m or 0.0, ghost
            )
        )
    return tuple(faults)


def _initial_q(scenario: Scenario) -> np.ndarray:
    value = scenario.robot.initial_q_rad
    q = HOME_Q_RAD.copy() if value == "home" else np.array(value, dtype=float)
    if not within_position_limits(q):
        raise ScenarioError(
            _origin(scenario),
            "robot.initial_q_rad",
            f"outside the Panda's joint limits [{PANDA_LIMITS.q_min_rad.tolist()}, "
            f"{PANDA_LIMITS.q_max_rad.tolist()}] rad",
        )
    return q


# position fields of a scenario, each checked to lie within the monitor's workspace
_POSITION_FIELDS = (
    "xy_m", "to_xy_m", "face_xy_m", "target_m", "position_m", "look_at_m", "pick_m", "place_m",
)  # fmt: skip


def _positions(node, path: str = ""):
    """(field path, value) of every position field in a scenario's dumped model."""
    if isinstance(node, dict):
        for key, value in node.items():
            where = f"{path}.{key}" if path else key
            if key in _POSITION_FIELDS and isinstance(value, list):
                yield where, value
            else:
                yield from _positions(value, where)
    elif isinstance(node, list):
        for i, value in enumerate(node):
            yield from _positions(value, f"{path}[{i}]")


def _check_within_cell(scenario: Scenario, origin, limit_m: float) -> None:
    """Refuse a position farther from the robot base (horizontally) than ``limit_m``, the
    monitor's workspace (`MonitorParams.workspace_half_extent_m` of `controller.params`): the
    monitor would call a person there implausible, and nothing of a cell stands so far."""
    for where, value in _positions(scenario.model_dump()):
        reach_m = float(np.hypot(value[0], value[1]))
        if reach_m > limit_m:
            raise ScenarioError(
                origin,
                where,
                f"{tuple(value)} lies {reach_m:.1f} m from the robot base; everything in a scenario "
                f"must lie within {limit_m:g} m of it (the monitor's workspace)",
            )


GUARD_CHECK_PERIOD_S = 0.1  # a person's path is checked against the guarded regions this often


def _check_guarded(scenario: Scenario, motions: dict, origin) -> None:
    """Refuse a person whose mid-hip walks into a `guarded` region: those are kept free of people
    (the camera-coverage check does not look there)."""
    t = np.arange(0.0, scenario.duration_s + 1e-9, GUARD_CHECK_PERIOD_S)
    for i, (name, motion) in enumerate(motions.items()):
        hips = motion.keypoints(t)[:, [Keypoint.LEFT_HIP, Keypoint.RIGHT_HIP], :2]
        hip = hips.mean(axis=1)  # (T, 2) mid-hip on the floor [m]
        for j, region in enumerate(scenario.guarded):
            inside = region.contains(hip)
            if np.any(inside):
                k = int(np.argmax(inside))
                what = f" ({region.note})" if region.note else ""
                raise ScenarioError(
                    origin,
                    f"humans[{i}]",
                    f"{name} walks into guarded[{j}]{what} at t = {t[k]:.1f} s, at "
                    f"({hip[k, 0]:.2f}, {hip[k, 1]:.2f}) m: a guarded region is kept free of people",
                )


START_CLEARANCE_M = 0.0  # at t = 0 a person's capsules must not overlap the arm or another person


def _check_start_clearance(cell, motions: dict, q_start: np.ndarray, origin: str) -> None:
    """Refuse a scenario whose people start inside the robot or inside each other: every body-part
    capsule of each person at t = 0 against the arm at ``initial_q_rad`` and against every other
    person (``mujoco.mj_geomDistance``, the exact signed distance of MuJoCo's convex pair)."""
    import mujoco

    data = cell.new_data(q_start)
    names = list(motions)
    for name, motion in motions.items():
        binding = cell.mannequins[name]
        pos, quat = binding.part_poses(motion.keypoints(np.zeros(1)))
        binding.apply(data, pos[0], quat[0])
    mujoco.mj_forward(cell.model, data)
    owners = cell.geom_owner
    human_geoms = {n: cell.mannequins[n].geom_ids for n in names}
    robot_geoms = sorted(cell.robot_geom_ids)
    fromto = np.zeros(6)
    for i, name in enumerate(names):
        others = [(f"the robot's {owners[g].name}", g) for g in robot_geoms] + [
            (f"humans[{j}] ({other})'s {owners[g].part}", g)
            for j, other in enumerate(names[i + 1 :], start=i + 1)
            for g in human_geoms[other]
        ]
        for g in human_geoms[name]:
            for what, h in others:
                gap = mujoco.mj_geomDistance(cell.model, data, int(g), int(h), 1.0, fromto)
                if gap < START_CLEARANCE_M:
                    raise ScenarioError(
                        origin,
                        f"humans[{i}]",
                        f"at t = 0 {name}'s {owners[g].part} overlaps {what} by {-gap * 100:.1f} cm: "
                        "people must start clear of the robot and of each other",
                    )


def build_world(scenario: Scenario) -> World:
    """Build the run's objects; raises `ScenarioError` naming the field at fault."""
    origin = _origin(scenario)
    loop_params = validated(LoopParams, scenario.controller.params)
    _check_within_cell(scenario, origin, loop_params.monitor.workspace_half_extent_m)
    q_start = _initial_q(scenario)
    task_spec = scenario.robot.task
    try:
        task = plan_pick_and_place(
            q_start,
            np.array(task_spec.pick_m),
            np.array(task_spec.place_m),
            approach_height_m=task_spec.approach_height_m,
            dwell_s=task_spec.dwell_s,
            cycles=task_spec.cycles,
        )
    except PlannerError as e:
        raise ScenarioError(origin, "robot.task", str(e)) from e

    motions, humans = {}, []
    for i, human in enumerate(scenario.humans):
        dims, motion = _motion(scenario, i)
        motions[human.name] = motion
        try:
            if human.rgba is not None:
                spec = HumanSpec(human.name, dims, tuple(human.rgba))
            else:
                spec = HumanSpec(human.name, dims, part_rgba=_outfit(scenario, i).part_rgba())
        except CellError as e:
            raise ScenarioError(origin, f"humans[{i}]", str(e)) from e
        humans.append(spec)
    occluders = []
    for i, occ in enumerate(scenario.occluders):
        try:
            occluders.append(
                OccluderSpec(
                    occ.kind, tuple(occ.xy_m), occ.yaw_rad, None if occ.size_m is None else tuple(occ.size_m)
                )
            )
        except CellError as e:
            raise ScenarioError(origin, f"occluders[{i}].{e.field.split('.')[-1]}", e.reason) from e
    cameras = []
    for i, cam in enumerate(scenario.cameras):
        try:
            cameras.append(
                CameraSpec(
                    name=cam.name,
                    mount=cam.mount,
                    position_m=tuple(cam.position_m),
                    look_at_m=None if cam.look_at_m is None else tuple(cam.look_at_m),
                    quat_wxyz=None if cam.quat_wxyz is None else tuple(cam.quat_wxyz),
                    fovy_deg=cam.fovy_deg,
                    width_px=cam.width_px,
                    height_px=cam.height_px,
                )
            )
        except CellError as e:
            raise ScenarioError(origin, f"cameras[{i}].{e.field.split('.')[-1]}", e.reason) from e
    try:
        cell = build_cell(
            CellSpec(
                occluders=tuple(occluders),
                humans=tuple(humans),
                cameras=tuple(cameras),
                timestep_s=1.0 / scenario.simulation.physics_rate_hz,
            )
        )
    except CellError as e:
        raise ScenarioError(origin, None, f"cannot build the cell: {e}") from e
    _check_start_clearance(cell, motions, q_start, origin)
    _check_guarded(scenario, motions, origin)

    p = scenario.perception
    visibility = None
    if p.camera is not None and p.source in ("emulated", "agorp"):
        try:
            visibility = KeypointVisibility(cell, p.camera)  # also checks the camera exists
        except CellError as e:
            raise ScenarioError(origin, "perception.camera", str(e)) from e
        if p.source == "agorp":
            visibility = None  # the model sees for itself
    options = SourceOptions(
        humans=tuple(motions.values()),
        rate_hz=p.rate_hz,
        latency_s=p.latency_s,
        seed=scenario.seed,
        keypoint_noise_m=p.keypoint_noise_m,
        occluded_noise_m=p.occluded_noise_m,
        dropout_rate=p.dropout_rate,
        weights=None if p.weights is None else Path(p.weights),
        calibration=_calibration_path(p.calibration),
    )
    try:
        perception = build_source(p.source, options)
    except AgorpInputError as e:
        field = "perception.calibration" if p.source == "emulated" else "perception.weights"
        raise ScenarioError(origin, field, str(e)) from e
    if p.faults:
        perception = FaultySource(perception, _faults(scenario), scenario.seed)
    return World(
        scenario=scenario,
        cell=cell,
        motions=motions,
        task=task,
        q_start_rad=q_start,
        perception=perception,
        perception_camera=p.camera,
        visibility=visibility,
        contact_monitor=ContactMonitor(cell),
        loop_params=loop_params,
        braking_limits=(PANDA_LIMITS.qdd_max_radps2.copy(), PANDA_LIMITS.qddd_max_radps3.copy()),
    )
