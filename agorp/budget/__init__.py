"""The perception budget: parameters, FLOPs, bytes, CPU latency and the Jetson AGX Orin latency
estimate per stage of the AGORP model, and the perception delay the control loop takes from it.

Modules: ``stages`` (the model cut into stages), ``counting`` (FLOPs with
``torch.utils.flop_counter``, bytes moved), ``timing`` (CPU latency), ``roofline`` (the Orin
model), ``budget`` (the budget document of ``agorp budget``), ``budget_file`` (:func:`load_budget`).
``orin_paper_budget.json`` is the budget of the ``paper`` config (random weights; the counts do not
depend on them), reproducible with::

    agorp budget --config paper --threads 1 --out agorp/budget/orin_paper_budget.json

(CPU latencies change from run to run; the FLOPs, bytes, Orin estimates and
``perception_latency_s`` do not).
"""

from pathlib import Path

from agorp.budget.budget_file import (
    BUDGET_FORMAT,
    BUDGET_VERSION,
    PAPER_FPS,
    PerceptionBudget,
    StageBudget,
    load_budget,
)
from agorp.budget.roofline import ORIN_BANDWIDTH_BYTES_PER_S, ORIN_PEAK_FP16_FLOPS, OrinRoofline

_TORCH_NAMES = ("BudgetOptions", "compute_budget", "round_up")  # need torch: imported on first use


def __getattr__(name: str):
    """`compute_budget` and friends import torch; the control loop only reads budget files."""
    if name in _TORCH_NAMES:
        from agorp.budget import budget

        return getattr(budget, name)
    raise AttributeError(f"module 'agorp.budget' has no attribute {name!r}")


__all__ = [
    "BUDGET_FORMAT",
    "BUDGET_VERSION",
    "ORIN_BANDWIDTH_BYTES_PER_S",
    "ORIN_PAPER_BUDGET",
    "ORIN_TOPDOWN_BUDGET",
    "ORIN_PEAK_FP16_FLOPS",
    "PAPER_FPS",
    "BudgetOptions",
    "OrinRoofline",
    "PerceptionBudget",
    "StageBudget",
    "compute_budget",
    "load_budget",
    "round_up",
]

ORIN_PAPER_BUDGET = Path(__file__).with_name("orin_paper_budget.json")  # the shipped `paper` budget
ORIN_TOPDOWN_BUDGET = Path(__file__).with_name("orin_topdown_budget.json")  # the `agorp` source's pipeline
