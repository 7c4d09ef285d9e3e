"""Reading a budget file written by ``agorp budget``: :func:`load_budget` -> :class:`PerceptionBudget`.

The control side takes its perception delay from :attr:`PerceptionBudget.perception_latency_s`
(an Orin *estimate*, sense time to estimate delivered [s]). Every field it relies on is checked:
a missing file, a file of another format or version, a missing or mistyped field, a latency
outside (0, 1] s, or a latency that does not equal its own parts (rounded compute + camera
allowance) raises :class:`~agorp.errors.AgorpInputError` naming the file and the field.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from agorp.errors import AgorpInputError

BUDGET_FORMAT = "agorp-perception-budget"
BUDGET_VERSION = 1
PAPER_FPS = 31.0  # AGORP paper, Table II: Jetson AGX Orin 32 GB, TensorRT FP16

__all__ = ["PerceptionBudget", "StageBudget", "load_budget"]

PARTS = ("image", "temporal")
MAX_LATENCY_S = 1.0  # the scenario schema's bound on a perception latency


def _bad(source: str, field: str, value: Any, reason: str) -> AgorpInputError:
    return AgorpInputError(f"{source}: field {field!r} = {value!r}: {reason}")


def _get(data: dict, key: str, source: str, prefix: str = "") -> Any:
    if not isinstance(data, dict) or key not in data:
        raise AgorpInputError(f"{source}: field {prefix + key!r} is missing")
    return data[key]


def _number(source: str, field: str, value: Any, low: float = 0.0, high: float = math.inf) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise _bad(source, field, value, "must be a finite number")
    if not low <= value <= high:
        raise _bad(source, field, value, f"must be in [{low}, {high}]")
    return float(value)


def _count(source: str, field: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise _bad(source, field, value, "must be a non-negative integer")
    return int(value)


@dataclass(frozen=True)
class StageBudget:
    """One stage's row (units in the names; Orin figures are estimates).

    Attributes:
        name: stage name (``agorp.budget.stages``); part: ``"image"`` or ``"temporal"``.
        params: learnable parameters; flops: FLOPs per call; bytes_total: bytes moved per call.
        orin_estimate_s: roofline estimate [s]; cpu_median_s, cpu_p90_s: measured here [s] or None.
    """

    name: str
    part: str
    params: int
    flops: int
    bytes_total: int
    orin_estimate_s: float
    cpu_median_s: float | None
    cpu_p90_s: float | None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise AgorpInputError(f"StageBudget.name = {self.name!r}: must be a non-empty string")
        if self.part not in PARTS:
            raise AgorpInputError(f"StageBudget.part = {self.part!r}: must be one of {list(PARTS)}")
        for name in ("params", "flops", "bytes_total"):
            _count(f"StageBudget {self.name}", name, getattr(self, name))
        _number(f"StageBudget {self.name}", "orin_estimate_s", self.orin_estimate_s)
        for name in ("cpu_median_s", "cpu_p90_s"):
            if getattr(self, name) is not None:
                _number(f"StageBudget {self.name}", name, getattr(self, name))


@dataclass(frozen=True)
class PerceptionBudget:
    """A validated budget file.

    Attributes:
        path: the file it was read from.
        perception_latency_s: sense time to estimate delivered on the Orin [s], an estimate.
        estimate: always True (no Orin measured it).
        config: the model config it was computed for; checkpoint: its checkpoint or None.
        image_size: (H, W) model input [px]; sequence_length: frames T in the window.
        image_model_orin_s, temporal_model_orin_s: roofline estimates per frame [s].
        prepost_allowance_s, camera_allowance_s, granularity_s: the stated allowances [s].
        compute_orin_s: image + temporal + pre/post allowance, before rounding [s].
        compute_efficiency, bandwidth_efficiency: the roofline's efficiency factors.
        paper_fps: the paper's measured throughput on the Orin, for comparison.
        stages: per-stage rows.
    """

    path: Path
    perception_latency_s: float
    estimate: bool
    config: str
    checkpoint: str | None
    image_size: tuple[int, int]
    sequence_length: int
    image_model_orin_s: float
    temporal_model_orin_s: float
    prepost_allowance_s: float
    camera_allowance_s: float
    granularity_s: float
    compute_orin_s: float
    compute_efficiency: float
    bandwidth_efficiency: float
    paper_fps: float
    stages: tuple[StageBudget, ...]

    def __post_init__(self) -> None:
        src = str(self.path)
        if self.estimate is not True:
            raise _bad(src, "estimate", self.estimate, "must be true: every Orin figure is an estimate")
        _number(src, "perception_latency_s", self.perception_latency_s, 1e-6, MAX_LATENCY_S)
        if not isinstance(self.config, str) or not self.config:
            raise _bad(src, "model.config", self.config, "must be a non-empty string")
        if _count(src, "model.sequence_length", self.sequence_length) < 1:
            raise _bad(src, "model.sequence_length", self.sequence_length, "must be positive")
        if self.checkpoint is not None and not isinstance(self.checkpoint, str):
            raise _bad(src, "model.checkpoint", self.checkpoint, "must be a string or null")
        for name in ("compute_efficiency", "bandwidth_efficiency"):
            value = getattr(self, name)
            if _number(src, f"roofline.{name}", value) <= 0.0 or value > 1.0:
                raise _bad(src, f"roofline.{name}", value, "must be in (0, 1]")
        _number(src, "latency.granularity_s", self.granularity_s, 1e-6, 0.1)
        for name in (
            "image_model_orin_s",
            "temporal_model_orin_s",
            "prepost_allowance_s",
            "camera_allowance_s",
        ):
            _number(src, f"latency.{name}", getattr(self, name), 0.0, MAX_LATENCY_S)
        expected = self.image_model_orin_s + self.temporal_model_orin_s + self.prepost_allowance_s
        if not math.isclose(self.compute_orin_s, expected, rel_tol=1e-9, abs_tol=1e-12):
            raise _bad(
                src,
                "latency.compute_s",
                self.compute_orin_s,
                f"must equal image + temporal + pre/post = {expected!r}",
            )
        steps = math.ceil(self.compute_orin_s / self.granularity_s - 1e-9)
        total = round(steps * self.granularity_s, 6) + self.camera_allowance_s
        if not math.isclose(self.perception_latency_s, total, abs_tol=2e-6):
            raise _bad(
                src,
                "perception_latency_s",
                self.perception_latency_s,
                f"must equal the compute rounded up to {self.granularity_s} s plus the camera allowance, "
                f"{total:.6f}",
            )

    @property
    def stage_names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.stages)


def load_budget(path: Path | str) -> PerceptionBudget:
    """Read and validate a budget file (see the module docstring)."""
    path = Path(path)
    src = str(path)
    if not path.is_file():
        raise AgorpInputError(f"{src}: budget file not found")
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise AgorpInputError(f"{src}: not a readable JSON budget file ({e})") from e
    if not isinstance(data, dict):
        raise AgorpInputError(f"{src}: expected a JSON object, got {type(data).__name__}")
    if data.get("format") != BUDGET_FORMAT:
        raise _bad(src, "format", data.get("format"), f"expected {BUDGET_FORMAT!r}")
    if data.get("version") != BUDGET_VERSION:
        raise _bad(src, "version", data.get("version"), f"this reader reads version {BUDGET_VERSION}")
    model = _get(data, "model", src)
    latency = _get(data, "latency", src)
    roofline = _get(data, "roofline", src)
    paper = _get(data, "paper", src)
    size = _get(model, "image_size", src, "model.")
    if not (
        isinstance(size, list)
        and len(size) == 2
        and all(_count(src, "model.image_size", s) > 0 for s in size)
    ):
        raise _bad(src, "model.image_size", size, "must be [height, width] in pixels")
    sequence_length = _count(src, "model.sequence_length", _get(model, "sequence_length", src, "model."))
    rows = _get(data, "stages", src)
    if not isinstance(rows, list) or not rows:
        raise _bad(src, "stages", rows, "must be a non-empty list")
    stages = []
    for i, row in enumerate(rows):
        prefix = f"stages[{i}]."
        cpu = _get(row, "cpu_latency_s", src, prefix)
        if cpu is not None and not isinstance(cpu, dict):
            raise _bad(src, prefix + "cpu_latency_s", cpu, "must be an object or null")
        try:
            stages.append(
                StageBudget(
                    name=_get(row, "name", src, prefix),
                    part=_get(row, "part", src, prefix),
                    params=_get(row, "params", src, prefix),
                    flops=_get(row, "flops", src, prefix),
                    bytes_total=_get(_get(row, "bytes", src, prefix), "total", src, prefix + "bytes."),
                    orin_estimate_s=_get(row, "orin_estimate_s", src, prefix),
                    cpu_median_s=None
                    if cpu is None
                    else _get(cpu, "median_s", src, prefix + "cpu_latency_s."),
                    cpu_p90_s=None if cpu is None else _get(cpu, "p90_s", src, prefix + "cpu_latency_s."),
                )
            )
        except AgorpInputError as e:
            raise AgorpInputError(f"{src}: field {prefix[:-1]!r}: {e}") from e

    def lat(key: str) -> Any:
        return _get(latency, key, src, "latency.")

    return PerceptionBudget(
        path=path,
        perception_latency_s=_get(data, "perception_latency_s", src),
        estimate=_get(data, "estimate", src),
        config=_get(model, "config", src, "model."),
        checkpoint=_get(model, "checkpoint", src, "model."),
        image_size=(int(size[0]), int(size[1])),
        sequence_length=sequence_length,
        image_model_orin_s=lat("image_model_orin_s"),
        temporal_model_orin_s=lat("temporal_model_orin_s"),
        prepost_allowance_s=lat("prepost_allowance_s"),
        camera_allowance_s=lat("camera_allowance_s"),
        granularity_s=lat("granularity_s"),
        compute_orin_s=lat("compute_s"),
        compute_efficiency=_get(roofline, "compute_efficiency", src, "roofline."),
        bandwidth_efficiency=_get(roofline, "bandwidth_efficiency", src, "roofline."),
        paper_fps=_number(src, "paper.fps", _get(paper, "fps", src, "paper."), 1e-6),
        stages=tuple(stages),
    )
