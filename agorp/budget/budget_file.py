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
from pathlib import Path
from typing import Annotated, Any, Literal, Self

from pydantic import BeforeValidator, Field, model_validator

from agorp.errors import AgorpInputError
from robots.config_model import (
    FieldError,
    NonNegativeFloat,
    NonNegativeInt,
    PathValue,
    PositiveFraction,
    PositiveInt,
    as_tuple,
    config_model,
)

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


# where a field of StageBudget / PerceptionBudget sits in the budget file (the others: at its name)
_FILE_FIELD = {
    "bytes_total": "bytes.total",
    "cpu_median_s": "cpu_latency_s.median_s",
    "cpu_p90_s": "cpu_latency_s.p90_s",
    "config": "model.config",
    "checkpoint": "model.checkpoint",
    "image_size": "model.image_size",
    "sequence_length": "model.sequence_length",
    "image_model_orin_s": "latency.image_model_orin_s",
    "temporal_model_orin_s": "latency.temporal_model_orin_s",
    "prepost_allowance_s": "latency.prepost_allowance_s",
    "camera_allowance_s": "latency.camera_allowance_s",
    "granularity_s": "latency.granularity_s",
    "compute_orin_s": "latency.compute_s",
    "compute_efficiency": "roofline.compute_efficiency",
    "bandwidth_efficiency": "roofline.bandwidth_efficiency",
    "paper_fps": "paper.fps",
}


def _file_field_error(field: str, reason: str) -> AgorpInputError:
    """``robots.config_model``'s ``[source: ]Owner.field[ = value]`` as the budget file's
    ``[source: ]field 'a.b'[ = value]``."""
    place, _, value = field.partition(" = ")
    source, colon, where = place.rpartition(": ")
    name, *inside = where.partition(".")[2].split(".")
    path = _FILE_FIELD.get(name, name) + "".join(f"[{p}]" if p.isdigit() else f".{p}" for p in inside)
    got = f" = {value}" if value else ""
    return AgorpInputError(f"{source}{colon}field {path!r}{got}: {reason}")


_config = config_model(_file_field_error)
_Seconds = Annotated[float, Field(ge=0.0, le=MAX_LATENCY_S, allow_inf_nan=False)]  # [0, 1] s


@_config
class StageBudget:
    """One stage's row (units in the names; Orin figures are estimates).

    Attributes:
        name: stage name (``agorp.budget.stages``); part: ``"image"`` or ``"temporal"``.
        params: learnable parameters; flops: FLOPs per call; bytes_total: bytes moved per call
            (non-negative integers).
        orin_estimate_s: roofline estimate [s]; cpu_median_s, cpu_p90_s: measured here [s] or None
            (finite, >= 0).
    """

    name: Annotated[str, Field(min_length=1)]
    part: Literal[PARTS]
    params: NonNegativeInt
    flops: NonNegativeInt
    bytes_total: NonNegativeInt
    orin_estimate_s: NonNegativeFloat
    cpu_median_s: NonNegativeFloat | None
    cpu_p90_s: NonNegativeFloat | None


@_config
class PerceptionBudget:
    """A validated budget file.

    Attributes:
        path: the file it was read from.
        perception_latency_s: sense time to estimate delivered on the Orin [s], an estimate, in
            (0, 1]; it must equal ``compute_orin_s`` rounded up to ``granularity_s`` plus
            ``camera_allowance_s``.
        estimate: always True (no Orin measured it).
        config: the model config it was computed for; checkpoint: its checkpoint or None.
        image_size: (H, W) model input [px]; sequence_length: frames T in the window.
        image_model_orin_s, temporal_model_orin_s: roofline estimates per frame [s], in [0, 1].
        prepost_allowance_s, camera_allowance_s: the stated allowances [s], in [0, 1];
            granularity_s: the rounding step [s], in (0, 0.1].
        compute_orin_s: image + temporal + pre/post allowance, before rounding [s].
        compute_efficiency, bandwidth_efficiency: the roofline's efficiency factors, in (0, 1].
        paper_fps: the paper's measured throughput on the Orin, for comparison.
        stages: per-stage rows.
    """

    path: PathValue
    perception_latency_s: Annotated[float, Field(ge=1e-6, le=MAX_LATENCY_S, allow_inf_nan=False)]
    estimate: Literal[True]
    config: Annotated[str, Field(min_length=1)]
    checkpoint: str | None
    image_size: Annotated[tuple[PositiveInt, PositiveInt], BeforeValidator(as_tuple)]
    sequence_length: PositiveInt
    image_model_orin_s: _Seconds
    temporal_model_orin_s: _Seconds
    prepost_allowance_s: _Seconds
    camera_allowance_s: _Seconds
    granularity_s: Annotated[float, Field(ge=1e-6, le=0.1, allow_inf_nan=False)]
    compute_orin_s: float
    compute_efficiency: PositiveFraction
    bandwidth_efficiency: PositiveFraction
    paper_fps: Annotated[float, Field(ge=1e-6, allow_inf_nan=False)]
    stages: Annotated[tuple[StageBudget, ...], BeforeValidator(as_tuple)]

    @model_validator(mode="after")
    def _latency_adds_up(self) -> Self:
        expected = self.image_model_orin_s + self.temporal_model_orin_s + self.prepost_allowance_s
        if not math.isclose(self.compute_orin_s, expected, rel_tol=1e-9, abs_tol=1e-12):
            raise FieldError(
                "compute_orin_s",
                f"must equal image + temporal + pre/post = {expected!r} (got {self.compute_orin_s!r})",
            )
        steps = math.ceil(self.compute_orin_s / self.granularity_s - 1e-9)
        total = round(steps * self.granularity_s, 6) + self.camera_allowance_s
        if not math.isclose(self.perception_latency_s, total, abs_tol=2e-6):
            raise FieldError(
                "perception_latency_s",
                f"must equal the compute rounded up to {self.granularity_s} s plus the camera allowance, "
                f"{total:.6f} (got {self.perception_latency_s!r})",
            )
        return self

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

    fields = {
        "perception_latency_s": _get(data, "perception_latency_s", src),
        "estimate": _get(data, "estimate", src),
        "config": _get(model, "config", src, "model."),
        "checkpoint": _get(model, "checkpoint", src, "model."),
        "image_size": _get(model, "image_size", src, "model."),
        "sequence_length": _get(model, "sequence_length", src, "model."),
        "image_model_orin_s": lat("image_model_orin_s"),
        "temporal_model_orin_s": lat("temporal_model_orin_s"),
        "prepost_allowance_s": lat("prepost_allowance_s"),
        "camera_allowance_s": lat("camera_allowance_s"),
        "granularity_s": lat("granularity_s"),
        "compute_orin_s": lat("compute_s"),
        "compute_efficiency": _get(roofline, "compute_efficiency", src, "roofline."),
        "bandwidth_efficiency": _get(roofline, "bandwidth_efficiency", src, "roofline."),
        "paper_fps": _get(paper, "fps", src, "paper."),
    }
    try:
        return PerceptionBudget(path=path, stages=tuple(stages), **fields)
    except AgorpInputError as e:
        raise AgorpInputError(f"{src}: {e}") from e
