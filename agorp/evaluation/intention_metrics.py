"""Intention classification: accuracy and macro-F1 of the arg-max class.

Macro-F1 averages the per-class F1 over the classes *present in the ground truth* of the
evaluated images (a bucket may hold only some of the 12 classes); predicting an absent class is
still an error (a false negative of the true class) but adds no F1 term of its own. Images whose
prediction has no intention probabilities are not counted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agorp.estimate import NUM_INTENTIONS

__all__ = ["IntentionResult", "intention_metrics"]


@dataclass(frozen=True)
class IntentionResult:
    """Accuracy and macro-F1 in [0, 1] (None without any counted image).

    Attributes:
        count: images counted; classes: the ground-truth classes present (F1 averaged over them).
        per_class_f1: class index -> F1, for those classes.
    """

    accuracy: float | None
    macro_f1: float | None
    count: int
    classes: tuple[int, ...]
    per_class_f1: dict[int, float]


def intention_metrics(true_classes: np.ndarray, probabilities: np.ndarray) -> IntentionResult:
    """``true_classes`` (N,) int, ``probabilities`` (N, 12) -> :class:`IntentionResult`."""
    y = np.asarray(true_classes, dtype=np.int64).reshape(-1)
    probs = np.asarray(probabilities, dtype=np.float64).reshape(-1, NUM_INTENTIONS)
    if y.size != probs.shape[0]:
        raise ValueError(f"{y.size} true classes but {probs.shape[0]} probability rows")
    if y.size == 0:
        return IntentionResult(None, None, 0, (), {})
    pred = probs.argmax(axis=1)
    classes = tuple(int(c) for c in np.unique(y))
    f1 = {}
    for c in classes:
        tp = int(np.count_nonzero((pred == c) & (y == c)))
        fp = int(np.count_nonzero((pred == c) & (y != c)))
        fn = int(np.count_nonzero((pred != c) & (y == c)))
        f1[c] = 2 * tp / (2 * tp + fp + fn)  # fn >= 1 or tp >= 1: the class is present
    return IntentionResult(
        accuracy=float(np.mean(pred == y)),
        macro_f1=float(np.mean(list(f1.values()))),
        count=int(y.size),
        classes=classes,
        per_class_f1=f1,
    )
