"""Counting what a piece of the model costs: FLOPs (``torch.utils.flop_counter``) and bytes moved.

FLOPs. :func:`count_flops` runs a callable under ``FlopCounterMode`` and returns its total: 2 FLOPs
per multiply-accumulate of every convolution (``aten.convolution``, transposed and grouped ones
included), matrix product (``mm``, ``addmm``, ``bmm``) and attention product. Elementwise work
(activations, normalisation, softmax, the soft-argmax weights) is not counted; it is bandwidth
bound and enters through the bytes. Two settings make the count complete and are restored after:
``nn.MultiheadAttention``'s fused inference fast path (``torch._native_multi_head_attention``,
which the counter does not see) is turned off, and scaled-dot-product attention runs its math
backend, whose ``bmm`` calls the counter sees (on the CPU the fused kernel is not in its
registry). Neither setting changes the arithmetic that is counted.

Bytes. :func:`count_bytes` runs a callable under a dispatch mode that sees every ATen operator.
The model (stated here because the Orin estimate depends on it): every operator reads each
tensor argument once and writes each output once, unfused; views and reshapes (operators whose
schema says they alias their input) move nothing; a tensor whose storage belongs to a parameter
or buffer of the model is a *weight*: weights are counted once per stage as the stage's parameter
and buffer bytes (read once per frame), not per use. All element counts are converted at one
``bytes_per_element`` (2 for FP16 TensorRT engines). TensorRT fuses pointwise operators into the
convolution or matrix product before them, so the unfused count is an upper bound on the DRAM
traffic of the engine; :class:`ByteCount` also keeps the traffic of the compute operators alone
(convolutions, matrix and attention products: the fully fused lower bound) for comparison.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any

import torch
from torch import nn
from torch.utils._python_dispatch import TorchDispatchMode
from torch.utils._pytree import tree_leaves
from torch.utils.flop_counter import FlopCounterMode

__all__ = ["ByteCount", "count_bytes", "count_flops", "counting_settings", "parameter_count", "weight_numel"]

# operators that do the counted arithmetic; their traffic is the fused lower bound of ByteCount
_COMPUTE_OPS = frozenset(
    {
        "convolution",
        "_convolution",
        "mm",
        "addmm",
        "bmm",
        "baddbmm",
        "_scaled_dot_product_flash_attention_for_cpu",
        "_scaled_dot_product_efficient_attention",
        "_scaled_dot_product_flash_attention",
    }
)


@contextlib.contextmanager
def counting_settings() -> Iterator[None]:
    """Attention through counted kernels (MHA fast path off, SDPA math backend), restored after."""
    from torch.nn.attention import SDPBackend, sdpa_kernel

    fast_path = torch.backends.mha.get_fastpath_enabled()
    torch.backends.mha.set_fastpath_enabled(False)
    try:
        with sdpa_kernel(SDPBackend.MATH):
            yield
    finally:
        torch.backends.mha.set_fastpath_enabled(fast_path)


def count_flops(fn: Callable[[], Any]) -> int:
    """FLOPs of one call of ``fn`` (2 per multiply-accumulate; see the module docstring)."""
    counter = FlopCounterMode(display=False)
    with torch.no_grad(), counting_settings(), counter:
        fn()
    return int(counter.get_total_flops())


def _unique(tensors: Iterable[torch.Tensor]) -> list[torch.Tensor]:
    seen: set[int] = set()
    out = []
    for t in tensors:
        if id(t) not in seen:
            seen.add(id(t))
            out.append(t)
    return out


def parameter_count(modules: Iterable[nn.Module]) -> int:
    """Learnable parameters (elements) of ``modules``, each parameter counted once."""
    return sum(p.numel() for p in _unique(p for m in modules for p in m.parameters()))


def weight_numel(modules: Iterable[nn.Module]) -> int:
    """Elements of the parameters and buffers of ``modules`` (what an engine stores), each once."""
    tensors = _unique(t for m in modules for t in (*m.parameters(), *m.buffers()))
    return sum(t.numel() for t in tensors)


@dataclass(frozen=True)
class ByteCount:
    """Activation traffic of one call, in elements (multiply by the bytes per element).

    Attributes:
        read_numel: activation elements read by all operators (unfused).
        written_numel: activation elements written by all operators (unfused).
        compute_read_numel, compute_written_numel: the same for the compute operators only
            (convolutions, matrix and attention products): the traffic if every other operator
            were fused into them.
        operators: operators executed (views excluded).
    """

    read_numel: int
    written_numel: int
    compute_read_numel: int
    compute_written_numel: int
    operators: int


class _ByteCounter(TorchDispatchMode):
    def __init__(self, weight_storages: set[int]) -> None:
        super().__init__()
        self.weight_storages = weight_storages
        self.read = self.written = self.compute_read = self.compute_written = self.operators = 0

    def _activation_numel(self, tree: Any) -> int:
        total = 0
        for leaf in tree_leaves(tree):
            if isinstance(leaf, torch.Tensor):
                if leaf.untyped_storage().data_ptr() in self.weight_storages:
                    continue
                total += leaf.numel()
        return total

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):
        kwargs = kwargs or {}
        out = func(*args, **kwargs)
        if func.is_view or func._schema.name.startswith("aten::_local_scalar"):
            return out
        read, written = self._activation_numel((args, kwargs)), self._activation_numel(out)
        self.read += read
        self.written += written
        self.operators += 1
        if func._schema.name.removeprefix("aten::") in _COMPUTE_OPS:
            self.compute_read += read
            self.compute_written += written
        return out


def count_bytes(fn: Callable[[], Any], model: nn.Module) -> ByteCount:
    """Activation traffic of one call of ``fn``; tensors stored in ``model``'s parameters and
    buffers are weights and are not counted here (see the module docstring)."""
    storages = {t.untyped_storage().data_ptr() for t in (*model.parameters(), *model.buffers())}
    counter = _ByteCounter(storages)
    with torch.no_grad(), counting_settings(), counter:
        fn()
    return ByteCount(
        counter.read, counter.written, counter.compute_read, counter.compute_written, counter.operators
    )
