"""Bracketed root finders (the Illinois variant of regula falsi), free of scipy for fast start-up."""

from __future__ import annotations

from typing import Callable

import numpy as np


def illinois(fn: Callable[[float], float], a: float, b: float, fa: float, fb: float, *, xtol: float = 1e-13, ftol: float = 0.0, maxiter: int = 100) -> float:
    """Root of fn in [a, b], given fn(a) = fa and fn(b) = fb of opposite signs (or one of them zero)."""
    if fa == 0.0:
        return a
    if fb == 0.0:
        return b
    side = 0
    for _ in range(maxiter):
        c = b - fb * (b - a) / (fb - fa) if fb != fa else 0.5 * (a + b)
        if not min(a, b) < c < max(a, b):
            c = 0.5 * (a + b)
        fc = fn(c)
        if fc == 0.0 or abs(fc) <= ftol or abs(b - a) <= xtol * max(abs(a), abs(b), 1e-300):
            return c
        if (fc > 0) == (fb > 0):
            b, fb = c, fc
            if side == -1:
                fa *= 0.5
            side = -1
        else:
            a, fa = c, fc
            if side == 1:
                fb *= 0.5
            side = 1
    return c


def illinois_many(
    fn: Callable[[np.ndarray, np.ndarray], np.ndarray],
    a: np.ndarray,
    b: np.ndarray,
    fa: np.ndarray,
    fb: np.ndarray,
    *,
    xtol: float = 1e-13,
    maxiter: int = 100,
) -> np.ndarray:
    """`illinois` for many brackets at once, each element taking exactly the scalar method's steps.

    fn(c, which) evaluates the function of the brackets `which` (indices) at c; an element
    stops as soon as its own bracket has converged, so each root equals the scalar one.
    One bracket is solved by the scalar method itself (fn(c, 0) with a float c), where
    numpy's overhead per step would dominate.
    """
    if np.size(a) == 1:
        root = illinois(lambda c: float(fn(c, 0)), float(np.ravel(a)[0]), float(np.ravel(b)[0]), float(np.ravel(fa)[0]), float(np.ravel(fb)[0]), xtol=xtol, maxiter=maxiter)
        return np.array([root])
    a, b = np.array(a, dtype=float), np.array(b, dtype=float)
    fa, fb = np.array(fa, dtype=float), np.array(fb, dtype=float)
    root = np.where(fa == 0.0, a, b)
    active = (fa != 0.0) & (fb != 0.0)
    side = np.zeros(a.shape, dtype=np.int8)
    last = root.copy()
    for _ in range(maxiter):
        idx = np.nonzero(active)[0]
        if not idx.size:
            break
        A, B, FA, FB = a[idx], b[idx], fa[idx], fb[idx]
        same = FB == FA
        with np.errstate(divide="ignore", invalid="ignore"):
            c = np.where(same, 0.5 * (A + B), B - FB * (B - A) / np.where(same, 1.0, FB - FA))
        outside = ~((np.minimum(A, B) < c) & (c < np.maximum(A, B)))
        c = np.where(outside, 0.5 * (A + B), c)
        fc = np.asarray(fn(c, idx), dtype=float)
        last[idx] = c
        stop = (fc == 0.0) | (np.abs(B - A) <= xtol * np.maximum(np.maximum(np.abs(A), np.abs(B)), 1e-300))
        root[idx[stop]] = c[stop]
        active[idx[stop]] = False
        go = ~stop
        to_b = go & ((fc > 0) == (FB > 0))
        to_a = go & ~to_b
        s = side[idx]
        # Replacing b: halve fa if b was also replaced last time (the Illinois rule), and the mirror case.
        fa[idx[to_b & (s == -1)]] *= 0.5
        fb[idx[to_a & (s == 1)]] *= 0.5
        b[idx[to_b]], fb[idx[to_b]] = c[to_b], fc[to_b]
        a[idx[to_a]], fa[idx[to_a]] = c[to_a], fc[to_a]
        side[idx[to_b]] = -1
        side[idx[to_a]] = 1
    root[active] = last[active]
    return root
