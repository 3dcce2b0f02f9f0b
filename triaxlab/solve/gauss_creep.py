"""Creep at constant q by vectorised quadrature: the solution at the cost of a few model evaluations.

At constant q and p' the rate law depends on the strain alone, γ̇ = f(γ), so
t(γ) = ∫ dγ / f. In u = ln|γ_eq − γ| the integrand e^u / |f| is smooth and bounded
(it tends to 1/k, k = |df/dγ| at γ_eq), so Gauss–Legendre panels integrate it
to the tolerance: each panel is computed with 8 and 16 nodes, and a panel whose two
sums differ by more than the tolerance is halved. Within 1e-7 of γ_eq the rate is
linear in the distance to rounding, and the tail t(u) is exact in closed form, so a
creep of 1 s and one of 1e8 s cost the same. The output times are inverted to
strains by Newton's method on t(u), with the exact quadrature of the part panel.

Many creeps (one per case of a batch, each with its own parameters, q and p') are
solved together: their panels are one flat list, each panel knowing its case, so
every step is one model evaluation for all of them. Each case takes exactly the
steps it would take alone (its panels are refined and its Newton iteration stops
by its own test).
"""

from __future__ import annotations

import math

import numpy as np

from ..laws import LAWS, ConstitutiveLaw
from ..model import ModelParameters, parameters_at
from .common import CHUNK, chunks

_X8, _W8 = np.polynomial.legendre.leggauss(8)
_X16, _W16 = np.polynomial.legendre.leggauss(16)
#: within this relative distance of γ_eq the rate is linear in the distance (the closed-form tail)
TAIL = 1e-7
MAX_LEVELS = 12


def _arr(x) -> np.ndarray:
    return np.atleast_1d(np.asarray(x, dtype=float))


def _sub(x, where):
    """x[where], where x is per element (an array) or the same for all (a scalar: one case alone)."""
    return x if np.ndim(x) == 0 else x[where]


