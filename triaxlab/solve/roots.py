"""Bracketed root finders (the Illinois variant of regula falsi, and Newton's method kept in its bracket), free of scipy for fast start-up."""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from ..arrays import one_value
from ..scalar import halfway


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
        root = illinois(lambda c: float(fn(c, 0)), *map(one_value, (a, b, fa, fb)), xtol=xtol, maxiter=maxiter)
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


def newton_bracketed(fn: Callable[[float], tuple[float, float]], a: float, b: float, fa: float, fb: float, *, xtol: float = 1e-15, maxiter: int = 200) -> float:
    """Root of a smooth fn in [a, b] (fa = fn(a), fb = fn(b) of opposite signs, or one of them zero) by
    Newton's method from a, fn(x) giving (value, slope). A step that would leave the bracket is replaced
    by halving it (geometrically where it spans more than a factor of 4 on one side of 0, as a creep's
    piece may span decades). Stops where a Newton step is below xtol·|x| (quadratic convergence leaves
    far less than that) or the bracket is below xtol·|x|."""
    if fa == 0.0:
        return a
    if fb == 0.0:
        return b
    lo, hi, f_lo = a, b, fa  # lo: the end on fa's side
    x = a
    fx, slope = fn(a)
    for _ in range(maxiter):
        x_new = x - fx / slope if slope != 0.0 and math.isfinite(slope) else math.nan
        if not min(lo, hi) < x_new < max(lo, hi):
            x_new = halfway(lo, hi)
        elif abs(x_new - x) <= xtol * abs(x_new):
            return x_new
        f_new, slope = fn(x_new)
        if f_new == 0.0:
            return x_new
        if (f_new > 0.0) == (f_lo > 0.0):
            lo, f_lo = x_new, f_new
        else:
            hi = x_new
        if abs(hi - lo) <= xtol * max(abs(lo), abs(hi)):
            return x_new
        x, fx = x_new, f_new
    return x


def newton_bracketed_many(
    fn: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]],
    a: np.ndarray,
    b: np.ndarray,
    fa: np.ndarray,
    fb: np.ndarray,
    *,
    xtol: float = 1e-15,
    maxiter: int = 200,
) -> np.ndarray:
    """`newton_bracketed` for many brackets at once, each element taking exactly the scalar method's steps
    (fn(x, which) evaluates the brackets `which`, indices, at x). One bracket is solved by the scalar
    method itself (fn(x, 0) with a float x), where numpy's overhead per step would dominate."""
    if np.size(a) == 1:
        one = lambda x: tuple(float(v) for v in fn(x, 0))  # noqa: E731
        return np.array([newton_bracketed(one, *map(one_value, (a, b, fa, fb)), xtol=xtol, maxiter=maxiter)])
    a, b = np.array(a, dtype=float), np.array(b, dtype=float)
    fa, fb = np.asarray(fa, dtype=float), np.asarray(fb, dtype=float)
    root = np.where(fa == 0.0, a, b)
    live = np.nonzero((fa != 0.0) & (fb != 0.0))[0]
    lo, hi, f_lo = a.copy(), b.copy(), fa.copy()
    x = a.copy()
    fx, slope = np.zeros(a.shape), np.zeros(a.shape)
    if live.size:
        fx[live], slope[live] = fn(x[live], live)
    for _ in range(maxiter):
        if not live.size:
            break
        X, FX, S, LO, HI = x[live], fx[live], slope[live], lo[live], hi[live]
        newton = (S != 0.0) & np.isfinite(S)
        with np.errstate(divide="ignore", invalid="ignore"):
            x_new = np.where(newton, X - FX / np.where(newton, S, 1.0), np.nan)
        inside = (np.minimum(LO, HI) < x_new) & (x_new < np.maximum(LO, HI))
        small, large = np.minimum(np.abs(LO), np.abs(HI)), np.maximum(np.abs(LO), np.abs(HI))
        geometric = (LO * HI > 0.0) & (large > 4.0 * small)
        middle = np.where(geometric, np.copysign(np.sqrt(small) * np.sqrt(large), LO), 0.5 * (LO + HI))
        x_new = np.where(inside, x_new, middle)
        converged = inside & (np.abs(x_new - X) <= xtol * np.abs(x_new))
        root[live[converged]] = x_new[converged]
        go = ~converged
        live, x_new, LO, HI, F_LO = live[go], x_new[go], LO[go], HI[go], f_lo[live[go]]
        if not live.size:
            break
        f_new, s_new = (np.asarray(v, dtype=float) for v in fn(x_new, live))
        same = (f_new > 0.0) == (F_LO > 0.0)
        LO, F_LO = np.where(same, x_new, LO), np.where(same, f_new, F_LO)
        HI = np.where(same, HI, x_new)
        lo[live], hi[live], f_lo[live] = LO, HI, F_LO
        stop = (f_new == 0.0) | (np.abs(HI - LO) <= xtol * np.maximum(np.abs(LO), np.abs(HI)))
        root[live[stop]] = x_new[stop]
        x[live], fx[live], slope[live] = x_new, f_new, s_new
        live = live[~stop]
    root[live] = x[live]
    return root
