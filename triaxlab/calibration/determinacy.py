"""What the tests determine: weak directions of the fit, profile intervals, and which parameters are not determined.

The linearised interval (the Jacobian's covariance) is trusted only where the
cost is well described by its quadratic form within the bounds. Elsewhere the
interval comes from the profile of the cost: one parameter is held at a value,
the others are re-optimised, and the interval is where the cost stays within
the noise (the 95 % point of chi-square with one degree of freedom, in units of
the residual variance). A parameter whose profile stays within the noise up to
both of its bounds is *not determined* by the tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .objective import Objective
from .optimize import EIGEN_FLOOR, Optimum

#: the 95 % point of chi-square with one degree of freedom
CHI2_95 = 3.841458820694124
#: a direction whose 95 % half-width (in the unit coordinates, where the bounds span 1) exceeds this is weak
WEAK_HALF_WIDTH = 0.25
#: the smallest misfit, relative to a test's scale, the comparison resolves (the solver's error and the
#: interpolation's lie below it): noise-free data does not make every direction look determined
MODEL_NOISE = 1e-6
#: a parameter's share of a weak direction above which it is named in it
LOADING = 0.3
#: a profile point this far below the optimum's cost (as a share of the noise rise) means the fit had not converged
BETTER = 0.05
#: where the loose parameters also start, in the unit coordinates, at every profile point
LOOSE_STARTS = (0.1, 0.5, 0.9)
#: bisections that narrow a crossing of the noise rise
BISECTIONS = 6
#: steps of the profile walk on each side before it gives up (it doubles its step each time)
PROFILE_STEPS = 10


@dataclass
class WeakDirection:
    """A direction in the unit coordinates along which the cost moves by less than the noise over the bounds."""

    vector: np.ndarray
    half_width: float  # 95 % half-width along the direction, in the unit coordinates
    names: list[str]  # the parameters with a large share of it

    def describe(self) -> str:
        if len(self.names) == 1:
            return f"{self.names[0]} alone"
        return " and ".join([", ".join(self.names[:-1]), self.names[-1]]) if len(self.names) > 2 else " and ".join(self.names)


@dataclass
class Profile:
    """One parameter's profile: its interval in the unit coordinates, None on a side the cost never leaves the noise."""

    low: float | None
    high: float | None
    better: tuple[float, np.ndarray] | None = None  # a point the profile found with a lower cost than the optimum

    @property
    def determined(self) -> bool:
        return self.low is not None and self.high is not None


@dataclass
class Determinacy:
    residual_variance: float
    covariance_unit: np.ndarray  # linearised, in the unit coordinates (eigenvalues floored, never truncated)
    information: np.ndarray  # J'J / residual variance: the tests' information on the unit coordinates
    weak: list[WeakDirection]
    profiles: dict[int, Profile]

    def partners(self, j: int, names: list[str]) -> list[str]:
        """The parameters that share a weak direction with parameter j."""
        out: list[str] = []
        for w in self.weak:
            if names[j] in w.names:
                out += [n for n in w.names if n != names[j] and n not in out]
        return out


def noise_level(obj: Objective, opt: Optimum, dof: int) -> tuple[float, float]:
    """(residual variance, the cost rise of the 95 % interval), never below the comparison's own resolution."""
    n = max(int(opt.residuals.size), 1)
    variance = max(2.0 * opt.cost / max(dof, 1), MODEL_NOISE**2 / n)
    return variance, 0.5 * variance * CHI2_95


def analyse(obj: Objective, opt: Optimum, dof: int, progress: Callable[[str], None] | None = None) -> Determinacy:
    """Weak directions from the Jacobian, and a profile for every parameter whose linearised interval is not trustworthy."""
    names = [p.name for p in obj.spec.parameters]
    variance, rise = noise_level(obj, opt, dof)
    J = opt.jacobian
    A = J.T @ J
    lam, V = np.linalg.eigh(A)
    top = float(lam.max()) if lam.size else 0.0
    lam_floor = np.maximum(lam, max(EIGEN_FLOOR * top, 1e-300))
    cov = (V / lam_floor) @ V.T * variance
    half = np.sqrt(CHI2_95 * np.maximum(np.diag(cov), 0.0))
    weak = []
    for k in range(lam.size):
        width = math.sqrt(CHI2_95 * variance / lam_floor[k]) if variance > 0 else 0.0
        if width > WEAK_HALF_WIDTH:
            v = V[:, k]
            share = np.abs(v) / max(float(np.max(np.abs(v))), 1e-300)
            named = [names[i] for i in np.argsort(-np.abs(v)) if share[i] >= LOADING and abs(v[i]) >= LOADING / 2]
            weak.append(WeakDirection(v, width, named))
    doubtful = [
        j
        for j in range(len(names))
        if half[j] > WEAK_HALF_WIDTH or opt.z[j] - half[j] < 0.0 or opt.z[j] + half[j] > 1.0 or any(names[j] in w.names for w in weak)
    ]
    profiles = {}
    loose = sorted({names.index(n) for w in weak for n in w.names})
    for j in doubtful:
        if progress:
            progress(f"profiling {names[j]}: the linearised interval is not trustworthy")
        profiles[j] = profile(obj, opt, j, rise, min(max(float(half[j]) / 4, 0.02), 0.1), [i for i in loose if i != j])
    information = A / variance if variance > 0 else A * 0.0
    return Determinacy(variance, cov, information, weak, profiles)


