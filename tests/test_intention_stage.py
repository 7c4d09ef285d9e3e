"""The intention stage: the TCN trained on the pipeline's skeletons, resumed exactly, released."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from test_evaluation_model import write_frames
from test_evaluation_synthetic import coco_dict, write_dataset
from test_export import save_random_checkpoint

from agorp.errors import AgorpInputError
from agorp.model.config import IntentionConfig
from agorp.training.intention_stage import (
    IntentionStageOptions,
    load_intention,
    synthetic_sequences,
    train_intention,
)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("data")
    splits = {"train": coco_dict(2, 8, seed=0), "val": coco_dict(1, 8, seed=5, first_id=100)}
    pose = [[0.0, 0.0, 1.0, -2.0], [-1.0, 0.0, 0.0, 0.0], [0.0, -1.0, 0.0, 1.2], [0.0, 0.0, 0.0, 1.0]]
    for data in splits.values():
        for image in data["images"]:
            image["T_world_camera"] = pose
    write_dataset(root, splits)
    for data in splits.values():
        write_frames(root, data)
    return root


@pytest.fixture(scope="module")
def topdown(tmp_path_factory):
    return save_random_checkpoint(tmp_path_factory.mktemp("ckpt") / "topdown.pt", config_name="tiny_crop")


def _options(topdown, dataset, out, **kw) -> IntentionStageOptions:
    return IntentionStageOptions(
        checkpoint=topdown, data=dataset, out=out, epochs=3, batch_size=4, synthetic=6, channels=8, **kw
    )


def test_synthetic_motions_are_the_datasets_and_seeded():
    a, la = synthetic_sequences(3, seed=4, length=8, rate_hz=15.0)
    b, lb = synthetic_sequences(3, seed=4, length=8, rate_hz=15.0)
    assert a.shape == (3, 8, 17, 3) and la.shape == (3, 8) and la.max() < 12
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(la, lb)
    assert not np.array_equal(a, synthetic_sequences(3, seed=5, length=8, rate_hz=15.0)[0])


@pytest.mark.slow
def test_an_interrupted_run_resumes_to_the_same_tcn(topdown, dataset, tmp_path):
    whole = train_intention(_options(topdown, dataset, tmp_path / "whole"), log=lambda _: None)

    def crash_after_first_epoch(line: str) -> None:
        if line.startswith("epoch 1/"):
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        train_intention(_options(topdown, dataset, tmp_path / "cut"), log=crash_after_first_epoch)
    with pytest.raises(AgorpInputError, match="already there"):
        train_intention(_options(topdown, dataset, tmp_path / "cut"), log=lambda _: None)
    resumed = train_intention(_options(topdown, dataset, tmp_path / "cut", resume=True), log=lambda _: None)
    assert resumed == whole
    for name in ("last.pt", "best.pt"):
        _, a = load_intention(tmp_path / "whole" / name)
        _, b = load_intention(tmp_path / "cut" / name)
        assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    lines = (tmp_path / "cut" / "metrics.jsonl").read_text().splitlines()
    assert len(lines) == 3  # one record per epoch, as if never interrupted
    with pytest.raises(AgorpInputError, match="no last.pt"):
        train_intention(_options(topdown, dataset, tmp_path / "none", resume=True), log=lambda _: None)


@pytest.mark.slow
def test_the_released_model_reads_the_fused_skeleton(topdown, dataset, tmp_path):
    from agorp.evaluation.split import load_split
    from agorp.model.inference import load_model, recover_sequence
    from agorp.training.release import release_checkpoint

    train_intention(_options(topdown, dataset, tmp_path / "run"), log=lambda _: None)
    release_checkpoint(topdown, tmp_path / "released.pt", intention_from=tmp_path / "run" / "best.pt")
    loaded = load_model(tmp_path / "released.pt")
    assert loaded.config.intention == IntentionConfig(
        channels=8, dropout=0.2, frame="robot_base", depth="fused"
    )
    split = load_split(dataset, "val")
    image = split.images[split.sequences[0][0]]
    rng = np.random.default_rng(0)
    uv = rng.uniform(100, 200, (8, 17, 2))
    args = (uv, np.full((8, 17), 0.9), np.zeros((8, 17)), rng.uniform(2.0, 2.6, (8, 17)), (240, 320))
    window = recover_sequence(loaded, *args, K=image.K, T_world_camera=image.T_world_camera)
    unfused = recover_sequence(loaded, *args, K=image.K, T_world_camera=image.T_world_camera, fusion=None)
    np.testing.assert_allclose(window.intention_probs.sum(axis=1), 1.0, rtol=1e-6)
    assert not np.allclose(window.depth_m, unfused.depth_m)  # the fusion moved joints ...
    assert not np.allclose(window.intention_probs, unfused.intention_probs)  # ... and the TCN read them
    with pytest.raises(AgorpInputError, match="not an intention-stage checkpoint"):
        release_checkpoint(topdown, tmp_path / "bad.pt", intention_from=topdown)


def test_bad_options_are_refused_by_name(topdown, dataset, tmp_path):
    with pytest.raises(AgorpInputError, match="epochs"):
        IntentionStageOptions(topdown, dataset, tmp_path, epochs=0)
    with pytest.raises(AgorpInputError, match="synthetic"):
        IntentionStageOptions(topdown, dataset, tmp_path, synthetic=-1)
    with pytest.raises(AgorpInputError, match="depth"):
        IntentionConfig(depth="fused")  # the fused skeleton is read in the robot base frame


def _split_of_three_joints():
    """One sequence of one frame: joints at 2 m in front of a camera at the origin."""
    true = np.zeros((1, 1, 17, 3), dtype=np.float32)
    true[..., 0] = 2.0
    recovered = true.copy()
    recovered[0, 0, 0] = [2.5, 0.2, 0.0]  # off in range and across the ray
    recovered[0, 0, 1] = np.nan  # not located
    confidence = np.full((1, 1, 17), 0.9, dtype=np.float32)
    confidence[0, 0, 2] = 0.1
    recovered[0, 0, 2] = [1.0, 0.5, 0.0]
    return {
        "recovered": recovered,
        "true": true,
        "confidence": confidence,
        "detected": np.ones((1, 1), dtype=bool),
        "camera_m": np.zeros((1, 1, 3), dtype=np.float32),
    }


def test_each_condition_removes_its_own_part_of_the_error():
    from agorp.training.intention_bound import CONDITIONS, condition_joints

    split = _split_of_three_joints()
    rec, true = split["recovered"][0, 0], split["true"][0, 0]
    got = {name: condition_joints(name, split, confident=0.5)[0, 0] for name in CONDITIONS}
    np.testing.assert_array_equal(got["pipeline"], rec)
    np.testing.assert_array_equal(got["true joints"], true)
    # confident joints (0 and 1) take the truth when only the unsure joints' errors are kept
    np.testing.assert_array_equal(got["unsure joints' errors only"][[0, 1]], true[[0, 1]])
    np.testing.assert_array_equal(got["unsure joints' errors only"][2], rec[2])
    np.testing.assert_array_equal(got["confident joints' errors only"][2], true[2])
    np.testing.assert_array_equal(got["confident joints' errors only"][0], rec[0])
    # no range error: on the recovered joint's ray, at the true range
    p = got["no range error"][0]
    assert np.linalg.norm(p) == pytest.approx(2.0, abs=1e-6)
    np.testing.assert_allclose(np.cross(p, rec[0]), 0.0, atol=1e-6)
    # no direction error: on the true joint's ray, at the recovered range
    q = got["no direction error"][0]
    np.testing.assert_allclose(q, [np.linalg.norm(rec[0]), 0.0, 0.0], atol=1e-6)
    assert np.isnan(got["no range error"][1]).all()  # a joint not located stays so
    with pytest.raises(ValueError, match="unknown condition"):
        condition_joints("no error", split, confident=0.5)


@pytest.mark.slow
def test_the_bound_measures_every_condition_once_and_resumes(topdown, dataset, tmp_path):
    from agorp.training.intention_bound import CONDITIONS, intention_bound

    options = _options(topdown, dataset, tmp_path)
    lines = []
    results = intention_bound(options, test_split="val", log=lines.append)
    assert list(results) == list(CONDITIONS)
    assert all(0.0 <= r["test_accuracy"] <= 100.0 and 1 <= r["epoch"] <= 3 for r in results.values())
    table = (tmp_path / "table.md").read_text().splitlines()
    assert len(table) == 2 + len(CONDITIONS) and table[-1].startswith("| true joints |")
    with np.load(tmp_path / "pipeline_val.npz") as cached:
        assert cached["confidence"].shape == cached["recovered"].shape[:3]
        np.testing.assert_allclose(cached["camera_m"][0, 0], [-2.0, 0.0, 1.2])
    again = []
    assert intention_bound(options, test_split="val", log=again.append) == results
    assert not any("test accuracy" in line for line in again)  # nothing trained again
