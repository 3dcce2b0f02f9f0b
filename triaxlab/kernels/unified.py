"""The unified law's compiled kernels: creep by quadrature at held q, the drained Newton of strain control, and the
Rosenbrock step of stress control.

Each is the numpy route's own algorithm (solve/gauss_creep.py, model.py and solve/rosenbrock.py), step
for step, sample by sample; one state's pieces (scalar.py: q^s and its slope, the drained Newton,
a bracket's middle, the rate law of stress control; rosenbrock_method.py: a step's arithmetic) are the
numpy route's own functions, compiled as they are: the same panels halved by the same test, the same
Newton iterations stopped by the same tests. Sums run in a different order than
numpy's, so results agree to rounding, not bit for bit (1e-13 relative, tested).
The law's rate is compiled into the quadrature (a kernel passed as an argument
would be compiled anew in every process instead of read from the cache).

Every kernel follows numpy's error model: a division by zero gives inf or NaN, as in
the numpy route, never an exception.

Importing this module imports numba: only `triaxlab.kernels` decides to.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numba.extending import register_jitable

from .. import scalar
from .. import rosenbrock_method as rosenbrock

# One state's pieces, registered for compiled code as they are (one source for both routes; each may call the others).
for _piece in (scalar.sign_of, scalar.shear_modulus_of, scalar.quasi_static_stress_of, scalar.quasi_static_stress_and_slope_of,
               scalar.drained_newton, scalar.halfway, scalar.quasi_static_abs, scalar.rate_of, scalar.fraction_of, scalar.rate_state,
               scalar.jacobian_at, scalar.jacobian_of, scalar.jacobian_and_time_slope_of,
               rosenbrock.step_shift, rosenbrock.first_stage, rosenbrock.second_stage, rosenbrock.last_stage):
    register_jitable(error_model="numpy")(_piece)  # numpy's error model, as every kernel here

#: the rest-distance rate's constants, in the order of RestDistanceRate.kernel_constants
G, GR1, GR2, LNP, TOWARD, DM, K, M0, K_MU1P, SIGMA, Q, SCALE = range(12)


@njit(cache=True, error_model="numpy")
def rest_rate(d: float, c: np.ndarray) -> float:
    """RestDistanceRate._exact at one distance d > 0 from rest (NaN where the form gives no rate)."""
    big_g = c[G]
    delta = c[TOWARD] * d
    g = big_g - delta
    g_gr1 = g + c[GR1]
    log_ratio = -math.log1p(-delta / big_g) + c[DM] * c[GR1] * delta / ((big_g + c[GR1]) * g_gr1) * c[LNP] - math.log1p(delta / (c[GR2] + g))
    aqs = c[K] * g / (1.0 + g / c[GR2]) * math.exp((c[M0] + c[DM] * g / g_gr1) * c[LNP])
    capacity = c[K_MU1P] - aqs
    if d <= 0.5 * big_g:
        excess = c[SIGMA] * aqs * math.expm1(log_ratio)
    else:
        excess = c[Q] - c[SIGMA] * aqs
    r = excess / capacity
    a = abs(r)
    if a < 1.0 and capacity > 0.0:
        return c[SCALE] * r / (1.0 - a)
    return math.nan


@njit(cache=True, error_model="numpy")
def creep_panels(edges: np.ndarray, tol: float, c: np.ndarray, max_levels: int, x8: np.ndarray, w8: np.ndarray,
                 x16_down: np.ndarray, w16: np.ndarray, start_cuts: np.ndarray):
    """One creep's panels (GaussCreep._panels_of_one): (edges, running total of t, the panels' 16-node
    sums, h at their 16 nodes, ok), each bad panel halved (the first cut towards u0) until every panel's
    two sums agree. A case's panels are this function's alone or among many: the same bits."""
    for _ in range(max_levels):
        n = edges.size - 1
        i8 = np.empty(n)
        i16 = np.empty(n)
        h16 = np.empty((n, x16_down.size))
        for j in range(n):
            a, b = edges[j], edges[j + 1]
            half = 0.5 * (a - b)
            mid = 0.5 * (a + b)
            s8 = 0.0
            for k in range(x8.size):
                d = math.exp(mid + half * x8[k])
                s8 += d / abs(rest_rate(d, c)) * w8[k]
            s16 = 0.0
            for k in range(x16_down.size):
                d = math.exp(mid + half * x16_down[k])
                h = d / abs(rest_rate(d, c))
                h16[j, k] = h
                s16 += h * w16[k]
            i8[j] = half * s8
            i16[j] = half * s16
        total = np.cumsum(i16)
        fine = math.isfinite(total[-1])
        for j in range(n):
            if not i16[j] > 0.0:
                fine = False
        if not fine:
            return edges, total, i16, h16, False
        floor = total[-1] * 1e-300
        bad = np.zeros(n, dtype=np.bool_)
        any_bad = False
        for j in range(n):
            if abs(i16[j] - i8[j]) > 0.1 * tol * max(total[j], floor):
                bad[j] = True
                any_bad = True
        if not any_bad:
            return edges, total, i16, h16, True
        count = n + 1
        for j in range(n):
            if bad[j]:
                count += start_cuts.size if j == 0 else 1
        refined = np.empty(count)
        at = 0
        for j in range(n):
            a, b = edges[j], edges[j + 1]
            refined[at] = a
            at += 1
            if bad[j]:
                if j == 0:  # the creep's first panel: cut geometrically towards u0
                    for f in start_cuts:
                        refined[at] = a - (a - b) * f
                        at += 1
                else:
                    refined[at] = 0.5 * (a + b)
                    at += 1
        refined[at] = edges[n]
        edges = refined
    return edges, np.zeros(0), np.zeros(0), np.zeros((0, x16_down.size)), False


@njit(cache=True, error_model="numpy")
def creep_panels_many(edges: np.ndarray, offsets: np.ndarray, tol: np.ndarray, c: np.ndarray, max_levels: int, x8, w8, x16_down, w16, start_cuts):
    """Many creeps' panels, each case's by creep_panels (its own initial edges edges[offsets[k]:offsets[k + 1]],
    tolerance and constants c[k]): (upper edges, lower edges, case, 16-node sums, h at the nodes) of
    every panel in case order, and ok per case (a case that fails has no panels)."""
    n = offsets.size - 1
    ok = np.zeros(n, dtype=np.bool_)
    found_edges = []
    found_sums = []
    found_h = []
    for k in range(n):
        e, _, i16, h16, good = creep_panels(edges[offsets[k]:offsets[k + 1]].copy(), tol[k], c[k], max_levels, x8, w8, x16_down, w16, start_cuts)
        ok[k] = good
        if good:
            found_edges.append(e)
            found_sums.append(i16)
            found_h.append(h16)
        else:
            found_edges.append(np.zeros(1))
            found_sums.append(np.zeros(0))
            found_h.append(np.zeros((0, x16_down.size)))
    size = 0
    for k in range(n):
        size += found_sums[k].size
    upper = np.empty(size)
    lower = np.empty(size)
    owner = np.empty(size, dtype=np.int64)
    sums = np.empty(size)
    h = np.empty((size, x16_down.size))
    at = 0
    for k in range(n):
        m = found_sums[k].size
        for j in range(m):
            upper[at + j] = found_edges[k][j]
            lower[at + j] = found_edges[k][j + 1]
            owner[at + j] = k
            sums[at + j] = found_sums[k][j]
            h[at + j, :] = found_h[k][j, :]
        at += m
    return upper, lower, owner, sums, h, ok


@njit(cache=True, error_model="numpy")
def _fclip(x: float) -> float:
    """np.fmin(np.fmax(x, -1), 1): a NaN goes to -1, the lower edge."""
    if not x >= -1.0:
        return -1.0
    return 1.0 if x > 1.0 else x


@njit(cache=True, error_model="numpy")
def _u_at(t: float, cumulative: np.ndarray, first_edge: int, last_edge: int, first_panel: int, mid: np.ndarray, half: np.ndarray,
          node_t: np.ndarray, node_h: np.ndarray, xs: np.ndarray, bw_xs: np.ndarray, bw_t: np.ndarray, newton_steps: int) -> float:
    """u where one case's t(u) reaches t (0 < t < its tail's time), its edges' times cumulative[first_edge:last_edge]
    and its panels the columns from first_panel: Newton's method on the panel's t(u) from the inverse
    interpolant's guess (GaussCreep._invert)."""
    i = np.searchsorted(cumulative[first_edge:last_edge], t, side="right") - 1
    if i < 0:
        i = 0
    tau = t - cumulative[first_edge + i]
    col = first_panel + i
    m = xs.size  # the upper edge, the 16 nodes and the lower edge
    top = 0.0
    bottom = 0.0
    for j in range(m):
        dj = tau - node_t[j, col]
        if dj == 0.0:
            dj = 1e-200
        r = bw_xs[j] / dj
        top += r * xs[j]
        bottom += r
    x = _fclip(top / bottom) if bottom != 0.0 else 0.0
    for _ in range(newton_steps):
        value = 0.0
        slope = 0.0
        bottom = 0.0
        for j in range(m - 1):
            dj = x - xs[j]
            if dj == 0.0:
                dj = 1e-200
            r = bw_t[j] / dj
            bottom += r
            value += r * node_t[j, col]
            slope += r * node_h[j, col]
        x_new = _fclip(x + (value / bottom - tau) / (half[col] * (slope / bottom)))
        going = abs(x_new - x) > 1e-6
        x = x_new
        if not going:
            break
    return mid[col] + half[col] * x


