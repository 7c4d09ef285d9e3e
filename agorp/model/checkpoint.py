"""Checkpoint files: what a training run saves, and safe, validated loading (on the model side:
the runtime, the budget and the export load models without importing training).

A checkpoint is a ``torch.save`` dict (loaded with ``weights_only=True``: tensors and plain data
only, never arbitrary pickled objects) with these keys:

- ``format`` = ``"agorp-checkpoint"``, ``version`` = 1;
- ``stage``: ``"full"`` (an :class:`~agorp.model.AgorpModel` state) or ``"temporal"`` (a
  :class:`~agorp.model.TemporalModel` state: OATT + TCN only);
- ``config``: :meth:`AgorpConfig.to_dict`; ``image_size``: [H, W] of the images the model's pixel
  coordinates refer to (the model input for ``full``, the annotated images for ``temporal``);
- ``model``, ``optimizer``, ``scheduler``: state dicts;
- ``epoch`` (epochs completed), ``step`` (optimizer steps taken), ``epochs`` (planned),
  ``seed``, ``batch_size``, ``wall_s`` (training time so far [s]);
- ``val_loss`` (this epoch's validation loss), ``best_val_loss``, ``best_epoch``;
- ``rng``: the torch, numpy and Python global generator states (``agorp.training.rng_state``);
- ``model_sha256``: the SHA-256 of the model's tensors (:func:`tensor_digest`), written by
  :func:`save_checkpoint` and checked on load (files written before it existed have none).

A model tensor that is not finite, or a model whose tensors do not match ``model_sha256`` (a
flipped bit), is refused on load. Any unreadable file, a file of another format, a missing key or
a checkpoint of another config raises :class:`~agorp.errors.AgorpInputError` naming the file and
the reason.
"""

from __future__ import annotations

import hashlib
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from agorp.errors import AgorpInputError
from agorp.model.agorp_model import AgorpModel
from agorp.model.config import AgorpConfig, config_from_dict
from agorp.model.temporal_model import TemporalModel

__all__ = [
    "CHECKPOINT_FORMAT",
    "CHECKPOINT_VERSION",
    "REQUIRED_KEYS",
    "STAGES",
    "Checkpoint",
    "build_stage_model",
    "config_difference",
    "load_checkpoint",
    "load_state",
    "read_torch_file",
    "save_checkpoint",
    "tensor_digest",
    "write_torch_file",
]

CHECKPOINT_FORMAT = "agorp-checkpoint"
CHECKPOINT_VERSION = 1
STAGES = ("full", "temporal", "crop", "detector")  # crop, detector: parts of the top-down model
REQUIRED_KEYS = (
    "format",
    "version",
    "stage",
    "config",
    "image_size",
    "model",
    "optimizer",
    "scheduler",
    "epoch",
    "step",
    "epochs",
    "seed",
    "batch_size",
    "wall_s",
    "val_loss",
    "best_val_loss",
    "best_epoch",
    "rng",
)


@dataclass(frozen=True)
class Checkpoint:
    """A validated checkpoint: its parsed config, stage and the raw payload dict."""

    path: Path
    config: AgorpConfig
    stage: str
    image_size: tuple[int, int]
    payload: dict[str, Any]

    @property
    def epoch(self) -> int:
        """Epochs completed when it was written."""
        return int(self.payload["epoch"])

    @property
    def step(self) -> int:
        """Optimizer steps taken when it was written."""
        return int(self.payload["step"])


def tensor_digest(state: dict[str, torch.Tensor]) -> str:
    """SHA-256 (hex) of a state dict: every tensor's name, dtype, shape and bytes, in name order."""
    digest = hashlib.sha256()
    for name in sorted(state):
        tensor = state[name].detach().cpu().contiguous()
        digest.update(f"{name}|{tensor.dtype}|{tuple(tensor.shape)}|".encode())
        digest.update(tensor.reshape(-1).view(torch.uint8).numpy().tobytes())
    return digest.hexdigest()


def _check_model_tensors(path: Path, data: dict[str, Any]) -> None:
    """Refuse non-finite model weights and a model that does not match its ``model_sha256``."""
    state = data["model"]
    if not isinstance(state, dict):
        raise AgorpInputError(f"{path}: field 'model' is a {type(state).__name__}, expected a state dict")
    for name, tensor in state.items():
        if torch.is_floating_point(tensor) and not bool(torch.isfinite(tensor).all()):
            raise AgorpInputError(f"{path}: model tensor {name!r} has non-finite values (NaN or inf)")
    expected = data.get("model_sha256")
    if expected is not None and tensor_digest(state) != expected:
        raise AgorpInputError(
            f"{path}: corrupt: the model's tensors do not match its model_sha256 (changed after saving)"
        )


def save_checkpoint(path: Path, payload: dict[str, Any]) -> None:
    """Write ``payload`` (with ``format``, ``version`` and ``model_sha256`` added) atomically to
    ``path``."""
    data = {"format": CHECKPOINT_FORMAT, "version": CHECKPOINT_VERSION, **payload}
    if isinstance(data.get("model"), dict):
        data["model_sha256"] = tensor_digest(data["model"])
    missing = [k for k in REQUIRED_KEYS if k not in data]
    if missing:
        raise ValueError(f"checkpoint payload lacks {missing}")
    write_torch_file(path, data)


