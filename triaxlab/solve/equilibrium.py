"""Quasi-static states: the strain where q^s carries a given q (where creep settles, or a
rate-independent law sits)."""

from __future__ import annotations

import math

import numpy as np

from ..laws import LAWS, ConstitutiveLaw
from ..model import ModelParameters, parameters_at
from .common import AXIAL_STRAIN_LIMIT, CHUNK, Context, chunks, gamma_of_axial
from .roots import illinois, illinois_many

#: the strain beyond which no stage goes
GAMMA_LIMIT = gamma_of_axial(AXIAL_STRAIN_LIMIT)


def equilibrium_strain(ctx: Context, gamma0: float, q: float, p: float) -> float | None:
    """First strain from gamma0, in the direction of creep, where the law's q^s = q; None if there is none."""
    found = _equilibrium_strain_alone(ctx.law.quasi_static_stress, ctx.par, float(gamma0), float(q), float(p))
    return None if math.isnan(found) else found


#: distances from the creep's start at which the first sign change of q^s - q is looked for
_EQUILIBRIUM_STEPS = np.concatenate([[0.0], np.logspace(-12, math.log10(GAMMA_LIMIT * 1.5), 1200)])


def equilibrium_strains(par: ModelParameters, gamma0: np.ndarray, q: np.ndarray, p: np.ndarray, law: ConstitutiveLaw = LAWS["unified"]) -> np.ndarray:
    """equilibrium_strain of many cases at once (stacked parameters); NaN where there is none."""
    quasi_static_stress = law.quasi_static_stress
    n = gamma0.size
    if n == 1 and not par.varying:
        return np.array([_equilibrium_strain_alone(quasi_static_stress, par, float(gamma0[0]), float(q[0]), float(p[0]))])
    owner = np.arange(n)
    cases = parameters_at(par, owner)
    qs0 = np.asarray(quasi_static_stress(cases, gamma0, p), dtype=float)
    out = np.full(n, np.nan)
    at_rest = qs0 == q
    out[at_rest] = gamma0[at_rest]
    direction = np.where(q > qs0, 1.0, -1.0)
    steps = _EQUILIBRIUM_STEPS
    # The first sign change on the grid, a few cases at a time (the grid is large).
    lo = np.zeros((n, 3))  # per case: strain and q^s - q on both sides of the change, and whether there is one
    hi = np.zeros((n, 2))
    for sl in chunks(n, max(1, CHUNK // steps.size)):
        grid = gamma0[sl, None] + direction[sl, None] * steps[None, :]
        g = quasi_static_stress(parameters_at(par, owner[sl, None]), grid, p[sl, None] + 0.0 * grid) - q[sl, None]
        crossed = (np.sign(g) != np.where(g[:, :1] >= 0, 1.0, -1.0)) & ~at_rest[sl, None]
        k = np.argmax(crossed, axis=1)
        rows = np.arange(grid.shape[0])
        lo[sl] = np.stack([grid[rows, k - 1], g[rows, k - 1], crossed.any(axis=1)], axis=1)
        hi[sl] = np.stack([grid[rows, k], g[rows, k]], axis=1)
    rows = np.nonzero(lo[:, 2] > 0)[0]
    if rows.size:

        def residual(x: np.ndarray, idx: np.ndarray) -> np.ndarray:
            r = rows[idx]
            if np.ndim(r) == 0:  # one bracket, solved by the scalar method: plain floats are far cheaper than numpy's
                return float(quasi_static_stress(parameters_at(par, r), float(x), float(p[r]))) - float(q[r])
            return quasi_static_stress(parameters_at(par, r), x, p[r]) - q[r]

        out[rows] = illinois_many(residual, lo[rows, 0], hi[rows, 0], lo[rows, 1], hi[rows, 1], xtol=1e-15)
    return out


def _equilibrium_strain_alone(quasi_static_stress, par: ModelParameters, gamma0: float, q: float, p: float) -> float:
    """equilibrium_strains for one case, in floats: the same grid and the same root, without per-case arrays."""
    qs0 = float(quasi_static_stress(par, gamma0, p))
    if qs0 == q:
        return gamma0
    grid = gamma0 + (1.0 if q > qs0 else -1.0) * _EQUILIBRIUM_STEPS
    g = quasi_static_stress(par, grid, p) - q
    crossed = np.nonzero(np.sign(g) != (1.0 if g[0] >= 0 else -1.0))[0]
    if not crossed.size:
        return math.nan
    k = int(crossed[0])
    return illinois(lambda x: float(quasi_static_stress(par, x, p)) - q, float(grid[k - 1]), float(grid[k]), float(g[k - 1]), float(g[k]), xtol=1e-15)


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
        gamma[plateau] = _first_reach(lambda x: quasi_static_stress(par, x, p_flat[plateau]), target[plateau], hi[plateau])
    roots = np.nonzero(f_hi > 0)[0]
    if roots.size:

        def residual(x, idx):
            if np.ndim(idx) == 0:  # one root, by the scalar method in floats
                return float(quasi_static_stress(par, float(x), float(p_flat[roots[idx]]))) - float(target[roots[idx]])
            return quasi_static_stress(par, x, p_flat[roots[idx]]) - target[roots[idx]]

        gamma[roots] = illinois_many(residual, lo[roots], hi[roots], f_lo[roots], f_hi[roots], xtol=1e-15)
    return sign * gamma.reshape(q.shape)


def _first_reach(stress, target: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The smallest strain in [0, hi] where stress(strain) >= target, by vectorised bisection."""
    lo = np.zeros_like(target)
    hi = hi.copy()
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        above = stress(mid) >= target
        hi = np.where(above, mid, hi)
        lo = np.where(above, lo, mid)
        if np.all(hi - lo <= 1e-15 * np.maximum(hi, 1e-300)):
            break
    return hi
