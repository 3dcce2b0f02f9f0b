"""Quasi-static states: the strain where q^s carries a given q (where creep settles, or a
rate-independent law sits)."""

from __future__ import annotations

import math

import numpy as np

from ..laws import LAWS, ConstitutiveLaw
from ..parameters import ModelParameters, parameters_at
from .common import AXIAL_STRAIN_LIMIT, CHUNK, Context, chunks, gamma_of_axial
from .roots import illinois, illinois_many, newton_bracketed, newton_bracketed_many

#: the strain beyond which no stage goes
GAMMA_LIMIT = gamma_of_axial(AXIAL_STRAIN_LIMIT)


def equilibrium_strain(ctx: Context, gamma0: float, q: float, p: float) -> float | None:
    """First strain from gamma0, in the direction of creep, where the law's q^s = q; None if there is none."""
    found = _equilibrium_strain_alone(ctx.law, ctx.par, float(gamma0), float(q), float(p))
    return None if math.isnan(found) else found


#: where a monotone piece holding a root is cut to narrow it, as fractions of its length from its start
_PIECE_FRACTIONS = np.logspace(-12, 0, 49)
#: distances from the creep's start at which the first sign change of q^s - q is looked for
_EQUILIBRIUM_STEPS = np.concatenate([[0.0], np.logspace(-12, math.log10(GAMMA_LIMIT * 1.5), 1200)])


