"""The Bayesian route: the posterior of the fitted parameters, sampled with emcee's ensemble sampler.

Priors are the fit's bounds: uniform in each parameter's coordinate (log-uniform
where `scale: log`). The noise of each test's quantity is unknown and estimated:
with Jeffreys' prior on its standard deviation and the deviation integrated out,
each (test, quantity) contributes -n/2 log(SSE) to the log-likelihood, the errors weighted by
the noise's shape along the test as the least-squares residuals show it (the noise's
scale is what is estimated). With
`options.noise` given per quantity, the likelihood is Gaussian with that noise.
All walkers of a step are evaluated together, one batch of forward runs per
stage (the same path as `run_batch`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from contextlib import contextmanager
from typing import Any, Callable, Iterator

import numpy as np

from .. import kernels
from ..errors import InputError
from ..memory import keep_freed_memory
from .forward import Q, QUANTITY_NAMES, STRAIN
from .objective import Objective
from .optimize import LOCAL_VARIANCE_POINTS, running_mean
from .spec import si_unit_of

#: walkers per fitted parameter (emcee needs at least two per dimension). More walkers and fewer steps for the
#: same forward runs: each move evaluates half the walkers together, and a batch's cost per case falls with its
#: size. Fewer steps leave each walker a shorter chain, which split R-hat (over the walkers) holds against: on the
#: synthetic problem, 32 x 400 gives R-hat 1.06-1.12 in 0.61 of the time of 16 x 800 (1.02-1.05); 64 x 200 takes
#: 0.50 of it, but leaves R-hat at 1.15-1.18.
WALKERS_PER_PARAMETER = 8
MIN_WALKERS = 32
DEFAULT_STEPS = 400
#: chains whose R-hat exceeds this have not mixed
RHAT_MIXED = 1.1
#: spread of the starting walkers around the least-squares optimum, in the unit coordinates
START_SPREAD = 1e-3


@dataclass
class Posterior:
    names: list[str]
    units: list[str]
    chain: np.ndarray  # (steps, walkers, parameters), SI values
    log_prob: np.ndarray  # (steps, walkers)
    burn_in: int
    summary: dict[str, dict[str, Any]]
    noise: dict[str, dict[str, float]]  # per test and quantity: posterior median of the noise's standard deviation
    acceptance: float
    forward_runs: int
    wall_time_s: float
    kernels: str = "numpy"  # the inner loops the forward runs took (triaxlab.kernels)
    processes: int = 1  # the processes the walkers were evaluated on (the chain is the same on any number)
    predictive: list[dict[str, np.ndarray]] = field(default_factory=list)  # per test: x, low, median, high

    def as_dict(self) -> dict[str, Any]:
        return {
            "sampler": "emcee ensemble, differential-evolution moves (80 %) and snooker moves (20 %)",
            "walkers": int(self.chain.shape[1]),
            "steps": int(self.chain.shape[0]),
            "burn_in": self.burn_in,
            "acceptance_fraction": self.acceptance,
            "forward_runs": self.forward_runs,
            "wall_time_s": self.wall_time_s,
            "kernels": self.kernels,
            "processes": self.processes,
            "parameters": self.summary,
            "noise": self.noise,
            "file": "posterior.h5",
        }


def require_emcee():
    try:
        import emcee
    except ImportError:
        raise InputError(
            "fit --sample needs emcee, an optional extra: pip install 'triaxlab[bayes]' (or pip install emcee)", file="--sample"
        ) from None
    return emcee


class LogPosterior:
    """log p(z | data) for many z at once (vectorised over walkers)."""

    def __init__(self, obj: Objective, noise: dict[int, float] | None = None, z_opt: np.ndarray | None = None):
        self.obj = obj
        self.groups = [(i, code) for i in range(len(obj.models)) for code in (Q, STRAIN)]
        self.noise = noise or {}
        # The noise's shape along each test (a load cell's error grows with q; q read against a measured strain
        # is noisiest where the curve is steep), from the least-squares residuals as the intervals take it; its
        # scale per (test, quantity) is what the posterior estimates.
        self.shape: list[np.ndarray | None] = [None] * len(obj.models)
        if z_opt is not None:
            for t, pred in enumerate(obj.predictions(z_opt)):
                err = pred.value - obj.models[t].measured(pred.quantity)
                shape = np.ones(err.size)
                for code in (Q, STRAIN):
                    sel = pred.compared & (pred.quantity == code)
                    if np.count_nonzero(sel) > 2 * LOCAL_VARIANCE_POINTS:
                        local = np.sqrt(running_mean(err[sel] ** 2, LOCAL_VARIANCE_POINTS))
                        shape[sel] = local / max(float(np.sqrt(np.mean(err[sel] ** 2))), 1e-300)
                self.shape[t] = np.maximum(shape, 1e-3)
        self._pool = None
        #: the processes the walkers are evaluated on
        self.processes = 1

    @contextmanager
    def spread_over(self, workers: int) -> Iterator[None]:
        """Evaluate the walkers on `workers` processes for a with-block (in this process where workers is 1). Each
        walker's value depends on its own parameters only, so the chain is the same on any number of processes."""
        if workers <= 1:
            yield
            return
        from ..pool import worker_pool

        with worker_pool(workers, _start_worker, (self.obj, self.noise, self.shape, kernels.in_use())) as pool:
            self._pool, self.processes = pool, workers
            try:
                yield
            finally:
                self._pool = None

    def group_sse(self, zs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per z and group: the sum of squared errors in SI (inf where a run failed), and the number of compared points."""
        if self._pool is None or len(zs) < 2:
            return self._group_sse_here(zs)
        parts = list(self._pool.map(_worker_group_sse, np.array_split(np.asarray(zs), min(self.processes, len(zs)))))
        self.obj.evaluations += len(zs)
        for _, _, runs in parts:
            for model, n in zip(self.obj.models, runs):
                model.runs += n
        return np.concatenate([sse for sse, _, _ in parts]), np.concatenate([count for _, count, _ in parts])

    def _group_sse_here(self, zs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        per_test = self.obj.predictions_many(list(zs))
        sse = np.zeros((len(zs), len(self.groups)))
        count = np.zeros((len(zs), len(self.groups)), dtype=int)
        for g, (t, code) in enumerate(self.groups):
            model = self.obj.models[t]
            for w, pred in enumerate(per_test[t]):
                sel = pred.compared & (pred.quantity == code)
                err = pred.value[sel] - model.measured(pred.quantity)[sel]
                if self.shape[t] is not None and not self.noise.get(code):
                    err = err / self.shape[t][sel]
                sse[w, g] = float(err @ err) if not pred.failure else np.inf
                count[w, g] = int(np.count_nonzero(sel))
        return sse, count

    def __call__(self, zs: np.ndarray) -> np.ndarray:
        zs = np.atleast_2d(zs)
        out = np.full(zs.shape[0], -np.inf)
        inside = np.all((zs >= 0.0) & (zs <= 1.0), axis=1)
        if not np.any(inside):
            return out
        sse, count = self.group_sse(zs[inside])
        logl = np.zeros(sse.shape[0])
        for g, (i, code) in enumerate(self.groups):
            n = count[:, g]
            if self.noise.get(code):
                sigma = self.noise[code]
                logl += -0.5 * sse[:, g] / sigma**2
            else:
                with np.errstate(divide="ignore"):
                    logl += np.where(n > 0, -0.5 * n * np.log(np.maximum(sse[:, g], 1e-300)), 0.0)
        logl = np.where(np.isfinite(logl), logl, -np.inf)
        out[inside] = logl
        return out


#: a pool worker's own copy of the posterior (set once by _start_worker)
_IN_WORKER: LogPosterior | None = None


def _start_worker(obj: Objective, noise: dict[int, float], shape: list, kernel_mode: str) -> None:
    global _IN_WORKER
    keep_freed_memory()
    kernels.use(kernel_mode)
    _IN_WORKER = LogPosterior(obj, noise)
    _IN_WORKER.shape = shape


def _worker_group_sse(zs: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """In a worker: group_sse for some walkers, and the forward runs it took per test (the coordinator counts them)."""
    models = _IN_WORKER.obj.models
    before = [m.runs for m in models]
    sse, count = _IN_WORKER.group_sse(zs)
    return sse, count, [m.runs - b for m, b in zip(models, before)]


def sample(
    obj: Objective,
    z_opt: np.ndarray,
    undetermined: list[int],
    *,
    steps: int = DEFAULT_STEPS,
    walkers: int | None = None,
    seed: int = 0,
    noise: dict[int, float] | None = None,
    progress: Callable[[str], None] | None = None,
    covariance: np.ndarray | None = None,
    workers: int = 1,
) -> Posterior:
    """Sample the posterior from the least-squares optimum.

    The walkers start from the Laplace approximation (the optimum and the linearised covariance, in the
    unit coordinates), so that little of the chain is burn-in; undetermined parameters start across
    their whole bounds, so that the chain cannot mistake the start for the answer. With workers > 1 each
    step's walkers are split over that many processes (the same chain, sooner).
    """
    emcee = require_emcee()
    clock = time.perf_counter()
    spec = obj.spec
    ndim = len(spec.parameters)
    nwalkers = walkers or max(WALKERS_PER_PARAMETER * ndim, MIN_WALKERS)
    if nwalkers < 2 * ndim or nwalkers % 2:
        raise InputError(f"--walkers must be even and at least {2 * ndim} (twice the fitted parameters), got {nwalkers}", file="--walkers")
    rng = np.random.default_rng(seed)
    determined = [j for j in range(ndim) if j not in undetermined]
    p0 = np.tile(np.asarray(z_opt, dtype=float), (nwalkers, 1))
    if covariance is not None and determined:
        sub = np.asarray(covariance)[np.ix_(determined, determined)]
        lam, V = np.linalg.eigh(0.5 * (sub + sub.T))
        draws = rng.standard_normal((nwalkers, len(determined))) * np.sqrt(np.clip(lam, 0.0, 0.25**2))
        p0[:, determined] += draws @ V.T
    else:
        p0 += START_SPREAD * rng.standard_normal((nwalkers, ndim))
    p0 = np.clip(p0, 1e-9, 1 - 1e-9)
    for j in undetermined:
        p0[:, j] = rng.uniform(0.0, 1.0, nwalkers)
    # Thousands of batches of a few dozen cases each: their arrays reused, not faulted in afresh each time.
    keep_freed_memory()
    log_post = LogPosterior(obj, noise, z_opt)
    runs_before = obj.forward_runs
    # Differential-evolution moves (with a snooker share), as emcee's documentation recommends for correlated
    # posteriors: on the synthetic problem R-hat 1.10 against the stretch move's 1.42 at the same cost.
    moves = [(emcee.moves.DEMove(), 0.8), (emcee.moves.DESnookerMove(), 0.2)]
    sampler = emcee.EnsembleSampler(nwalkers, ndim, log_post, vectorize=True, moves=moves)
    sampler.random_state = np.random.RandomState(seed).get_state()  # the moves' own generator, seeded: a run repeats
    report_every = max(steps // 20, 1)
    where = f" on {workers} processes" if workers > 1 else ""
    burn = steps // 2
    with log_post.spread_over(workers):
        for k, _ in enumerate(sampler.sample(p0, iterations=steps), start=1):
            if progress and k % report_every == 0:
                progress(f"sampling the posterior: step {k}/{steps} ({nwalkers} walkers{where})")
        z_chain = sampler.get_chain()
        noise_out = _noise_summary(obj, log_post, z_chain[burn:], noise)
    values = np.stack([np.vectorize(p.from_unit)(z_chain[..., j]) for j, p in enumerate(spec.parameters)], axis=-1)
    kept = values[burn:]
    flat = kept.reshape(-1, ndim)
    tau = _autocorr_time(z_chain[burn:])
    summary = {}
    for j, p in enumerate(spec.parameters):
        lo, med, hi = np.percentile(flat[:, j], [2.5, 50.0, 97.5])
        summary[p.name] = {
            "median": float(med),
            "ci95": [float(lo), float(hi)],
            "prior": [p.low, p.high],
            "prior_scale": "log-uniform" if p.log else "uniform",
            "ess": float(flat.shape[0] / tau[j]) if math.isfinite(tau[j]) and tau[j] > 0 else float("nan"),
            "rhat": rhat(kept[:, :, j]),
            "spans_prior": bool(_span_share(flat[:, j], p) > 0.8),
        }
    post = Posterior(
        names=[p.name for p in spec.parameters],
        units=[si_unit_of(p.name) for p in spec.parameters],
        chain=values,
        log_prob=sampler.get_log_prob(),
        burn_in=burn,
        summary=summary,
        noise=noise_out,
        acceptance=float(np.mean(sampler.acceptance_fraction)),
        forward_runs=obj.forward_runs - runs_before,
        wall_time_s=time.perf_counter() - clock,
        kernels=kernels.in_use(),
        processes=log_post.processes,
    )
    post.predictive = predictive_bands(obj, z_chain[burn:], rng)
    return post


def _span_share(x: np.ndarray, p) -> float:
    """The share of the prior's range (in its own coordinate) that the central 95 % of the samples covers."""
    lo, hi = np.percentile(x, [2.5, 97.5])
    return float((p.to_unit(hi) - p.to_unit(lo)))


def _autocorr_time(chain: np.ndarray) -> np.ndarray:
    """Integrated autocorrelation time per parameter (emcee's estimator, without its length check)."""
    import emcee

    import logging

    logger = logging.getLogger("emcee.autocorr")
    level = logger.level
    logger.setLevel(logging.ERROR)  # a short chain is reported in the summary (R-hat), not as a log line
    try:
        return np.asarray(emcee.autocorr.integrated_time(chain, quiet=True), dtype=float)
    except Exception:  # noqa: BLE001 - a chain too short to estimate from has no ESS
        return np.full(chain.shape[2], np.nan)
    finally:
        logger.setLevel(level)


def rhat(chains: np.ndarray) -> float:
    """Split R-hat (Gelman-Rubin) of one parameter, chains as (steps, walkers): each walker's halves are two chains."""
    n = chains.shape[0] // 2
    if n < 2:
        return float("nan")
    split = np.concatenate([chains[:n], chains[n : 2 * n]], axis=1)
    means = split.mean(axis=0)
    within = float(np.mean(split.var(axis=0, ddof=1)))
    between = float(n * means.var(ddof=1))
    if within <= 0:
        return float("nan")
    return math.sqrt(((n - 1) / n * within + between / n) / within)


def _noise_summary(obj, log_post: LogPosterior, z_kept, noise) -> dict[str, dict[str, float]]:
    """The noise's standard deviation per test and quantity, at 200 posterior draws (median), in the data's units."""
    from .forward import QUANTITY_UNITS

    draws = z_kept.reshape(-1, z_kept.shape[2])
    pick = draws[np.linspace(0, draws.shape[0] - 1, min(200, draws.shape[0])).astype(int)]
    sse, count = log_post.group_sse(pick)
    out: dict[str, dict[str, float]] = {}
    for g, (i, code) in enumerate(log_post.groups):
        if not np.any(count[:, g]):
            continue
        unit, k = QUANTITY_UNITS[code]
        given = (noise or {}).get(code)
        sigma = given if given else float(np.median(np.sqrt(sse[:, g] / np.maximum(count[:, g], 1))))
        out.setdefault(obj.spec.tests[i].name, {})[QUANTITY_NAMES[code]] = {"sd": sigma * k, "unit": unit, "given": bool(given)}
    return out


def predictive_bands(obj: Objective, z_kept: np.ndarray, rng: np.random.Generator, draws: int = 60) -> list[dict[str, np.ndarray]]:
    """Per test, the 2.5/50/97.5 % of the model over posterior draws at every reading (SI)."""
    flat = z_kept.reshape(-1, z_kept.shape[2])
    pick = flat[rng.choice(flat.shape[0], size=min(draws, flat.shape[0]), replace=False)]
    per_test = obj.predictions_many(list(pick))
    out = []
    for preds in per_test:
        values = np.array([p.value for p in preds])
        lo, med, hi = np.nanpercentile(values, [2.5, 50, 97.5], axis=0)
        out.append({"low": lo, "median": med, "high": hi, "quantity": preds[0].quantity})
    return out


def write_posterior(post: Posterior, path) -> None:
    """posterior.h5: the chain (SI), its log-probabilities, and what each axis is."""
    import h5py

    with h5py.File(path, "w") as f:
        d = f.create_dataset("chain", data=post.chain, compression="gzip")
        d.attrs["dimensions"] = "step, walker, parameter"
        d.attrs["parameters"] = post.names
        d.attrs["units"] = post.units
        f.create_dataset("log_prob", data=post.log_prob, compression="gzip").attrs["dimensions"] = "step, walker"
        f.attrs["burn_in"] = post.burn_in
        f.attrs["note"] = "samples after burn_in steps are the posterior; priors are the fit's bounds (log-uniform where scale: log)"
