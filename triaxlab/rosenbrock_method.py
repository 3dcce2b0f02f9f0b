"""The Rosenbrock method of the step-by-step integrator (solve/rosenbrock.py): Shampine's (1982) coefficients
(gamma = 1/2, order 4 with an embedded order-3 estimate), and a step's arithmetic between its evaluations of
the rate (at t + A2X h and t + A3X h), in plain floats. The integrator runs these, and the compiled kernels
(kernels.unified.stress_step) compile them as they are.
"""

from __future__ import annotations

GAM = 0.5
A21 = 2.0
A31, A32 = 48.0 / 25.0, 6.0 / 25.0
C21 = -8.0
C31, C32 = 372.0 / 25.0, 12.0 / 5.0
C41, C42, C43 = -112.0 / 125.0, -54.0 / 125.0, -2.0 / 5.0
B1, B2, B3, B4 = 19.0 / 9.0, 0.5, 25.0 / 108.0, 125.0 / 108.0
E1, E2, E3, E4 = 17.0 / 54.0, 7.0 / 36.0, 0.0, 125.0 / 108.0
C1X, C2X, C3X, C4X = 0.5, -1.5, 121.0 / 50.0, 29.0 / 250.0
A2X, A3X = 1.0, 3.0 / 5.0


def step_shift(h: float, J: float) -> float:
    """1 / (gamma h) - J: the step's one-by-one "matrix"."""
    return 1.0 / (GAM * h) - J


def first_stage(y: float, f0: float, h: float, dfdt: float, a: float) -> tuple[float, float]:
    """g1, and the state at which the second stage evaluates the rate."""
    g1 = (f0 + h * C1X * dfdt) / a
    return g1, y + A21 * g1


def second_stage(y: float, h: float, dfdt: float, a: float, g1: float, f1: float) -> tuple[float, float]:
    """g2, and the state at which the third stage evaluates the rate."""
    g2 = (f1 + C21 * g1 / h + h * C2X * dfdt) / a
    return g2, y + A31 * g1 + A32 * g2


def last_stage(y: float, h: float, dfdt: float, a: float, g1: float, g2: float, f2: float) -> tuple[float, float]:
    """The order-4 solution at the step's end and the embedded error estimate."""
    g3 = (f2 + (C31 * g1 + C32 * g2) / h + h * C3X * dfdt) / a
    g4 = (f2 + (C41 * g1 + C42 * g2 + C43 * g3) / h + h * C4X * dfdt) / a
    return y + B1 * g1 + B2 * g2 + B3 * g3 + B4 * g4, E1 * g1 + E2 * g2 + E3 * g3 + E4 * g4
