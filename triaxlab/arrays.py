"""Array helpers for many parts of different lengths laid end to end (a batch's cases, a clock's samples)."""

from __future__ import annotations

import numpy as np


def one_value(x) -> float:
    """The value of a float, or of an array (or anything numpy reads) of one: the scalar paths' way in,
    cheaper than np.ravel for the float or array they are usually given."""
    if isinstance(x, float):
        return float(x)
    if isinstance(x, np.ndarray):
        return float(x.reshape(-1)[0])
    return float(np.ravel(x)[0])


def ragged_arange(counts: np.ndarray) -> np.ndarray:
    """0, 1, ..., counts[0] - 1, then 0, 1, ..., counts[1] - 1, and so on, end to end."""
    counts = np.asarray(counts, dtype=np.int64)
    starts = np.repeat(np.cumsum(counts) - counts, counts)
    return np.arange(int(counts.sum()), dtype=np.int64) - starts


def constant_rows(values, shape) -> np.ndarray:
    """Each value (a float, or an array that broadcasts to `shape`) as a column, a row per element of shape:
    the per-case constants the compiled kernels read, C-contiguous."""
    return np.ascontiguousarray(np.column_stack([np.broadcast_to(np.asarray(v, dtype=float), shape).reshape(-1) for v in values]))
