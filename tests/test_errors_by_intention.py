"""The hidden joints' 2-D error per true intention, on a synthetic split with known errors."""

from __future__ import annotations

import dataclasses

import numpy as np
from test_evaluation_synthetic import coco_dict, perfect_predictions, write_dataset

from agorp.evaluation.errors_by_intention import main, occluded_errors_by_intention
from agorp.evaluation.predictions import write_predictions
from agorp.evaluation.split import load_split


def _hidden_offset(split, predictions, offset_px):
    out = []
    for p in predictions:
        hidden = split.images[p.image_id].visibility == 1
        shifted = p.keypoints_2d.copy()
        shifted[hidden] += offset_px
        out.append(dataclasses.replace(p, keypoints_2d=shifted))
    return out


def test_errors_are_the_hidden_joints_only_grouped_by_true_intention(tmp_path, capsys):
    root = write_dataset(tmp_path / "data", {"test": coco_dict(num_sequences=4, frames=12)})
    split = load_split(root, "test")
    perfect = perfect_predictions(split)
    moved = _hidden_offset(split, perfect, np.array([3.0, 4.0]))  # 5 px on hidden joints only
    by_intention = occluded_errors_by_intention(split, moved)
    hidden = sum(int((t.visibility == 1).sum()) for t in split.images.values())
    assert hidden > 0 and sum(e.size for e in by_intention.values()) == hidden
    assert {int(k) for k in by_intention} == {
        t.intention for t in split.images.values() if (t.visibility == 1).any()
    }
    for errors in by_intention.values():
        np.testing.assert_allclose(errors, 5.0)
    assert all(np.all(e == 0.0) for e in occluded_errors_by_intention(split, perfect).values())

    write_predictions(tmp_path / "preds" / "moved.json", moved)
    write_predictions(tmp_path / "preds" / "perfect.json", perfect)
    argv = ["--data", str(root), "--predictions", str(tmp_path / "preds"), "--rows", "moved", "perfect"]
    assert main(argv) == 0
    rows = [
        line for line in capsys.readouterr().out.splitlines() if line.startswith("| ") and "|---" not in line
    ]
    assert len(rows) == 1 + len(by_intention)  # header + one row per intention
    assert all(row.endswith("| 5.0 | 0.0 |") for row in rows[1:])


def test_a_file_without_predictions_for_a_class_shows_a_dash(tmp_path, capsys):
    root = write_dataset(tmp_path / "data", {"test": coco_dict(num_sequences=4, frames=12)})
    split = load_split(root, "test")
    perfect = perfect_predictions(split)
    dropped = split.images[perfect[0].image_id].intention
    partial = [p for p in perfect if split.images[p.image_id].intention != dropped]
    write_predictions(tmp_path / "preds" / "all.json", perfect)
    write_predictions(tmp_path / "preds" / "partial.json", partial)
    argv = ["--data", str(root), "--predictions", str(tmp_path / "preds"), "--rows", "all", "partial"]
    assert main(argv) == 0
    assert any(line.endswith("| 0.0 | – |") for line in capsys.readouterr().out.splitlines())


def test_a_missing_predictions_file_is_a_clear_error(tmp_path, capsys):
    root = write_dataset(tmp_path / "data", {"test": coco_dict(num_sequences=1, frames=8)})
    assert main(["--data", str(root), "--predictions", str(tmp_path), "--rows", "absent"]) == 2
    assert "absent.json: predictions file not found" in capsys.readouterr().err