@njit(cache=True, error_model="numpy")
def creep_invert(times: np.ndarray, owner: np.ndarray, cumulative: np.ndarray, edge_offsets: np.ndarray, mid: np.ndarray, half: np.ndarray,
                 node_t: np.ndarray, node_h: np.ndarray, u_tail: np.ndarray, k: np.ndarray, t_tail: np.ndarray, gamma_eq: np.ndarray,
                 sign: np.ndarray, gamma0: np.ndarray, xs: np.ndarray, bw_xs: np.ndarray, bw_t: np.ndarray, newton_steps: int):
    """GaussCreep.strain_and_distance_at: (γ, |γ_eq − γ|) at each time of case owner[s] (its edges'
    times cumulative[edge_offsets[o]:edge_offsets[o + 1]], its panels from column edge_offsets[o] - o);
    the closed-form tail past the last panel, the start's state at t <= 0."""
    n = times.size
    gamma = np.empty(n)
    distance = np.empty(n)
    for s in range(n):
        o = owner[s]
        t = times[s]
        if t <= 0.0:
            gamma[s] = gamma0[o]
            distance[s] = abs(gamma_eq[o] - gamma0[o])
            continue
        if t >= t_tail[o]:
            u = u_tail[o] - k[o] * (t - t_tail[o])
        else:
            u = _u_at(t, cumulative, edge_offsets[o], edge_offsets[o + 1], edge_offsets[o] - o, mid, half, node_t, node_h, xs, bw_xs, bw_t, newton_steps)
        d = math.exp(u)
        distance[s] = d
        gamma[s] = gamma_eq[o] - sign[o] * d
    return gamma, distance


