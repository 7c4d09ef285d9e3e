"""agorp datagen's onset occlusion profile: the target in view first, then hidden behind a person."""

from __future__ import annotations

import collections
import json

import numpy as np
import pytest

from agorp.datagen.config import ONSET_LEAD_FRAMES, GenerationConfig
from agorp.datagen.driver import generate_dataset
from agorp.datagen.scene import ONSET_TAIL_SHARE, _onset_distance
from agorp.errors import AgorpInputError

LENGTH = 24


def _severities(root, split: str) -> dict[int, str]:
    """Sequence id -> the severity initials of its frames in order (u, l, m, s)."""
    coco = json.loads((root / "annotations" / f"person_keypoints_{split}.json").read_text())
    images = {i["id"]: i for i in coco["images"]}
    frames = collections.defaultdict(list)
    for a in coco["annotations"]:
        image = images[a["image_id"]]
        frames[image["sequence_id"]].append((image["frame_index"], a["severity"][0]))
    return {s: "".join(c for _, c in sorted(f)) for s, f in frames.items()}


def test_onset_sequences_show_the_target_then_hide_it(tmp_path):
    config = GenerationConfig(
        seed=5, num_sequences=6, width=160, height=120, sequence_length=LENGTH, keypoints_only=True,
        occlusion_profile="onset", val_fraction=0.0, test_fraction=0.5,
    )  # fmt: skip
    generate_dataset(tmp_path / "onset", config, workers=1, progress=False)
    sequences = {**_severities(tmp_path / "onset", "train"), **_severities(tmp_path / "onset", "test")}
    assert len(sequences) == 6
    tail = round(ONSET_TAIL_SHARE * LENGTH)
    onsets = [
        s for s in sequences.values()
        if set(s[:ONSET_LEAD_FRAMES]) <= {"u", "l"} and set(s[-tail:]) == {"s"}
    ]  # fmt: skip
    assert len(onsets) >= 3, sequences  # the best of the candidates; some layouts get only near it
    rank = {"u": 0, "l": 1, "m": 2, "s": 3}
    for s in sequences.values():  # every sequence: more hidden at its end than at its start
        assert max(rank[c] for c in s[:ONSET_LEAD_FRAMES]) <= 1, sequences
        assert min(rank[c] for c in s[-tail:]) >= 2, sequences
    records = [json.loads(p.read_text()) for p in sorted((tmp_path / "onset" / "records").glob("*.json"))]
    assert {r["meta"]["aimed_bucket"] for r in records} == {"onset"}
    assert {r["meta"]["other_person"] for r in records} == {"occluder"}


def test_onset_distance_is_zero_only_for_an_onset():
    lead, rest = ONSET_LEAD_FRAMES, LENGTH - ONSET_LEAD_FRAMES
    assert _onset_distance(np.array([0] * lead + [12] * rest)) == 0.0
    assert _onset_distance(np.array([4] * lead + [9] * rest)) == 0.0  # light, then just severe
    assert _onset_distance(np.array([5] + [0] * (lead - 1) + [12] * rest)) > 0.0  # moderate at the start
    assert _onset_distance(np.array([0] * lead + [12] * (rest - 1) + [8])) > 0.0  # moderate at the end
    assert _onset_distance(np.array([12] * LENGTH)) > _onset_distance(np.array([5] * lead + [12] * rest))


def test_onset_needs_room_for_the_lead_and_the_hiding():
    with pytest.raises(AgorpInputError, match="sequence_length"):
        GenerationConfig(seed=0, num_sequences=1, sequence_length=12, occlusion_profile="onset")
    with pytest.raises(AgorpInputError, match="occlusion_profile"):
        GenerationConfig(seed=0, num_sequences=1, occlusion_profile="sudden")
    # a dataset written before the option resumes as what it was generated with
    assert GenerationConfig.field_default("occlusion_profile") == "constant"
