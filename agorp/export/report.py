"""Export a model's two graphs, check them against torch, write ``export.json`` beside them.

``export.json`` records: the config (name and full dict), the checkpoint (or "random weights"),
the exporter, opset, torch / onnx / onnxruntime versions, each graph's inputs and outputs with
their shapes and dynamic axes, and every check (random inputs always; dataset frames when a
dataset is given) with the max absolute difference per output and its tolerance.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import torch
from tqdm import tqdm

from agorp.export.check import (
    GraphCheck,
    check_graph,
    random_image_inputs,
    random_temporal_inputs,
    real_frames,
)
from agorp.export.graphs import (
    IMAGE_OUTPUTS,
    TEMPORAL_OUTPUTS,
    ImageModelGraph,
    TemporalModelGraph,
    example_camera_inputs,
)
from agorp.export.onnx_export import ExportedGraph, default_opset, export_image_model, export_temporal_model
from agorp.files import write_text_atomically
from agorp.model.agorp_model import AgorpModel, temporal_half
from agorp.model.coordinates import px_to_norm
from agorp.model.temporal_model import TemporalModel

__all__ = ["IMAGE_FILE", "TEMPORAL_FILE", "ExportReport", "export_and_check"]

IMAGE_FILE = "agorp_image.onnx"
TEMPORAL_FILE = "agorp_temporal.onnx"
REPORT_FILE = "export.json"


@dataclass(frozen=True)
class ExportReport:
    """What :func:`export_and_check` wrote and found.

    Attributes:
        out_dir: the directory holding the ``.onnx`` files and ``export.json``.
        graphs: the exported graphs (image model first, when the model has one).
        checks: every onnxruntime-against-torch check.
        document: the content of ``export.json``.
    """

    out_dir: Path
    graphs: tuple[ExportedGraph, ...]
    checks: tuple[GraphCheck, ...]
    document: dict

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)


def _versions() -> dict[str, str]:
    import onnx
    import onnxruntime

    return {"torch": torch.__version__, "onnx": onnx.__version__, "onnxruntime": onnxruntime.__version__}


def export_and_check(
    model: AgorpModel | TemporalModel,
    out_dir: Path | str,
    *,
    source: str,
    opset: int | None = None,
    exporter: str = "torchscript",
    data: Path | str | None = None,
    split: str = "test",
    seed: int = 0,
    progress: bool = False,
) -> ExportReport:
    """Export ``model`` (eval mode) to ``out_dir`` and check it (see the module docstring).

    Args:
        model: a full :class:`AgorpModel` (both graphs) or a :class:`TemporalModel` (temporal only).
        out_dir: output directory (created).
        source: the checkpoint path, or a note such as "random weights (seed 0)", for the record.
        opset, exporter: see :mod:`agorp.export.onnx_export` (opset None: the exporter's default).
        data, split: a dataset written by ``agorp datagen`` for the real-input checks (None: none).
        seed: seed of the random check inputs.
        progress: a bar of the exports and checks on a terminal's stderr (tqdm; none in a pipe).
    """
    opset = default_opset(exporter) if opset is None else opset
    model.eval()
    config = model.config
    temporal = temporal_half(model)
    t = config.sequence_length
    full = isinstance(model, AgorpModel)
    # the dataset's frames first: a bad --data is refused before anything is written
    real = real_frames(data, split, config, t) if data is not None and full else None
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    graphs: list[ExportedGraph] = []
    checks: list[GraphCheck] = []
    image_graph = None
    windows = [(1, t)] if exporter == "torchscript" else [(2, t), (1, max(1, t - 3))]
    steps = 2 * full + 1 + len(windows) + 2 * (full and data is not None)
    bar = tqdm(total=steps, desc="agorp export", unit="step", disable=None if progress else True)
    graphs, checks = _Counted(graphs, bar), _Counted(checks, bar)
    if full:
        graphs.append(export_image_model(model, out_dir / IMAGE_FILE, opset=opset, exporter=exporter))
        image_graph = ImageModelGraph(model)
        n = 3
        inputs = random_image_inputs(config, n, seed=seed + 1)
        checks.append(
            check_graph(
                image_graph,
                out_dir / IMAGE_FILE,
                inputs,
                IMAGE_OUTPUTS,
                part="image",
                kind="random",
                description=f"{n} random frames of {config.image_width}x{config.image_height} px",
            )
        )
    graphs.append(export_temporal_model(temporal, out_dir / TEMPORAL_FILE, opset=opset, exporter=exporter))
    temporal_graph = TemporalModelGraph(temporal)

    def camera(b: int, frames: int) -> dict[str, torch.Tensor]:  # calibration inputs, when needed
        return example_camera_inputs(b, frames) if temporal.needs_camera else {}

    for b, frames in windows:
        checks.append(
            check_graph(
                temporal_graph,
                out_dir / TEMPORAL_FILE,
                {**random_temporal_inputs(b, frames, seed=seed + 2), **camera(b, frames)},
                TEMPORAL_OUTPUTS,
                part="temporal",
                kind="random",
                description=f"random joint observations, window (B, T) = ({b}, {frames})",
            )
        )
    if real is not None:
        frames_in, description = real
        checks.append(
            check_graph(
                image_graph,
                out_dir / IMAGE_FILE,
                frames_in,
                IMAGE_OUTPUTS,
                part="image",
                kind="real",
                description=description,
            )
        )
        with torch.no_grad():
            out = image_graph(*frames_in.values())
        size = (config.image_height, config.image_width)
        obs = {
            "uv_norm": px_to_norm(out[2], size)[None],
            "confidence": out[3][None],
            "occlusion": out[4][None],
            "depth_m": out[5][None],
            **camera(1, t),
        }
        checks.append(
            check_graph(
                temporal_graph,
                out_dir / TEMPORAL_FILE,
                obs,
                TEMPORAL_OUTPUTS,
                part="temporal",
                kind="real",
                description=f"the torch image model's peaks on the {description}",
            )
        )
    document = {
        "format": "agorp-onnx-export",
        "version": 1,
        "config": config.name,
        "model_config": config.to_dict(),
        "weights": source,
        "exporter": exporter,
        "opset": opset,
        "versions": _versions(),
        "graphs": [g.to_dict() for g in graphs],
        "checks": [c.to_dict() for c in checks],
        "passed": all(c.passed for c in checks),
        "real_inputs": "checked" if real is not None else "not checked",
    }
    bar.close()
    write_text_atomically(out_dir / REPORT_FILE, json.dumps(document, indent=2) + "\n")
    return ExportReport(out_dir, tuple(graphs), tuple(checks), document)


class _Counted(list):
    """A list whose every append advances a progress bar (one export or check done)."""

    def __init__(self, items: list, bar) -> None:
        super().__init__(items)
        self._bar = bar

    def append(self, item) -> None:
        super().append(item)
        self._bar.update(1)