@njit(cache=True, error_model="numpy")
def rest_rates_many(d: np.ndarray, owner: np.ndarray, c: np.ndarray) -> np.ndarray:
    """rest_rate at each distance d[s] of case owner[s] (constants c[owner[s]])."""
    out = np.empty(d.size)
    for i in range(d.size):
        out[i] = rest_rate(d[i], c[owner[i]])
    return out



@njit(cache=True, error_model="numpy")
def drained_stress(gamma: np.ndarray, rate: np.ndarray, q_guess: np.ndarray, confining: np.ndarray, c: np.ndarray, cap: bool,
                   viscous: bool) -> np.ndarray:
    """q on a drained path at each strain and rate (model.stress_at_rate): scalar.drained_newton for every
    sample. confining is sigma3 per sample (or one for all); row s of c (or its one row) is model.drained_constants
    (A0, stiffness scale, gamma_r2, m0, m1, gamma_r1, d50, rho_s, mu1, M, I0, p_ref); q_guess is NaN where q^s at sigma3,
    capped as the law caps it, is the start."""
    out = np.empty(gamma.size)
    per_sample = c.shape[0] > 1
    each_confining = confining.size > 1
    for s in range(gamma.size):
        k = c[s] if per_sample else c[0]
        sigma3 = confining[s] if each_confining else confining[0]
        q = q_guess[s]
        if q != q:
            q = scalar.quasi_static_stress_of(gamma[s], sigma3, k[0], k[1], k[2], k[3], k[4], k[5], k[11], k[9], cap)
        out[s] = scalar.drained_newton(q, sigma3, gamma[s], rate[s], k[0], k[1], k[2], k[3], k[4], k[5], k[6], k[7], k[8], k[9], k[10], k[11], cap, viscous)
    return out



