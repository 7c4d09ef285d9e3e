"""The agorp package's configuration models (``robots.config_model``): a bad value raises the
package's error naming the class and the field, a good one builds (and one read from a file comes
back from its JSON); and the per-frame types' builders (``checked``) keep the checks their
constructors no longer run."""

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from agorp.budget import ORIN_PAPER_BUDGET, load_budget
from agorp.budget.budget import BudgetOptions
from agorp.budget.budget_file import PerceptionBudget, StageBudget
from agorp.budget.roofline import OrinRoofline
from agorp.datagen.config import GenerationConfig
from agorp.datagen.depth_sensor import DepthSensorModel
from agorp.errors import AgorpInputError
from agorp.estimate import HumanEstimate
from agorp.evaluation.baselines import ConstantVelocity, HoldLast
from agorp.evaluation.kalman import KalmanConfig
from agorp.evaluation.runner import EvalConfig
from agorp.evaluation.tracks import TrackDetections
from agorp.evaluation.tuning import TuningGrid
from agorp.model.config import get_config
from agorp.model.depth_fusion import DepthFusion
from agorp.perception.emulated import EmulatedSettings, EmulatedSource
from agorp.runtime.calibration import CameraCalibration
from agorp.runtime.perceiver import WindowOptions
from agorp.training.depth_corruption import DepthCorruption
from agorp.training.emulated_detector import EmulatedDetectorConfig
from agorp.training.intention_stage import IntentionStageOptions
from agorp.training.trainer import TrainOptions
from robots.config_model import FieldError, from_mapping


def _refused(error: type[Exception], field: str, make) -> str:
    with pytest.raises(error) as info:
        make()
    message = str(info.value)
    assert field in message and "\n" not in message, message
    return message


def test_depth_fusion():
    assert DepthFusion(min_joints=17).min_joints == 17
    _refused(AgorpInputError, "DepthFusion.cluster_m", lambda: DepthFusion(cluster_m=1.0))
    _refused(AgorpInputError, "DepthFusion.min_joints", lambda: DepthFusion(min_joints=3.0))


def test_window_options():
    options = WindowOptions(track_id=2, image_size=[96, 128], max_gap_s=1, max_velocity_gap_s=None)
    assert options.image_size == (96, 128) and options.max_gap_s == 1.0 and type(options.max_gap_s) is float
    _refused(AgorpInputError, "WindowOptions.track_id", lambda: WindowOptions(track_id=-1))
    _refused(AgorpInputError, "WindowOptions.min_kept_joints", lambda: WindowOptions(min_kept_joints=18))
    _refused(AgorpInputError, "WindowOptions.max_gap_s", lambda: WindowOptions(max_gap_s=0.0))


def test_emulated_settings():
    source = EmulatedSource(rate_hz=15, visible_confidence=[0.5, 0.9])
    assert (
        source.rate_hz == 15.0 and type(source.rate_hz) is float and source.visible_confidence == (0.5, 0.9)
    )
    assert EmulatedSettings().intention_confidence == 0.6
    message = _refused(
        ValueError, "EmulatedSettings.visible_confidence", lambda: EmulatedSource(visible_confidence=(1, 0))
    )
    assert "lo <= hi" in message
    _refused(FieldError, "EmulatedSettings.latency_s", lambda: EmulatedSource(latency_s=float("inf")))


def test_eval_config():
    assert EvalConfig(box_margin=0.0).box_margin == 0.0
    _refused(AgorpInputError, "EvalConfig.pckh_alpha", lambda: EvalConfig(pckh_alpha=0.0))
    _refused(AgorpInputError, "EvalConfig.box_margin", lambda: EvalConfig(box_margin=1.5))


def test_kalman_config():
    assert KalmanConfig(threshold=1.0, accel_std_px=0.0).accel_std_px == 0.0
    _refused(AgorpInputError, "KalmanConfig.meas_std_m", lambda: KalmanConfig(meas_std_m=float("nan")))
    _refused(ValueError, "KalmanConfig.threshold", lambda: dataclasses.replace(KalmanConfig(), threshold=1.5))


def test_hold_last():
    assert HoldLast(0.5).threshold == 0.5 and HoldLast(threshold=1.0).name == "hold-last"
    _refused(AgorpInputError, "HoldLast.threshold", lambda: HoldLast(0.0))


def test_constant_velocity():
    assert ConstantVelocity(0.25).threshold == 0.25
    _refused(AgorpInputError, "ConstantVelocity.threshold", lambda: ConstantVelocity(threshold="0.5"))


