"""Creep at constant q by vectorised quadrature: the solution at the cost of a few model evaluations.

At constant q and p' the rate law depends on the strain alone, γ̇ = f(γ), so
t(γ) = ∫ dγ / f. In u = ln|γ_eq − γ| the integrand e^u / |f| is smooth and bounded
(it tends to 1/k, k = |df/dγ| at γ_eq), so Gauss–Legendre panels integrate it
to the tolerance: each panel is computed with 8 and 16 nodes, and a panel whose two
sums differ by more than the tolerance is halved. Within 1e-7 of γ_eq the rate is
linear in the distance to rounding, and the tail t(u) is exact in closed form, so a
creep of 1 s and one of 1e8 s cost the same. The output times are inverted to
strains by Newton's method on t(u), with the exact quadrature of the part panel.
"""

from __future__ import annotations

import math

import numpy as np

from ..model import rate_from_stress, rate_jacobian

_X8, _W8 = np.polynomial.legendre.leggauss(8)
_X16, _W16 = np.polynomial.legendre.leggauss(16)
#: within this relative distance of γ_eq the rate is linear in the distance (the closed-form tail)
TAIL = 1e-7
MAX_LEVELS = 12


class GaussCreep:
    """t(γ) and its inverse for one creep stage; `ok` is False where the method does not apply."""

    def __init__(self, par, q: float, p: float, gamma0: float, gamma_eq: float, rtol: float):
        self.par, self.q, self.p = par, q, p
        self.gamma0, self.gamma_eq = gamma0, gamma_eq
        self.sign = 1.0 if gamma_eq > gamma0 else -1.0
        self.evaluations = 0
        self.tol = max(rtol, 1e-14)
        self.u0 = math.log(abs(gamma_eq - gamma0))
        self.u_tail = math.log(max(TAIL * abs(gamma_eq), 1e-300))
        self.k = abs(float(rate_jacobian(par, gamma_eq, q, p)))
        self.ok = self.u_tail < self.u0 and self.k > 0 and math.isfinite(self.k)
        if self.ok:
            self._panels()

    def _h(self, w: np.ndarray) -> np.ndarray:
        """dt/d(-u) = e^u / |f(γ(u))|."""
        self.evaluations += 1
        gamma = self.gamma_eq - self.sign * np.exp(w)
        f = np.abs(rate_from_stress(self.par, gamma, np.full(w.shape, self.q), np.full(w.shape, self.p)))
        return np.exp(w) / f

    def _panels(self) -> None:
        # Edges from u0 down to the tail, about one unit of u a panel to start with.
        n = max(4, int(math.ceil(self.u0 - self.u_tail)))
        edges = np.linspace(self.u0, self.u_tail, n + 1)
        for _ in range(MAX_LEVELS):
            a, b = edges[:-1], edges[1:]
            i8, i16 = self._sum(a, b, _X8, _W8), self._sum(a, b, _X16, _W16)
            if not (np.all(np.isfinite(i16)) and np.all(i16 > 0)):
                self.ok = False
                return
            total = np.cumsum(i16)
            bad = np.abs(i16 - i8) > 0.1 * self.tol * np.maximum(total, total[-1] * 1e-300)
            if not np.any(bad):
                break
            mids = 0.5 * (a[bad] + b[bad])
            edges = np.sort(np.concatenate([edges, mids]))[::-1]
        else:
            self.ok = False
            return
        self.edges = edges
        self.cumulative = np.concatenate([[0.0], np.cumsum(i16)])  # t at each edge
        self.slopes = self._h(edges)  # dt/d(-u) at each edge, for the starting guesses of the inversion

    def _sum(self, a: np.ndarray, b: np.ndarray, x: np.ndarray, w: np.ndarray) -> np.ndarray:
        """∫_b^a h (a > b) on each panel, all panels in one evaluation."""
        half = 0.5 * (a - b)
        nodes = (0.5 * (a + b))[:, None] + half[:, None] * x[None, :]
        return half * (self._h(nodes) @ w)

    # --- t(u) and its inverse --------------------------------------------------------

    @property
    def t_tail(self) -> float:
        return float(self.cumulative[-1])

    def time_at_u(self, u: np.ndarray) -> np.ndarray:
        u = np.atleast_1d(np.asarray(u, dtype=float))
        out = np.empty(u.shape)
        tail = u <= self.u_tail
        out[tail] = self.t_tail + (self.u_tail - u[tail]) / self.k
        body = ~tail
        if np.any(body):
            # The panel each u lies in (edges decrease), then the part of it from its upper edge.
            i = np.clip(np.searchsorted(-self.edges, -u[body], side="right") - 1, 0, self.edges.size - 2)
            upper = self.edges[i]
            out[body] = self.cumulative[i] + self._sum(upper, u[body], _X16, _W16)
        return out

    def time(self, gamma: float) -> float:
        return float(self.time_at_u(np.array([math.log(abs(self.gamma_eq - gamma))]))[0])

    def strain_at(self, times: np.ndarray) -> np.ndarray:
        """γ at each time (s since the stage start), by Newton on t(u) = t."""
        times = np.asarray(times, dtype=float)
        u = np.empty(times.shape)
        tail = times >= self.t_tail
        u[tail] = self.u_tail - self.k * (times[tail] - self.t_tail)
        body = ~tail
        if np.any(body):
            tb = times[body]
            ub = self._guess(tb)
            for _ in range(30):
                step = (self.time_at_u(ub) - tb) / self._h(ub)
                ub = np.clip(ub + step, self.u_tail, self.u0)
                # A step in u moves the strain by e^u du. Newton converges quadratically, so once a step moves
                # it by under 1e-6 of γ_eq the strain left to correct is of order 1e-12 (and near γ_eq the
                # rate's own rounding limits u, not the strain).
                if np.all(np.exp(ub) * np.abs(step) <= 1e-6 * max(abs(self.gamma_eq), 1e-300)):
                    break
            u[body] = ub
        gamma = self.gamma_eq - self.sign * np.exp(u)
        gamma[times <= 0] = self.gamma0
        return gamma

    def _guess(self, t: np.ndarray) -> np.ndarray:
        """u at times t from the cubic Hermite of t(u) on each panel (edge values and slopes), no model calls."""
        i = np.clip(np.searchsorted(self.cumulative, t, side="right") - 1, 0, self.edges.size - 2)
        a, b = self.edges[i], self.edges[i + 1]
        ta, tb_ = self.cumulative[i], self.cumulative[i + 1]
        w = a - b  # panel width in -u
        # t(s) on s in [0, 1] from edge a (s = 0) to edge b (s = 1), slopes dt/ds = h * w
        ma, mb = self.slopes[i] * w, self.slopes[i + 1] * w
        s = np.clip((t - ta) / np.where(tb_ > ta, tb_ - ta, 1.0), 0.0, 1.0)
        for _ in range(4):
            h00, h10, h01, h11 = (1 + 2 * s) * (1 - s) ** 2, s * (1 - s) ** 2, s * s * (3 - 2 * s), s * s * (s - 1)
            value = h00 * ta + h10 * ma + h01 * tb_ + h11 * mb
            d = (6 * s * s - 6 * s) * ta + (3 * s * s - 4 * s + 1) * ma + (6 * s - 6 * s * s) * tb_ + (3 * s * s - 2 * s) * mb
            s = np.clip(s - (value - t) / np.where(d > 0, d, 1.0), 0.0, 1.0)
        return a - s * w