@njit(cache=True, error_model="numpy")
def _qs_excess_and_slope(x: float, q: float, p: float, c: np.ndarray, cap: bool):
    """(q^s - q, d q^s / d gamma) at strain x and p'. c: model.quasi_static_constants (A0, stiffness scale, gamma_r2, m0, m1, gamma_r1, p_ref, M)."""
    qs, slope = scalar.quasi_static_stress_and_slope_of(x, p, c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], cap)
    return qs - q, slope


@njit(cache=True, error_model="numpy")
def settling_strains(a: np.ndarray, b: np.ndarray, fa: np.ndarray, fb: np.ndarray, q: np.ndarray, p: np.ndarray, c: np.ndarray,
                     cap: bool, xtol: float, maxiter: int) -> np.ndarray:
    """Where q^s = q in each bracket [a, b] (roots.newton_bracketed, step for step, with the model's q^s and
    its slope inline): the strain each creep settles at. Row k of c is case k's (see _qs_excess_and_slope)."""
    out = np.empty(a.size)
    for k in range(a.size):
        if fa[k] == 0.0:
            out[k] = a[k]
            continue
        if fb[k] == 0.0:
            out[k] = b[k]
            continue
        lo, hi, f_lo = a[k], b[k], fa[k]
        x = a[k]
        fx, slope = _qs_excess_and_slope(x, q[k], p[k], c[k], cap)
        root = math.nan
        found = False
        for _ in range(maxiter):
            if slope != 0.0 and math.isfinite(slope):
                x_new = x - fx / slope
            else:
                x_new = math.nan
            if not (min(lo, hi) < x_new < max(lo, hi)):
                x_new = scalar.halfway(lo, hi)
            elif abs(x_new - x) <= xtol * abs(x_new):
                root, found = x_new, True
                break
            f_new, slope = _qs_excess_and_slope(x_new, q[k], p[k], c[k], cap)
            if f_new == 0.0:
                root, found = x_new, True
                break
            if (f_new > 0.0) == (f_lo > 0.0):
                lo, f_lo = x_new, f_new
            else:
                hi = x_new
            if abs(hi - lo) <= xtol * max(abs(lo), abs(hi)):
                root, found = x_new, True
                break
            x, fx = x_new, f_new
        out[k] = root if found else x
    return out


@njit(cache=True, error_model="numpy")
def creep_tables(upper: np.ndarray, lower: np.ndarray, sums: np.ndarray, h: np.ndarray, s: np.ndarray, l1: np.ndarray):
    """GaussCreep._interpolants: each panel's midpoint and half-width, h at its upper edge and nodes, and t from
    its upper edge at its nodes and lower edge (one panel a column), from its 16-node sums and h at the nodes."""
    n, nodes = h.shape[0], h.shape[1]
    mid = 0.5 * (upper + lower)
    half = 0.5 * (upper - lower)
    node_h = np.empty((nodes + 1, n))
    node_t = np.empty((nodes + 2, n))
    for i in range(n):
        edge = 0.0
        for k in range(nodes):
            edge += h[i, k] * l1[k]
            node_h[k + 1, i] = h[i, k]
        node_h[0, i] = edge
        node_t[0, i] = 0.0
        for j in range(nodes):
            t = 0.0
            for k in range(nodes):
                t += s[j, k] * h[i, k]
            node_t[j + 1, i] = t * half[i]
        node_t[nodes + 1, i] = sums[i]
    return mid, half, node_h, node_t


