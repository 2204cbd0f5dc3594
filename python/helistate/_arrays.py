"""Input coercion: everything that crosses into Rust is C-contiguous float64 of a checked shape."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def as_rows(field: str, x: Any, cols: int) -> FloatArray:
    """An ``(n, cols)`` float64 array; a single row of length ``cols`` is not accepted."""
    try:
        a = np.ascontiguousarray(x, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{field}: cannot be read as float64 numbers ({e})") from None
    if a.ndim != 2 or a.shape[1] != cols:
        raise ValueError(f"{field}: expected shape (n, {cols}), got {a.shape}")
    return a


def as_triple(field: str, x: Any) -> tuple[float, float, float]:
    """Three floats (e.g. one gyro sample)."""
    a = np.asarray(x, dtype=np.float64).reshape(-1)
    if a.shape != (3,):
        raise ValueError(f"{field}: expected 3 values, got shape {np.shape(x)}")
    return (float(a[0]), float(a[1]), float(a[2]))


BoolArray = NDArray[np.bool_]


def rms_norm(err: FloatArray) -> float:
    """Root mean square of the Euclidean norm of the rows of an ``(n, d)`` array."""
    return float(np.sqrt(np.mean(np.sum(err * err, axis=-1))))


def every_kth(n: int, at_most: int) -> slice:
    """A slice keeping every k-th of ``n`` samples, the smallest k that leaves ``at_most`` or
    fewer: how long logs are drawn (a plot cannot show more points than it has pixels)."""
    return slice(None, None, max(1, -(-n // at_most)))