def write_torch_file(path: Path | str, data: Any) -> None:
    """``torch.save(data)`` to a temporary name beside ``path``, then renamed: never half a file."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    torch.save(data, tmp)
    os.replace(tmp, path)


def read_torch_file(path: Path | str) -> Any:
    """``torch.load`` of ``path`` (weights only, on the CPU); a missing or unreadable file raises
    AgorpInputError naming it and the reason on one line."""
    path = Path(path)
    if not path.is_file():
        raise AgorpInputError(f"{path}: checkpoint file not found")
    try:
        with warnings.catch_warnings():  # torch warns about unusual pickle protocols before failing
            warnings.simplefilter("ignore")
            return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # torch raises many types for a corrupt file (pickle, zip, EOF, OS, runtime)
        raise AgorpInputError(f"{path}: not a readable checkpoint ({_load_failure(e)})") from e


def _flatten(data: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(data, dict):
        out: dict[str, Any] = {}
        for key, value in data.items():
            out.update(_flatten(value, f"{prefix}{key}."))
        return out
    return {prefix[:-1]: tuple(data) if isinstance(data, list) else data}


def _load_failure(error: Exception) -> str:
    """One line on why ``torch.load`` failed (its weights-only message spans many lines)."""
    lines = [line.strip() for line in str(error).splitlines() if line.strip()]
    marker = "WeightsUnpickler error"
    detail = next((lines[i + 1] for i, line in enumerate(lines[:-1]) if marker in line), None)
    if detail is None:
        detail = lines[0] if lines else "no detail"
    if len(detail) > 160:
        detail = detail[:157] + "..."
    return f"{type(error).__name__}: {detail}; expected a file written by agorp train"


def config_difference(a: AgorpConfig, b: AgorpConfig) -> str | None:
    """The first field (dotted path) where two configs differ, as ``field: a vs b``; None if equal.

    The ``name`` is reported only when nothing else differs.
    """
    fa, fb = _flatten(a.to_dict()), _flatten(b.to_dict())
    keys = [k for k in fa if k != "name"] + ["name"]
    for key in keys:
        if fa[key] != fb.get(key):
            return f"{key}: {fa[key]!r} vs {fb.get(key)!r}"
    return None


def load_checkpoint(
    path: Path | str, expected_config: AgorpConfig | None = None, expected_stage: str | None = None
) -> Checkpoint:
    """Read and validate a checkpoint (on the CPU).

    Args:
        path: the ``.pt`` file.
        expected_config: if given, the checkpoint's config must equal it.
        expected_stage: if given, the checkpoint's stage must equal it.

    Raises:
        AgorpInputError: the file is missing or unreadable, not an AGORP checkpoint, lacks a key,
            has an invalid config, or differs from the expected config or stage.
    """
    path = Path(path)
    data = read_torch_file(path)
    if not isinstance(data, dict):
        raise AgorpInputError(f"{path}: not an AGORP checkpoint (a {type(data).__name__}, expected a dict)")
    if data.get("format") != CHECKPOINT_FORMAT:
        raise AgorpInputError(
            f"{path}: field 'format' is {data.get('format')!r}, expected {CHECKPOINT_FORMAT!r}"
        )
    if data.get("version") != CHECKPOINT_VERSION:
        raise AgorpInputError(
            f"{path}: field 'version' is {data.get('version')!r}, expected {CHECKPOINT_VERSION}"
        )
    for key in REQUIRED_KEYS:
        if key not in data:
            raise AgorpInputError(f"{path}: checkpoint lacks key {key!r}")
    _check_model_tensors(path, data)
    stage = data["stage"]
    if stage not in STAGES:
        raise AgorpInputError(f"{path}: field 'stage' is {stage!r}, expected one of {list(STAGES)}")
    config = config_from_dict(data["config"], source=str(path))
    size = data["image_size"]
    if not (
        isinstance(size, list | tuple) and len(size) == 2 and all(isinstance(s, int) and s > 0 for s in size)
    ):
        raise AgorpInputError(f"{path}: field 'image_size' is {size!r}, expected [height, width] in pixels")
    if expected_stage is not None and stage != expected_stage:
        raise AgorpInputError(
            f"{path}: a {stage!r}-stage checkpoint, expected a {expected_stage!r}-stage one"
        )
    if expected_config is not None:
        diff = config_difference(config, expected_config)
        if diff is not None:
            raise AgorpInputError(
                f"{path}: checkpoint of config {config.name!r}, not {expected_config.name!r} "
                f"(field {diff}, checkpoint vs requested)"
            )
    return Checkpoint(path, config, stage, (int(size[0]), int(size[1])), data)


def build_stage_model(config: AgorpConfig, stage: str) -> torch.nn.Module:
    """The module a stage trains and saves: :class:`AgorpModel` (full) or :class:`TemporalModel`."""
    return TemporalModel(config) if stage == "temporal" else AgorpModel(config)


def load_state(module: torch.nn.Module, state: Any, path: Path, what: str = "model") -> None:
    """``module.load_state_dict(state)`` (strict); a mismatch raises AgorpInputError naming ``path``."""
    try:
        module.load_state_dict(state)
    except (RuntimeError, KeyError, TypeError, ValueError, AttributeError) as e:
        reason = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise AgorpInputError(f"{path}: {what} state does not fit ({type(e).__name__}: {reason})") from e