def test_tuning_grid():
    assert TuningGrid(thresholds=[0.5]).thresholds == (0.5,)
    _refused(AgorpInputError, "TuningGrid.meas_std_px", lambda: TuningGrid(meas_std_px=()))
    _refused(AgorpInputError, "TuningGrid.thresholds", lambda: TuningGrid(thresholds=(0.5, 1.5)))


def test_intention_stage_options(tmp_path):
    data = {"checkpoint": "topdown.pt", "data": str(tmp_path), "out": "runs/intention", "epochs": 2}
    options = from_mapping(IntentionStageOptions, data, "options.json")
    assert options.out == Path("runs/intention") and options.epochs == 2
    assert IntentionStageOptions("a.pt", tmp_path, tmp_path / "out") == dataclasses.replace(
        options, checkpoint=Path("a.pt"), data=tmp_path, out=tmp_path / "out", epochs=20
    )
    _refused(
        AgorpInputError, "IntentionStageOptions.dropout", lambda: dataclasses.replace(options, dropout=2.0)
    )
    _refused(
        AgorpInputError,
        "options.json: IntentionStageOptions.lr",
        lambda: from_mapping(IntentionStageOptions, {**data, "lr": -1.0}, "options.json"),
    )


def test_depth_corruption():
    assert DepthCorruption(front_prob=0.5, back_prob=0.5, invalid_prob=0.0).back_prob == 0.5
    _refused(AgorpInputError, "DepthCorruption.far_extra_m", lambda: DepthCorruption(far_extra_m=-1.0))
    message = _refused(
        AgorpInputError, "DepthCorruption.front_prob", lambda: DepthCorruption(invalid_prob=0.9)
    )
    assert "must not exceed 1" in message


def test_emulated_detector_config():
    config = EmulatedDetectorConfig(surface_offset_m=[0, 2], min_depth_m=0)
    assert config.surface_offset_m == (0.0, 2.0) and type(config.surface_offset_m[0]) is float
    assert config.min_depth_m == 0.0 and type(config.min_depth_m) is float
    _refused(
        AgorpInputError,
        "EmulatedDetectorConfig.low_confidence",
        lambda: EmulatedDetectorConfig(low_confidence=(0.5, 1.5)),
    )
    _refused(
        AgorpInputError, "EmulatedDetectorConfig.clutter_prob", lambda: EmulatedDetectorConfig(swap_prob=0.9)
    )


def test_train_options(tmp_path):
    options = TrainOptions(config=get_config("tiny"), out_dir=str(tmp_path), epochs=1, detections=None)
    assert options.out_dir == tmp_path and options.stage == "full"
    temporal = TrainOptions(get_config("tiny"), tmp_path, 1, "temporal", detections=str(tmp_path / "d.npz"))
    assert temporal.detections == tmp_path / "d.npz"
    _refused(AgorpInputError, "TrainOptions.batch_size", lambda: dataclasses.replace(options, batch_size=0))
    _refused(AgorpInputError, "TrainOptions.workers", lambda: dataclasses.replace(options, workers=-1))
    message = _refused(
        AgorpInputError,
        "TrainOptions.init_model",
        lambda: dataclasses.replace(options, resume=True, init_model=tmp_path / "m.pt"),
    )
    assert "only for a new run" in message


def test_orin_roofline():
    roofline = OrinRoofline(compute_efficiency=1.0)
    assert from_mapping(OrinRoofline, json.loads(json.dumps(roofline.to_dict())), "budget.json") == roofline
    _refused(AgorpInputError, "OrinRoofline.bytes_per_element", lambda: OrinRoofline(bytes_per_element=2.0))
    _refused(
        AgorpInputError, "OrinRoofline.peak_flops_per_s", lambda: OrinRoofline(peak_flops_per_s=float("inf"))
    )


def test_stage_budget():
    row = {
        "name": "rgb_stem",
        "part": "image",
        "params": 10,
        "flops": 200,
        "bytes_total": 300,
        "orin_estimate_s": 1e-4,
        "cpu_median_s": None,
        "cpu_p90_s": None,
    }
    assert from_mapping(StageBudget, row, "budget.json") == StageBudget(**row)
    message = _refused(AgorpInputError, "'part'", lambda: StageBudget(**{**row, "part": "both"}))
    assert message.startswith("field 'part' = 'both'")
    _refused(AgorpInputError, "'cpu_latency_s.p90_s'", lambda: StageBudget(**{**row, "cpu_p90_s": -1.0}))
    _refused(
        AgorpInputError,
        "budget.json: field 'bytes.total'",
        lambda: from_mapping(StageBudget, {**row, "bytes_total": -1}, "budget.json"),
    )


