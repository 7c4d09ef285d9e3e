"""The scenario file format, version 1 (documented in docs/scenario-format.md).

Pydantic models that validate a user's YAML once, before the run starts: unknown keys,
wrong types, out-of-range numbers and inconsistent references are all rejected with the
field's path. The loop never sees an unvalidated value.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, field_validator, model_validator

from agorp.perception.faults import FAULT_KINDS
from control.loop_params import LoopParams
from robots.config_model import validated

__all__ = ["FORMAT_VERSION", "Scenario"]

FORMAT_VERSION = 1

Vec2 = Annotated[list[float], Field(min_length=2, max_length=2)]
Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Vec7 = Annotated[list[float], Field(min_length=7, max_length=7)]
PositiveFloat = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
NonNegativeFloat = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]


class _Strict(BaseModel):
    # strict: YAML types are taken as written (no "7" -> 7, 7.5 -> int or true -> 1.0); an int
    # where a float is expected is still fine
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False, strict=True)


class PickAndPlaceSpec(_Strict):
    """The robot's nominal task: TCP positions in the world frame [m]."""

    kind: Literal["pick_and_place"] = "pick_and_place"
    pick_m: Vec3
    place_m: Vec3
    approach_height_m: Annotated[float, Field(ge=0.0, le=0.4)] = 0.15
    dwell_s: Annotated[float, Field(ge=0.0, le=10.0)] = 0.4
    cycles: Annotated[int, Field(ge=1, le=100)] = 2
    speed_scale: Annotated[float, Field(gt=0.0, le=1.0)] = 0.5
    """Fraction of the datasheet velocity limit the nominal plan uses (acceleration and jerk
    are scaled by its square and cube so the path stays the same shape)."""


class RobotSpec(_Strict):
    initial_q_rad: str | list[float] = "home"
    """"home" (the ready pose) or 7 joint positions [rad]."""
    task: PickAndPlaceSpec

    @field_validator("initial_q_rad", mode="before")
    @classmethod
    def _finite_joints(cls, value):
        if isinstance(value, list):
            for i, q in enumerate(value):
                if isinstance(q, bool) or not isinstance(q, int | float) or not math.isfinite(q):
                    raise ValueError(f"joint {i} is {q!r}: joint positions must be finite numbers [rad]")
        return value

    @field_validator("initial_q_rad")
    @classmethod
    def _home_or_seven(cls, value: str | list[float]) -> str | list[float]:
        if isinstance(value, str) and value != "home":
            raise ValueError(f"expected 'home' or 7 joint positions [rad], got {value!r}")
        if isinstance(value, list) and len(value) != 7:
            raise ValueError(f"expected 7 joint positions [rad], got {len(value)}")
        return value


class MotionStepSpec(_Strict):
    """One step of a human's motion. Which optional fields each intention takes, and their
    defaults, are in docs/scenario-format.md (`robots.human.motion.STEP_FIELDS`); a field the
    intention does not use is an error."""

    intention: str
    hand: Literal["left", "right"] | None = None
    target_m: Vec3 | None = None
    to_xy_m: Vec2 | None = None
    face_xy_m: Vec2 | None = None
    speed_mps: PositiveFloat | None = None
    duration_s: PositiveFloat | None = None
    hold_s: NonNegativeFloat | None = None
    lift_m: NonNegativeFloat | None = None
    push_m: NonNegativeFloat | None = None
    push_direction: Vec3 | None = None
    lean_rad: Annotated[float, Field(ge=0.0, le=1.0)] | None = None

    @field_validator("intention")
    @classmethod
    def _known_intention(cls, value: str) -> str:
        from robots.human.motion import Intention

        names = [i.name.lower() for i in Intention]
        if value not in names:
            raise ValueError(f"unknown intention {value!r}; valid: {names}")
        return value


class HumanStartSpec(_Strict):
    xy_m: Vec2
    heading_rad: Annotated[float, Field(ge=-7.0, le=7.0)] | None = None
    """Body yaw about world z [rad], 0 = facing +x; omitted: facing the robot."""


