"""Roofline estimate of a stage's latency on the Jetson AGX Orin 32 GB (an estimate, never a
measurement: no Orin is available here).

    time_s = max(flops / (peak_flops_per_s * compute_efficiency),
                 bytes / (bandwidth_bytes_per_s * bandwidth_efficiency))

Figures (``shared/DESIGN.md``, Reference figures): about 26.7e12 dense FP16 tensor FLOP/s (derived
from the module's published figures; treat as an estimate) and 204.8e9 B/s of LPDDR5.

Efficiency factors (assumptions, stated and varied):

- ``compute_efficiency`` = 0.15. Published TensorRT FP16 figures on Orin-class boards run at
  10-35 % of peak. This model runs at batch 1 with depthwise-separable convolutions, 7x1 gate
  convolutions and attention over small token sets (136 OATT tokens, MobileViT's 2x2 patches),
  shapes that keep the tensor cores far from the dense-GEMM regime where the top of that range
  is reached; and a latency budget that the safety distance depends on must not be optimistic.
  So the lower part of the range, 0.15; the budget also reports 0.10 and 0.35. (With the
  unfused bytes of :mod:`agorp.budget.counting` most stages are bandwidth bound, so the compute
  efficiency moves the total little; the budget also gives the estimate with the fused lower
  bound of the bytes.)
- ``bandwidth_efficiency`` = 0.6: GPUs sustain roughly 60-80 % of their theoretical DRAM bandwidth
  in streaming kernels; the conservative end is taken (an assumption, not a measured Orin figure).
- ``bytes_per_element`` = 2: FP16 engines (weights and activations).
"""

from __future__ import annotations

import dataclasses

from agorp.errors import invalid_input
from robots.config_model import PositiveFloat, PositiveFraction, PositiveInt, config_model

__all__ = ["ORIN_BANDWIDTH_BYTES_PER_S", "ORIN_PEAK_FP16_FLOPS", "OrinRoofline"]

ORIN_PEAK_FP16_FLOPS = 26.7e12  # dense FP16 tensor FLOP/s, Jetson AGX Orin 32 GB (derived estimate)
ORIN_BANDWIDTH_BYTES_PER_S = 204.8e9  # LPDDR5, Jetson AGX Orin 32 GB


@config_model(invalid_input)
class OrinRoofline:
    """The roofline model above; every time it gives is an Orin *estimate* [s].

    Attributes:
        peak_flops_per_s: dense FP16 peak [FLOP/s], positive and finite.
        bandwidth_bytes_per_s: DRAM bandwidth [B/s], positive and finite.
        compute_efficiency: fraction of the peak reached, in (0, 1].
        bandwidth_efficiency: fraction of the bandwidth reached, in (0, 1].
        bytes_per_element: storage of one weight or activation element [B], a positive int.
    """

    peak_flops_per_s: PositiveFloat = ORIN_PEAK_FP16_FLOPS
    bandwidth_bytes_per_s: PositiveFloat = ORIN_BANDWIDTH_BYTES_PER_S
    compute_efficiency: PositiveFraction = 0.15
    bandwidth_efficiency: PositiveFraction = 0.6
    bytes_per_element: PositiveInt = 2

    def compute_time_s(self, flops: float) -> float:
        """flops / (peak * compute_efficiency) [s]."""
        return float(flops) / (self.peak_flops_per_s * self.compute_efficiency)

    def memory_time_s(self, bytes_moved: float) -> float:
        """bytes / (bandwidth * bandwidth_efficiency) [s]."""
        return float(bytes_moved) / (self.bandwidth_bytes_per_s * self.bandwidth_efficiency)

    def time_s(self, flops: float, bytes_moved: float) -> float:
        """Estimated stage latency [s]: the larger of the compute and the memory time."""
        return max(self.compute_time_s(flops), self.memory_time_s(bytes_moved))

    def bound(self, flops: float, bytes_moved: float) -> str:
        """``"compute"`` or ``"memory"``: which term sets :meth:`time_s`."""
        return "compute" if self.compute_time_s(flops) >= self.memory_time_s(bytes_moved) else "memory"

    def with_compute_efficiency(self, efficiency: float) -> OrinRoofline:
        """The same model at another compute efficiency (for the sensitivity rows)."""
        return dataclasses.replace(self, compute_efficiency=efficiency)

    def to_dict(self) -> dict:
        """Plain data for the budget file."""
        return dataclasses.asdict(self)
