"""agorp.data readers: contract shapes and dtypes, resizing, windows, keypoints-only, bad input."""

from __future__ import annotations

import json
import os
import shutil

import numpy as np
import pytest
import torch

from agorp.data import KeypointSequenceDataset, SequenceDataset, load_split
from agorp.datagen.config import GenerationConfig
from agorp.datagen.driver import generate_dataset
from agorp.errors import AgorpInputError
from robots.cell import RendererUnavailable

pytestmark = pytest.mark.slow  # builds datasets or ONNX graphs: not in the fast tier

os.environ.setdefault("MUJOCO_GL", "egl")

CONFIG = GenerationConfig(seed=21, num_sequences=3, width=128, height=96, sequence_length=8)


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    out = tmp_path_factory.mktemp("reader") / "rgbd"
    try:
        generate_dataset(out, CONFIG, workers=1, progress=False)
    except RendererUnavailable as e:
        pytest.skip(f"no offscreen OpenGL here: {e}")
    return out


@pytest.mark.slow
def test_items_have_the_contract_shapes_and_dtypes(root):
    ds = SequenceDataset(root, "train", sequence_length=8)
    item = ds[0]
    T, H, W = 8, 96, 128
    expected = {
        "rgb": ((T, 3, H, W), torch.float32),
        "depth": ((T, 1, H, W), torch.float32),
        "occlusion_mask": ((T, 1, H, W), torch.float32),
        "keypoints_2d": ((T, 17, 2), torch.float32),
        "visibility": ((T, 17), torch.int64),
        "keypoints_camera_m": ((T, 17, 3), torch.float32),
        "K": ((T, 3, 3), torch.float32),
        "T_world_camera": ((T, 4, 4), torch.float32),
        "intention": ((T,), torch.int64),
        "image_id": ((T,), torch.int64),
        "bbox": ((T, 4), torch.float32),
        "other_bbox": ((T, 4), torch.float32),
    }
    assert set(item) == set(expected)
    for key, (shape, dtype) in expected.items():
        assert tuple(item[key].shape) == shape and item[key].dtype == dtype, key
    assert 0.0 <= item["rgb"].min() and item["rgb"].max() <= 1.0
    assert set(torch.unique(item["occlusion_mask"]).tolist()) <= {0.0, 1.0}
    assert 0.0 <= item["depth"].min() and item["depth"].max() <= 6.0 + 1e-6 and (item["depth"] == 0).any()
    assert torch.all(torch.diff(item["image_id"]) == 1)  # consecutive frames of one sequence
    assert set(item["visibility"].unique().tolist()) <= {0, 1, 2}


def test_window_count_and_stride(root):
    split = load_split(root, "train")
    n_seq = len(split.sequence_starts) - 1
    assert len(SequenceDataset(root, "train", sequence_length=8)) == n_seq
    assert len(KeypointSequenceDataset(root, "train", sequence_length=4, stride=2)) == n_seq * 3
    ds = KeypointSequenceDataset(root, "train", sequence_length=4, stride=2)
    for i in range(len(ds)):
        rows = ds.rows(i)
        assert len(set(split.sequence_id[rows].tolist())) == 1
    with pytest.raises(AgorpInputError, match="sequence_length"):
        KeypointSequenceDataset(root, "train", sequence_length=9)


def test_resizing_keeps_keypoints_on_the_body_and_K_consistent(root):
    native = SequenceDataset(root, "train", include_visible_mask=True)
    small = SequenceDataset(root, "train", image_size=(60, 100), include_visible_mask=True)
    near, total = 0, 0
    for i in range(len(small)):
        a, b = native[i], small[i]
        v = b["visibility"]
        # K and keypoints stay consistent: projecting the 3D keypoints with the new K gives the new 2D ones
        p = b["keypoints_camera_m"]
        uv = torch.einsum("tij,tkj->tki", b["K"], p)
        uv = uv[..., :2] / uv[..., 2:3]
        assert torch.allclose(uv[v > 0], b["keypoints_2d"][v > 0], atol=0.01)
        assert torch.all(b["keypoints_2d"][v == 0] == 0)
        # nearest-neighbour depth: no value that is not in the source frame (no blending with zeros)
        for t in range(a["depth"].shape[0]):
            assert set(torch.unique(b["depth"][t]).tolist()) <= set(torch.unique(a["depth"][t]).tolist())
        mask = b["visible_mask"][:, 0].numpy() > 0.5
        for t, j in zip(*np.nonzero(v.numpy() == 2), strict=True):
            c, r = (int(round(x)) for x in b["keypoints_2d"][t, j].tolist())
            near += bool(mask[t, max(0, r - 1) : r + 2, max(0, c - 1) : c + 2].any())
            total += 1
    assert total > 50 and near / total >= 0.98


