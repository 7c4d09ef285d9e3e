"""agorp datagen end to end: COCO files, splits, determinism, resume, refusal, keypoints-only, CLI."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
import torchvision  # noqa: F401  (see below)
from PIL import Image

from agorp.datagen.config import GenerationConfig
from agorp.datagen.driver import generate_dataset
from agorp.datagen.writer import DatasetWriter
from agorp.errors import AgorpInputError
from robots.cell import RendererUnavailable

pytestmark = pytest.mark.slow  # builds datasets or ONNX graphs: not in the fast tier

# Importing torchvision after a MuJoCo EGL context exists (Mesa llvmpipe) crashes the process; the
# CLI test below imports the model commands (timm, torchvision), so torchvision is imported first.
os.environ.setdefault("MUJOCO_GL", "egl")

CONFIG = GenerationConfig(seed=4, num_sequences=4, width=128, height=96, sequence_length=8)
SPLITS = ("train", "val", "test")


def _files(root: Path) -> dict[str, bytes]:
    names = [f"annotations/person_keypoints_{s}.json" for s in SPLITS] + ["dataset.json"]
    return {n: (root / n).read_bytes() for n in names}


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("datagen") / "a"
    try:
        report = generate_dataset(root, CONFIG, workers=1, progress=False)
    except RendererUnavailable as e:
        pytest.skip(f"no offscreen OpenGL here: {e}")
    return root, report


@pytest.mark.slow
def test_report_and_layout(dataset):
    root, report = dataset
    assert report.num_frames == report.frames_generated == 32
    assert sum(report.severity_histogram.values()) == 32
    meta = json.loads((root / "dataset.json").read_text())
    assert meta["format"] == "agorp-synthetic-rgbd" and meta["version"] == 1
    assert (meta["num_sequences"], meta["num_frames"], meta["sequence_length"]) == (4, 32, 8)
    for s in range(4):
        for k in range(8):
            for suffix in ("rgb", "depth", "occlusion", "visible"):
                assert (root / f"sequences/seq_{s:06d}/{k:03d}_{suffix}.png").is_file()


def test_pycocotools_loads_every_split_and_splits_are_disjoint_by_sequence(dataset):
    from pycocotools.coco import COCO

    root, _ = dataset
    meta = json.loads((root / "dataset.json").read_text())
    seen: dict[int, str] = {}
    for split in SPLITS:
        coco = COCO(str(root / f"annotations/person_keypoints_{split}.json"))
        assert coco.getCatIds() == [1] and len(coco.loadCats(1)[0]["keypoints"]) == 17
        images = coco.loadImgs(coco.getImgIds())
        assert len(coco.getAnnIds()) == len(images)
        for img in images:
            assert seen.setdefault(img["sequence_id"], split) == split  # never in two splits
            assert (root / img["file_name"]).is_file() and (root / img["depth_file"]).is_file()
        assert sorted({img["sequence_id"] for img in images}) == meta["splits"][split]
        for ann in coco.loadAnns(coco.getAnnIds()):
            v = np.array(ann["keypoints"][2::3])
            assert ann["num_keypoints"] == np.count_nonzero(v > 0)
            assert ann["occluded_fraction"] == np.count_nonzero(v != 2) / 17
    assert sorted(seen) == [0, 1, 2, 3]


def test_depth_and_mask_pngs(dataset):
    root, _ = dataset
    with Image.open(root / "sequences/seq_000000/003_depth.png") as image:
        assert image.mode == "I;16"
        depth = np.asarray(image)
    assert depth.dtype == np.uint16 and depth.max() <= 6000 and (depth > 0).any()
    for name in ("occlusion", "visible"):
        with Image.open(root / f"sequences/seq_000000/003_{name}.png") as image:
            assert image.mode == "L" and set(np.unique(np.asarray(image)).tolist()) <= {0, 255}


@pytest.mark.slow
def test_same_seed_gives_identical_annotations(dataset, tmp_path):
    root, _ = dataset
    generate_dataset(tmp_path / "b", CONFIG, workers=1, progress=False)
    assert _files(tmp_path / "b") == _files(root)


@pytest.mark.slow
def test_two_workers_give_the_same_annotations(dataset, tmp_path):
    root, _ = dataset
    report = generate_dataset(tmp_path / "c", CONFIG, workers=2, progress=False)
    assert report.workers == 2
    assert _files(tmp_path / "c") == _files(root)


@pytest.mark.slow
def test_resume_after_an_interruption_gives_identical_annotations(dataset, tmp_path):
    from agorp.datagen.sequence import SequenceGenerator

    root, _ = dataset
    out = tmp_path / "d"
    writer = DatasetWriter(out, CONFIG)
    assert writer.prepare() == [0, 1, 2, 3]
    with SequenceGenerator(CONFIG) as generator:
        generator.generate(2, writer)
        partial = writer.begin_sequence(3)  # interrupted in the middle of sequence 3
        (partial / "000_rgb.png").write_bytes(b"half-written")
    assert DatasetWriter(out, CONFIG).prepare() == [0, 1, 3]
    report = generate_dataset(out, CONFIG, workers=1, progress=False)
    assert report.frames_generated == 24
    assert _files(out) == _files(root)
    assert not (out / "sequences/seq_000003.partial").exists()
    again = generate_dataset(out, CONFIG, workers=1, progress=False)  # complete: nothing to do
    assert again.frames_generated == 0 and _files(out) == _files(root)


def test_out_dir_holding_another_dataset_is_refused(dataset, tmp_path):
    root, _ = dataset
    for change, field in (
        ({"seed": 5}, "seed"),
        ({"width": 160}, "width"),
        ({"num_sequences": 5}, "num_sequences"),
    ):
        other = GenerationConfig(**{**CONFIG.__dict__, **change})
        with pytest.raises(AgorpInputError, match=rf"datagen_state\.json: field '{field}'"):
            generate_dataset(root, other, workers=1, progress=False)
    (tmp_path / "notes.txt").write_text("not a dataset")
    with pytest.raises(AgorpInputError, match="not empty"):
        generate_dataset(tmp_path, CONFIG, workers=1, progress=False)


def test_keypoints_only_mode_agrees_with_the_rendered_annotations(dataset, tmp_path):
    root, _ = dataset
    config = GenerationConfig(**{**CONFIG.__dict__, "keypoints_only": True})
    report = generate_dataset(tmp_path / "k", config, workers=1, progress=False)
    assert report.frames_generated == 32
    assert not (tmp_path / "k/sequences").exists()
    files = ("file_name", "depth_file", "occlusion_file", "visible_file")
    for split in SPLITS:
        rendered = json.loads((root / f"annotations/person_keypoints_{split}.json").read_text())
        fast = json.loads((tmp_path / f"k/annotations/person_keypoints_{split}.json").read_text())
        assert fast["annotations"] == rendered["annotations"]  # keypoints, visibility, boxes, areas, labels
        for a, b in zip(fast["images"], rendered["images"], strict=True):
            assert all(a[k] is None for k in files)
            assert {k: v for k, v in a.items() if k not in files} == {
                k: v for k, v in b.items() if k not in files
            }


def test_cli_reports_bad_input_on_one_line_with_exit_code_2(tmp_path, capsys):
    from control.cli import main

    assert main(["datagen", "--out", str(tmp_path / "x"), "--frames", "0", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("agorp: error: frames:") and "\n" not in err
    assert main(["datagen", "--out", str(tmp_path / "x"), "--frames", "8", "--workers", "0"]) == 2
    assert "workers" in capsys.readouterr().err