def equilibrium_strains(par: ModelParameters, gamma0: np.ndarray, q: np.ndarray, p: np.ndarray, law: ConstitutiveLaw = LAWS["unified"]) -> np.ndarray:
    """equilibrium_strain of many cases at once (stacked parameters); NaN where there is none."""
    quasi_static_stress = law.quasi_static_stress
    n = gamma0.size
    if n == 1 and not par.varying:
        return np.array([_equilibrium_strain_alone(law, par, float(gamma0[0]), float(q[0]), float(p[0]))])
    owner = np.arange(n)
    cases = parameters_at(par, owner)
    qs0 = np.asarray(quasi_static_stress(cases, gamma0, p), dtype=float)
    out = np.full(n, np.nan)
    at_rest = qs0 == q
    out[at_rest] = gamma0[at_rest]
    direction = np.where(q > qs0, 1.0, -1.0)
    # Per case: strain and q^s - q on both sides of the first sign change, and whether there is one.
    lo, hi = np.zeros((n, 3)), np.zeros((n, 2))
    turns = law.quasi_static_turns(cases, p)
    on_grid = np.full(n, turns is None)
    # q on the cap's plateau is carried by every strain past the plateau's start: the start is found by halving.
    plateau = ~on_grid & (np.abs(q) >= par.M * p) if par.cap_quasi_static else np.zeros(n, bool)
    r = np.nonzero(~on_grid & ~at_rest)[0]
    if r.size:
        lo[r], hi[r] = _first_crossing_pieces_many(law, par, gamma0[r], q[r], p[r], direction[r], qs0[r] - q[r], turns[r], r, plateau[r])
    grid_rows = np.nonzero(on_grid & ~at_rest)[0]
    steps = _EQUILIBRIUM_STEPS
    # The first sign change on the grid, a few cases at a time (the grid is large).
    for sl in chunks(grid_rows.size, max(1, CHUNK // steps.size)):
        r = grid_rows[sl]
        grid = gamma0[r, None] + direction[r, None] * steps[None, :]
        g = quasi_static_stress(parameters_at(par, r[:, None]), grid, p[r, None] + 0.0 * grid) - q[r, None]
        crossed = np.sign(g) != np.where(g[:, :1] >= 0, 1.0, -1.0)
        k = np.argmax(crossed, axis=1)
        at = np.arange(grid.shape[0])
        lo[r] = np.stack([grid[at, k - 1], g[at, k - 1], crossed.any(axis=1)], axis=1)
        hi[r] = np.stack([grid[at, k], g[at, k]], axis=1)
    halved = np.nonzero((lo[:, 2] > 0) & plateau)[0]
    if halved.size:

        def excess(x: np.ndarray, idx: np.ndarray) -> np.ndarray:
            r = halved[idx]
            return quasi_static_stress(parameters_at(par, r), x, p[r]) - q[r]

        out[halved] = _halve_to_first_change(excess, lo[halved, 0], hi[halved, 0], np.where(qs0[halved] - q[halved] >= 0, 1.0, -1.0))
    rows = np.nonzero((lo[:, 2] > 0) & ~plateau & ~on_grid)[0]
    if rows.size:

        def residual_and_slope(x: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            r = rows[idx]
            if np.ndim(r) == 0:  # one bracket, solved by the scalar method: plain floats are far cheaper than numpy's
                qs, slope = law.quasi_static_stress_and_slope(parameters_at(par, r), float(x), float(p[r]))
                return float(qs) - float(q[r]), float(slope)
            qs, slope = law.quasi_static_stress_and_slope(parameters_at(par, r), x, p[r])
            return qs - q[r], slope

        constants = law.quasi_static_kernel_constants(par, n)
        if constants is not None:  # each case the compiled steps it takes alone
            out[rows] = _settle_compiled(lo[rows, 0], hi[rows, 0], lo[rows, 1], hi[rows, 1], q[rows], p[rows], constants[rows], par)
        else:
            out[rows] = newton_bracketed_many(residual_and_slope, lo[rows, 0], hi[rows, 0], lo[rows, 1], hi[rows, 1], xtol=1e-15)
    rows = np.nonzero((lo[:, 2] > 0) & ~plateau & on_grid)[0]
    if rows.size:

        def residual(x: np.ndarray, idx: np.ndarray) -> np.ndarray:
            r = rows[idx]
            if np.ndim(r) == 0:  # one bracket, solved by the scalar method: plain floats are far cheaper than numpy's
                return float(quasi_static_stress(parameters_at(par, r), float(x), float(p[r]))) - float(q[r])
            return quasi_static_stress(parameters_at(par, r), x, p[r]) - q[r]

        out[rows] = illinois_many(residual, lo[rows, 0], hi[rows, 0], lo[rows, 1], hi[rows, 1], xtol=1e-15)
    return out


def _settle_compiled(a, b, fa, fb, q, p, constants: np.ndarray, par: ModelParameters) -> np.ndarray:
    from ..kernels.unified import settling_strains

    as_array = lambda x: np.ascontiguousarray(x, dtype=float)  # noqa: E731
    return settling_strains(as_array(a), as_array(b), as_array(fa), as_array(fb), as_array(q), as_array(p), constants, bool(par.cap_quasi_static), 1e-15, 200)


def _first_crossing_pieces_many(law, par, gamma0, q, p, direction, excess0, turns, owner, first_reach) -> tuple[np.ndarray, np.ndarray]:
    """_first_crossing_on_pieces for many cases at once: each case's bracket of its first root (its
    piece, narrowed on the piece's grid where first_reach), as the rows (strain, excess, found) and
    (strain, excess) of equilibrium_strains."""
    reach = float(_EQUILIBRIUM_STEPS[-1])
    end = gamma0 + direction * reach
    cuts = np.concatenate([np.zeros((gamma0.size, 1)), turns, -turns], axis=1)
    distance = direction[:, None] * (cuts - gamma0[:, None])
    inside = (distance > 0) & (distance < reach)  # NaN (no such turn) is not
    order = np.argsort(np.where(inside, distance, reach), axis=1)
    ends = np.where(inside, cuts, end[:, None])
    points = np.concatenate([gamma0[:, None], np.take_along_axis(ends, order, axis=1), end[:, None]], axis=1)
    excess = np.empty(points.shape)
    excess[:, 0] = excess0
    excess[:, 1:] = law.quasi_static_stress(parameters_at(par, owner[:, None]), points[:, 1:], p[:, None] + 0.0 * points[:, 1:]) - q[:, None]
    start_sign = np.where(excess0 >= 0, 1.0, -1.0)
    changed = ~(excess[:, 1:] * start_sign[:, None] > 0)  # the other sign, zero, or no number
    k = np.argmax(changed, axis=1) + 1
    at = np.arange(gamma0.size)
    found = changed.any(axis=1)
    a, fa, b, fb = points[at, k - 1], excess[at, k - 1], points[at, k], excess[at, k]
    # Where the first strain that reaches q is wanted, each piece narrowed, as for one case alone (the
    # halving after it reads the strains alone).
    n = np.nonzero(first_reach)[0]
    if n.size:

        def excess_on(grid: np.ndarray) -> np.ndarray:
            return law.quasi_static_stress(parameters_at(par, owner[n, None]), grid, p[n, None] + 0.0 * grid) - q[n, None]

        a[n], b[n] = _narrowed(excess_on, a[n], b[n], start_sign[n])
        fa[n] = fb[n] = np.nan
    return np.stack([a, fa, found], axis=1), np.stack([b, fb], axis=1)


def _narrowed(excess_on, a: np.ndarray, b: np.ndarray, start_sign: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each bracket [a, b] cut to the step of a grid of fractions of it where excess first leaves
    start_sign's side (a piece may span decades); excess_on(grid) evaluates it, one bracket a row."""
    grid = a[:, None] + (b - a)[:, None] * _PIECE_FRACTIONS[None, :]
    changed = ~(excess_on(grid) * start_sign[:, None] > 0)
    j = np.argmax(changed, axis=1)
    narrowed = changed.any(axis=1)  # (not where the root is within rounding of b)
    at = np.arange(a.size)
    return np.where(narrowed & (j > 0), grid[at, j - 1], a), np.where(narrowed, grid[at, j], b)


def _equilibrium_strain_alone(law: ConstitutiveLaw, par: ModelParameters, gamma0: float, q: float, p: float) -> float:
    """equilibrium_strains for one case, in floats, without per-case arrays."""
    quasi_static_stress = law.quasi_static_stress
    qs0 = float(quasi_static_stress(par, gamma0, p))
    if qs0 == q:
        return gamma0
    direction = 1.0 if q > qs0 else -1.0
    turns = law.quasi_static_turns(par, p)
    if turns is not None:
        plateau = par.cap_quasi_static and abs(q) >= par.M * p
        if plateau:
            return _first_crossing_on_pieces(lambda x: quasi_static_stress(par, x, p) - q, gamma0, direction, qs0 - q, turns, first_reach=True)

        def excess_and_slope(x: float) -> tuple[float, float]:
            qs, slope = law.quasi_static_stress_and_slope(par, x, p)
            return qs - q, slope

        newton = None
        constants = law.quasi_static_kernel_constants(par)
        if constants is not None:

            def newton(a: float, b: float, fa: float, fb: float) -> float:
                return float(_settle_compiled(np.array([a]), np.array([b]), np.array([fa]), np.array([fb]), np.array([q]), np.array([p]), constants, par)[0])

        return _first_crossing_on_pieces(lambda x: quasi_static_stress(par, x, p) - q, gamma0, direction, qs0 - q, turns, excess_and_slope=excess_and_slope, newton=newton)
    # Without the turns: the first sign change on a grid of distances from the start.
    grid = gamma0 + direction * _EQUILIBRIUM_STEPS
    g = quasi_static_stress(par, grid, p) - q
    crossed = np.nonzero(np.sign(g) != (1.0 if g[0] >= 0 else -1.0))[0]
    if not crossed.size:
        return math.nan
    k = int(crossed[0])
    return illinois(lambda x: float(quasi_static_stress(par, x, p)) - q, float(grid[k - 1]), float(grid[k]), float(g[k - 1]), float(g[k]), xtol=1e-15)


def _first_crossing_on_pieces(excess, gamma0: float, direction: float, excess0: float, turns, first_reach: bool = False, excess_and_slope=None, newton=None) -> float:
    """The first root of excess(gamma) = q^s - q from gamma0 in `direction`, up to the grid's reach,
    where q^s is monotone between 0 and the turns of |q^s| (at +-turns): one sign change a piece at
    most, so the first piece whose end changes sign holds the root, which Newton's method finds
    (excess_and_slope gives excess and its slope). `excess` takes a float or an array. With
    `first_reach` (q on the cap's plateau), the first strain where excess reaches 0."""
    end = gamma0 + direction * float(_EQUILIBRIUM_STEPS[-1])
    lo, hi = min(gamma0, end), max(gamma0, end)
    cuts = [0.0]
    for t in turns if isinstance(turns, tuple) else np.ravel(turns):
        if t == t:
            cuts += [float(t), -float(t)]
    inside = sorted((c for c in cuts if lo < c < hi), key=lambda c: direction * (c - gamma0))
    start_sign = 1.0 if excess0 >= 0 else -1.0
    a, fa = gamma0, excess0
    for b in inside + [end]:
        fb = excess(b)
        if not fb * start_sign > 0:  # the other sign, zero, or no number
            if not first_reach:
                if newton is not None:  # the same steps, compiled
                    return newton(a, b, fa, fb)
                return newton_bracketed(excess_and_slope, a, b, fa, fb, xtol=1e-15)
            # The first strain that reaches q: the piece narrowed, then halved, as among many (in arrays of one).
            sign = np.array([start_sign])
            lo, hi = _narrowed(excess, np.array([a]), np.array([b]), sign)
            return float(_halve_to_first_change(lambda x, _: excess(x), lo, hi, sign)[0])
        a, fa = b, fb
    return math.nan


#: halvings at most of a bracket to 1e-15 of its size (about 50 are needed)
_HALVINGS = 200


def _halve_to_first_change(excess, a: np.ndarray, b: np.ndarray, start_sign: np.ndarray) -> np.ndarray:
    """For each bracket, the first strain from a towards b where excess is no longer on start_sign's side
    (b is, a is not), by halving to 1e-15 of the bracket, each bracket stopping by its own test: a root
    finder would stop anywhere on a plateau where excess is 0. excess(x, which) evaluates the brackets
    `which` (indices) at x."""
    a, b = a.copy(), b.copy()
    live = np.arange(a.size)
    for _ in range(_HALVINGS):
        live = live[~(np.abs(b[live] - a[live]) <= 1e-15 * np.maximum(np.abs(a[live]), np.abs(b[live])))]
        if not live.size:
            break
        mid = 0.5 * (a[live] + b[live])
        inside = excess(mid, live) * start_sign[live] > 0
        a[live[inside]] = mid[inside]
        b[live[~inside]] = mid[~inside]
    return b


def strain_at_stress(ctx: Context, q: np.ndarray, p: np.ndarray, near: np.ndarray | None = None) -> np.ndarray:
    """Quasi-static equilibrium strain for each q (rate-independent model): the root of
    q^s(|gamma|) = |q| between 0 and beyond the strain limit, by the vectorised Illinois method
    (the largest strain where q^s never reaches |q|).

    `near`, where given, is a strain close to each root (the root at a nearby q): the root is
    then sought within 0.1 % of it first, which takes a few steps where the whole range takes
    about twenty, and over the whole range where that bracket does not hold it."""
    par, quasi_static_stress = ctx.par, ctx.law.quasi_static_stress
    q = np.asarray(q, dtype=float)
    p = np.broadcast_to(np.asarray(p, dtype=float), q.shape)
    sign = np.where(q < 0, -1.0, 1.0)
    target = np.abs(q).ravel()
    p_flat = p.ravel()
    gamma = np.full(target.shape, GAMMA_LIMIT * 1.5)
    lo, hi = np.zeros(target.shape), gamma.copy()
    rest = np.arange(target.size)  # the elements searched over the whole range
    if near is not None:
        g = np.abs(np.broadcast_to(np.asarray(near, dtype=float), q.shape)).ravel()
        lo_n, hi_n = g * (1.0 - 1e-3), np.minimum(g * (1.0 + 1e-3), hi)
        f_lo_n = np.asarray(quasi_static_stress(par, lo_n, p_flat), dtype=float) - target
        f_hi_n = np.asarray(quasi_static_stress(par, hi_n, p_flat), dtype=float) - target
        held = (f_lo_n < 0) & (f_hi_n > 0)
        lo[held], hi[held] = lo_n[held], hi_n[held]
        rest = np.nonzero(~held)[0]
    f_lo, f_hi = np.empty(target.shape), np.empty(target.shape)
    if near is not None:
        f_lo[held], f_hi[held] = f_lo_n[held], f_hi_n[held]
    f_lo[rest] = np.asarray(quasi_static_stress(par, lo[rest], p_flat[rest]), dtype=float) - target[rest]
    f_hi[rest] = np.asarray(quasi_static_stress(par, hi[rest], p_flat[rest]), dtype=float) - target[rest]
    # |q| at the cap exactly: q^s reaches it at the plateau's start and keeps it, so the first strain
    # where q^s >= |q| is found by bisection (a root finder may stop anywhere on the plateau).
    plateau = rest[f_hi[rest] == 0]
    if plateau.size:
        below = np.full(plateau.size, -1.0)  # q^s < |q| at 0

        def excess(x, idx):
            return quasi_static_stress(par, x, p_flat[plateau[idx]]) - target[plateau[idx]]

        gamma[plateau] = _halve_to_first_change(excess, np.zeros(plateau.size), hi[plateau], below)
    roots = np.nonzero(f_hi > 0)[0]
    if roots.size:

        def residual(x, idx):
            if np.ndim(idx) == 0:  # one root, by the scalar method in floats
                return float(quasi_static_stress(par, float(x), float(p_flat[roots[idx]]))) - float(target[roots[idx]])
            return quasi_static_stress(par, x, p_flat[roots[idx]]) - target[roots[idx]]

        gamma[roots] = illinois_many(residual, lo[roots], hi[roots], f_lo[roots], f_hi[roots], xtol=1e-15)
    return sign * gamma.reshape(q.shape)
