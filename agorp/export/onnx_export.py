"""ONNX export of the image model and of the temporal model (OATT + TCN).

Exporter. ``"torchscript"`` (default): ``torch.onnx.export(..., dynamo=False)``, the tracing
exporter. torch 2.14 defaults to the ``torch.export``-based exporter (``"dynamo"``, needs
onnxscript); both produce graphs that match torch within the tolerances of
:mod:`agorp.export.check`, but the dynamo exporter took about 30 s for the two ``tiny`` graphs on
this 2-core machine against 2 s for the tracing one, so the tracing one is the default and
``"dynamo"`` is offered for its dynamic window length.

Opset 17 (default with the tracing exporter; the dynamo exporter writes 18 or later, and 18 is its
default): the first opset with a native ``LayerNormalization`` (the OATT's pre-norm layers); it
has ``GridSample`` (opset 16: the occlusion and depth read at each peak); TensorRT 8.5 (JetPack
5.1) and later parse it.

Dynamic axes:

- image model: the frame batch ``N`` (axis 0 of every input and output) with both exporters;
  ``H`` and ``W`` are fixed to the config's input size (MobileViT's unfolding and the heatmap
  grid are traced at that size).
- temporal model, ``"torchscript"``: none, the graph is for one window of exactly T = the
  config's ``sequence_length`` frames, B = 1 (the traced ``nn.MultiheadAttention`` reshapes fix
  the token count and batch). A runtime with fewer than T frames runs the torch model, which takes
  shorter windows (:class:`agorp.runtime.Perceiver`), or waits for T frames.
- temporal model, ``"dynamo"``: ``B`` and ``T`` (1 <= T <= sequence_length), axes 0 and 1 of every
  input and output.

Each export is followed by ``onnx.checker.check_model``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path

import onnx
import torch

from agorp.errors import AgorpInputError
from agorp.export.graphs import (
    IMAGE_OUTPUTS,
    TEMPORAL_OUTPUTS,
    ImageModelGraph,
    TemporalModelGraph,
    example_camera_inputs,
)
from agorp.model.agorp_model import AgorpModel
from agorp.model.temporal_model import TemporalModel

__all__ = [
    "DEFAULT_OPSET",
    "EXPORTERS",
    "ExportedGraph",
    "export_image_model",
    "export_temporal_model",
    "default_opset",
    "graph_shapes",
]

DEFAULT_OPSET = 17
EXPORTERS = ("torchscript", "dynamo")
MIN_OPSET = {"torchscript": 17, "dynamo": 18}  # the dynamo exporter writes opset 18 or later


@dataclass(frozen=True)
class ExportedGraph:
    """One exported ONNX file and what it expects.

    Attributes:
        part: ``"image"`` or ``"temporal"``.
        path: the ``.onnx`` file.
        exporter: ``"torchscript"`` or ``"dynamo"``.
        opset: ONNX opset of the default domain.
        inputs, outputs: name -> shape as read back from the file (ints, or the names of the
            dynamic axes).
        dynamic_axes: name -> {axis: axis name} of the dynamic axes (empty: static graph).
    """

    part: str
    path: Path
    exporter: str
    opset: int
    inputs: dict[str, list[int | str]]
    outputs: dict[str, list[int | str]]
    dynamic_axes: dict[str, dict[int, str]] = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {
            "part": self.part,
            "file": self.path.name,
            "exporter": self.exporter,
            "opset": self.opset,
            "inputs": self.inputs,
            "outputs": self.outputs,
            "dynamic_axes": {k: {str(a): n for a, n in v.items()} for k, v in self.dynamic_axes.items()},
            "bytes": self.path.stat().st_size,
        }


def _dims(value_info) -> list[int | str]:
    return [d.dim_param if d.dim_param else int(d.dim_value) for d in value_info.type.tensor_type.shape.dim]


def graph_shapes(path: Path) -> tuple[dict[str, list[int | str]], dict[str, list[int | str]], int]:
    """(inputs, outputs, opset) of an ONNX file: name -> shape (ints or dynamic axis names)."""
    model = onnx.load(str(path), load_external_data=False)
    opset = next((o.version for o in model.opset_import if o.domain in ("", "ai.onnx")), -1)
    inputs = {i.name: _dims(i) for i in model.graph.input}
    outputs = {o.name: _dims(o) for o in model.graph.output}
    return inputs, outputs, int(opset)


def _set_output_shapes(path: Path, shapes: dict[str, list[int | str]]) -> None:
    """Write the known output shapes into the file (the exporters leave some axes unnamed)."""
    model = onnx.load(str(path))
    for output in model.graph.output:
        dims = output.type.tensor_type.shape.dim
        del dims[:]
        for d in shapes[output.name]:
            dim = dims.add()
            if isinstance(d, str):
                dim.dim_param = d
            else:
                dim.dim_value = int(d)
    onnx.save(model, str(path))


def _output_shapes(
    module: torch.nn.Module, args: tuple, names: tuple[str, ...], dynamic_axes: dict[str, dict[int, str]]
) -> dict[str, list[int | str]]:
    with torch.no_grad():
        outputs = module(*args)
    shapes = {}
    for name, out in zip(names, outputs, strict=True):
        axes = dynamic_axes.get(name, {})
        shapes[name] = [axes.get(i, int(n)) for i, n in enumerate(out.shape)]
    return shapes


def _check_exporter(exporter: str, opset: int) -> None:
    if exporter not in EXPORTERS:
        raise AgorpInputError(f"exporter {exporter!r}: choose one of {list(EXPORTERS)}")
    low = MIN_OPSET[exporter]
    if isinstance(opset, bool) or not isinstance(opset, int) or not low <= opset <= 21:
        raise AgorpInputError(
            f"opset {opset!r}: must be an integer in [{low}, 21] for the {exporter} exporter "
            "(17: LayerNormalization, GridSample; the dynamo exporter writes 18 or later)"
        )


def _export(
    module: torch.nn.Module,
    args: tuple[torch.Tensor, ...],
    path: Path,
    input_names: tuple[str, ...],
    output_names: tuple[str, ...],
    dynamic_axes: dict[str, dict[int, str]],
    dynamic_shapes: dict | None,
    opset: int,
    exporter: str,
) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with warnings.catch_warnings():
        # tracer warnings about Python ints and the legacy exporter's deprecation notice: the
        # traced shapes are the documented static ones, and the result is checked against torch
        warnings.simplefilter("ignore")
        if exporter == "torchscript":
            torch.onnx.export(
                module,
                args,
                str(path),
                input_names=list(input_names),
                output_names=list(output_names),
                dynamic_axes=dynamic_axes or None,
                opset_version=opset,
                dynamo=False,
            )
        else:
            program = torch.onnx.export(
                module,
                args,
                None,
                input_names=list(input_names),
                output_names=list(output_names),
                dynamic_shapes=dynamic_shapes,
                opset_version=opset,
                dynamo=True,
                verbose=False,
            )
            program.save(str(path), external_data=False)
    _set_output_shapes(path, _output_shapes(module, args, output_names, dynamic_axes))
    onnx.checker.check_model(str(path), full_check=True)


def default_opset(exporter: str) -> int:
    """The opset used when none is given: 17 (torchscript), 18 (dynamo)."""
    return max(DEFAULT_OPSET, MIN_OPSET.get(exporter, DEFAULT_OPSET))


def export_image_model(
    model: AgorpModel, path: Path | str, *, opset: int | None = None, exporter: str = "torchscript"
) -> ExportedGraph:
    """Export :class:`ImageModelGraph` of ``model`` (put in eval mode) to ``path``; see the module.
    ``opset`` None: :func:`default_opset`."""
    opset = default_opset(exporter) if opset is None else opset
    _check_exporter(exporter, opset)
    path = Path(path)
    graph = ImageModelGraph(model)
    c = model.config
    n = 2  # an example batch of 2 keeps N dynamic with the dynamo exporter (no 0/1 specialisation)
    g = torch.Generator().manual_seed(0)
    args = [torch.rand(n, 3, c.image_height, c.image_width, generator=g)]
    if not c.rgb_only:
        args.append(0.5 + 3.5 * torch.rand(n, 1, c.image_height, c.image_width, generator=g))
    names = graph.input_names
    dynamic_axes = {name: {0: "N"} for name in (*names, *IMAGE_OUTPUTS)}
    dynamic_shapes = None
    if exporter == "dynamo":
        batch = torch.export.Dim("N", min=1, max=1024)
        dynamic_shapes = {name: {0: batch} for name in ("rgb", "depth_m")[: len(names)]}
    _export(graph, tuple(args), path, names, IMAGE_OUTPUTS, dynamic_axes, dynamic_shapes, opset, exporter)
    inputs, outputs, file_opset = graph_shapes(path)
    return ExportedGraph("image", path, exporter, file_opset, inputs, outputs, dynamic_axes)


def export_temporal_model(
    temporal: TemporalModel, path: Path | str, *, opset: int | None = None, exporter: str = "torchscript"
) -> ExportedGraph:
    """Export :class:`TemporalModelGraph` of ``temporal`` (put in eval mode) to ``path``; see the
    module for the window shape each exporter supports. ``opset`` None: :func:`default_opset`."""
    opset = default_opset(exporter) if opset is None else opset
    _check_exporter(exporter, opset)
    path = Path(path)
    graph = TemporalModelGraph(temporal)
    t = temporal.config.sequence_length
    b = 1 if exporter == "torchscript" else 2
    g = torch.Generator().manual_seed(0)
    args = (
        torch.rand(b, t, 17, 2, generator=g),
        torch.rand(b, t, 17, generator=g),
        torch.rand(b, t, 17, generator=g),
        0.5 + 3.5 * torch.rand(b, t, 17, generator=g),
    )
    if temporal.needs_camera:
        args = (*args, *example_camera_inputs(b, t).values())
    names = graph.input_names
    dynamic_axes: dict[str, dict[int, str]] = {}
    dynamic_shapes = None
    if exporter == "dynamo":
        batch, frames = torch.export.Dim("B", min=1, max=1024), torch.export.Dim("T", min=1, max=t)
        dynamic_shapes = {name: {0: batch, 1: frames} for name in names}
        dynamic_axes = {name: {0: "B", 1: "T"} for name in (*names, *TEMPORAL_OUTPUTS)}
    _export(graph, args, path, names, TEMPORAL_OUTPUTS, dynamic_axes, dynamic_shapes, opset, exporter)
    inputs, outputs, file_opset = graph_shapes(path)
    return ExportedGraph("temporal", path, exporter, file_opset, inputs, outputs, dynamic_axes)
