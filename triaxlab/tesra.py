"""The `tesra` law: the unified law's q^s, and a viscous stress that forgets (TESRA, viscous evanescent).

Sands such as Toyoura at 400 kPa show Temporary Effects of Strain Rate and
Acceleration: after a jump of rate, q rises at once and then returns to the curve
it would have followed. Following Di Benedetto, Tatsuoka and co-workers, the viscous
stress remembers each increment of the isotach viscous stress q^v_iso (the unified
law's q^v at the current rate and state) and forgets it over a decay strain gamma_d:

    q^v(gamma) = integral exp(-(s(gamma) - s(zeta)) / gamma_d) d q^v_iso(zeta),

with s the accumulated shear strain (|d gamma| summed, so unloading forgets as
loading does). Its internal state is what has been forgotten so far,
m = q^v - q^v_iso, which is continuous: a jump of rate at constant strain changes
q^v by exactly the change of q^v_iso, and

    dm/dt = -q^v |gamma_dot| / gamma_d = -(q - q^s) |gamma_dot| / gamma_d.

Under strain control q = q^s + q^v_iso(rate) + m; under stress control the rate is
the one at which q^v_iso carries q - q^s - m. Forgetting goes with strain, not time:
a creep comes to rest where q^v_iso = 0, with q = q^s + m (the viscous stress the
law still remembers). gamma_d -> infinity gives the unified law.
"""

from __future__ import annotations

import math

import numpy as np

from . import model, units
from .laws import RUNAWAY_R, Dataset, Parameter, StageStatus, UnifiedLaw, register_law
from .model import StressPath
from .units import pressure_text
from .solve.integrated import IntegratedLaw


@register_law
class TesraLaw(IntegratedLaw, UnifiedLaw):
    name = "tesra"
    version = "1"
    summary = "the unified law's q^s with a viscous stress that fades over a decay strain gamma_d (TESRA, viscous evanescent)"
    parameters = UnifiedLaw.parameters + ("gamma_d",)
    own_parameters = (
        Parameter("gamma_d", units.DIMENSIONLESS, "decay strain of the viscous stress's memory (a shear strain)", low=0.0, shown="%"),
    )
    datasets = UnifiedLaw.datasets + (Dataset("isotach_viscous_stress", "Pa", "isotach viscous stress q^v_iso: the unified law's q^v at the current rate"),)
    state = (Dataset("viscous_memory", "Pa", "q^v - q^v_iso: the viscous stress forgotten so far "),)

    def stress_with_state(self, par, path, gamma, rate, state):
        m = state[0]
        # q - m is the unified law's q on the path shifted by m: p' = c + dp/dq (q' + m).
        shifted = StressPath(path.kind, path.confining + path.dp_dq * m)
        if np.ndim(gamma) == 0:
            return float(model.stress_at_rate(par, shifted, np.array([gamma]), rate)[0]) + float(m)
        return model.stress_at_rate(par, shifted, np.asarray(gamma, dtype=float), rate) + m

    def rate_with_state(self, par, gamma, q, p, state):
        r = model.rate_from_stress(par, gamma, q - state[0], p)
        return float(r) if np.ndim(r) == 0 else r

    def state_rate(self, par, gamma, rate, q, p, state):
        qs = model.quasi_static_stress(par, gamma, p)
        return np.array([-(q - qs) * np.abs(rate) / par.gamma_d])

    def stress_carried(self, par, state):
        return float(state[0])

    def limit_margin(self, par, gamma, q, p, state):
        r, qs = model.stress_fraction(par, gamma, q - float(state[0]), p)
        # Past zero at the runaway (|r| -> 1), and where mu_m reaches mu1 (no rate carries any q^v there).
        reach = (abs(float(qs)) - model.SQRT3 * par.mu1 * p) / (model.SQRT3 * par.mu1 * p)
        return max(abs(float(r)) - RUNAWAY_R, reach) if math.isfinite(float(r)) else 1.0

    def limit_with_state(self, par, gamma, q, p, state):
        m = float(state[0])
        found = self.limit_at(par, gamma, q - m, p)
        if found is None and self.limit_margin(par, gamma, q, p, state) >= -1e-9:
            # On the limit itself (where the solver located it), to rounding: which of the two it is.
            qs = float(model.quasi_static_stress(par, gamma, p))
            if abs(qs) >= model.SQRT3 * par.mu1 * p * (1 - 1e-9):
                found = (StageStatus.MODEL_LIMIT, f"model limit: mu_m = {abs(qs) / (model.SQRT3 * p):.4g} reaches mu1 = {par.mu1:.4g}")
            else:
                found = (StageStatus.RUNAWAY, self.runaway_reason(par, q - m, qs, p))
        if found is None:
            return None
        # The law's limits are those of the unified law at q - m: say what the memory carries.
        status, reason = found
        return status, f"{reason} (tesra: q - m with the remembered viscous stress m = {pressure_text(m)}, at the held q = {pressure_text(q)})"

    def derived(self, par, gamma, rate, p, q, state):
        qs = model.quasi_static_stress(par, gamma, p)
        iso = model.viscous_stress(par, gamma, rate, p, qs)
        return {"quasi_static_stress": qs, "viscous_stress": q - qs, "isotach_viscous_stress": iso, "inertial_number": model.inertial_number(par, rate, p)}

    def regime_note(self, max_inertial_ratio, max_viscous_share):
        return f"I/I0 up to {max_inertial_ratio:.3g}, q^v up to {max_viscous_share * 100:.3g} % of the stage's largest q (it fades over gamma_d)"
