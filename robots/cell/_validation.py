"""Field validators shared by the specs of the cell (raise ``InvalidCellConfig``).

``Name`` is the field type of the cell's ``robots.config_model`` specs; the functions check the
arguments of the asset builders.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Annotated

import numpy as np
from pydantic import AfterValidator, Field

from robots.cell.errors import InvalidCellConfig

__all__ = [
    "Name",
    "finite_scalar",
    "finite_vector",
    "name",
    "positive_int",
    "positive_scalar",
    "positive_vector",
    "rgba",
]


def finite_vector(field: str, value: Sequence[float] | np.ndarray, size: int) -> tuple[float, ...]:
    """Return ``value`` as a tuple of ``size`` finite floats or raise ``InvalidCellConfig``."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as e:
        raise InvalidCellConfig(field, f"expected {size} numbers, got {value!r}") from e
    if arr.shape != (size,):
        raise InvalidCellConfig(field, f"expected shape ({size},), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidCellConfig(field, f"must be finite, got {arr.tolist()}")
    return tuple(float(v) for v in arr)


def positive_vector(field: str, value: Sequence[float] | np.ndarray, size: int) -> tuple[float, ...]:
    """Return ``value`` as a tuple of ``size`` finite floats > 0 or raise ``InvalidCellConfig``."""
    out = finite_vector(field, value, size)
    if min(out) <= 0.0:
        raise InvalidCellConfig(field, f"every entry must be > 0, got {list(out)}")
    return out


def finite_scalar(field: str, value: float) -> float:
    """Return ``value`` as a finite float or raise ``InvalidCellConfig``."""
    if not np.isscalar(value) or isinstance(value, (str, bytes, bool)):
        raise InvalidCellConfig(field, f"expected a number, got {value!r}")
    out = float(value)
    if not np.isfinite(out):
        raise InvalidCellConfig(field, f"must be finite, got {out}")
    return out


def positive_scalar(field: str, value: float) -> float:
    """Return ``value`` as a finite float > 0 or raise ``InvalidCellConfig``."""
    out = finite_scalar(field, value)
    if out <= 0.0:
        raise InvalidCellConfig(field, f"must be > 0, got {out}")
    return out


def positive_int(field: str, value: int) -> int:
    """Return ``value`` as an int >= 1 or raise ``InvalidCellConfig``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InvalidCellConfig(field, f"expected an integer, got {value!r}")
    if value < 1:
        raise InvalidCellConfig(field, f"must be >= 1, got {value}")
    return int(value)


def rgba(field: str, value: Sequence[float] | np.ndarray) -> tuple[float, float, float, float]:
    """Return ``value`` as an RGBA tuple with entries in [0, 1] or raise ``InvalidCellConfig``."""
    out = finite_vector(field, value, 4)
    if min(out) < 0.0 or max(out) > 1.0:
        raise InvalidCellConfig(field, f"entries must lie in [0, 1], got {list(out)}")
    return (out[0], out[1], out[2], out[3])


def _spaced_or_slashed(value: str) -> bool:
    return any(c.isspace() for c in value) or "/" in value


def name(field: str, value: str) -> str:
    """Return ``value`` if it is a non-empty name without '/' or whitespace, else raise."""
    if not isinstance(value, str) or not value:
        raise InvalidCellConfig(field, f"expected a non-empty string, got {value!r}")
    if _spaced_or_slashed(value):
        raise InvalidCellConfig(field, f"must not contain whitespace or '/', got {value!r}")
    return value


def _plain_name(value: str) -> str:
    if _spaced_or_slashed(value):
        raise ValueError("must not contain whitespace or '/'")
    return value


# A MuJoCo name (body, camera, mannequin prefix): non-empty, without whitespace or '/'.
Name = Annotated[str, Field(min_length=1), AfterValidator(_plain_name)]
