"""ONNX export of the AGORP model: the per-frame image model and the per-window temporal model
(OATT + TCN) as two graphs, each checked against torch with onnxruntime.

Modules: ``graphs`` (the exported modules, their input and output names, shapes and units),
``onnx_export`` (exporter, opset, dynamic axes), ``check`` (onnxruntime against torch, tolerances),
``report`` (export both, check, write ``export.json``). CLI: ``agorp export``.
"""

from agorp.export.check import TOLERANCES, GraphCheck, OutputCheck, check_graph
from agorp.export.graphs import (
    IMAGE_INPUTS,
    IMAGE_OUTPUTS,
    TEMPORAL_INPUTS,
    TEMPORAL_OUTPUTS,
    ImageModelGraph,
    TemporalModelGraph,
)
from agorp.export.onnx_export import (
    DEFAULT_OPSET,
    EXPORTERS,
    ExportedGraph,
    export_image_model,
    export_temporal_model,
)
from agorp.export.report import IMAGE_FILE, TEMPORAL_FILE, ExportReport, export_and_check

__all__ = [
    "DEFAULT_OPSET",
    "EXPORTERS",
    "IMAGE_FILE",
    "IMAGE_INPUTS",
    "IMAGE_OUTPUTS",
    "TEMPORAL_FILE",
    "TEMPORAL_INPUTS",
    "TEMPORAL_OUTPUTS",
    "TOLERANCES",
    "ExportReport",
    "ExportedGraph",
    "GraphCheck",
    "ImageModelGraph",
    "OutputCheck",
    "TemporalModelGraph",
    "check_graph",
    "export_and_check",
    "export_image_model",
    "export_temporal_model",
]
