"""The robots package's configuration models: a bad value raises the package's error naming the
field, a good one builds with the values normalised as before (tuples of Python floats) and
round-trips through `from_mapping`; `PandaLimits` (a constant) checks in its builder."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from robots.cell import CameraSpec, CellSpec, HumanSpec, InvalidCellConfig, OccluderSpec
from robots.config_model import FieldError, config_model, from_mapping, named_field, vector
from robots.human import BodyDimensions, BodyPart, HumanParameterError
from robots.human.motion import HumanStart, Intention, MotionStep
from robots.human.motion.library import SamplingContext
from robots.panda import PANDA_LIMITS, PandaLimits
from robots.panda.capsules import LinkCapsule
from robots.panda.errors import InvalidCapsule, InvalidJointVector

DIMS = BodyDimensions.from_height(1.75)


def _floats(values) -> bool:
    return type(values) is tuple and all(type(v) is float for v in values)


def _round_trips(spec) -> None:
    assert from_mapping(type(spec), dataclasses.asdict(spec), "test.yaml") == spec


def test_named_field_vector_and_positional_arguments():
    @config_model(named_field(FieldError))
    class Point:
        name: str
        xy_m: vector(2)

    with pytest.raises(FieldError) as info:
        Point("p", (0.0, np.nan))  # positional: still named by its field
    assert info.value.field == "Point.xy_m"
    assert info.value.reason == "Input should be a finite number (got xy_m[1] = nan)"
    with pytest.raises(FieldError, match=r"^Point\.xy_m: missing field \(at xy_m\[1\]\)$"):
        Point("p", [1.0])
    assert _floats(Point("p", np.array([1, 2])).xy_m)

    @config_model(named_field(FieldError, owner=False))
    class Bare:
        xy_m: vector(2)

    with pytest.raises(FieldError, match=r"^xy_m: .*\(got xy_m\[1\] = 'a'\)$"):
        Bare((1.0, "a"))


def test_occluder_spec():
    with pytest.raises(InvalidCellConfig) as info:
        OccluderSpec("shelf", (0.0, float("inf")))
    assert info.value.field == "OccluderSpec.xy_m"
    with pytest.raises(InvalidCellConfig, match=r"OccluderSpec\.yaw_rad: Input should be a valid number"):
        OccluderSpec("shelf", (0.0, 0.0), True)
    spec = OccluderSpec("table", np.array([1.0, 2.0]), 1, size_m=[1, 0.5, 0.7], name="t")
    assert _floats(spec.xy_m) and _floats(spec.size_m) and type(spec.yaw_rad) is float
    _round_trips(spec)


def test_camera_spec():
    with pytest.raises(InvalidCellConfig) as info:
        CameraSpec("c", mount="panda_hand", quat_wxyz=(0.0, 0.0, 0.0, 1e-12))
    assert info.value.field == "CameraSpec.quat_wxyz"
    with pytest.raises(InvalidCellConfig, match=r"CameraSpec\.mount: must not contain whitespace"):
        CameraSpec("c", mount="panda hand")
    with pytest.raises(InvalidCellConfig, match=r"CameraSpec\.width_px: .*\(got 640\.0\)"):
        CameraSpec("c", look_at_m=(0, 0, 0), width_px=640.0)
    cam = CameraSpec("c", mount="panda_hand", position_m=[0, 0, 0.1], quat_wxyz=(2.0, 0.0, 0.0, 0.0))
    assert cam.quat_wxyz == (1.0, 0.0, 0.0, 0.0) and _floats(cam.quat_wxyz) and _floats(cam.position_m)
    world = CameraSpec("w", position_m=(2, 0, 1), look_at_m=np.zeros(3), fovy_deg=60)
    assert _floats(world.look_at_m) and type(world.fovy_deg) is float
    _round_trips(world)


def test_human_spec():
    with pytest.raises(InvalidCellConfig) as info:
        HumanSpec("a/b", DIMS)
    assert info.value.field == "HumanSpec.name"
    with pytest.raises(InvalidCellConfig, match=r"HumanSpec\.rgba: .*\(got rgba\[3\] = -1\)"):
        HumanSpec("a", DIMS, (1, 1, 1, -1))
    assert _floats(HumanSpec("a", DIMS, [1, 0, 0, 1]).rgba)


def test_cell_spec():
    with pytest.raises(InvalidCellConfig) as info:
        CellSpec(solver_iterations=0)
    assert info.value.field == "CellSpec.solver_iterations"
    with pytest.raises(InvalidCellConfig, match=r"CellSpec\.work_table_size_xy_m: .*greater than 0"):
        CellSpec(work_table_size_xy_m=(1.0, 0.0))
    with pytest.raises(InvalidCellConfig, match=r"CellSpec\.humans: HumanSpec\.name: .*\(at humans\[0\]\)"):
        CellSpec(humans=[("", DIMS)])
    with pytest.raises(InvalidCellConfig, match=r"CellSpec\.occluders\[0\]\.name: 'world' is reserved"):
        CellSpec(occluders=[OccluderSpec("table", (1.0, 1.0), name="world")])
    spec = CellSpec(
        occluders=[OccluderSpec("table", (2.0, 0.0))],
        humans=[["a", DIMS]],
        cameras=[CameraSpec("c", look_at_m=(0, 0, 0))],
        work_table_xy_m=np.array([0.3, 0.0]),
    )
    assert type(spec.occluders) is tuple and spec.humans == (HumanSpec("a", DIMS),)
    assert _floats(spec.work_table_xy_m) and spec.occluder_names == ("table_0",)
    _round_trips(spec)


def test_body_dimensions():
    fields = {f.name: getattr(DIMS, f.name) for f in dataclasses.fields(BodyDimensions)}
    with pytest.raises(HumanParameterError) as info:
        BodyDimensions(**{**fields, "hand_m": 0.0})
    assert info.value.field == "hand_m"
    with pytest.raises(HumanParameterError, match=r"^knee_height_m: .* m must be below hip_height_m"):
        BodyDimensions(**{**fields, "knee_height_m": DIMS.hip_height_m})
    with pytest.raises(HumanParameterError, match=r"^height_m: .*less than or equal to 2\.1"):
        BodyDimensions(**{**fields, "height_m": 2.2})
    varied = BodyDimensions.from_height(1.7, rng=0, variation=0.05)
    assert all(type(getattr(varied, name)) is float for name in fields)
    _round_trips(varied)


def test_body_part():
    with pytest.raises(HumanParameterError) as info:
        BodyPart("x", "nose", "nose", 0.1, 0.03)
    assert (info.value.field, info.value.reason) == ("distal", "must differ from proximal")
    with pytest.raises(HumanParameterError, match=r"^body_radius_fraction: .*less than 0\.2"):
        BodyPart("x", "nose", "left_eye", 0.1, 0.2)
    _round_trips(BodyPart("x", "mid_hip", "left_toe", 0.1, 0.03))


def test_motion_step():
    with pytest.raises(HumanParameterError) as info:
        MotionStep(Intention.PUSH, target_m=(1.0, 0.0, 0.1), push_direction=(0, 0, 0))
    assert (info.value.field, info.value.reason) == (
        "push_direction",
        "must be a non-zero direction (got (0, 0, 0))",
    )
    with pytest.raises(HumanParameterError, match=r"^target_m: is more than 10\.0 m from the robot base"):
        MotionStep(Intention.REACH, target_m=(11.0, 0.0, 0.0))
    with pytest.raises(HumanParameterError, match=r"^lean_rad: is not used by REACH"):
        MotionStep(Intention.REACH, target_m=(1.0, 0.0, 0.0), lean_rad=0.1)
    with pytest.raises(HumanParameterError, match=r"^intention: is not one of \['IDLE'"):
        MotionStep(12)
    step = MotionStep(1, target_m=np.array([1, 0, 0.1]))
    assert step.intention is Intention.REACH and _floats(step.target_m)
    assert (step.hand, step.speed_mps, step.hold_s) == ("right", 1.0, 0.5)  # the REACH defaults
    walk = MotionStep(Intention.APPROACH, to_xy_m=[1, 0], speed_mps=1)
    assert walk.face_xy_m == (0.0, 0.0) and type(walk.speed_mps) is float
    _round_trips(walk)


def test_human_start():
    with pytest.raises(HumanParameterError) as info:
        HumanStart((11.0, 0.0))
    assert info.value.field == "xy_m"
    with pytest.raises(HumanParameterError, match=r"^heading_rad: .*valid number"):
        HumanStart((1.0, 0.0), "north")
    start = HumanStart(np.array([1.0, 1.0]))
    assert _floats(start.xy_m) and start.heading_rad == math.atan2(-1.0, -1.0)
    _round_trips(start)


def test_sampling_context():
    with pytest.raises(HumanParameterError) as info:
        SamplingContext((1.0, 0.0), float("nan"))
    assert info.value.field == "heading_rad"
    with pytest.raises(HumanParameterError, match=r"^xy_m: "):
        SamplingContext((1.0, 0.0, 0.0), 0.0)
    ctx = SamplingContext(np.array([1.0, 0.0]), 0.5)
    assert _floats(ctx.xy_m)
    after = ctx.after(MotionStep(Intention.WALK_BY, to_xy_m=(1.0, 1.0)))
    assert after.xy_m == (1.0, 1.0) and after.heading_rad == pytest.approx(math.pi / 2)
    _round_trips(ctx)


def test_link_capsule():
    with pytest.raises(InvalidCapsule, match=r"LinkCapsule\.b_link_m = .*: must be a finite \(3,\) array"):
        LinkCapsule("x", np.zeros(3), [0.0, np.nan, 0.0], 0.1)
    with pytest.raises(InvalidCapsule, match=r"capsule of 'x': LinkCapsule\.radius_m = 0"):
        LinkCapsule.from_json({"link_name": "x", "a_link_m": [0, 0, 0], "b_link_m": [0, 0, 1], "radius_m": 0})
    a = [0.0, 0.0, 0.0]
    capsule = LinkCapsule("x", a, np.array([0.0, 0.0, 1.0]), 0.1)
    assert capsule.a_link_m.dtype == np.float64 and not capsule.a_link_m.flags.writeable
    again = LinkCapsule.from_json(capsule.to_json())
    np.testing.assert_array_equal(again.b_link_m, capsule.b_link_m)
    assert again.radius_m == 0.1


def test_panda_limits_checked():
    arrays = {f.name: getattr(PANDA_LIMITS, f.name) for f in dataclasses.fields(PandaLimits)}
    with pytest.raises(InvalidJointVector, match="q_min_rad < q_max_rad"):
        PandaLimits.checked(**{**arrays, "q_min_rad": arrays["q_max_rad"]})
    with pytest.raises(InvalidJointVector, match="qd_max_radps must be a finite array"):
        PandaLimits.checked(**{**arrays, "qd_max_radps": np.ones(6)})
    limits = PandaLimits.checked(**{**arrays, "qd_max_radps": list(arrays["qd_max_radps"])})
    assert not limits.qd_max_radps.flags.writeable
    np.testing.assert_array_equal(limits.qd_max_radps, PANDA_LIMITS.qd_max_radps)
    assert all(not getattr(PANDA_LIMITS, name).flags.writeable for name in arrays)
