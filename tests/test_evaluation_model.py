"""The AGORP checkpoint as an evaluated method (tiny random-weight checkpoints): online windows
agree with the inference API's predict_window, frame t never sees later frames, temporal-stage
checkpoints read a detection source, the emulated source is seeded per sequence, and `agorp eval`
writes Table II and Table III rows for checkpoints."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest
import torch
from PIL import Image
from test_evaluation_synthetic import coco_dict, write_dataset

from agorp.errors import AgorpInputError
from agorp.evaluation.baselines import CachedSource
from agorp.evaluation.emulated_source import EmulatedDetectionSource
from agorp.evaluation.model_predictor import model_predictor
from agorp.evaluation.runner import evaluate_predictor
from agorp.evaluation.split import load_split
from agorp.model.checkpoint import build_stage_model, save_checkpoint
from agorp.model.config import get_config

pytestmark = pytest.mark.slow  # trains or builds models and checkpoints: not in the fast tier


@pytest.fixture(autouse=True)
def _one_thread():
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def write_checkpoint(path, stage="full", ablations=()):
    config = get_config("tiny", ablations)
    torch.manual_seed(0)
    model = build_stage_model(config, stage)
    payload = {
        "stage": stage,
        "config": config.to_dict(),
        "image_size": [config.image_height, config.image_width] if stage == "full" else [240, 320],
        "model": model.state_dict(),
        "optimizer": {},
        "scheduler": {},
        "epoch": 1,
        "step": 1,
        "epochs": 1,
        "seed": 0,
        "batch_size": 1,
        "wall_s": 0.0,
        "val_loss": 0.0,
        "best_val_loss": 0.0,
        "best_epoch": 1,
        "rng": {},
    }
    save_checkpoint(path, payload)
    return path


def write_frames(root, data, seed=0):
    rng = np.random.default_rng(seed)
    for img in data["images"]:
        (root / img["file_name"]).parent.mkdir(parents=True, exist_ok=True)
        rgb = rng.integers(0, 256, (img["height"], img["width"], 3), dtype=np.uint8)
        Image.fromarray(rgb).save(root / img["file_name"])
        depth = rng.integers(2000, 4000, (img["height"], img["width"])).astype(np.uint16)
        Image.fromarray(depth).save(root / img["depth_file"])


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("data")
    splits = {
        "test": coco_dict(num_sequences=2, frames=10, seed=0),
        "val": coco_dict(1, 8, seed=5, first_id=100),
    }
    write_dataset(root, splits)
    for data in splits.values():
        write_frames(root, data)
    return root


@pytest.mark.slow
def test_full_checkpoint_is_online_and_matches_predict_window(dataset, tmp_path):
    from agorp.model.inference import load_model, predict_window

    ckpt = write_checkpoint(tmp_path / "full.pt")
    split = load_split(dataset, "test")
    predictor = model_predictor(ckpt)
    preds = {p.image_id: p for p in predictor.predict(split)}
    assert sorted(preds) == sorted(split.image_ids)
    for p in preds.values():
        assert (p.keypoints_2d >= -0.5).all() and (p.keypoints_2d[:, 0] <= 319.5).all()
        assert p.intention_probs.sum() == pytest.approx(1.0) and p.keypoints_camera_m.shape == (17, 3)
    # frame t = 9 with the 8-frame window 2..9, through the inference API
    loaded = load_model(ckpt)
    ids = split.sequences[0]
    rgb = np.stack([np.asarray(Image.open(dataset / split.images[i].file_name)) for i in ids[2:]])
    depth = np.stack(
        [np.asarray(Image.open(dataset / split.images[i].depth_file), dtype=float) / 1000 for i in ids[2:]]
    )
    window = predict_window(loaded, rgb, depth)
    np.testing.assert_allclose(preds[ids[-1]].keypoints_2d, window.keypoints_uv_px[-1], atol=1e-3)
    np.testing.assert_allclose(preds[ids[-1]].intention_probs, window.intention_probs[-1], atol=1e-5)
    # the single-frame source is the image stage's peaks, shared (computed once)
    tracks = predictor.detections.detect(split)
    np.testing.assert_allclose(tracks[0].keypoints_2d[-8:], window.peaks_uv_px, atol=1e-3)
    assert predictor.detections.detect(split) is tracks
    # changing the newest frame of sequence 0 changes its detections, and no earlier prediction
    last = split.images[ids[-1]]
    Image.fromarray(np.zeros((240, 320, 3), dtype=np.uint8)).save(dataset / last.file_name)
    try:
        changed = model_predictor(ckpt)
        again = {p.image_id: p for p in changed.predict(split)}
        peaks = changed.detections.detect(split)[0].keypoints_2d
    finally:
        Image.fromarray(rgb[-1]).save(dataset / last.file_name)
    for i in ids[:-1]:
        np.testing.assert_array_equal(again[i].keypoints_2d, preds[i].keypoints_2d)
    np.testing.assert_array_equal(peaks[:-1], tracks[0].keypoints_2d[:-1])
    assert not np.array_equal(peaks[-1], tracks[0].keypoints_2d[-1])


def test_temporal_checkpoint_reads_a_detection_source(dataset, tmp_path):
    ckpt = write_checkpoint(tmp_path / "temporal.pt", stage="temporal")
    split = load_split(dataset, "test")
    with pytest.raises(AgorpInputError, match="temporal'-stage checkpoint has no image model"):
        model_predictor(ckpt)
    source = CachedSource(EmulatedDetectionSource(seed=3))
    result = evaluate_predictor(model_predictor(ckpt, detections=source), split)
    assert result.overall.keypoints.num_predicted == len(split.images)
    assert result.overall.intention.count == len(split.images)
    repeat = model_predictor(ckpt, detections=CachedSource(EmulatedDetectionSource(seed=3))).predict(split)
    for a, b in zip(result.predictions, repeat, strict=True):
        np.testing.assert_array_equal(a.keypoints_2d, b.keypoints_2d)


def test_emulated_source_is_seeded_per_sequence(dataset):
    split = load_split(dataset, "test")
    a = EmulatedDetectionSource(seed=1).detect(split)
    b = EmulatedDetectionSource(seed=1).detect(split)
    c = EmulatedDetectionSource(seed=2).detect(split)
    np.testing.assert_array_equal(a[1].keypoints_2d, b[1].keypoints_2d)
    assert not np.array_equal(a[1].keypoints_2d, c[1].keypoints_2d)
    vis = np.stack([split.images[i].visibility for i in split.sequences[1]])
    truth = np.stack([split.images[i].keypoints[:, :2] for i in split.sequences[1]])
    err = np.linalg.norm(a[1].keypoints_2d - truth, axis=-1)
    assert np.median(err[vis == 2]) < 5.0 < np.median(err[vis == 1])  # the emulator's error model


@pytest.mark.slow
def test_agorp_eval_with_checkpoint_and_ablation(dataset, tmp_path):
    from agorp.commands import eval as eval_command

    full = write_checkpoint(tmp_path / "full.pt")
    no_oatt = write_checkpoint(tmp_path / "no_oatt.pt", ablations=("no_oatt",))
    parser = argparse.ArgumentParser()
    eval_command.register(parser.add_subparsers())
    out = tmp_path / "out"
    args = parser.parse_args(
        ["eval", "--data", str(dataset), "--checkpoint", str(full), "--ablation", f"no OATT={no_oatt}"]
        + ["--out", str(out)]
    )
    assert args.func(args) == 0
    report = json.loads((out / "metrics.json").read_text())
    names = [m["name"] for m in report["methods"]]
    assert names == ["single-frame", "hold-last", "constant-velocity", "kalman-cv", "AGORP"]
    assert report["ablations"][0]["info"]["ablations"] == ["no_oatt"]
    assert report["methods"][-1]["info"]["stage"] == "full"
    assert "val" in report["setup"]["baselines"]["hold-last"]["chosen_by"]
    assert "| no OATT | no_oatt |" in (out / "table.md").read_text()


def test_agorp_eval_kept_joints_gives_one_row_per_choice(dataset, tmp_path):
    from agorp.commands import eval as eval_command

    ckpt = write_checkpoint(tmp_path / "temporal.pt", stage="temporal")
    parser = argparse.ArgumentParser()
    eval_command.register(parser.add_subparsers())
    out = tmp_path / "out"
    args = parser.parse_args(
        ["eval", "--data", str(dataset), "--checkpoint", str(ckpt), "--detector", "emulated"]
        + ["--kept-joints", "pass", "refine", "--no-baselines", "--out", str(out)]
        + ["--ablation", f"zero mask={ckpt}"]
    )
    assert args.func(args) == 0
    report = json.loads((out / "metrics.json").read_text())
    rows = {m["name"]: m["info"]["kept_joints"] for m in report["methods"] if m.get("info")}
    assert rows == {"AGORP (kept joints: refine)": "refine", "AGORP (kept joints: pass)": "pass"}
    assert report["ablations"][0]["info"]["kept_joints"] == "pass"  # the first choice


def test_agorp_eval_model_hold_last_holds_the_models_unconfident_joints(dataset, tmp_path):
    from agorp.commands import eval as eval_command
    from agorp.evaluation.predictions import read_predictions

    ckpt = write_checkpoint(tmp_path / "temporal.pt", stage="temporal")
    parser = argparse.ArgumentParser()
    eval_command.register(parser.add_subparsers())
    out = tmp_path / "out"
    threshold = 0.5
    args = parser.parse_args(
        ["eval", "--data", str(dataset), "--checkpoint", str(ckpt), "--detector", "emulated"]
        + ["--threshold", str(threshold), "--model-hold-last", "--out", str(out)]
    )
    assert args.func(args) == 0
    report = json.loads((out / "metrics.json").read_text())
    row = report["methods"][-1]
    assert row["name"] == "AGORP + hold-last" and row["info"]["hold_last_threshold"] == threshold
    split = load_split(dataset, "test")
    model = {p.image_id: p for p in read_predictions(out / "predictions" / "AGORP.json", split.image_ids)}
    held = {
        p.image_id: p for p in read_predictions(out / "predictions" / "AGORP_hold-last.json", split.image_ids)
    }
    holds = 0
    for image_ids in split.sequences.values():
        last = None
        for i in image_ids:
            m, h = model[i], held[i]
            confident = m.keypoint_scores >= threshold
            expected = m.keypoints_2d.copy()
            if last is not None:
                fill = ~confident & ~np.isnan(last[:, 0])
                expected[fill] = last[fill]
                holds += int(fill.sum())
            np.testing.assert_allclose(h.keypoints_2d, expected)
            np.testing.assert_array_equal(h.keypoint_scores, m.keypoint_scores)
            last = np.where(confident[:, None], m.keypoints_2d, np.nan if last is None else last)
    assert holds > 0  # the emulator gives occluded joints low confidences: some joints were held


def test_agorp_eval_model_hold_last_needs_the_baselines(dataset, tmp_path):
    from agorp.commands import eval as eval_command

    parser = argparse.ArgumentParser()
    eval_command.register(parser.add_subparsers())
    args = parser.parse_args(
        ["eval", "--data", str(dataset), "--checkpoint", str(tmp_path / "absent.pt"), "--no-baselines"]
        + ["--model-hold-last", "--out", str(tmp_path / "out")]
    )
    with pytest.raises(AgorpInputError, match="--model-hold-last needs --checkpoint and the baselines"):
        args.func(args)


def test_top_down_source_scores_the_detections_boxes_refined_by_their_crops_pose(
    dataset, tmp_path, monkeypatch
):
    from test_export import save_random_checkpoint

    import agorp.model.topdown as topdown
    import agorp.perception.agorp_source as agorp_source
    from agorp.evaluation.model_predictor import TopDownDetectionSource, _read_frames
    from agorp.model.inference import load_model
    from agorp.model.person_detector import Detections
    from agorp.model.pose_box import refine_boxes, rescore, second_look
    from agorp.model.topdown import observe_crops

    loaded = load_model(save_random_checkpoint(tmp_path / "topdown.pt", config=get_config("tiny_crop")))
    monkeypatch.setattr(TopDownDetectionSource, "RAW_THRESHOLD", 0.0)  # random weights score ~0.01
    monkeypatch.setattr(agorp_source, "CONTINUATION_SCORE", 0.0)  # the loop crops them all, too
    detect = topdown.detect_people

    def uneven(model, rgb, depth, threshold=None):  # frame t keeps t % 3 detections: 0, 1, 2, 0, ...
        return [
            Detections(d.boxes_xywh[: t % 3], d.scores[: t % 3])
            for t, d in enumerate(detect(model, rgb, depth, threshold))
        ]

    monkeypatch.setattr(topdown, "detect_people", uneven)
    split = load_split(dataset, "test")
    source = TopDownDetectionSource(loaded)
    source.detect(split)
    assert set(source.raw) == set(split.images)
    ids = split.sequences[min(split.sequences)]
    rgb, depth = _read_frames(split, ids, with_depth=True)
    rgb_t = torch.from_numpy(rgb).permute(0, 3, 1, 2).float().div_(255.0)
    depth_t = torch.from_numpy(depth).float()[:, None]
    width, height = rgb.shape[2], rgb.shape[1]
    for t, det in enumerate(uneven(loaded.model, rgb_t, depth_t, threshold=0.0)):
        assert len(det.scores) == t % 3
        if t % 3 == 0:
            assert len(source.raw[ids[t]][0]) == len(source.detected[ids[t]][0]) == 0
            continue
        obs = observe_crops(loaded.model, rgb_t, depth_t, torch.full((len(det.scores),), t), det.boxes_xywh)
        own = det.boxes_xywh.double().numpy()
        kept, expected, rescored = second_look(
            own,
            det.scores.double().numpy(),
            obs.uv_px.double().numpy(),
            obs.confidence.double().numpy(),
            (width, height),
        )
        boxes, scores = source.raw[ids[t]]
        np.testing.assert_allclose(boxes, expected, atol=1e-3)
        np.testing.assert_allclose(
            boxes, refine_boxes(own, obs.uv_px.double().numpy(), (width, height))[kept], atol=1e-3
        )
        np.testing.assert_allclose(scores, rescored, atol=1e-6)
        assert not np.allclose(boxes, own[kept], atol=1e-3)  # refined, not the detector's
        np.testing.assert_array_equal(source.detected[ids[t]][0], own)
        np.testing.assert_array_equal(source.detected[ids[t]][1], det.scores.double().numpy())
        # what the loop tracks: every detection, its box the detector's, its score revised
        loop_boxes, loop_scores = source.rescored[ids[t]]
        np.testing.assert_array_equal(loop_boxes, own)
        np.testing.assert_allclose(
            loop_scores, rescore(det.scores.double().numpy(), obs.confidence.double().numpy()), atol=1e-6
        )


def test_top_down_source_without_the_second_look_gives_the_same_tracks(dataset, tmp_path, monkeypatch):
    from test_export import save_random_checkpoint

    from agorp.evaluation.model_predictor import TopDownDetectionSource
    from agorp.model.inference import load_model

    loaded = load_model(save_random_checkpoint(tmp_path / "topdown.pt", config=get_config("tiny_crop")))
    monkeypatch.setattr(TopDownDetectionSource, "RAW_THRESHOLD", 0.0)  # random weights score ~0.01
    split = load_split(dataset, "test")
    looked, only_targets = TopDownDetectionSource(loaded), TopDownDetectionSource(loaded, second_look=False)
    with_look, without = looked.detect(split), only_targets.detect(split)
    assert looked.raw and not only_targets.raw
    assert with_look.keys() == without.keys()
    for seq in with_look:
        a, b = with_look[seq], without[seq]
        for field in ("keypoints_2d", "keypoint_scores", "depth_m", "boxes", "occlusion"):
            np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