# --- stress control step by step (solve/rosenbrock.py's method, with the rate law of scalar.py) -------------------------

#: after the rate law's constants (scalar.A0C ...), the stress history's: q = Q0 + RATE_Q t, p' held at P_HELD or
#: on the path (DRAINED: CONFINING + q / 3; else CONFINING + 0 q), and dp'/dt
Q0, RATE_Q, CONFINING, P_HELD, PATH, DP_DT = range(11, 17)
HELD, DRAINED, CONSTANT_P = 0.0, 1.0, 2.0


@njit(cache=True, error_model="numpy")
def _stress_at(t: float, c: np.ndarray) -> tuple[float, float]:
    """(q, p') at time t of the stress history (as the Python route's q_of_t and p_of_t give them)."""
    if c[PATH] == HELD:
        return c[Q0], c[P_HELD]
    q = c[Q0] + c[RATE_Q] * t
    if c[PATH] == DRAINED:
        return q, c[CONFINING] + (c[Q0] + c[RATE_Q] * t) / 3.0
    return q, c[CONFINING] + 0.0 * (c[Q0] + c[RATE_Q] * t)


@njit(cache=True, error_model="numpy")
def stress_rate(t: float, y: float, c: np.ndarray) -> float:
    """The strain rate at strain y and time t of the stress history (the integrator's right-hand side)."""
    q, p = _stress_at(t, c)
    return scalar.rate_of(y, q, p, c)


@njit(cache=True, error_model="numpy")
def stress_fraction(t: float, y: float, c: np.ndarray) -> float:
    """The viscous fraction r at strain y and time t (the runaway event's)."""
    q, p = _stress_at(t, c)
    return scalar.fraction_of(y, q, p, c)


@njit(cache=True, error_model="numpy")
def stress_step(t: float, y: float, f0: float, h: float, c: np.ndarray) -> tuple[float, float, int, bool]:
    """Rosenbrock4.step from (t, y) with slope f0: (y at t + h, error estimate, rate evaluations made, whether
    the step stands; False where the Python route raises StepFailure)."""
    q, p = _stress_at(t, c)
    if c[PATH] == HELD:
        J, dfdt = scalar.jacobian_of(y, q, p, c), 0.0
    else:
        J, dfdt = scalar.jacobian_and_time_slope_of(y, q, p, c[RATE_Q], c[DP_DT], c)
    a = rosenbrock.step_shift(h, J)
    if a == 0.0 or not math.isfinite(a):
        return math.nan, math.nan, 0, False
    g1, y1 = rosenbrock.first_stage(y, f0, h, dfdt, a)
    f1 = stress_rate(t + rosenbrock.A2X * h, y1, c)
    if not math.isfinite(f1):
        return math.nan, math.nan, 1, False
    g2, y2 = rosenbrock.second_stage(y, h, dfdt, a, g1, f1)
    f2 = stress_rate(t + rosenbrock.A3X * h, y2, c)
    if not math.isfinite(f2):
        return math.nan, math.nan, 2, False
    y_new, err = rosenbrock.last_stage(y, h, dfdt, a, g1, g2, f2)
    return y_new, err, 2, math.isfinite(y_new)


class StressSteps:
    """The step-by-step integrator's right-hand side, runaway fraction and Rosenbrock step along one stress
    history, compiled: ScalarRateLaw.stepping gives it to the integrator where the compiled kernels run."""

    def __init__(self, constants: tuple[float, ...], q0: float, rate_q: float, path, p: float | None = None):
        if p is not None:
            history = (float(q0), 0.0, 0.0, float(p), HELD, 0.0)
        else:
            kind = DRAINED if path.kind == "drained" else CONSTANT_P
            history = (float(q0), float(rate_q), float(path.confining), 0.0, kind, path.dp_dq * rate_q)
        self.c = np.array(constants + history, dtype=float)

    def rate(self, t: float, y: float) -> float:
        return stress_rate(t, y, self.c)

    def fraction(self, t: float, y: float) -> float:
        return stress_fraction(t, y, self.c)

    def step(self, t: float, y: float, f0: float, h: float) -> tuple[float, float, int, bool]:
        return stress_step(t, y, f0, h, self.c)