def test_reader_and_writer_agree_on_the_format():
    from agorp.data import dataset
    from agorp.datagen import writer

    assert (dataset.DATASET_FORMAT, dataset.DATASET_VERSION) == (
        writer.DATASET_FORMAT,
        writer.DATASET_VERSION,
    )


def test_keypoint_dataset_matches_the_image_dataset(root):
    images = SequenceDataset(root, "train")
    keypoints = KeypointSequenceDataset(root, "train")
    assert len(images) == len(keypoints)
    a, b = images[0], keypoints[0]
    assert set(b) == {
        "keypoints_2d",
        "visibility",
        "keypoints_camera_m",
        "K",
        "T_world_camera",
        "intention",
        "image_id",
        "bbox",
        "other_bbox",
    }
    for key, value in b.items():
        torch.testing.assert_close(value, a[key], rtol=0, atol=0, equal_nan=True, msg=key)


def test_keypoints_only_dataset(tmp_path):
    config = GenerationConfig(**{**CONFIG.__dict__, "keypoints_only": True})
    generate_dataset(tmp_path / "kp", config, workers=1, progress=False)
    ds = KeypointSequenceDataset(tmp_path / "kp", "train", sequence_length=8)
    assert tuple(ds[0]["keypoints_2d"].shape) == (8, 17, 2)
    with pytest.raises(AgorpInputError, match="keypoints-only"):
        SequenceDataset(tmp_path / "kp", "train")


def _copy_annotations(root, dst):
    dst.mkdir()
    shutil.copy(root / "dataset.json", dst / "dataset.json")
    shutil.copytree(root / "annotations", dst / "annotations")
    return dst / "annotations" / "person_keypoints_train.json"


def test_corrupt_annotation_files_raise_naming_file_and_field(root, tmp_path):
    path = _copy_annotations(root, tmp_path / "broken")
    text = path.read_text()
    path.write_text(text[: len(text) // 2])  # truncated
    with pytest.raises(AgorpInputError, match=r"person_keypoints_train\.json: \(file\): not valid JSON"):
        load_split(tmp_path / "broken", "train")
    doc = json.loads(text)
    doc["annotations"][0]["keypoints"] = doc["annotations"][0]["keypoints"][:-3]
    path.write_text(json.dumps(doc))
    with pytest.raises(AgorpInputError, match=r"annotations\[0\]\.keypoints: expected shape \(51,\)"):
        load_split(tmp_path / "broken", "train")
    doc = json.loads(text)
    doc["annotations"][1]["intention"] = 12
    path.write_text(json.dumps(doc))
    with pytest.raises(AgorpInputError, match=r"annotations\[1\]\.intention"):
        load_split(tmp_path / "broken", "train")
    doc = json.loads(text)
    del doc["annotations"][2]
    path.write_text(json.dumps(doc))
    with pytest.raises(AgorpInputError, match="without an annotation"):
        load_split(tmp_path / "broken", "train")
    meta = json.loads((tmp_path / "broken" / "dataset.json").read_text())
    meta["format"] = "something-else"
    (tmp_path / "broken" / "dataset.json").write_text(json.dumps(meta))
    with pytest.raises(AgorpInputError, match=r"dataset\.json: format"):
        load_split(tmp_path / "broken", "train")
    with pytest.raises(AgorpInputError, match=r"dataset\.json: \(file\): dataset description not found"):
        load_split(tmp_path, "train")
    with pytest.raises(AgorpInputError, match="split"):
        load_split(root, "training")


def test_missing_or_corrupt_image_raises_naming_the_file(root, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(root, copy)
    ds = SequenceDataset(copy, "train")
    rgb = copy / ds.annotations.files[ds.rows(0)[3]][0]
    rgb.write_bytes(b"not a png")
    with pytest.raises(AgorpInputError, match=rf"{rgb.name}: \(image\): unreadable image"):
        ds[0]
    rgb.unlink()
    with pytest.raises(AgorpInputError, match=rf"{rgb.name}: \(file\): image file not found"):
        ds[0]
