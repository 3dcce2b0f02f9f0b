"""The exact solution of creep at constant q: t(gamma) = integral of dgamma / f(gamma).

At constant q (and so constant p') the rate equation is autonomous, so time is a
quadrature over strain. Written in u = ln(gamma_eq - gamma), the integrand stays
finite up to the quasi-static state gamma_eq. This is the yardstick for the
step-controlled solver and the `reference` accuracy preset.
"""

from __future__ import annotations

import math

import numpy as np

from ..laws import LAWS, ConstitutiveLaw
from ..sampling import SampleClock
from .common import StageOutput, condition, creep_ends
from .equilibrium import GAMMA_LIMIT, equilibrium_strain
from .roots import illinois


class CreepQuadrature:
    """t(gamma) and its inverse for creep from gamma0 at fixed q, p towards gamma_eq."""

    def __init__(self, par, q: float, p: float, gamma0: float, gamma_eq: float, epsrel: float = 1e-13, law: ConstitutiveLaw = LAWS["unified"]):
        self.par, self.q, self.p, self.law = par, q, p, law
        self.gamma0, self.gamma_eq = gamma0, gamma_eq
        self.sign = 1.0 if gamma_eq > gamma0 else -1.0
        self.epsrel = epsrel
        self.slope_eq = abs(float(law.rate_jacobian(par, gamma_eq, q, p)))
        # The rate against the distance from rest, as the law gives it: where it keeps its precision next
        # to rest, q - q^s is not the noise of a difference there, which quad could not integrate to epsrel.
        near_rest = law.rate_near_rest(par, q, p, gamma0, gamma_eq, self.sign)
        self.rate_at_distance = near_rest if bool(getattr(near_rest, "exact", False)) else None
        #: below this u the integrand is the linear limit's constant (_integrand), with a hair's margin
        self.u_linear = math.log(max(1e-9 * abs(gamma_eq), 1e-300)) - 1e-9

    def rate(self, gamma: float) -> float:
        return float(self.law.rate_at_stress(self.par, gamma, self.q, self.p))

    def _integrand(self, u: float) -> float:
        dist = math.exp(u)
        if dist < 1e-9 * abs(self.gamma_eq) or dist < 1e-300:
            # Within rounding of gamma_eq, q - q^s is noise: the linear limit of the rate takes over.
            return 1.0 / self.slope_eq
        if self.rate_at_distance is None:  # (a rate taken at gamma: the plain form is as good, and cheaper)
            return dist / abs(self.rate(self.gamma_eq - self.sign * dist))
        return dist / abs(float(self.rate_at_distance(np.array([dist]), 0)[0]))

    def _u(self, gamma: float) -> float:
        return math.log(abs(self.gamma_eq - gamma))

    def time(self, gamma: float) -> float:
        """Time to creep from gamma0 to gamma."""
        return self._between_u(self._u(gamma), self._u(self.gamma0))

    def strain_at(self, times: np.ndarray) -> np.ndarray:
        """gamma(t) for increasing times, each by a bracketed root of t(u) - T in u."""
        out = np.empty(len(times))
        u_prev, t_prev = self._u(self.gamma0), 0.0
        for i, T in enumerate(times):
            if u_prev < self.u_linear:
                # From here on t(u) is linear in u (the integrand is constant): every later sample in closed form.
                out[i:] = self.gamma_eq - self.sign * np.exp(u_prev - (np.asarray(times[i:], dtype=float) - t_prev) / self._integrand(u_prev))
                return out
            if T > t_prev:
                fn = lambda u: t_prev + self._between_u(u, u_prev) - T  # noqa: E731
                u_lo = u_prev - 1.0
                f_lo = fn(u_lo)
                while f_lo < 0:
                    u_lo -= 4.0
                    f_lo = fn(u_lo)
                u_prev = illinois(fn, u_lo, u_prev, f_lo, t_prev - T, xtol=1e-15)
                t_prev = T
            out[i] = self.gamma_eq - self.sign * math.exp(u_prev)
        return out

    def _between_u(self, u_a: float, u_b: float) -> float:
        import warnings

        from scipy.integrate import IntegrationWarning, quad

        with warnings.catch_warnings():
            # At epsrel near rounding quad may report that it cannot do better: that is the floor sought.
            warnings.simplefilter("ignore", IntegrationWarning)
            value, _ = quad(self._integrand, u_a, u_b, epsabs=0.0, epsrel=self.epsrel, limit=200)
        return value

#: strains between the start and rest where the law's limits are looked for before the quadrature takes the creep
LIMIT_PROBES = 512


def _limit_on_the_way(ctx, g0: float, g_eq: float, q: float, p: float) -> bool:
    """Whether a state between the start and rest lies at one of the law's limits (a runaway forwards or
    backwards, mu_m at mu1): there the quadrature would integrate through what every other route stops at.
    Rest itself is left out (its rate is 0), and the probes cluster next to the start, where limits lie."""
    u = np.linspace(0.0, 1.0, LIMIT_PROBES, endpoint=False) ** 2
    gammas = g0 + (g_eq - g0) * u
    return bool(np.any(ctx.law.limited(ctx.par, gammas, np.full(gammas.size, q), np.full(gammas.size, p))))


def creep_reference(ctx, stage, state, q: float, p: float, t_cap: float):
    """The reference solution of a creep stage, or None where the quadrature does not apply."""
    gamma_eq = equilibrium_strain(ctx, state.gamma, q, p)
    if gamma_eq is None or gamma_eq == state.gamma or abs(gamma_eq) >= GAMMA_LIMIT:
        return None  # (a creep that settles past the strain limit stops at it: stepped, with its event)
    if _limit_on_the_way(ctx, state.gamma, gamma_eq, q, p):
        return None  # a runaway (or the end of the law's domain) before rest: stepped, which meets it with its reason
    quad = CreepQuadrature(ctx.par, q, p, state.gamma, gamma_eq, law=ctx.law)

    def rate_falls_to(below: float) -> float:
        g0, ge = state.gamma, gamma_eq
        fn = lambda g: abs(quad.rate(g)) - below  # noqa: E731
        return quad.time(illinois(fn, g0, ge - (ge - g0) * 1e-15, fn(g0), -below, xtol=1e-15))

    ends = creep_ends(stage, t_cap, state.gamma, gamma_eq, quad.time, rate_falls_to)
    if condition(stage, "strain_rate_above") is not None or not ends:
        return None
    t_end, reason = min(ends)
    clock = SampleClock(first=min(1e-3 * t_end, 1.0), per_decade=ctx.output.points_per_decade, max_dt=ctx.output.max_interval or math.inf, max_samples=ctx.output.max_samples)
    times = clock.to_end(t_end)
    gamma = quad.strain_at(times)
    qv = np.full(times.size, q)
    rate = ctx.law.rate_at_stress(ctx.par, gamma, qv, np.full(times.size, p))
    return StageOutput(times, gamma, qv, rate, reason)
