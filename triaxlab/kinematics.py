"""Triaxial kinematics: compression positive, incompressible, gamma = (sqrt(3)/2) axial strain; the stress paths."""

from __future__ import annotations

import math
from dataclasses import dataclass

SQRT3 = math.sqrt(3.0)
GAMMA_PER_AXIAL = SQRT3 / 2.0


def on_one_side(gamma0, gamma_eq):
    """Where a creep from gamma0 settles at gamma_eq without passing gamma = 0 (floats or arrays). A start
    within rounding of gamma = 0 on the other side counts as on gamma_eq's: |q^s| there is rounding too."""
    return (gamma0 * gamma_eq >= 0) | (abs(gamma0) <= 1e-12 * abs(gamma_eq))


@dataclass(frozen=True)
class StressPath:
    """p'(q): drained (sigma3 constant, p' = sigma3 + q/3) or constant p'."""

    kind: str  # "drained" | "constant_p"
    confining: float  # sigma3 for drained, p' for constant_p

    def p(self, q, confining=None):
        """p' at q, with the path's confining pressure or the one given (per sample, in consolidation)."""
        c = self.confining if confining is None else confining
        if self.kind == "drained":
            return c + q / 3.0
        return c + 0.0 * q

    def p_along_ramp(self, q0: float, rate_q: float):
        """p'(t) as q ramps from q0 at rate_q, as a function of t in floats (`p` for each t, the same
        bits, without its call: the step-by-step integrator asks for it several times a step)."""
        c, q0, rate_q = float(self.confining), float(q0), float(rate_q)
        if self.kind == "drained":
            return lambda t: c + (q0 + rate_q * t) / 3.0
        return lambda t: c + 0.0 * (q0 + rate_q * t)

    @property
    def dp_dq(self) -> float:
        return 1.0 / 3.0 if self.kind == "drained" else 0.0
