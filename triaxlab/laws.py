"""Constitutive laws: what the solvers ask of a law, and the two laws a protocol can name.

A solver never reads a law's equations or parameters directly: it asks the law
for the stress at a strain and rate, the rate at a stress, their derivatives,
and the law's own limits with their reasons. `model: {law: ...}` picks the law
(`viscous: false` is another spelling of rate_independent), and results record
which one ran.
"""

from __future__ import annotations

import math
from enum import StrEnum
from typing import ClassVar

import numpy as np

from . import model
from .arrays import one_value
from .model import SQRT3, ModelParameters, ScalarRateLaw, StressPath
from .units import pressure_text

#: the stress fraction |r| = I/(I0 + I) at which a stress-controlled state counts as running away
RUNAWAY_R = model.RUNAWAY_R
RUNAWAY_REASON = "runaway: mu reached mu1"


class StageStatus(StrEnum):
    """How a stage ended. Anything but OK stops the run after the stage (its results are kept)."""

    OK = "ok"  # its own end: a duration or an until condition
    RUNAWAY = "runaway"  # the flow became collisional (mu reached mu1), or flowed backwards
    MODEL_LIMIT = "model_limit"  # the law has no state there (mu_m at mu1, q above M p', a solver failure)
    LIMIT = "limit"  # a bound of the run: the axial strain limit, or a horizon without the stage's condition
    UNREACHABLE = "unreachable"  # its condition cannot be met from where the earlier stages left it


