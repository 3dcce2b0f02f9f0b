"""The one cubic Hermite interpolant: samples with their slopes, between two of them or over many."""

from __future__ import annotations

import numpy as np


def hermite_weights(s):
    """The four cubic Hermite basis values at s in [0, 1] (floats or arrays): y0, h f0, y1, h f1."""
    return (1 + 2 * s) * (1 - s) ** 2, s * (1 - s) ** 2, s * s * (3 - 2 * s), s * s * (s - 1)


def hermite_between(s, h, y0, f0, y1, f1):
    """The interpolant at s = (t - t0) / h of one step from (y0, slope f0) to (y1, slope f1) of width h."""
    h00, h10, h01, h11 = hermite_weights(s)
    return h00 * y0 + h10 * h * f0 + h01 * y1 + h11 * h * f1


def hermite(t: np.ndarray, y: np.ndarray, dy: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Cubic Hermite interpolation of samples (t, y) with slopes dy, at the times `at` (within [t0, tn])."""
    if t.size == 1:
        return np.full(np.shape(at), y[0])
    i = np.clip(np.searchsorted(t, at, side="right") - 1, 0, t.size - 2)
    h = t[i + 1] - t[i]
    safe = np.where(h > 0, h, 1.0)
    s = np.where(h > 0, (at - t[i]) / safe, 0.0)
    return hermite_between(s, h, y[i], dy[i], y[i + 1], dy[i + 1])


def hermite_many(ts: list[np.ndarray], ys: list[np.ndarray], dys: list[np.ndarray], at: np.ndarray) -> np.ndarray:
    """hermite(ts[c], ys[c], dys[c], at[c]) for every case c at once, as a (cases, points) array: the same values
    as one case at a time, from one search and one evaluation for all."""
    at = np.asarray(at, dtype=float)
    sizes = np.array([t.size for t in ts])
    if np.any(sizes < 2):
        return np.array([hermite(t, y, dy, a) for t, y, dy, a in zip(ts, ys, dys, at)])
    cases, points = at.shape
    t_all = np.concatenate(ts)
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    # Each case's search restricted to its own samples, exactly: ranks of every time (equal times equal ranks)
    # keep the order within a case, and the case's number above them keeps the cases apart.
    _, rank = np.unique(np.concatenate([t_all, at.ravel()]), return_inverse=True)
    span = rank.max() + 1
    owner = np.repeat(np.arange(cases), sizes)
    keys = owner * span + rank[: t_all.size]
    wanted = (np.arange(cases)[:, None] * span + rank[t_all.size :].reshape(cases, points)).ravel()
    local = np.searchsorted(keys, wanted, side="right").reshape(cases, points) - 1 - starts[:, None]
    i = np.clip(local, 0, (sizes - 2)[:, None]) + starts[:, None]
    y_all, dy_all = np.concatenate(ys), np.concatenate(dys)
    h = t_all[i + 1] - t_all[i]
    safe = np.where(h > 0, h, 1.0)
    s = np.where(h > 0, (at - t_all[i]) / safe, 0.0)
    return hermite_between(s, h, y_all[i], dy_all[i], y_all[i + 1], dy_all[i + 1])