Unit = Annotated[float, Field(ge=0.0, le=1.0)]
Rgb = Annotated[list[Unit], Field(min_length=3, max_length=3)]


class OutfitSpec(_Strict):
    """What a person wears (``robots.human.outfit``), colours as RGB in [0, 1]."""

    skin: Rgb
    shirt: Rgb
    trousers: Rgb
    shoes: Rgb
    long_sleeves: bool = True


class HumanSpec(_Strict):
    name: Annotated[str, Field(pattern=r"^[a-z][a-z0-9_]*$", max_length=32)]
    height_m: Annotated[float, Field(ge=1.4, le=2.1)] = 1.75
    rgba: Annotated[list[Unit], Field(min_length=4, max_length=4)] | None = None
    """One colour for the whole body (an undressed mannequin)."""
    outfit: OutfitSpec | None = None
    """What the person wears; with neither ``rgba`` nor ``outfit`` it is drawn from the scenario's seed."""
    start: HumanStartSpec
    motion: Annotated[list[MotionStepSpec], Field(min_length=1)]

    @model_validator(mode="after")
    def _one_colouring(self) -> HumanSpec:
        if self.rgba is not None and self.outfit is not None:
            raise ValueError("rgba and outfit: give one of them (rgba colours the whole body alike)")
        return self


class OccluderSpecModel(_Strict):
    kind: str
    xy_m: Vec2
    yaw_rad: float = 0.0
    size_m: Vec3 | None = None


class CameraSpecModel(_Strict):
    name: Annotated[str, Field(pattern=r"^[a-z][a-z0-9_]*$", max_length=32)]
    mount: str = "world"
    position_m: Vec3
    look_at_m: Vec3 | None = None
    quat_wxyz: Annotated[list[float], Field(min_length=4, max_length=4)] | None = None
    fovy_deg: Annotated[float, Field(gt=10.0, lt=150.0)] = 58.0
    width_px: Annotated[int, Field(ge=16, le=4096)] = 640
    height_px: Annotated[int, Field(ge=16, le=4096)] = 480


class GuardedRegionSpec(_Strict):
    """A floor region [m] kept free of people by a fence or wall outside the simulation; the
    camera-coverage check (`control.coverage`) does not ask the camera to see it, and no person
    may walk into it."""

    min_xy_m: Vec2
    max_xy_m: Vec2
    note: str = ""

    def contains(self, xy_m) -> np.ndarray:
        """(N,) whether each floor point (N, 2) [m] lies in the region (edges included)."""
        xy = np.asarray(xy_m, dtype=float).reshape(-1, 2)
        return np.all((xy >= self.min_xy_m) & (xy <= self.max_xy_m), axis=1)

    @model_validator(mode="after")
    def _ordered(self) -> GuardedRegionSpec:
        if not (self.min_xy_m[0] < self.max_xy_m[0] and self.min_xy_m[1] < self.max_xy_m[1]):
            raise ValueError(f"min_xy_m {self.min_xy_m} must be below max_xy_m {self.max_xy_m} on both axes")
        return self


class PerceptionFaultSpec(_Strict):
    """A fault injected between the source and the loop over sense times [start_s, start_s +
    duration_s) (`agorp.perception.faults`): dropout (no frames), latency (frames
    `extra_latency_s` late), noise (`noise_m` more error per axis), ghost (a person who is not
    there, standing at `xy_m`), nonfinite (NaN joints), frozen (the last frame's joints repeated
    under new stamps)."""

    kind: Literal[FAULT_KINDS]
    start_s: Annotated[float, Field(ge=0.0, le=600.0)]
    duration_s: Annotated[float, Field(gt=0.0, le=600.0)]
    extra_latency_s: Annotated[float, Field(gt=0.0, le=2.0)] | None = None
    noise_m: Annotated[float, Field(gt=0.0, le=1.0)] | None = None
    xy_m: Vec2 | None = None

    @model_validator(mode="after")
    def _fields_of_the_kind(self) -> PerceptionFaultSpec:
        needs = {"latency": "extra_latency_s", "noise": "noise_m", "ghost": "xy_m"}
        for kind, name in needs.items():
            given = getattr(self, name) is not None
            if self.kind == kind and not given:
                raise ValueError(f"{name}: a {kind} fault needs it")
            if self.kind != kind and given:
                raise ValueError(f"{name}: only a {kind} fault uses it, not {self.kind}")
        return self