def profile(obj: Objective, opt: Optimum, j: int, rise: float, step: float, loose: list[int] = ()) -> Profile:
    """Walk out from the optimum along parameter j, re-optimising the others, until the cost rises by `rise`.

    The `loose` parameters (those of weak directions) are flat near the optimum, so a re-optimisation from
    the last point can stay where their gradient vanishes; they are also started across their bounds.
    """
    limits: list[float | None] = []
    better: tuple[float, np.ndarray] | None = None
    for side in (-1.0, 1.0):
        z = np.array(opt.z, dtype=float)
        t, before, h, limit = float(opt.z[j]), 0.0, step, None
        for _ in range(PROFILE_STEPS):
            t_new = min(max(t + side * h, 0.0), 1.0)
            if t_new == t:
                break
            z, above = _held_at(obj, opt, z, j, t_new, loose)
            if above < -BETTER * rise and (better is None or opt.cost + above < better[0]):
                better = (opt.cost + above, z.copy())
            above = max(above, 0.0)
            if above >= rise:
                # Narrow the crossing by bisection (a first step can overshoot by far), then take the
                # square root of the rise as linear in t (the rise grows about quadratically) for the last bit.
                inner, outer, z_in = (t, before), (t_new, above), z
                for _ in range(BISECTIONS):
                    if outer[1] <= 4 * rise or abs(outer[0] - inner[0]) < 1e-3:
                        break
                    mid = 0.5 * (inner[0] + outer[0])
                    z_mid, a_mid = _held_at(obj, opt, z_in.copy(), j, mid, loose)
                    a_mid = max(a_mid, 0.0)
                    if a_mid >= rise:
                        outer = (mid, a_mid)
                    else:
                        inner, z_in = (mid, a_mid), z_mid
                a, b = math.sqrt(inner[1]), math.sqrt(outer[1])
                limit = inner[0] + (outer[0] - inner[0]) * (math.sqrt(rise) - a) / (b - a) if b > a else outer[0]
                break
            if t_new in (0.0, 1.0):
                break
            t, before, h = t_new, above, h * 2
        limits.append(limit)
    return Profile(limits[0], limits[1], better)


def _held_at(obj: Objective, opt: Optimum, z: np.ndarray, j: int, t: float, loose) -> tuple[np.ndarray, float]:
    """The best point with parameter j held at t (from z, and from the loose parameters spread), and its cost above the optimum."""
    z = z.copy()
    z[j] = t
    tries = [reoptimise(obj, z, j)]
    if loose:
        # The spread starts are screened together (one batch), and only the best is refined.
        starts = []
        for spread in LOOSE_STARTS:
            start = z.copy()
            start[list(loose)] = spread
            starts.append(start)
        screened = obj.residuals_many(starts)
        tries.append(reoptimise(obj, starts[int(np.argmin([obj.cost_of(r) for r in screened]))], j))
    best = min(tries, key=obj.cost)
    return best, obj.cost(best) - opt.cost


def reoptimise(obj: Objective, z: np.ndarray, j: int) -> np.ndarray:
    """The other parameters re-optimised with parameter j held at z[j]."""
    from scipy.optimize import least_squares

    free = [i for i in range(z.size) if i != j]
    if not free:
        return z
    held = float(z[j])

    def full(x):
        out = np.empty(z.size)
        out[free] = x
        out[j] = held
        return out

    res = least_squares(
        lambda x: obj.residuals(full(x)),
        z[free],
        jac=lambda x: obj.jacobian(full(x), columns=free),
        bounds=(0.0, 1.0),
        method="trf",
        loss=obj.loss(),
        ftol=1e-8,
        xtol=1e-8,
        gtol=max(1e-8 * obj.cost(z), 1e-15),  # relative, as the fit's own (see optimize._refine)
        max_nfev=25,
    )
    return full(np.clip(res.x, 0.0, 1.0))
