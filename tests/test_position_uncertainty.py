"""Z_d measured from predictions: detected people only, visible joints at 1-3 m, the 75th percentile."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from test_evaluation_synthetic import coco_dict, make_split, perfect_predictions, write_dataset

from agorp.errors import AgorpInputError
from agorp.evaluation.position_uncertainty import (
    detected_visible_joint_errors_m,
    main,
    position_uncertainty_m,
)
from agorp.evaluation.predictions import write_predictions


def _shifted(split, shift_m: float, missed: set[int]):
    """Perfect predictions moved by ``shift_m`` along x; the images in ``missed`` boxed elsewhere."""
    out = []
    for p in perfect_predictions(split):
        moved = p.keypoints_camera_m + np.array([shift_m, 0.0, 0.0])
        box = (0.0, 0.0, 5.0, 5.0) if p.image_id in missed else p.box
        out.append(dataclasses.replace(p, keypoints_camera_m=moved, box=box))
    return out


def test_only_detected_people_and_visible_joints_at_one_to_three_metres_count():
    split = make_split(num_sequences=3, frames=12)
    ids = sorted(split.images)
    missed = set(ids[:5])
    errors, detected = detected_visible_joint_errors_m(split, _shifted(split, 0.07, missed))
    assert detected == len(ids) - len(missed)
    expected = 0
    for i in ids[5:]:
        t = split.images[i]
        z = t.keypoints_camera_m[:, 2]
        expected += int(np.count_nonzero((t.keypoints[:, 2] == 2) & (z >= 1.0) & (z <= 3.0)))
    assert errors.size == expected > 0
    np.testing.assert_allclose(errors, 0.07, atol=1e-9)


def test_z_d_is_the_75th_percentile_rounded_up_to_the_centimetre():
    errors = np.concatenate([np.full(76, 0.101), np.full(24, 0.9)])
    assert position_uncertainty_m(errors) == 0.11
    assert position_uncertainty_m(np.full(8, 0.13)) == 0.13  # exact centimetres stay
    with pytest.raises(AgorpInputError, match="nothing to measure Z_d on"):
        position_uncertainty_m(np.zeros(0))


def test_command_prints_z_d_and_names_a_missing_file(tmp_path, capsys):
    root = write_dataset(tmp_path / "data", {"val": coco_dict(num_sequences=2, frames=10)})
    split = make_split(num_sequences=2, frames=10)
    write_predictions(tmp_path / "p.json", _shifted(split, 0.05, set()))
    assert main(["--data", str(root), "--split", "val", "--predictions", str(tmp_path / "p.json")]) == 0
    assert "Z_d = 0.05 m" in capsys.readouterr().out
    assert main(["--data", str(root), "--split", "val", "--predictions", str(tmp_path / "none.json")]) == 2
    assert "none.json: predictions file not found" in capsys.readouterr().err