class PerceptionSpec(_Strict):
    """What the controller is told about the humans."""

    source: Literal["ground_truth", "emulated", "agorp"] = "ground_truth"
    """ground_truth: the mannequin's true keypoints (with the noise and dropouts below);
    emulated: what a keypoint estimator on `camera` would report (occlusions, noise, dropouts);
    agorp: the shipped AGORP model on `camera`'s rendered RGB-D (detection, crops, OATT, TCN)."""
    camera: str | None = None
    rate_hz: Annotated[float, Field(gt=0.0, le=120.0)] = 30.0
    latency_s: Annotated[float, Field(ge=0.0, le=1.0)] = 0.1
    keypoint_noise_m: Annotated[float, Field(ge=0.0, le=0.2)] | None = None
    """Std per axis of the error of visible keypoints [m]; default 0 (ground_truth), 0.02 (emulated)."""
    occluded_noise_m: Annotated[float, Field(ge=0.0, le=1.0)] = 0.15
    """Emulated: std per axis of the guess for an occluded joint [m]."""
    dropout_rate: Annotated[float, Field(ge=0.0, lt=1.0)] = 0.0
    budget: str | None = None
    """Take `latency_s` from a perception budget file written by `agorp budget` (its
    `perception_latency_s`, an estimate); "orin" is the shipped Jetson AGX Orin estimate for the
    AGORP paper configuration (`agorp/budget/orin_paper_budget.json`), "orin-topdown" the one
    for the top-down pipeline the `agorp` source runs (`agorp/budget/orin_topdown_budget.json`).
    Not with `latency_s`."""
    weights: str | None = None
    """agorp: the checkpoint to run (default: the shipped `agorp/weights/agorp_cpu_topdown.pt`)."""
    faults: list[PerceptionFaultSpec] = []
    """Faults injected into what the source delivers (campaigns, fault tests)."""
    calibration: str | None = None
    """emulated: take the noise, confidences, miss rate and intention confusion per occlusion bucket
    from a calibration file fitted to the AGORP model; "agorp" is the shipped one
    (`agorp/perception/emulated_calibration.json`, `python -m agorp.perception.emulated_calibration`)."""

    @model_validator(mode="before")
    @classmethod
    def _latency_from_budget(cls, data):
        if not isinstance(data, dict) or data.get("budget") is None:
            return data
        if not isinstance(data["budget"], str):
            raise ValueError(f"budget: expected a file path or 'orin', got {data['budget']!r}")
        from agorp.budget import ORIN_PAPER_BUDGET, ORIN_TOPDOWN_BUDGET, load_budget  # torch-free

        named = {"orin": ORIN_PAPER_BUDGET, "orin-topdown": ORIN_TOPDOWN_BUDGET}
        path = named.get(data["budget"], Path(data["budget"]))
        latency_s = load_budget(path).perception_latency_s
        if "latency_s" in data and data["latency_s"] != latency_s:  # equal: a resolved spec, dumped
            raise ValueError("budget: give either latency_s or budget, not both")
        return {**data, "latency_s": latency_s}

    @model_validator(mode="after")
    def _camera_for_emulation(self) -> PerceptionSpec:
        if self.source in ("emulated", "agorp") and self.camera is None:
            raise ValueError(
                f"camera: the {self.source} source needs the name of the camera it looks through"
            )
        if self.weights is not None and self.source != "agorp":
            raise ValueError("weights: only the agorp source runs a model")
        if self.calibration is not None and self.source != "emulated":
            raise ValueError("calibration: only the emulated source is calibrated")
        return self