def test_perception_budget():
    budget = load_budget(ORIN_PAPER_BUDGET)  # the shipped file
    assert isinstance(budget, PerceptionBudget) and budget.image_size == (480, 640)
    message = _refused(
        AgorpInputError,
        "'roofline.bandwidth_efficiency'",
        lambda: dataclasses.replace(budget, bandwidth_efficiency=1.5),
    )
    assert "= 1.5" in message
    _refused(
        AgorpInputError, "'latency.granularity_s'", lambda: dataclasses.replace(budget, granularity_s=0.0)
    )
    _refused(
        AgorpInputError,
        "'perception_latency_s'",
        lambda: dataclasses.replace(budget, perception_latency_s=budget.perception_latency_s + 0.005),
    )


def test_budget_options():
    assert BudgetOptions(camera_size=[240, 320]).camera_size == (240, 320)
    _refused(AgorpInputError, "BudgetOptions.granularity_s", lambda: BudgetOptions(granularity_s=0.5))
    _refused(AgorpInputError, "BudgetOptions.warmup", lambda: BudgetOptions(warmup=-1))
    _refused(AgorpInputError, "BudgetOptions.camera_size", lambda: BudgetOptions(camera_size=(480,)))


def test_generation_config():
    config = GenerationConfig(seed=3, num_sequences=4, rate_hz=30, fovy_min_deg=50, fovy_max_deg=50)
    assert config.rate_hz == 30.0 and type(config.fovy_min_deg) is float
    stored = {k: v for k, v in config.to_json().items() if k in GenerationConfig.field_names()}
    assert from_mapping(GenerationConfig, json.loads(json.dumps(stored)), "datagen_state.json") == config
    _refused(
        AgorpInputError, "GenerationConfig.keypoints_only", lambda: GenerationConfig(0, 1, keypoints_only=1)
    )
    _refused(
        AgorpInputError,
        "datagen_state.json: GenerationConfig.height",
        lambda: from_mapping(GenerationConfig, {**stored, "height": 5000}, "datagen_state.json"),
    )


def test_depth_sensor_model():
    sensor = DepthSensorModel(min_range_m=1, max_range_m=2)
    assert sensor.min_range_m == 1.0 and type(sensor.min_range_m) is float
    assert from_mapping(DepthSensorModel, dataclasses.asdict(sensor), "dataset.json") == sensor
    _refused(AgorpInputError, "DepthSensorModel.max_range_m", lambda: DepthSensorModel(max_range_m=70.0))
    _refused(AgorpInputError, "DepthSensorModel.min_range_m", lambda: DepthSensorModel(min_range_m=6.0))


# ----------------------------------------------------------------- per-frame types: their builders
def test_human_estimate_checked_copies_read_only_arrays_and_checks_shapes():
    keypoints = np.zeros((17, 3))
    unknown, uniform = np.full((17, 3), np.nan), np.full(12, 1 / 12)
    e = HumanEstimate.checked(np.float64(1.5), keypoints, [1.0] * 17, [0] * 17, unknown, uniform, np.int64(3))
    keypoints[0] = 9.0
    assert e.keypoints_world_m[0, 0] == 0.0 and not e.keypoints_world_m.flags.writeable
    assert e.occluded.dtype == bool and type(e.stamp_s) is float and type(e.track_id) is int
    with pytest.raises(ValueError, match=r"HumanEstimate.intention_probs: expected shape \(12,\)"):
        HumanEstimate.checked(0.0, keypoints, np.ones(17), np.zeros(17, bool), keypoints, np.ones(11))


def test_camera_calibration_checked_refuses_what_is_not_a_camera():
    K = [[100.0, 0.0, 50.0], [0.0, 100.0, 40.0], [0.0, 0.0, 1.0]]
    calibration = CameraCalibration.checked(K, np.eye(4), owner="cam")
    assert calibration.K.dtype == np.float64 and not calibration.T_world_camera.flags.writeable
    with pytest.raises(AgorpInputError, match="cam: T_world_camera is not a rigid transform"):
        CameraCalibration.checked(K, np.diag([1.0, 1.0, 2.0, 1.0]), owner="cam")


def test_track_detections_checked_checks_shapes_and_time_order():
    t = 3
    arrays = (np.arange(t), np.arange(t) * 0.1, np.zeros((t, 17, 2)), np.ones((t, 17)), np.ones(t))
    track = TrackDetections.checked(*arrays)
    assert track.image_ids.dtype == np.int64 and track.stamps_s.dtype == np.float64
    with pytest.raises(ValueError, match="TrackDetections.stamps_s: must increase strictly"):
        TrackDetections.checked(arrays[0], np.zeros(t), *arrays[2:])
    with pytest.raises(ValueError, match="depth_m needs K"):
        TrackDetections.checked(*arrays, depth_m=np.ones((t, 17)))
