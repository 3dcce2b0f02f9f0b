"""Creep at constant q by vectorised quadrature: the solution at the cost of a few model evaluations.

At constant q and p' the rate law depends on the strain alone, γ̇ = f(γ), so
t(γ) = ∫ dγ / f. In u = ln|γ_eq − γ| the integrand e^u / |f| is smooth and bounded
(it tends to 1/k, k = |df/dγ| at γ_eq), so Gauss–Legendre panels integrate it
to the tolerance: each panel is computed with 8 and 16 nodes (one evaluation), and a
panel whose two sums differ by more than the tolerance (at most 1e-9) is halved. The
law gives the rate against the distance from rest (`rate_near_rest`), free of the
rounding of q - q^s next to γ_eq. Within 1e-7 of γ_eq the rate is linear in the
distance to rounding, and the tail t(u) is exact in closed form, so a creep of 1 s
and one of 1e8 s cost the same.

The output times are inverted to strains without evaluating the model again: on
each panel t(u) is the antiderivative of the polynomial through h at its 16 nodes
(whose value at the panel's end is its 16-node sum), tabled at its nodes, and
Newton's method solves t(u) = t on it. The tolerance cap keeps that polynomial as
accurate inside a panel as the panel's sum is.

Many creeps (one per case of a batch, each with its own parameters, q and p') are
solved together: their panels are one flat list, each panel knowing its case, so
every step is one model evaluation for all of them. Each case takes exactly the
steps it would take alone (its panels are refined and its Newton iteration stops
by its own test).
"""

from __future__ import annotations

import math

import numpy as np

from .. import kernels
from ..laws import LAWS, ConstitutiveLaw
from ..arrays import one_value, ragged_arange
from ..parameters import ModelParameters
from .common import CHUNK, chunks

_X8, _W8 = np.polynomial.legendre.leggauss(8)
_X16, _W16 = np.polynomial.legendre.leggauss(16)
#: within this relative distance of γ_eq the rate is linear in the distance (the closed-form tail)
TAIL = 1e-7
MAX_LEVELS = 12
#: the first panels' width in u: one unit, where 16 nodes meet the panels' tolerance at the first level
#: even where the rate is the direct difference q - q^s (a law's own rate, or a creep on the cap), whose
#: rounding next to rest wider panels' 8-node test would take for an error and halve
PANEL_WIDTH = 1.0
#: ... growing to four past the first panel where the rate keeps its precision next to rest (the law's rate
#: says so: `exact`), and the integrand is smooth in u: fewer than half the nodes, the same samples to rounding
PRECISE_PANEL_WIDTH = 4.0
#: the panels' tolerance at most: the polynomial inside a panel is then as accurate as the preset's tightest
PANEL_RTOL = 1e-9


def _arr(x) -> np.ndarray:
    if isinstance(x, float):  # one case alone (a float, or numpy's float64): the same array, quicker
        return np.array([x])
    return np.atleast_1d(np.asarray(x, dtype=float))


def _is_one(x) -> bool:
    return isinstance(x, float) or np.size(x) == 1


def _sub(x, where):
    """x[where], where x is per element (an array) or the same for all (a scalar: one case alone)."""
    return x if np.ndim(x) == 0 else x[where]


