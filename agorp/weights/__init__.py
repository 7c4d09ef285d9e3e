"""Shipped AGORP weights (float16, inference only; how each was made and its evaluation are in
the README), both the `cpu` configuration trained on this project's synthetic data:

- `CPU_WEIGHTS`: the full model (image stages, OATT, TCN) on RGB-D frames.
- `CPU_TOPDOWN_WEIGHTS`: the top-down model (`crop` configuration): person detector on the whole
  frame, the dual-stream image stages on 128x96 person crops, OATT (gated) and TCN; what the
  closed loop's `agorp` perception source runs.
- `CPU_TEMPORAL_WEIGHTS`: the temporal half alone (OATT with `masked_joints="gated"`, TCN) on 2-D
  detections, for `agorp.runtime.DetectionPerceiver` and `agorp eval --detector emulated`.
"""

from pathlib import Path

__all__ = ["CPU_TEMPORAL_WEIGHTS", "CPU_TOPDOWN_WEIGHTS", "CPU_WEIGHTS"]

CPU_WEIGHTS = Path(__file__).with_name("agorp_cpu.pt")
CPU_TEMPORAL_WEIGHTS = Path(__file__).with_name("agorp_cpu_temporal.pt")
CPU_TOPDOWN_WEIGHTS = Path(__file__).with_name("agorp_cpu_topdown.pt")
