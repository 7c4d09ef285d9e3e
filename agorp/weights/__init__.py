"""Shipped AGORP weights: `CPU_WEIGHTS`, the `cpu` configuration trained on this project's
synthetic dataset (float16, inference only; how it was made and its evaluation are in the README)."""

from pathlib import Path

__all__ = ["CPU_WEIGHTS"]

CPU_WEIGHTS = Path(__file__).with_name("agorp_cpu.pt")