class GaussCreep:
    """t(γ) and its inverse for a batch of creep stages (arrays indexed by case); `ok[k]` is False
    where the method does not apply to case k. Scalars make a batch of one."""

    def __init__(self, par: ModelParameters, q, p, gamma0, gamma_eq, rtol, law: ConstitutiveLaw = LAWS["unified"]):
        self.par, self.law = par, law
        self.evaluations = 0
        if _is_one(q) and _is_one(rtol) and not par.varying:
            self._state_of_one(one_value(q), one_value(p), one_value(gamma0), one_value(gamma_eq), one_value(rtol))
            self.single = True
            self._compiled_form()
            self._panels()
            return
        self.q, self.p, self.gamma0, self.gamma_eq = _arr(q), _arr(p), _arr(gamma0), _arr(gamma_eq)
        n = self.q.size
        self.sign = np.where(self.gamma_eq > self.gamma0, 1.0, -1.0)
        self.tol = np.minimum(np.maximum(_arr(rtol), 1e-14), PANEL_RTOL) * (1.0 if n == 1 else np.ones(n))
        start_distance = np.abs(self.gamma_eq - self.gamma0)
        self.u0 = np.log(start_distance, out=np.full(n, -np.inf), where=start_distance > 0)
        self.u_tail = np.log(np.maximum(TAIL * np.abs(self.gamma_eq), 1e-300))
        self.k = np.abs(np.asarray(law.rate_jacobian(par, self.gamma_eq, self.q, self.p), dtype=float))
        self.ok = (self.u_tail < self.u0) & (self.k > 0) & np.isfinite(self.k)
        self.rate = law.rate_near_rest(par, self.q, self.p, self.gamma0, self.gamma_eq, self.sign)
        self.single = False
        self._compiled_form()
        self._panels()

    def _compiled_form(self) -> None:
        """The compiled kernels, where they run and the law's rate has a compiled form: its constants a row per
        case (`_kernel`) and the cases it covers (`_compiled`), which then take the kernels' steps, alone or
        among many (the same bits); the other cases take numpy's."""
        self._rate_constants, self._compiled = None, np.zeros(self.ok.shape, bool)
        constants = getattr(self.rate, "kernel_constants", None)
        if constants is None or not kernels.compiled():
            return
        rows, covered = constants()
        if covered.any():
            self._rate_constants, self._compiled = rows, covered

    def _state_of_one(self, q: float, p: float, gamma0: float, gamma_eq: float, rtol: float) -> None:
        """__init__'s state for one case, in floats (the same bits as for many: numpy's log, and arithmetic),
        then as arrays of one, which the lookups index; one case alone is looked up without per-element
        case indices."""
        sign = 1.0 if gamma_eq > gamma0 else -1.0
        distance = abs(gamma_eq - gamma0)
        u0 = float(np.log(distance)) if distance > 0 else -math.inf
        u_tail = float(np.log(max(TAIL * abs(gamma_eq), 1e-300)))
        k = abs(float(self.law.rate_jacobian(self.par, gamma_eq, q, p)))
        state = np.array([q, p, gamma0, gamma_eq, sign, min(max(rtol, 1e-14), PANEL_RTOL), u0, u_tail, k])
        self.q, self.p, self.gamma0, self.gamma_eq, self.sign, self.tol, self.u0, self.u_tail, self.k = (state[i : i + 1] for i in range(9))
        self.ok = np.array([u_tail < u0 and k > 0 and math.isfinite(k)])
        self.rate = self.law.rate_near_rest(self.par, q, p, gamma0, gamma_eq, sign)

    # --- the integrand and its panels ------------------------------------------------

    def _h(self, w: np.ndarray, owner: np.ndarray) -> np.ndarray:
        """dt/d(-u) = e^u / |f(γ(u))| at each w, for the case owner (broadcast against w)."""
        self.evaluations += 1
        d = np.exp(w)
        return d / np.abs(self.rate(d, owner))

    def _panel_sums(self, a: np.ndarray, b: np.ndarray, owner) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """On each panel [b, a] (a > b): the 8-node and the 16-node sums of ∫ h, and h at the 16 nodes
        (upper node first), all panels in one evaluation (in cache-sized pieces)."""
        # The sums are einsum's, row by row (a BLAS product's rounding depends on how many rows it has).
        if a.size <= CHUNK // _X24.size:  # in one piece: the same operations, without the copies
            half = 0.5 * (a - b)
            h = self._h((0.5 * (a + b))[:, None] + half[:, None] * _X24[None, :], owner if np.ndim(owner) == 0 else owner[:, None])
            h16 = h[:, _X8.size :]
            return half * np.einsum("ij,j->i", h[:, : _X8.size], _W8), half * np.einsum("ij,j->i", h16, _W16), h16
        i8, i16, h16 = np.empty(a.shape), np.empty(a.shape), np.empty((a.size, _X16.size))
        for sl in chunks(a.size, CHUNK // _X24.size):
            half = 0.5 * (a[sl] - b[sl])
            nodes = (0.5 * (a[sl] + b[sl]))[:, None] + half[:, None] * _X24[None, :]
            h = self._h(nodes, owner if np.ndim(owner) == 0 else owner[sl, None])
            i8[sl] = half * np.einsum("ij,j->i", h[:, : _X8.size], _W8)
            h16[sl] = h[:, _X8.size :]
            i16[sl] = half * np.einsum("ij,j->i", h16[sl], _W16)
        return i8, i16, h16

    def _wide(self) -> np.ndarray:
        """The cases whose panels grow wide after the first: those whose rate keeps its precision next
        to rest (a rate that says so as `exact`, per case)."""
        return np.broadcast_to(np.asarray(getattr(self.rate, "exact", False), bool), self.ok.shape)

    def _panels(self) -> None:
        if self.single:
            self._panels_of_one()
            return
        finished: list[tuple[np.ndarray, ...]] = []
        if self._rate_constants is not None:
            self._panels_compiled(finished)
        # Edges from u0 down to the tail, a first width in u a panel to start with.
        a, b, owner = _initial_panels(self.u0, self.u_tail, np.nonzero(self.ok & ~self._compiled)[0], self._wide())
        empty = np.zeros(0)
        for _ in range(MAX_LEVELS):
            if not a.size:
                break
            i8, i16, h16 = self._panel_sums(a, b, owner)
            broken = _per_case_any(~(np.isfinite(i16) & (i16 > 0)), owner, self.ok.size)
            self.ok[broken] = False
            total = _segment_cumsum(i16, owner)
            case_total = _segment_last(total, owner, self.ok.size)
            bad = np.abs(i16 - i8) > 0.1 * self.tol[owner] * np.maximum(total, case_total[owner] * 1e-300)
            needs = _per_case_any(bad, owner, self.ok.size) & self.ok
            done = ~needs[owner] & self.ok[owner]
            finished.append((a, b, owner, i16, h16) if done.all() else (a[done], b[done], owner[done], i16[done], h16[done]))
            if not needs.any():
                break
            keep = needs[owner]
            a, b, owner, bad = a[keep], b[keep], owner[keep], bad[keep]
            a, b, count = _refine(a, b, bad, a == self.u0[owner])
            owner = np.repeat(owner, count)
        else:
            self.ok[np.unique(owner)] = False  # still not converged after the last level
        if finished:
            A, B, O, I, H = (np.concatenate([f[j] for f in finished]) for j in range(5))
        else:
            A, B, O, I, H = empty, empty, np.zeros(0, np.int64), empty, np.zeros((0, _X16.size))
        O = O.astype(np.int64)
        if len(finished) > 1:
            order = np.argsort(O, kind="stable")
            A, B, O, I, H = A[order], B[order], O[order], I[order], H[order]
        # Per case: edges (its panels' upper edges, then its last lower edge) and t at each edge.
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
        self._interpolants(A, B, I, H, self._compiled[O] if self._rate_constants is not None else False)
        total = np.nan_to_num(self.t_tail, nan=1.0)
        self._t_total = np.where(total > 0, total, 1.0)
        self._t_keys = edge_owner * 4.0 + cumulative / self._t_total[edge_owner]
        valid = np.isfinite(edges)
        # Monotone keys that put every case's edges in one sorted array: case k's lie in [k, k + 1) spans.
        self._span = float(np.max((self.u0 - self.u_tail)[has])) + 2.0 if np.any(has) else 2.0
        self._u_keys = edge_owner * self._span + np.where(valid, self.u0[edge_owner] - np.nan_to_num(edges, nan=0.0), 0.0)

    def _panels_compiled(self, finished: list) -> None:
        """The panels of the cases the compiled kernel covers, each case's as alone (its own initial edges)."""
        from ..kernels.unified import creep_panels_many

        cases = np.nonzero(self.ok & self._compiled)[0]
        if not cases.size:
            return
        wide = self._wide()
        parts = [_initial_edges(float(self.u0[k]), float(self.u_tail[k]), bool(wide[k])) for k in cases.tolist()]
        offsets = np.concatenate([[0], np.cumsum([e.size for e in parts])]).astype(np.int64)
        self.evaluations += 1
        A, B, O, I, H, ok = creep_panels_many(np.concatenate(parts), offsets, np.ascontiguousarray(self.tol[cases]), np.ascontiguousarray(self._rate_constants[cases]),
                                              MAX_LEVELS, _X8, _W8, _X16_DOWN, _W16, _START_CUTS)
        self.ok[cases[~ok]] = False
        finished.append((A, B, cases[O], I, H))

    def _panels_of_one(self) -> None:
        """_panels for one case: the same panels, halved by the same test, without per-panel case indices."""
        if not self.ok[0]:
            self._one_case(np.zeros(1), np.zeros(0), np.zeros(0), np.zeros((0, _X16.size)))
            return
        u0, u_tail, tol = float(self.u0[0]), float(self.u_tail[0]), float(self.tol[0])
        edges = _initial_edges(u0, u_tail, bool(self._wide()[0]))
        if self._compiled[0]:
            from ..kernels.unified import creep_panels

            self.evaluations += 1
            edges, total, i16, h16, ok = creep_panels(edges, tol, self._rate_constants[0], MAX_LEVELS, _X8, _W8, _X16_DOWN, _W16, _START_CUTS)
            if ok:
                self._one_case(edges, total, i16, h16)
                return
            self.ok[0] = False
            self._one_case(np.zeros(1), np.zeros(0), np.zeros(0), np.zeros((0, _X16.size)))
            return
        for _ in range(MAX_LEVELS):
            a, b = edges[:-1], edges[1:]
            i8, i16, h16 = self._panel_sums(a, b, 0)
            total = np.cumsum(i16)
            if not ((i16 > 0).all() and math.isfinite(total[-1])):  # a NaN fails the first, an infinity the second
                self.ok[0] = False
                break
            bad = np.abs(i16 - i8) > 0.1 * tol * np.maximum(total, total[-1] * 1e-300)
            if not bad.any():
                self._one_case(edges, total, i16, h16)
                return
            at_start = np.zeros(a.size, bool)
            at_start[0] = True
            new_a, new_b, _ = _refine(a, b, bad, at_start)
            edges = np.append(new_a, new_b[-1])
        self.ok[0] = False
        self._one_case(np.zeros(1), np.zeros(0), np.zeros(0), np.zeros((0, _X16.size)))

    def _one_case(self, edges: np.ndarray, total: np.ndarray, I: np.ndarray, H: np.ndarray) -> None:
        """The tables of _panels for one case: its panels' edges, their running total of t (the panels'
        sums I) and h at their nodes H. (One case looks its panels up by its edges alone.)"""
        if not I.size:  # the method does not apply: tables that say so
            self.edges, self.cumulative, self.t_tail = np.full(1, np.nan), np.zeros(1), np.full(1, np.nan)
            self._interpolants(np.zeros(0), np.zeros(0), I, H)
            return
        self.edges = edges
        self.cumulative = np.concatenate((_ZERO, total))
        self.t_tail = total[-1:]
        self._interpolants(edges[:-1], edges[1:], I, H, bool(self._compiled[0]))

    def _interpolants(self, A: np.ndarray, B: np.ndarray, I: np.ndarray, H: np.ndarray, compiled: np.ndarray | bool = False) -> None:
        """Each panel's t(u) between its edges: the antiderivative of the polynomial through h at its
        16 nodes (exact at the panel's end, where it is the panel's Gauss sum), as its values at the
        upper edge, the nodes and the lower edge, in the order of time, and h at the upper edge and the
        nodes (the polynomial's value at the edge), one column a panel: the inversion's operations then run
        along long rows, many times quicker than along a panel's 17 values. The panels `compiled` marks (of
        the cases the compiled kernels cover; True for all) get the same tables from the compiled kernel."""
        if compiled is True or (isinstance(compiled, np.ndarray) and compiled.size and compiled.all()):
            self.mid, self.half, self.node_h, self.node_t = _compiled_tables(A, B, I, H)
            return
        self.mid, self.half = 0.5 * (A + B), 0.5 * (A - B)
        h = np.empty((_XS.size - 1, A.size))
        h[0] = np.einsum("ik,k->i", H, _L1)
        h[1:] = H.T
        self.node_h = h
        t = np.empty((_XS.size, A.size))
        t[0] = 0.0
        t[1:-1] = np.einsum("jk,ik->ji", _S, H) * self.half
        t[-1] = I
        self.node_t = t
        if isinstance(compiled, np.ndarray) and compiled.any():
            mid, half, node_h, node_t = _compiled_tables(A[compiled], B[compiled], I[compiled], H[compiled])
            self.mid[compiled], self.half[compiled] = mid, half
            self.node_h[:, compiled], self.node_t[:, compiled] = node_h, node_t

    # --- t(u) and its inverse --------------------------------------------------------

    def _panel_of_u(self, u: np.ndarray, owner: np.ndarray) -> np.ndarray:
        """Index (into edges) of the upper edge of the panel holding u, for each u of case owner."""
        if self.single:
            return _clamp(np.searchsorted(-self.edges, -u, side="right") - 1, 0, self.edges.size - 2)
        mine = owner * self._span + (self.u0[owner] - u)
        i = np.searchsorted(self._u_keys, mine, side="right") - 1
        return _clamp(i, self.edge_offsets[owner], self.edge_offsets[owner + 1] - 2)

    def _panel_of_t(self, t: np.ndarray, owner: np.ndarray) -> np.ndarray:
        """Index (into edges) of the upper edge of the panel whose time span holds t, for each t of case owner."""
        if self.single:
            return _clamp(np.searchsorted(self.cumulative, t, side="right") - 1, 0, self.edges.size - 2)
        # Monotone keys that put every case's times in one sorted array: case k's lie in [4k, 4k + 1].
        i = np.searchsorted(self._t_keys, owner * 4.0 + t / self._t_total[owner], side="right") - 1
        return _clamp(i, self.edge_offsets[owner], self.edge_offsets[owner + 1] - 2)

    def _panel(self, edge: np.ndarray, owner) -> np.ndarray:
        """The panel whose upper edge is edges[edge] (each case's edges hold one more entry than its panels)."""
        return edge if self.single else edge - owner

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
            panel = self._panel(i, ob)
            x = _clamp((u[body] - self.mid[panel]) / self.half[panel], -1.0, 1.0)
            out[body] = self.cumulative[i] + _time(_distances(x), self.node_t[:, panel])
        return out

    def time(self, gamma: float, case: int = 0) -> float:
        """Time from the stage start at which case `case` reaches strain gamma."""
        u = math.log(abs(float(self.gamma_eq[case]) - gamma))
        return float(self.time_at_u(np.array([u]), np.array([case]))[0])

    def strain_at(self, times, owner=None) -> np.ndarray:
        """γ at each time (s since the stage start) of case owner, by Newton's method on each panel's t(u)."""
        return self.strain_and_distance_at(times, owner)[0]

    def strain_and_distance_at(self, times, owner=None) -> tuple[np.ndarray, np.ndarray]:
        """γ at each time, and its distance from rest |γ_eq − γ| as the inversion found it (exact where
        γ itself rounds to γ_eq): the rate there is `rate_at(distance, owner)`."""
        times = _arr(times)
        if self.single:
            return self._strain_and_distance_of_one(times)
        owner = self._owner(owner, times.shape)
        if self._rate_constants is not None and times.ndim == 1:
            covered = self._compiled[owner]
            if covered.any():
                if covered.all():
                    return self._invert_compiled(times, owner, self.edge_offsets)
                gamma, distance = np.empty(times.shape), np.empty(times.shape)
                gamma[~covered], distance[~covered] = self._numpy_strain_and_distance(times[~covered], owner[~covered])
                gamma[covered], distance[covered] = self._invert_compiled(times[covered], owner[covered], self.edge_offsets)
                return gamma, distance
        return self._numpy_strain_and_distance(times, owner)

    def _numpy_strain_and_distance(self, times: np.ndarray, owner: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        u = np.empty(times.shape)
        tail = times >= self.t_tail[owner]
        ot = _sub(owner, tail)
        u[tail] = self.u_tail[ot] - self.k[ot] * (times[tail] - self.t_tail[ot])
        body = np.nonzero(~tail)[0]
        for sl in chunks(body.size, CHUNK // _XS.size):
            part = body[sl]
            ob = _sub(owner, part)
            i = self._panel_of_t(times[part], ob)
            panel = self._panel(i, ob)
            u[part] = self.mid[panel] + self.half[panel] * self._invert(times[part] - self.cumulative[i], panel)
        distance = np.exp(u)
        gamma = self.gamma_eq[owner] - self.sign[owner] * distance
        start = np.nonzero(times <= 0)[0]
        if start.size:
            gamma[start] = self.gamma0[_sub(owner, start)]
            distance[start] = np.abs(self.gamma_eq - self.gamma0)[_sub(owner, start)]
        return gamma, distance

    def _strain_and_distance_of_one(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """strain_and_distance_at for one case: the same steps on the same values, without per-sample case
        lookups (one short creep is dominated by numpy's cost per call)."""
        t_tail = self.t_tail[0]
        if self._compiled[0]:
            return self._invert_compiled(times, np.zeros(times.size, np.int64), np.array([0, self.cumulative.size]))
        body = times < t_tail
        n_body = int(np.count_nonzero(body))
        # The tail's closed form everywhere, the body's samples then overwritten.
        u = self.u_tail[0] - self.k[0] * (times - t_tail)
        if n_body:
            # Times in order put the body first: slices then stand for the body's indices.
            rows = None if int(np.count_nonzero(body[:n_body])) == n_body else np.nonzero(body)[0]
            for sl in chunks(n_body, CHUNK // _XS.size):
                part = sl if rows is None else rows[sl]
                tb = times[part]
                # A body time comes before the last edge's, so only a time <= 0 (the start's) needs a bound.
                i = np.maximum(np.searchsorted(self.cumulative, tb, side="right") - 1, 0)
                u[part] = self.mid[i] + self.half[i] * self._invert(tb - self.cumulative[i], i)
        distance = np.exp(u)
        gamma = self.gamma_eq[0] - self.sign[0] * distance
        if times.min() <= 0:
            start = times <= 0
            gamma[start] = self.gamma0[0]
            distance[start] = abs(self.gamma_eq[0] - self.gamma0[0])
        return gamma, distance

    def rate_at(self, distance: np.ndarray, owner=None) -> np.ndarray:
        """The rate at each distance from rest (as `strain_and_distance_at` gives it) of case owner."""
        owner = self._owner(owner, np.shape(distance))
        if self._rate_constants is None:
            return self.rate(distance, owner)
        from ..kernels.unified import rest_rates_many

        d = np.ascontiguousarray(distance, dtype=float).reshape(-1)
        o = np.broadcast_to(np.asarray(owner, dtype=np.int64), np.shape(distance)).reshape(-1)
        covered = self._compiled[o]
        if covered.all():
            return rest_rates_many(d, o, self._rate_constants).reshape(np.shape(distance))
        out = np.asarray(self.rate(distance, owner), dtype=float).reshape(-1).copy()
        out[covered] = rest_rates_many(d[covered], np.ascontiguousarray(o[covered]), self._rate_constants)
        return out.reshape(np.shape(distance))

    def _invert_compiled(self, times: np.ndarray, owner: np.ndarray, edge_offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """strain_and_distance_at by the compiled kernel, for samples of cases it covers."""
        from ..kernels.unified import creep_invert

        return creep_invert(np.ascontiguousarray(times, dtype=float), np.ascontiguousarray(owner, dtype=np.int64), self.cumulative, edge_offsets,
                            self.mid, self.half, np.ascontiguousarray(self.node_t), np.ascontiguousarray(self.node_h), self.u_tail, self.k,
                            np.ascontiguousarray(self.t_tail, dtype=float), self.gamma_eq, self.sign, self.gamma0, _XS, _BW_XS, _BW_T, NEWTON_STEPS)

    def _invert(self, tau: np.ndarray, panel: np.ndarray) -> np.ndarray:
        """x in [-1, 1] where each panel's t reaches tau (from its upper edge), by Newton's method from the
        inverse interpolant x(t) through the tabled times; each sample's steps are its own (the same alone
        or among many)."""
        table, nodes_h, half = self.node_t[:, panel], self.node_h[:, panel], self.half[panel]
        x = _inverse_guess(tau, table, _BW_XS)
        live = None  # all samples
        for _ in range(NEWTON_STEPS):
            xl, rows_t, rows_h, rows_half, target = (x, table, nodes_h, half, tau) if live is None else (x[live], table[:, live], nodes_h[:, live], half[live], tau[live])
            value, slope = _time_and_slope(xl, rows_t, rows_h)
            # Kept in the panel; a step of no number (a slope of 0) sends x to the lower edge, whence it goes on.
            x_new = np.fmin(np.fmax(xl + (value - target) / (rows_half * slope), -1.0), 1.0)
            # Quadratic convergence: after a step under 1e-6 the error left is of order 1e-12 of the panel.
            going = np.abs(x_new - xl) > 1e-6
            if live is None:
                x = x_new
                if not going.any():
                    break
                live = np.nonzero(going)[0]
            else:
                x[live] = x_new
                live = live[going]
                if not live.size:
                    break
        return x


def _compiled_tables(A: np.ndarray, B: np.ndarray, I: np.ndarray, H: np.ndarray):
    from ..kernels.unified import creep_tables

    c = lambda x: np.ascontiguousarray(x, dtype=float)  # noqa: E731
    return creep_tables(c(A), c(B), c(I), c(H), _S, _L1)


def _barycentric_weights(nodes: np.ndarray) -> np.ndarray:
    w = np.array([1.0 / np.prod(nodes[j] - np.delete(nodes, j)) for j in range(nodes.size)])
    return w / np.max(np.abs(w))


def _inverse_guess(s: np.ndarray, nodes: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """x at each time s (one panel a column, with its tabled times t_j), from the barycentric interpolant
    through (t_j, x_j) with the given weights (the formula is the same whatever the scale of t): t(x)
    is smooth with h > 0 on an accepted panel, so its inverse is too, and the guess is close."""
    d = s - nodes
    d[d == 0.0] = 1e-200
    r = weights[:, None] / d
    # Column by column, in an order that does not depend on how many columns there are (a BLAS
    # product's does): a case's result is then the same alone and in a batch.
    top, bottom = np.einsum("ji,j->i", r, _XS), r.sum(axis=0)
    # In the panel (fmax and fmin take a guess of no number to its lower edge: a start like any other).
    return np.fmin(np.fmax(np.divide(top, bottom, out=np.zeros(s.shape), where=bottom != 0.0), -1.0), 1.0)


def _initial_edges(u0: float, u_tail: float, wide: bool = False) -> np.ndarray:
    """Panel edges from u0 down to the tail, about PANEL_WIDTH in u a panel to start with, the first
    cut geometrically towards u0 as a bad one would be (_START_CUTS): a few more nodes in the one
    evaluation cost far less than a second level of panels, which a creep that starts far from
    rest would otherwise take. `wide` panels grow from there to PRECISE_PANEL_WIDTH (_WIDE_TEMPLATE)."""
    n = _panel_count(u0, u_tail)
    template = _template(n, wide)
    edges = u0 - (u0 - u_tail) / n * template[: _edge_count(n, wide)]
    edges[0], edges[-1] = u0, u_tail
    return edges


def _initial_panels(u0: np.ndarray, u_tail: np.ndarray, cases: np.ndarray, wide: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The panels [b, a] of _initial_edges for many cases at once (the same bits), and each one's case
    (u0, u_tail and wide per case)."""
    if not cases.size:
        return np.zeros(0), np.zeros(0), np.zeros(0, np.int64)
    top, tail, wide = u0[cases], u_tail[cases], np.asarray(wide, bool)[cases]
    n = np.array([_panel_count(x, y) for x, y in zip(top.tolist(), tail.tolist())], dtype=np.int64)
    count = np.array([_edge_count(k, w) for k, w in zip(n.tolist(), wide.tolist())], dtype=np.int64)
    step = (top - tail) / n
    rank = ragged_arange(count)
    of = np.repeat(np.arange(cases.size), count)
    longest = int(n.max())
    units = np.where(wide[of], _template(longest, True)[np.minimum(rank, _WIDE_TEMPLATE.size - 1)], _template(longest, False)[np.minimum(rank, longest + 3)])
    edges = top[of] - step[of] * units
    ends = np.cumsum(count)
    edges[ends - count], edges[ends - 1] = top, tail
    upper = np.ones(edges.size, bool)
    upper[ends - 1] = False  # a case's last edge is no panel's upper one
    lower = np.ones(edges.size, bool)
    lower[ends - count] = False
    return edges[upper], edges[lower], cases[of[upper]]


def _panel_count(u0: float, u_tail: float) -> int:
    """The creep's span in u, in about PANEL_WIDTH units (at least four)."""
    return max(4, int(math.ceil((u0 - u_tail) / PANEL_WIDTH)))


def _edge_count(n: int, wide: bool) -> int:
    """Edges of a creep whose span is n units: each unit a panel, or the wide ones' that begin short of
    the span, and the tail."""
    if not wide:
        return n + 4
    return int(np.searchsorted(_WIDE_TEMPLATE, n)) + 1


def _template(n: int, wide: bool) -> np.ndarray:
    """The first panels' edges in units of their first width, for n units and more (see _EDGE_TEMPLATE)."""
    if wide:
        return _WIDE_TEMPLATE
    return _EDGE_TEMPLATE if n < _EDGE_TEMPLATE.size - 3 else np.concatenate([_START_CUTS_AND_ONE, np.arange(2.0, n + 1.0)])


#: where a bad panel at a creep's start is cut, as fractions of its width from u0 (pieces 1:3:9:27): when
#: the creep starts far from rest, the integrand's nearest singularity lies just beyond u0, at about
#: the law's strain scale over |γ_eq| (q^s depends on γ/(γ + γ_r)), so halving alone closes in slowly
_START_CUTS = np.array([1.0, 4.0, 13.0]) / 40.0
_START_CUTS_AND_ONE = np.concatenate([[0.0], _START_CUTS, [1.0]])
#: the edges of the first panels in units of their width: the first cut towards u0, then whole ones
_EDGE_TEMPLATE = np.concatenate([_START_CUTS_AND_ONE, np.arange(2.0, 65.0)])
#: ... and where they are wide: the first cut towards u0, one of two units, then PRECISE_PANEL_WIDTH ones,
#: up to 1,500 units (beyond any creep's span in u: a span is the log of a ratio of two doubles, under 1,460)
_WIDE_TEMPLATE = np.concatenate([_START_CUTS_AND_ONE, np.arange(3.0, 1500.0 + PRECISE_PANEL_WIDTH, PRECISE_PANEL_WIDTH / PANEL_WIDTH)])


def _refine(a: np.ndarray, b: np.ndarray, bad: np.ndarray, at_start: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The panels [b, a] with each bad one cut (halved, or geometrically towards u0 where it starts the
    creep), the order kept: (new a, new b, how many pieces each old panel became)."""
    geometric = bad & at_start
    count = 1 + np.where(geometric, _START_CUTS.size, bad.astype(np.int64))
    first = np.cumsum(count) - count
    new_a, new_b = np.repeat(a, count), np.repeat(b, count)
    halved = bad & ~at_start
    mids = 0.5 * (a[halved] + b[halved])
    new_b[first[halved]] = mids
    new_a[first[halved] + 1] = mids
    g = np.nonzero(geometric)[0]
    for k, fraction in enumerate(_START_CUTS):
        cut = a[g] - (a[g] - b[g]) * fraction
        new_b[first[g] + k] = cut
        new_a[first[g] + k + 1] = cut
    return new_a, new_b, count


def _clamp(x, lo, hi):
    """np.clip without its cost per call (it dominates on arrays of a few hundred)."""
    return np.minimum(np.maximum(x, lo), hi)


def _time_and_slope(x: np.ndarray, table: np.ndarray, nodes_h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """At each x (one panel a column): t from the panel's upper edge, and h = -dt/dx per unit half-width,
    from the polynomials through the tabled times and through h (both barycentric on the upper edge and
    the 16 nodes, one set of weights for both)."""
    r = _BW_T[:, None] / _distances(x)
    bottom = r.sum(axis=0)
    return np.einsum("ji,ji->i", r, table[:-1]) / bottom, np.einsum("ji,ji->i", r, nodes_h) / bottom


def _time(d: np.ndarray, table: np.ndarray) -> np.ndarray:
    """t from the upper edge at the points whose distances to the tabled points are d."""
    r = _BW_T[:, None] / d
    return np.einsum("ji,ji->i", r, table[:-1]) / r.sum(axis=0)


def _distances(x: np.ndarray) -> np.ndarray:
    """x - (the upper edge and the 16 nodes), one column per x; exactly 0 becomes tiny, which gives that node's value."""
    d = x - _XS[:-1, None]
    d[d == 0.0] = 1e-200
    return d


#: the 16 nodes from the upper edge (x = 1) down, with 8 more for the error estimate
_X16_DOWN = _X16[::-1]
_X24 = np.concatenate([_X8, _X16_DOWN])
#: a panel's tabled times: at its upper edge, its 16 nodes and its lower edge, in the order of time
_XS = np.concatenate([[1.0], _X16_DOWN, [-1.0]])
_BW_T = _barycentric_weights(_XS[:-1])
#: the weights of the inverse interpolant: those of the reference points (1 - x_j) / 2, which a panel's
#: times over its span lie close to (the interpolant then passes through the panel's own (t_j, x_j), and is close)
_BW_XS = _barycentric_weights(_XS)


def _integration_matrix() -> np.ndarray:
    """S[j, k] = ∫_{x_j}^{1} ℓ_k: the time from the upper edge to node j (per unit half-width) of
    the polynomial through h at the 16 nodes (ℓ_k its Lagrange basis)."""
    leg = np.polynomial.legendre
    basis = np.linalg.inv(leg.legvander(_X16_DOWN, _X16.size - 1))  # column k: ℓ_k's Legendre coefficients
    antiderivative = leg.legint(basis, axis=0)
    return leg.legval(1.0, antiderivative)[None, :] - leg.legval(_X16_DOWN, antiderivative).T


_S = _integration_matrix()
#: l_k(1): h at a panel's upper edge from the polynomial through h at its 16 nodes
_L1 = _barycentric_weights(_X16_DOWN) / (1.0 - _X16_DOWN)
_L1 /= _L1.sum()
_ZERO = np.zeros(1)
NEWTON_STEPS = 30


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
