"""Multistart bounded least squares, and the statistics of the optimum.

Work is shared between starts: every scrambled-Sobol candidate inside the bounds
costs one evaluation (screening), and only the best few are refined by
`scipy.optimize.least_squares` (trust region reflective). The report keeps every
refined start's optimum so that a second minimum is visible.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .objective import Objective
from .spec import FitSpec

Progress = Callable[[str], None]


@dataclass
class Start:
    z0: np.ndarray
    screen_cost: float
    z: np.ndarray | None = None
    cost: float = math.nan
    evaluations: int = 0
    message: str = ""
    jacobian: np.ndarray | None = None  # at z, from the refinement (None when it joined another optimum)
    residuals: np.ndarray | None = None


@dataclass
class Optimum:
    z: np.ndarray
    cost: float
    jacobian: np.ndarray
    residuals: np.ndarray
    starts: list[Start] = field(default_factory=list)
    evaluations: int = 0
    forward_runs: int = 0
    wall_time_s: float = 0.0


def candidates(spec: FitSpec) -> np.ndarray:
    """Randomly shifted Halton points in [0, 1]^n (the user's start first, when one is given).

    Halton's sequence is written here rather than taken from scipy.stats.qmc: importing scipy.stats
    costs a fit's process about a second before its first run, more than a whole fit of a few tests.
    """
    n = len(spec.parameters)
    count = spec.options.starts
    points = halton(count, n, spec.options.seed)
    if any(p.start is not None for p in spec.parameters):
        user = np.array([p.to_unit(p.start) if p.start is not None else 0.5 for p in spec.parameters])
        points = np.vstack([user, points])[:count] if count > 1 else user[None, :]
    return points


_PRIMES = (2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53, 59, 61, 67, 71, 73, 79, 83, 89, 97, 101, 103, 107, 109, 113)


def halton(count: int, dims: int, seed: int) -> np.ndarray:
    """`count` points of Halton's sequence in `dims` dimensions (one prime base each, the first point skipped),
    shifted by a seeded random vector modulo 1 (Cranley-Patterson): low discrepancy, and reproducible."""
    if dims > len(_PRIMES):
        return np.random.default_rng(seed).random((count, dims))
    index = np.arange(1, count + 1)
    out = np.empty((count, dims))
    for d in range(dims):
        base, k, value, scale = _PRIMES[d], index.copy(), np.zeros(count), 1.0
        while np.any(k > 0):
            scale /= base
            value += scale * (k % base)
            k //= base
        out[:, d] = value
    return (out + np.random.default_rng(seed).random(dims)) % 1.0


#: starts screened together: large enough to amortise each stage's evaluation, small enough for steady progress
SCREEN_BATCH = 256


def minimise(spec: FitSpec, progress: Progress | None = None, objective: Objective | None = None, workers: int = 1) -> Optimum:
    """Screen the candidates, refine the best `polish` of them, keep the best optimum.

    The search runs the forward model at the `search_accuracy` preset; the best
    optimum is then refined once more, and its statistics taken, at the protocols'
    own accuracy.
    """
    clock = time.perf_counter()
    final = objective or Objective(spec)
    coarse = spec.options.search_accuracy
    obj = Objective(spec, accuracy=coarse) if coarse is not None else final
    used = [obj] if obj is final else [obj, final]  # every objective that ran, for the counts
    say = progress or (lambda message: None)
    pts = candidates(spec)
    # The starts run as batches (every stage one model evaluation for a batch), with progress between them.
    starts = []
    for k in range(0, len(pts), SCREEN_BATCH):
        say(f"screening starts: {k}/{len(pts)} done")
        batch = list(pts[k : k + SCREEN_BATCH])
        starts.extend(Start(z0, obj.cost_of(r)) for z0, r in zip(batch, obj.residuals_many(batch)))
    starts.sort(key=lambda s: (not math.isfinite(s.screen_cost), s.screen_cost))
    if final is not obj and _same_residuals(final.residuals(starts[0].z0), obj.residuals(starts[0].z0)):
        # The looser preset changes nothing the fit can see (creep by quadrature and strain control are
        # exact at any preset): one level, at the fit's own tolerance.
        obj = final
    chosen = starts[: spec.options.polish]
    search_tol = max(spec.options.tolerance, SEARCH_TOLERANCE) if final is not obj else spec.options.tolerance
    extra_evaluations = extra_runs = 0
    if workers > 1 and len(chosen) > 1:
        from ..pool import worker_pool

        say(f"refining {len(chosen)} starts on {workers} processes")
        with worker_pool(min(workers, len(chosen))) as pool:
            accuracy = coarse if obj is not final else None  # the search's own choice, as refining in turn takes it
            refined = pool.map(_refine_alone, [spec] * len(chosen), [s.z0 for s in chosen], [accuracy] * len(chosen), [search_tol] * len(chosen))
            for start, (z, cost, evaluations, runs, message) in zip(chosen, refined):
                start.z, start.cost, start.evaluations, start.message = z, cost, evaluations, message
                extra_evaluations += evaluations
                extra_runs += runs
        _as_in_turn(chosen, spec.options.tolerance)
    else:
        found: list[np.ndarray] = []
        for k, start in enumerate(chosen):
            before = obj.evaluations
            report = lambda it, cost: say(f"refining start {k + 1}/{len(chosen)}: iteration {it}, cost {cost:.4g}")  # noqa: E731
            try:
                start.z, start.message, start.jacobian, start.residuals = _refine(obj, start.z0, report, search_tol, found)
            except _Joined as joined:
                # This start's path reached an optimum found already: it would only repeat it.
                start.z, start.message = joined.z, f"joined the optimum of start {joined.index + 1}"
            start.cost = obj.cost(start.z)
            start.evaluations = obj.evaluations - before
            found.append(start.z)
            # Two refined starts that agree: the optimum is found, the others would repeat it.
            if k >= 1 and _same_optimum([s for s in chosen[: k + 1] if s.z is not None], spec.options.tolerance):
                break
    best = min((s for s in starts if s.z is not None), key=lambda s: s.cost)
    z, J, r = best.z, best.jacobian, best.residuals
    if final is not obj:
        say("refining the best optimum at full accuracy")
        z, _, J, r = _refine(final, best.z)
    elif J is None or r is None:
        J, r = final.jacobian(z), final.residuals(z)
    evaluations = sum(o.evaluations for o in used) + extra_evaluations
    runs = sum(o.forward_runs for o in used) + extra_runs
    return Optimum(z, final.cost(z), J, r, starts, evaluations, runs, time.perf_counter() - clock)


#: the search's refinements stop at this tolerance (or the fit's, if looser); the final one uses the fit's own
SEARCH_TOLERANCE = 1e-5


#: a refinement whose path comes this close (in the unit coordinates) to a known optimum joins it
JOIN_DISTANCE = 0.15


class _Joined(Exception):
    def __init__(self, z: np.ndarray, index: int):
        self.z = z
        self.index = index


def _refine(
    obj: Objective,
    z0: np.ndarray,
    report: Callable[[int, float], None] | None = None,
    tolerance: float | None = None,
    known: list[np.ndarray] | None = None,
):
    """Bounded trust-region least squares from z0, with the objective's own forward-difference Jacobian.

    Returns the optimum, the solver's message, and the Jacobian and residuals there.
    With `known` optima, raises _Joined as soon as an accepted point lies next to one.
    """
    from scipy.optimize import least_squares

    opts = obj.spec.options
    tol = opts.tolerance if tolerance is None else tolerance
    iteration = [0]

    def jac(z):
        iteration[0] += 1
        for i, other in enumerate(known or []):
            if float(np.max(np.abs(z - other))) < JOIN_DISTANCE:
                raise _Joined(np.array(other), i)
        if report:
            report(iteration[0], obj.cost(z))
        return obj.jacobian(z)

    res = least_squares(
        obj.residuals,
        z0,
        jac=jac,
        bounds=(0.0, 1.0),
        method="trf",
        loss=obj.loss(),
        ftol=tol,
        xtol=tol,
        # ftol and xtol are relative; the gradient's is not: taken relative to the starting cost, the stopping
        # rule is scale-free (a test's weight, or noise-free data with a cost near zero, cannot stop it early).
        # (floored at a few machine epsilons, below which scipy ignores the test: a cost of 0 stops by ftol)
        gtol=max(tol * obj.cost(z0), 1e-15),
        max_nfev=max(10, opts.max_evaluations // (len(obj.spec.parameters) + 1)),
    )
    z = np.clip(res.x, 0.0, 1.0)
    if not np.array_equal(z, res.x):
        return z, str(res.message), obj.jacobian(z), obj.residuals(z)
    return z, str(res.message), np.asarray(res.jac), obj.residuals(z)


def _refine_alone(spec: FitSpec, z0: np.ndarray, accuracy: str | None, tolerance: float):
    """One refinement in a worker process, at the accuracy and tolerance the search chose."""
    obj = Objective(spec, accuracy=accuracy)
    z, message, _, _ = _refine(obj, z0, tolerance=tolerance)
    return z, obj.cost(z), obj.evaluations, obj.forward_runs, message


def _as_in_turn(chosen: list[Start], tolerance: float) -> None:
    """Starts refined side by side, given the outcome of refining them in turn: a start that ends next to an
    optimum found before it joins that one, and after two that agree the others count as not refined. So the
    fit's answer does not depend on the number of processes (where a start's path ends next to where it passed)."""
    for k, start in enumerate(chosen):
        earlier = next((i for i, other in enumerate(chosen[:k]) if float(np.max(np.abs(start.z - other.z))) < JOIN_DISTANCE), None)
        if earlier is not None:
            start.z, start.cost, start.message = chosen[earlier].z, chosen[earlier].cost, f"joined the optimum of start {earlier + 1}"
        if k >= 1 and _same_optimum(chosen[: k + 1], tolerance):
            for later in chosen[k + 1 :]:
                later.z, later.cost = None, math.nan
            return


def _same_residuals(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.allclose(a, b, rtol=1e-9, atol=1e-12 * (float(np.max(np.abs(a))) or 1.0)))


def _same_optimum(done: list[Start], tolerance: float) -> bool:
    costs = sorted(s.cost for s in done)
    if len(costs) < 2:
        return False
    a, b = costs[0], costs[1]
    return abs(b - a) <= max(1e-6, 100 * tolerance) * max(abs(a), 1e-300)


# --- statistics ------------------------------------------------------------------------


@dataclass
class Statistics:
    stderr_coord: np.ndarray  # in the statistics coordinate (ln for log-scaled parameters)
    covariance: np.ndarray
    correlation: np.ndarray
    dof: int
    t95: float
    sensitivity: np.ndarray  # column norms of the Jacobian in the unit coordinates, relative to the largest


def statistics(obj: Objective, opt: Optimum, predictions, held: tuple[int, ...] = ()) -> Statistics:
    """Covariance from the Jacobian at the optimum, robust to how the tests were weighted.

    The sandwich form (J'J)^-1 J' V J (J'J)^-1, with V the residual variance at each
    point, estimated at the optimum as a running mean of the squared residuals along
    each test and quantity: the intervals stay honest whatever weights the user chose
    and wherever the noise is larger (q against a measured strain at small strain),
    and reduce to the usual s^2 (J'J)^-1 for uniform noise and matching weights.

    `held` parameters (those the tests do not determine) are taken as fixed: the others'
    covariance is conditional on them, and their own rows and columns are NaN, so that an
    undetermined direction does not make every correlation +/-1.
    """
    from scipy.special import stdtrit

    spans = np.array([p.span for p in obj.spec.parameters])
    n_all = spans.size
    kept = [j for j in range(n_all) if j not in held]
    J = (opt.jacobian / spans)[:, kept]  # d r / d theta, theta = value or ln(value)
    r = opt.residuals
    groups = _groups(obj, predictions)
    n_used = int(np.count_nonzero(groups >= 0))
    p = J.shape[1]
    variance = np.zeros(r.size)
    for g in np.unique(groups[groups >= 0]):
        sel = groups == g
        n_g = int(np.count_nonzero(sel))
        dof_g = max(n_g - p * n_g / max(n_used, 1), 1.0)
        # Local, not one per group: the noise seen in q against a measured strain grows with
        # the slope (strain noise times stiffness), so its variance changes along a test.
        variance[sel] = running_mean(r[sel] ** 2, LOCAL_VARIANCE_POINTS) * n_g / dof_g
    A = J.T @ J
    # A near-null direction keeps its (huge) variance: a truncated pseudo-inverse would give it none, and
    # a parameter the tests cannot determine a narrow interval.
    lam, V = np.linalg.eigh(A)
    top = float(lam.max()) if lam.size and lam.max() > 0 else 1.0
    Ainv = (V / np.maximum(lam, EIGEN_FLOOR * top)) @ V.T
    meat = J.T @ (variance[:, None] * J)
    cov = Ainv @ meat @ Ainv
    cov = 0.5 * (cov + cov.T)
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(se, se)
    corr = np.clip(np.where(np.isfinite(corr), corr, 0.0), -1.0, 1.0)
    np.fill_diagonal(corr, 1.0)
    dof = max(n_used - n_all, 1)
    norms = np.linalg.norm(opt.jacobian, axis=0)
    top = float(norms.max()) if norms.size and norms.max() > 0 else 1.0
    full_se, full_cov, full_corr = np.full(n_all, np.nan), np.full((n_all, n_all), np.nan), np.full((n_all, n_all), np.nan)
    full_se[kept] = se
    full_cov[np.ix_(kept, kept)] = cov
    full_corr[np.ix_(kept, kept)] = corr
    for j in held:
        full_corr[j, j] = 1.0
    return Statistics(full_se, full_cov, full_corr, dof, float(stdtrit(dof, 0.975)), norms / top)


#: the smallest eigenvalue of J'J kept, relative to the largest
EIGEN_FLOOR = 1e-15
#: points each side in the running estimate of the residual variance
LOCAL_VARIANCE_POINTS = 15


def running_mean(x: np.ndarray, half: int) -> np.ndarray:
    if x.size <= 2 * half + 1:
        return np.full(x.size, float(x.mean()))
    c = np.concatenate([[0.0], np.cumsum(x)])
    i = np.arange(x.size)
    lo = np.clip(i - half, 0, x.size)
    hi = np.clip(i + half + 1, 0, x.size)
    return (c[hi] - c[lo]) / (hi - lo)


def _groups(obj: Objective, predictions) -> np.ndarray:
    """A group id (test, quantity) per residual; -1 where a point is not compared."""
    out = []
    for i, pred in enumerate(predictions):
        g = 2 * i + pred.quantity
        out.append(np.where(pred.compared, g, -1))
    return np.concatenate(out)