class GaussCreep:
    """t(γ) and its inverse for a batch of creep stages (arrays indexed by case); `ok[k]` is False
    where the method does not apply to case k. Scalars make a batch of one."""

    def __init__(self, par: ModelParameters, q, p, gamma0, gamma_eq, rtol, law: ConstitutiveLaw = LAWS["unified"]):
        self.par, self.law = par, law
        self.q, self.p, self.gamma0, self.gamma_eq = _arr(q), _arr(p), _arr(gamma0), _arr(gamma_eq)
        n = self.q.size
        self.sign = np.where(self.gamma_eq > self.gamma0, 1.0, -1.0)
        self.evaluations = 0
        self.tol = np.maximum(np.broadcast_to(_arr(rtol), (n,)), 1e-14)
        with np.errstate(divide="ignore"):
            self.u0 = np.log(np.abs(self.gamma_eq - self.gamma0))
        self.u_tail = np.log(np.maximum(TAIL * np.abs(self.gamma_eq), 1e-300))
        if n == 1:  # the scalar form: the same equations, without numpy's cost per call
            self.k = np.array([abs(float(law.rate_jacobian(par, float(self.gamma_eq[0]), float(self.q[0]), float(self.p[0]))))])
        else:
            self.k = np.abs(np.asarray(law.rate_jacobian(par, self.gamma_eq, self.q, self.p), dtype=float))
        self.ok = (self.u_tail < self.u0) & (self.k > 0) & np.isfinite(self.k)
        # One case alone is looked up without per-element case indices (the same numbers, less work).
        self.single = n == 1
        self._panels()

    # --- the integrand and its panels ------------------------------------------------

    def _h(self, w: np.ndarray, owner: np.ndarray) -> np.ndarray:
        """dt/d(-u) = e^u / |f(γ(u))| at each w, for the case owner (broadcast against w)."""
        self.evaluations += 1
        gamma = self.gamma_eq[owner] - self.sign[owner] * np.exp(w)
        f = np.abs(self.law.rate_at_stress(parameters_at(self.par, owner), gamma, self.q[owner], self.p[owner]))
        return np.exp(w) / f

    def _sum(self, a: np.ndarray, b: np.ndarray, owner: np.ndarray, x: np.ndarray, w: np.ndarray) -> np.ndarray:
        """∫_b^a h (a > b) on each panel, all panels in one evaluation (in cache-sized pieces)."""
        out = np.empty(a.shape)
        for sl in chunks(a.size, CHUNK // x.size):
            half = 0.5 * (a[sl] - b[sl])
            nodes = (0.5 * (a[sl] + b[sl]))[:, None] + half[:, None] * x[None, :]
            out[sl] = half * (self._h(nodes, owner if np.ndim(owner) == 0 else owner[sl, None]) @ w)
        return out

    def _panels(self) -> None:
        if self.single:
            self._panels_of_one()
            return
        cases = np.nonzero(self.ok)[0]
        # Edges from u0 down to the tail, about one unit of u a panel to start with.
        a_parts, b_parts, o_parts = [], [], []
        for c in cases:
            n = max(4, int(math.ceil(self.u0[c] - self.u_tail[c])))
            edges = np.linspace(self.u0[c], self.u_tail[c], n + 1)
            a_parts.append(edges[:-1])
            b_parts.append(edges[1:])
            o_parts.append(np.full(n, c))
        empty = np.zeros(0)
        a = np.concatenate(a_parts) if a_parts else empty
        b = np.concatenate(b_parts) if b_parts else empty
        owner = np.concatenate(o_parts).astype(np.int64) if o_parts else np.zeros(0, np.int64)
        finished_a, finished_b, finished_o, finished_i = [], [], [], []
        for _ in range(MAX_LEVELS):
            if not a.size:
                break
            i8, i16 = self._sum(a, b, owner, _X8, _W8), self._sum(a, b, owner, _X16, _W16)
            broken = _per_case_any(~(np.isfinite(i16) & (i16 > 0)), owner, self.ok.size)
            self.ok[broken] = False
            total = _segment_cumsum(i16, owner)
            case_total = _segment_last(total, owner, self.ok.size)
            bad = np.abs(i16 - i8) > 0.1 * self.tol[owner] * np.maximum(total, case_total[owner] * 1e-300)
            needs = _per_case_any(bad, owner, self.ok.size) & self.ok
            done = ~needs[owner] & self.ok[owner]
            if done.all():
                finished_a.append(a), finished_b.append(b), finished_o.append(owner), finished_i.append(i16)
            else:
                finished_a.append(a[done]), finished_b.append(b[done]), finished_o.append(owner[done]), finished_i.append(i16[done])
            if not needs.any():
                break
            keep = needs[owner]
            a, b, owner, bad = a[keep], b[keep], owner[keep], bad[keep]
            # Halve the bad panels in place: each becomes (a, mid) and (mid, b), the order kept.
            mids = 0.5 * (a + b)
            count = 1 + bad.astype(np.int64)
            first = np.cumsum(count) - count
            new_a = np.repeat(a, count)
            new_b = np.repeat(b, count)
            new_b[first[bad]] = mids[bad]
            new_a[first[bad] + 1] = mids[bad]
            a, b, owner = new_a, new_b, np.repeat(owner, count)
        else:
            self.ok[np.unique(owner)] = False  # still not converged after the last level
        A, B, O, I = (np.concatenate(x) if x else np.zeros(0) for x in (finished_a, finished_b, finished_o, finished_i))
        if self.single and A.size:
            self._one_case(A, B, I)
            return
        O = O.astype(np.int64)
        if len(finished_o) > 1:
            order = np.argsort(O, kind="stable")
            A, B, O, I = A[order], B[order], O[order], I[order]
        # Per case: edges (its panels' upper edges, then its last lower edge), t at each edge, slopes there.
        counts = np.bincount(O, minlength=self.ok.size)
        panel_offsets = np.concatenate([[0], np.cumsum(counts)])
        self.edge_offsets = panel_offsets + np.arange(self.ok.size + 1)
        last = panel_offsets[1:] - 1
        has = counts > 0
        edges = np.empty(A.size + self.ok.size)
        cumulative = np.zeros(A.size + self.ok.size)
        edge_owner = np.repeat(np.arange(self.ok.size), counts + 1)
        panel_pos = np.arange(A.size) + O  # where each panel's upper edge goes
        edges[panel_pos] = A
        cumulative[panel_pos + 1] = _segment_cumsum(I, O)
        tail_pos = self.edge_offsets[1:] - 1
        edges[tail_pos[has]] = B[last[has]]
        edges[tail_pos[~has]] = np.nan
        cumulative[self.edge_offsets[:-1]] = 0.0
        self.edges, self.cumulative, self.edge_owner = edges, cumulative, edge_owner
        self.t_tail = np.where(has, cumulative[tail_pos], np.nan)
        self.slopes = np.full(edges.size, np.nan)
        valid = np.isfinite(edges)
        if np.any(valid):
            self.slopes[valid] = self._h(edges[valid], edge_owner[valid])  # dt/d(-u) at each edge, for starting guesses
        # Monotone keys that put every case's edges in one sorted array: case k's lie in [k, k + 1) spans.
        self._span = float(np.max((self.u0 - self.u_tail)[has])) + 2.0 if np.any(has) else 2.0
        self._u_keys = edge_owner * self._span + np.where(valid, self.u0[edge_owner] - np.nan_to_num(edges, nan=0.0), 0.0)

    def _panels_of_one(self) -> None:
        """_panels for one case: the same panels, halved by the same test, without per-panel case indices."""
        if not self.ok[0]:
            self._one_case(np.zeros(0), np.zeros(0), np.zeros(0))
            return
        u0, u_tail, tol = float(self.u0[0]), float(self.u_tail[0]), float(self.tol[0])
        edges = np.linspace(u0, u_tail, max(4, int(math.ceil(u0 - u_tail))) + 1)
        for _ in range(MAX_LEVELS):
            a, b = edges[:-1], edges[1:]
            i8, i16 = self._sum(a, b, 0, _X8, _W8), self._sum(a, b, 0, _X16, _W16)
            if not (np.all(np.isfinite(i16)) and np.all(i16 > 0)):
                self.ok[0] = False
                break
            total = np.cumsum(i16)
            bad = np.abs(i16 - i8) > 0.1 * tol * np.maximum(total, total[-1] * 1e-300)
            if not bad.any():
                self._one_case(a, b, i16)
                return
            edges = np.sort(np.concatenate([edges, 0.5 * (a[bad] + b[bad])]))[::-1]
        self.ok[0] = False
        self._one_case(np.zeros(0), np.zeros(0), np.zeros(0))

    def _one_case(self, A: np.ndarray, B: np.ndarray, I: np.ndarray) -> None:
        """The per-case tables of _panels for one case: its edges, t at each edge, slopes there."""
        if not A.size:  # the method does not apply: tables that say so
            self.edges, self.cumulative = np.full(1, np.nan), np.zeros(1)
            self.edge_owner, self.edge_offsets = np.zeros(1, np.int64), np.array([0, 1])
            self.t_tail, self.slopes, self._span, self._u_keys = np.full(1, np.nan), np.full(1, np.nan), 2.0, np.zeros(1)
            return
        self.edges = np.append(A, B[-1])
        self.cumulative = np.concatenate([[0.0], np.cumsum(I)])
        self.edge_owner = np.zeros(self.edges.size, np.int64)
        self.edge_offsets = np.array([0, self.edges.size])
        self.t_tail = self.cumulative[-1:]
        self.slopes = self._h(self.edges, 0)
        self._span = float(self.u0[0] - self.u_tail[0]) + 2.0
        self._u_keys = self.u0[0] - self.edges

    # --- t(u) and its inverse --------------------------------------------------------

    def _panel_of_u(self, u: np.ndarray, owner: np.ndarray) -> np.ndarray:
        """Index (into edges) of the upper edge of the panel holding u, for each u of case owner."""
        if self.single:
            return np.clip(np.searchsorted(-self.edges, -u, side="right") - 1, 0, self.edges.size - 2)
        mine = owner * self._span + (self.u0[owner] - u)
        i = np.searchsorted(self._u_keys, mine, side="right") - 1
        return np.clip(i, self.edge_offsets[owner], self.edge_offsets[owner + 1] - 2)

    def _owner(self, owner, shape):
        return 0 if self.single else (np.zeros(shape, np.int64) if owner is None else np.asarray(owner))

    def time_at_u(self, u, owner=None) -> np.ndarray:
        u = _arr(u)
        owner = self._owner(owner, u.shape)
        out = np.empty(u.shape)
        tail = u <= self.u_tail[owner]
        ot = _sub(owner, tail)
        out[tail] = self.t_tail[ot] + (self.u_tail[ot] - u[tail]) / self.k[ot]
        body = ~tail
        if np.any(body):
            ob = _sub(owner, body)
            i = self._panel_of_u(u[body], ob)
            out[body] = self.cumulative[i] + self._sum(self.edges[i], u[body], ob, _X16, _W16)
        return out

    def time(self, gamma: float, case: int = 0) -> float:
        """Time from the stage start at which case `case` reaches strain gamma."""
        u = math.log(abs(float(self.gamma_eq[case]) - gamma))
        return float(self.time_at_u(np.array([u]), np.array([case]))[0])

    def strain_at(self, times, owner=None) -> np.ndarray:
        """γ at each time (s since the stage start) of case owner, by Newton on t(u) = t."""
        times = _arr(times)
        owner = self._owner(owner, times.shape)
        u = np.empty(times.shape)
        tail = times >= self.t_tail[owner]
        ot = _sub(owner, tail)
        u[tail] = self.u_tail[ot] - self.k[ot] * (times[tail] - self.t_tail[ot])
        body = np.nonzero(~tail)[0]
        if body.size:
            tb, ob = times[body], _sub(owner, body)
            ub = self._guess(tb, ob)
            lo, hi = self.u_tail[ob], self.u0[ob]
            scale = 1e-6 * np.maximum(np.abs(self.gamma_eq[ob]), 1e-300)
            live = np.ones(body.size, bool)
            for _ in range(30):
                idx = np.nonzero(live)[0]
                if not idx.size:
                    break
                step = np.empty(idx.size)
                for sl in chunks(idx.size):
                    part = idx[sl]
                    step[sl] = (self.time_at_u(ub[part], _sub(ob, part)) - tb[part]) / self._h(ub[part], _sub(ob, part))
                ub[idx] = np.clip(ub[idx] + step, _sub(lo, idx), _sub(hi, idx))
                # A step in u moves the strain by e^u du. Newton converges quadratically, so once a step moves
                # it by under 1e-6 of γ_eq the strain left to correct is of order 1e-12 (and near γ_eq the
                # rate's own rounding limits u, not the strain). A case stops when all its samples have.
                small = np.exp(ub[idx]) * np.abs(step) <= _sub(scale, idx)
                if self.single:
                    if small.all():
                        break
                    continue
                unfinished = _per_case_any(~small, ob[idx], self.ok.size)
                live[idx] = unfinished[ob[idx]]
            u[body] = ub
        gamma = self.gamma_eq[owner] - self.sign[owner] * np.exp(u)
        start = times <= 0
        gamma[start] = self.gamma0[_sub(owner, start)]
        return gamma

    def _guess(self, t: np.ndarray, owner: np.ndarray) -> np.ndarray:
        """u at times t from the cubic Hermite of t(u) on each panel (edge values and slopes), no model calls."""
        if self.single:
            i = np.clip(np.searchsorted(self.cumulative, t, side="right") - 1, 0, self.edges.size - 2)
        else:
            total = np.nan_to_num(self.t_tail, nan=1.0)
            total = np.where(total > 0, total, 1.0)
            keys = self.edge_owner * 4.0 + self.cumulative / total[self.edge_owner]
            i = np.searchsorted(keys, owner * 4.0 + t / total[owner], side="right") - 1
            i = np.clip(i, self.edge_offsets[owner], self.edge_offsets[owner + 1] - 2)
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


def _per_case_any(flags: np.ndarray, owner: np.ndarray, n: int) -> np.ndarray:
    if n == 1:
        return np.array([bool(flags.any())])
    return np.bincount(owner[flags], minlength=n) > 0 if flags.size else np.zeros(n, bool)


def _segment_cumsum(values: np.ndarray, owner: np.ndarray) -> np.ndarray:
    """Running sums restarting at each case (values grouped by owner, in order), each case's
    sums exactly those of np.cumsum on its values alone (the rows of a padded table)."""
    if not values.size or owner[0] == owner[-1]:
        return np.cumsum(values)
    starts = np.concatenate([[True], owner[1:] != owner[:-1]])
    first = np.maximum.accumulate(np.where(starts, np.arange(values.size), 0))
    pos = np.arange(values.size) - first
    row = np.cumsum(starts) - 1
    table = np.zeros((int(row[-1]) + 1, int(pos.max()) + 1))
    table[row, pos] = values
    return np.cumsum(table, axis=1)[row, pos]


def _segment_last(values: np.ndarray, owner: np.ndarray, n: int) -> np.ndarray:
    """Each case's last value (0 for a case with none)."""
    out = np.zeros(n)
    if values.size and n == 1:
        out[0] = values[-1]
    elif values.size:
        ends = np.concatenate([owner[1:] != owner[:-1], [True]])
        out[owner[ends]] = values[ends]
    return out