class ControllerSpec(_Strict):
    kind: Literal["safe", "ssm-stop", "nominal"] = "safe"
    """safe: prediction + QP + ISO/TS 15066 + protective stop; ssm-stop: the classic reactive
    speed-scaling baseline; nominal: the task with no safety (the unsafe baseline)."""
    rate_hz: Annotated[float, Field(ge=10.0, le=1000.0)] = 30.0
    shield: Literal["ssm", "pfl"] = "pfl"
    """The `safe` controller's safety concept (ISO/TS 15066): pfl (speed and separation
    monitoring, and within S_p no faster than the body region's permissible contact speed) or
    ssm (speed and separation monitoring only). The baselines ignore it."""
    params: dict[str, Any] = {}
    """Settings of the safety loop (`control.loop_params.LoopParams`: its fields, and the nested `ssm`,
    `pfl`, `monitor` and `occupancy` mappings), validated by that model; a setting left out keeps
    its default. The SSM parameters also judge the run's SSM metrics. The nominal baseline
    ignores them."""

    @field_validator("params")
    @classmethod
    def _loop_params(cls, params: dict[str, Any]) -> dict[str, Any]:
        validated(LoopParams, params)  # a FieldError names the field inside params
        return params


class SimulationSpec(_Strict):
    physics_rate_hz: Annotated[float, Field(ge=1000.0, le=10000.0)] = 1200.0


class Scenario(_Strict):
    format_version: Literal[1]
    name: Annotated[str, Field(pattern=r"^[a-z][a-z0-9_]*$", max_length=64)]
    description: str = ""
    seed: Annotated[int, Field(ge=0, lt=2**32)]
    duration_s: Annotated[float, Field(gt=0.0, le=600.0)]
    robot: RobotSpec
    humans: Annotated[list[HumanSpec], Field(max_length=4)] = []
    occluders: list[OccluderSpecModel] = []
    cameras: list[CameraSpecModel] = []
    guarded: list[GuardedRegionSpec] = []
    perception: PerceptionSpec = PerceptionSpec()
    controller: ControllerSpec = ControllerSpec()
    simulation: SimulationSpec = SimulationSpec()
    _source: str = PrivateAttr(default="<scenario>")

    @property
    def source(self) -> str:
        """Where the scenario was read from (a file path, or a log's embedded copy)."""
        return self._source

    @field_validator("humans")
    @classmethod
    def _unique_human_names(cls, humans: list[HumanSpec]) -> list[HumanSpec]:
        names = [h.name for h in humans]
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise ValueError(f"human names must be unique, repeated: {duplicates}")
        return humans

    @model_validator(mode="after")
    def _consistent(self) -> Scenario:
        camera_names = [c.name for c in self.cameras]
        if len(set(camera_names)) != len(camera_names):
            raise ValueError(f"cameras: names must be unique, got {camera_names}")
        if self.perception.camera is not None and self.perception.camera not in camera_names:
            raise ValueError(
                f"perception.camera: {self.perception.camera!r} is not one of the cameras {camera_names}"
            )
        frames = self.controller.rate_hz / self.perception.rate_hz
        if abs(frames - round(frames)) > 1e-9:
            raise ValueError(
                f"perception.rate_hz ({self.perception.rate_hz}) must divide controller.rate_hz "
                f"({self.controller.rate_hz}): frames are sensed on control ticks"
            )
        if round(self.duration_s * self.controller.rate_hz) < 1:
            raise ValueError(
                f"duration_s ({self.duration_s} s) is shorter than one control tick "
                f"(1 / controller.rate_hz = {1.0 / self.controller.rate_hz:.4g} s)"
            )
        substeps = self.simulation.physics_rate_hz / self.controller.rate_hz
        if abs(substeps - round(substeps)) > 1e-9:
            raise ValueError(
                f"simulation.physics_rate_hz ({self.simulation.physics_rate_hz}) must be an integer "
                f"multiple of controller.rate_hz ({self.controller.rate_hz})"
            )
        return self
