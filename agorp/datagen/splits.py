"""Train / val / test split of the sequences: by sequence (a sequence never spans two splits), seeded."""

from __future__ import annotations

import math

from agorp.datagen.streams import stream_rng

__all__ = ["SPLITS", "assign_splits"]

SPLITS: tuple[str, ...] = ("train", "val", "test")


def assign_splits(
    seed: int, num_sequences: int, val_fraction: float, test_fraction: float
) -> dict[str, list[int]]:
    """Sequence ids (sorted) per split: a seeded permutation cut at the fractions.

    Val and test get ``round(fraction * n)`` sequences each, at least one whenever the fraction is
    > 0 and there are at least three sequences, and train keeps at least one.
    """
    n = int(num_sequences)
    order = stream_rng(seed, 0, "splits").permutation(n).tolist()

    def count(fraction: float) -> int:
        k = int(math.floor(fraction * n + 0.5))
        return max(k, 1) if fraction > 0.0 and n >= 3 else k

    n_val, n_test = count(val_fraction), count(test_fraction)
    while n_val + n_test > n - 1 and (n_val or n_test):
        if n_val >= n_test:
            n_val -= 1
        else:
            n_test -= 1
    val, test = order[:n_val], order[n_val : n_val + n_test]
    train = order[n_val + n_test :]
    return {"train": sorted(train), "val": sorted(val), "test": sorted(test)}