class ConstitutiveLaw:
    """The questions every solver may ask of a law. Arrays broadcast; `par` may be stacked over cases."""

    name: ClassVar[str]
    #: whether the strain rate matters: a rate-independent law reaches each state at once
    rate_dependent: ClassVar[bool]
    #: the material parameters (ModelParameters fields) the law reads
    parameters: ClassVar[tuple[str, ...]]

    def quasi_static_stress(self, par: ModelParameters, gamma, p):
        """q^s: the rate-independent part of q at strain gamma and p'."""
        return model.quasi_static_stress(par, gamma, p)

    def quasi_static_turns(self, par: ModelParameters, p) -> np.ndarray | tuple[float, ...] | None:
        """Where |q^s| turns at p': the |gamma| > 0 at which it changes from rising to falling or back,
        (..., 2) ascending and NaN-padded (a tuple of floats for one float p'); None where the law does
        not know (the first crossing of a q is then looked for on a fine grid)."""
        if type(self).quasi_static_stress is ConstitutiveLaw.quasi_static_stress:  # the model's q^s
            return model.quasi_static_turns(par, p)
        return None

    def quasi_static_stress_and_slope(self, par: ModelParameters, gamma, p):
        """(q^s, d q^s / d gamma at fixed p'), for Newton's method wherever quasi_static_turns is known: the
        model's in closed form; a law with a q^s of its own that gives its turns gets a central difference."""
        if type(self).quasi_static_stress is ConstitutiveLaw.quasi_static_stress:
            return model.quasi_static_stress_and_slope(par, gamma, p)
        h = 1e-7 * (np.abs(gamma) + 1e-9)
        qs = self.quasi_static_stress(par, gamma, p)
        return qs, (self.quasi_static_stress(par, gamma + h, p) - self.quasi_static_stress(par, gamma - h, p)) / (2.0 * h)

    def viscous_stress(self, par: ModelParameters, gamma, rate, p, qs=None):
        """q^v: the part of q carried by the strain rate."""
        raise NotImplementedError

    def stress_at_rate(self, par: ModelParameters, path: StressPath, gamma, rate, q_guess=None):
        """q at a strain and strain rate on the path (strain control; p' may follow q)."""
        return model.stress_at_rate(par, path, gamma, rate, q_guess=q_guess)

    def rate_at_stress(self, par: ModelParameters, gamma, q, p):
        """The strain rate at which q is carried at strain gamma (stress control); NaN where none exists."""
        raise NotImplementedError

    def rate_jacobian(self, par: ModelParameters, gamma, q, p):
        """d rate / d gamma at fixed q and p'."""
        raise NotImplementedError

    def scalar(self, par: ModelParameters) -> ScalarRateLaw:
        """rate_at_stress and rate_jacobian for one float state, for the step-by-step integrator."""
        raise NotImplementedError

    def rate_near_rest(self, par: ModelParameters, q, p, gamma0, gamma_eq, direction):
        """Creep's rate at held q and p' against the distance d > 0 from rest, gamma = gamma_eq -
        direction * d: a callable (d, owner) -> rate, per case (owner picks each d's case). A callable
        that keeps full precision next to rest may say so, per case, as its `exact` attribute (the
        quadrature's panels grow wider there); this one, a difference at gamma, does not."""
        if np.size(q) == 1:
            return lambda d, owner: self.rate_at_stress(par, gamma_eq - direction * d, q, p)
        gamma_eq, direction, q, p = (np.asarray(x) for x in (gamma_eq, direction, q, p))
        return lambda d, owner: self.rate_at_stress(model.parameters_at(par, owner), gamma_eq[owner] - direction[owner] * d, q[owner], p[owner])

    def limit_at(self, par: ModelParameters, gamma: float, q: float, p: float) -> tuple[StageStatus, str] | None:
        """Why the law has no state (or no steady one) at this stress, as (status, reason); None where it has."""
        raise NotImplementedError

    def stress_ratio_limit(self, par: ModelParameters) -> float:
        """The largest q/p' the law carries at all (beyond it, no state exists)."""
        raise NotImplementedError

    def limited(self, par: ModelParameters, gamma: np.ndarray, q: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Where limit_at may find a limit, for many states at once (limit_at then says which, and why)."""
        raise NotImplementedError

    def failure_at(self, par: ModelParameters, gamma: float, q: float, p: float) -> tuple[StageStatus, str] | None:
        """Why an integration that stopped here failed, where the law knows (its limits near this state)."""
        return None


class UnifiedLaw(ConstitutiveLaw):
    """The paper's law: q = q^s (Oztoprak-Bolton) + q^v (mu(I) rheology through the inertial number)."""

    name = "unified"
    rate_dependent = True
    parameters = ("void_ratio", "d50", "particle_density", "M", "A0", "gamma_r1", "gamma_r2", "m0", "m1", "p_ref", "mu1", "I0")

    def viscous_stress(self, par, gamma, rate, p, qs=None):
        return model.viscous_stress(par, gamma, rate, p, qs)

    def rate_at_stress(self, par, gamma, q, p):
        return model.rate_from_stress(par, gamma, q, p)

    def rate_jacobian(self, par, gamma, q, p):
        return model.rate_jacobian(par, gamma, q, p)

    def scalar(self, par):
        return ScalarRateLaw(par)

    def rate_near_rest(self, par, q, p, gamma0, gamma_eq, direction):
        return model.RestDistanceRate(par, q, p, gamma0, gamma_eq, direction)

    def limit_at(self, par, gamma, q, p):
        r, qs = model.stress_fraction(par, gamma, q, p)
        if SQRT3 * par.mu1 * p <= abs(qs) and q != qs:
            return (
                StageStatus.MODEL_LIMIT,
                f"model limit: mu_m = {abs(qs) / (SQRT3 * p):.4g} is at or above mu1 = {par.mu1:.4g}; "
                "the rate inverse has no physical solution under stress control",
            )
        if abs(r) >= RUNAWAY_R:
            return StageStatus.RUNAWAY, self.runaway_reason(par, q, qs, p)
        return None

    def stress_ratio_limit(self, par):
        return SQRT3 * par.mu1  # mu = mu1: the collisional limit

    def limited(self, par, gamma, q, p):
        if np.size(q) == 1 and not par.varying:  # one state, in floats (numpy's cost per call is most of it)
            g, qf, pf = (one_value(x) for x in (gamma, q, p))
            qs = float(model.quasi_static_stress(par, g, pf))
            capacity = SQRT3 * par.mu1 * pf - abs(qs)
            if capacity == 0.0:  # as for arrays: r is infinite (flagged) unless q = q^s (r is NaN)
                return np.array([qf != qs])
            r = (qf - qs) / capacity
            return np.array([(SQRT3 * par.mu1 * pf <= abs(qs) * (1 + 1e-12) and qf != qs) or abs(r) >= RUNAWAY_R * (1 - 1e-12)])
        with np.errstate(divide="ignore", invalid="ignore"):  # no capacity left: r is inf, and flagged
            r, qs = model.stress_fraction(par, gamma, q, p)
        # A margin of rounding either way: limit_at decides each flagged state alone.
        return ((SQRT3 * par.mu1 * p <= np.abs(qs) * (1 + 1e-12)) & (q != qs)) | (np.abs(r) >= RUNAWAY_R * (1 - 1e-12))

    def failure_at(self, par, gamma, q, p):
        # Steps fail where trial stages leave the law's domain: next to mu1 that is the runaway,
        # next to mu_m = mu1 (mu1 < mu_s) it is the end of the law's validity.
        r, qs = model.stress_fraction(par, gamma, q, p)
        mu_m = abs(qs) / (SQRT3 * p)
        if abs(r) > 0.99 and SQRT3 * par.mu1 * p > abs(qs):
            return StageStatus.RUNAWAY, self.runaway_reason(par, q, qs, p)
        if mu_m > par.mu1 * (1 - 1e-3):
            return (
                StageStatus.MODEL_LIMIT,
                f"model limit: mu_m = {mu_m:.4g} is at or above mu1 = {par.mu1:.4g} (below mu_s = {par.mu_s:.4g}) "
                f"at q = {pressure_text(q)}; the rate inverse has no physical solution under stress control",
            )
        return None

    def runaway_reason(self, par: ModelParameters, q: float, qs: float, p: float) -> str:
        """Why a stress-controlled state ran away: forward flow at mu1, or backward flow on unloading."""
        if abs(q) < abs(qs) and (q - qs) * qs < 0 and SQRT3 * par.mu1 * p > abs(qs):
            # Unloading: the viscous part would have to carry q^s - q backwards. (With mu_m past mu1 the viscous
            # stress opposes the rate, so q below q^s is forward flow: that is not a backward runaway.)
            return (
                f"runaway: backward flow at q = {pressure_text(q)}: q^s - q = {pressure_text(qs - q)} reaches the viscous "
                f"capacity sqrt(3) p' (mu1 - mu_m) = {pressure_text(SQRT3 * par.mu1 * p - abs(qs))}"
            )
        mu = q / (SQRT3 * p)
        return f"{RUNAWAY_REASON} at q = {pressure_text(q)} (mu = {abs(mu):.4g}, mu1 = {par.mu1:.4g})"


class RateIndependentLaw(ConstitutiveLaw):
    """The quasi-static part alone: q = q^s, reached at once whatever the rate (the law of `viscous: false`)."""

    name = "rate_independent"
    rate_dependent = False
    parameters = ("void_ratio", "M", "A0", "gamma_r1", "gamma_r2", "m0", "m1", "p_ref")

    def viscous_stress(self, par, gamma, rate, p, qs=None):
        return 0.0 * rate

    def limit_at(self, par, gamma, q, p):
        if par.cap_quasi_static and abs(q) > par.M * p:
            return StageStatus.MODEL_LIMIT, f"model limit: q = {pressure_text(q)} exceeds the quasi-static capacity M p' = {pressure_text(par.M * p)}"
        return None

    def stress_ratio_limit(self, par):
        return par.M if par.cap_quasi_static else math.inf

    def limited(self, par, gamma, q, p):
        return (np.abs(q) > par.M * p * (1 - 1e-12)) if par.cap_quasi_static else np.zeros(np.shape(q), dtype=bool)

    def _no_rate(self):
        raise TypeError("the rate-independent law reaches each state at once: it has no strain rate at a stress")

    def rate_at_stress(self, par, gamma, q, p):
        self._no_rate()

    def rate_jacobian(self, par, gamma, q, p):
        self._no_rate()

    def scalar(self, par):
        self._no_rate()


#: the laws a protocol can name (model.law)
LAWS: dict[str, ConstitutiveLaw] = {law.name: law for law in (UnifiedLaw(), RateIndependentLaw())}


def law_of(viscous: bool) -> ConstitutiveLaw:
    """The law a ModelParameters' switch stands for."""
    return LAWS["unified"] if viscous else LAWS["rate_independent"]
