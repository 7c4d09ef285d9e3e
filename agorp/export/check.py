"""Checks of an exported graph against torch: same inputs through onnxruntime (CPU execution
provider) and through the torch module, max absolute difference per output.

Inputs. ``random``: uniform RGB in [0, 1], depth uniform in [0.5, 4] m with 10 % of the pixels
invalid (0), and for the temporal model uniform normalised coordinates, confidences and occlusion
with depth in [0.5, 4] m, 10 % invalid. ``real``: frames of a dataset written by ``agorp datagen``
(:class:`agorp.data.SequenceDataset`, resized to the model's input size as in training) through
the image model, and the torch image model's peaks on those frames through the temporal model:
the observations the temporal graph sees in use.

Tolerances (:data:`TOLERANCES`, absolute): 1e-4 for probabilities, confidences, heatmap values,
normalised coordinates and depths [m]; 1e-3 px for ``peaks_uv_px`` (the soft-argmax sums
``h x w`` weighted pixel indices, so float32 rounding grows with the image side); ``keep`` must
match exactly. Two ties are not export errors and are counted instead (``ties``, with the raw
maximum kept): where a joint's heatmap has two maxima at different pixels that are equal within
the heatmaps' own difference, the hard arg-max may pick either, and the peak (and the occlusion
and depth read there) jumps between them; this happens with flat, untrained heatmaps.
``peak_depth_m`` reads the depth at the nearest pixel of each peak: where a peak
lies within the ``peaks_uv_px`` tolerance of a pixel boundary, a rounding-level difference of the
peak picks the neighbouring pixel, whose depth may differ by centimetres at an edge; such joints
are counted as ``ties`` and the check applies to the others (the count and the raw maximum are
reported). A check passes when every output is within its tolerance.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from agorp.errors import AgorpInputError

__all__ = [
    "TOLERANCES",
    "GraphCheck",
    "OutputCheck",
    "check_graph",
    "random_image_inputs",
    "random_temporal_inputs",
    "real_frames",
]

TOLERANCES = {
    "heatmaps": 1e-4,
    "occlusion": 1e-4,
    "peaks_uv_px": 1e-3,
    "peak_confidence": 1e-4,
    "peak_occlusion": 1e-4,
    "peak_depth_m": 1e-4,
    "keypoints_uv_norm": 1e-4,
    "keypoints_depth_m": 1e-4,
    "keep": 0.0,
    "intention_probs": 1e-4,
}


@dataclass(frozen=True)
class OutputCheck:
    """One output: ``max |onnxruntime - torch|`` against its tolerance.

    Attributes:
        name, shape: the output and its shape.
        max_abs_diff: over every element.
        tolerance: the absolute tolerance (:data:`TOLERANCES`).
        ties: elements beyond the tolerance that a tie explains (see the module docstring): a
            peak whose heatmap has two maxima within the heatmaps' own difference (``peaks_uv_px``,
            ``peak_occlusion``, ``peak_depth_m``), or, for ``peak_depth_m``, a peak on a pixel
            boundary; 0 for the other outputs.
        max_abs_diff_excluding_ties: ``max_abs_diff`` over the other elements (None when no tie
            rule applies); the check passes when it is within the tolerance.
    """

    name: str
    shape: tuple[int, ...]
    max_abs_diff: float
    tolerance: float
    ties: int = 0
    max_abs_diff_excluding_ties: float | None = None

    @property
    def passed(self) -> bool:
        diff = (
            self.max_abs_diff
            if self.max_abs_diff_excluding_ties is None
            else self.max_abs_diff_excluding_ties
        )
        return bool(diff <= self.tolerance)

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "shape": list(self.shape),
            "max_abs_diff": self.max_abs_diff,
            "tolerance": self.tolerance,
            "ties": self.ties,
            "max_abs_diff_excluding_ties": self.max_abs_diff_excluding_ties,
            "passed": self.passed,
        }


def _argmax_ties(heatmaps_a: np.ndarray, heatmaps_b: np.ndarray) -> np.ndarray:
    """(N, 17) True where the two runs' heatmaps have their arg-max at different pixels that are
    equal within the heatmaps' own max difference: either pixel is the maximum, and the peak (a
    soft-argmax around it) may jump between them."""
    n, k = heatmaps_b.shape[:2]
    a, b = heatmaps_a.reshape(n, k, -1).astype(np.float64), heatmaps_b.reshape(n, k, -1).astype(np.float64)
    margin = 2.0 * float(np.abs(a - b).max()) + 1e-12
    ia, ib = a.argmax(axis=2), b.argmax(axis=2)
    b_at_a = np.take_along_axis(b, ia[..., None], axis=2)[..., 0]
    return (ia != ib) & (b.max(axis=2) - b_at_a <= margin)


def _nearest_pixel_ties(peaks_uv_px: np.ndarray, band_px: float) -> np.ndarray:
    """(..., 17) True where a peak coordinate is within ``band_px`` of a pixel boundary (x.5):
    nearest-pixel sampling there flips between two pixels for a rounding-level change."""
    frac = peaks_uv_px - np.floor(peaks_uv_px)
    return (np.abs(frac - 0.5) <= band_px).any(axis=-1)


@dataclass(frozen=True)
class GraphCheck:
    """One graph on one set of inputs.

    Attributes:
        part: ``"image"`` or ``"temporal"``.
        inputs: ``"random"`` or ``"real"``.
        description: where the inputs came from and their shapes.
        outputs: one :class:`OutputCheck` per graph output.
    """

    part: str
    inputs: str
    description: str
    outputs: tuple[OutputCheck, ...]

    @property
    def passed(self) -> bool:
        return all(o.passed for o in self.outputs)

    def to_dict(self) -> dict:
        return {
            "part": self.part,
            "inputs": self.inputs,
            "description": self.description,
            "passed": self.passed,
            "outputs": [o.to_dict() for o in self.outputs],
        }


def check_graph(
    module: torch.nn.Module,
    onnx_path: Path | str,
    inputs: dict[str, torch.Tensor],
    output_names: tuple[str, ...],
    *,
    part: str,
    kind: str,
    description: str,
) -> GraphCheck:
    """Run ``inputs`` (name -> tensor, in the module's argument order) through ``module`` (no grad)
    and the graph's inputs among them through onnxruntime, and compare every output."""
    import onnxruntime as ort

    options = ort.SessionOptions()
    options.intra_op_num_threads = max(1, torch.get_num_threads())
    session = ort.InferenceSession(str(onnx_path), options, providers=["CPUExecutionProvider"])
    # the tracing exporter drops inputs the graph does not use (e.g. confidence with no_oatt)
    wanted = [i.name for i in session.get_inputs()]
    missing = [name for name in wanted if name not in inputs]
    if missing:
        raise AgorpInputError(f"{onnx_path}: the graph needs inputs {missing} that the check does not have")
    feed = {name: inputs[name].detach().cpu().numpy() for name in wanted}
    names = [o.name for o in session.get_outputs()]
    if tuple(names) != tuple(output_names):
        raise AgorpInputError(f"{onnx_path}: outputs {names}, expected {list(output_names)}")
    got = session.run(names, feed)
    with torch.no_grad():
        expected = module(*inputs.values())
    expected = {name: t.detach().cpu().numpy() for name, t in zip(names, expected, strict=True)}
    checks = []
    for name, a in zip(names, got, strict=True):
        b = expected[name]
        tolerance = TOLERANCES[name]
        if a.shape != b.shape:
            checks.append(OutputCheck(name, tuple(b.shape), float("inf"), tolerance))
            continue
        diff = np.abs(a.astype(np.float64) - b.astype(np.float64))
        check = OutputCheck(name, tuple(b.shape), float(diff.max()) if diff.size else 0.0, tolerance)
        heat = got[names.index("heatmaps")] if "heatmaps" in expected else None
        if (
            name in ("peaks_uv_px", "peak_occlusion", "peak_depth_m")
            and heat is not None
            and heat.shape == expected["heatmaps"].shape
        ):
            tied = _argmax_ties(heat, expected["heatmaps"])  # (N, 17)
            if name == "peak_depth_m":
                tied = tied | _nearest_pixel_ties(expected["peaks_uv_px"], TOLERANCES["peaks_uv_px"])
            if name == "peaks_uv_px":
                tied = np.broadcast_to(tied[..., None], diff.shape)
            ties = tied & (diff > tolerance)
            rest = diff[~ties]
            check = OutputCheck(
                name,
                check.shape,
                check.max_abs_diff,
                tolerance,
                ties=int(ties.sum()),
                max_abs_diff_excluding_ties=float(rest.max()) if rest.size else 0.0,
            )
        checks.append(check)
    return GraphCheck(part, kind, description, tuple(checks))


def random_image_inputs(config, n: int, seed: int = 0) -> dict[str, torch.Tensor]:
    """``rgb`` (n, 3, H, W) and (unless rgb_only) ``depth_m`` (n, 1, H, W) as described above."""
    g = torch.Generator().manual_seed(seed)
    h, w = config.image_height, config.image_width
    out = {"rgb": torch.rand(n, 3, h, w, generator=g)}
    if not config.rgb_only:
        depth = 0.5 + 3.5 * torch.rand(n, 1, h, w, generator=g)
        out["depth_m"] = torch.where(torch.rand(n, 1, h, w, generator=g) < 0.1, 0.0, depth)
    return out


def random_temporal_inputs(b: int, t: int, seed: int = 0) -> dict[str, torch.Tensor]:
    """A (b, t, 17) window of random joint observations as described above."""
    g = torch.Generator().manual_seed(seed)
    depth = 0.5 + 3.5 * torch.rand(b, t, 17, generator=g)
    return {
        "uv_norm": torch.rand(b, t, 17, 2, generator=g),
        "confidence": torch.rand(b, t, 17, generator=g),
        "occlusion": torch.rand(b, t, 17, generator=g),
        "depth_m": torch.where(torch.rand(b, t, 17, generator=g) < 0.1, 0.0, depth),
    }


def real_frames(root: Path | str, split: str, config, frames: int) -> tuple[dict[str, torch.Tensor], str]:
    """The first window of ``frames`` frames of ``split`` in the dataset at ``root``, resized to
    the model's input size: ``{"rgb": (frames, 3, H, W), "depth_m": (frames, 1, H, W)}`` and a
    description. Raises AgorpInputError (from the dataset reader) on a bad or image-less dataset."""
    from agorp.data import SequenceDataset

    dataset = SequenceDataset(root, split, (config.image_height, config.image_width), sequence_length=frames)
    if len(dataset) == 0:
        raise AgorpInputError(f"{root}: split {split!r} has no sequence of {frames} frames")
    item = dataset[0]
    out = {"rgb": item["rgb"]}
    if not config.rgb_only:
        out["depth_m"] = item["depth"]
    a = dataset.annotations
    description = (
        f"dataset {Path(root)}, split {split}, first window of {frames} frames "
        f"({a.width}x{a.height} px resized to {config.image_width}x{config.image_height})"
    )
    return out, description
