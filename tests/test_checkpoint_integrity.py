"""Checkpoint integrity: a SHA-256 of the model's tensors, checked on load; non-finite weights refused."""

from __future__ import annotations

import pytest
import torch
from test_export import save_random_checkpoint

from agorp.errors import AgorpInputError
from agorp.model.checkpoint import load_checkpoint, tensor_digest


def test_a_saved_checkpoint_carries_the_digest_of_its_tensors(tmp_path):
    path = save_random_checkpoint(tmp_path / "a.pt", config_name="tiny_crop")
    data = torch.load(path, weights_only=True)
    assert data["model_sha256"] == tensor_digest(data["model"]) and len(data["model_sha256"]) == 64
    load_checkpoint(path)  # checked and accepted


def test_a_changed_tensor_is_corrupt_and_a_nan_weight_is_refused(tmp_path):
    path = save_random_checkpoint(tmp_path / "a.pt", config_name="tiny_crop")
    data = torch.load(path, weights_only=True)
    name = next(k for k, v in data["model"].items() if torch.is_floating_point(v) and v.numel() > 8)
    flipped = dict(data)
    flipped["model"] = dict(data["model"])
    raw = flipped["model"][name].clone().reshape(-1).view(torch.uint8)
    raw[5] ^= 0x10  # one flipped bit, after saving
    flipped["model"][name] = raw.view(data["model"][name].dtype).reshape(data["model"][name].shape)
    torch.save(flipped, tmp_path / "flipped.pt")
    with pytest.raises(AgorpInputError, match=r"flipped.pt: corrupt: the model's tensors do not match"):
        load_checkpoint(tmp_path / "flipped.pt")
    legacy = {k: v for k, v in flipped.items() if k != "model_sha256"}  # a file from before digests
    torch.save(legacy, tmp_path / "legacy.pt")
    load_checkpoint(tmp_path / "legacy.pt")
    legacy["model"] = dict(legacy["model"])
    legacy["model"][name] = torch.full_like(legacy["model"][name], float("nan"))
    torch.save(legacy, tmp_path / "nan.pt")
    with pytest.raises(AgorpInputError, match=rf"nan.pt: model tensor '{name}' has non-finite values"):
        load_checkpoint(tmp_path / "nan.pt")


def test_the_shipped_weights_pass_the_check():
    from agorp.weights import CPU_TEMPORAL_WEIGHTS, CPU_TOPDOWN_WEIGHTS, CPU_WEIGHTS

    for path in (CPU_WEIGHTS, CPU_TEMPORAL_WEIGHTS, CPU_TOPDOWN_WEIGHTS):
        load_checkpoint(path)
