"""A bracketed scalar root finder (Illinois variant of regula falsi), free of scipy for fast start-up."""

from __future__ import annotations

from typing import Callable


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
