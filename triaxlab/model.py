"""The unified rate- and pressure-dependent model (Eqs. 4-16 of the paper), in SI.

Pure numerics: every function accepts floats or numpy arrays and does no I/O.
Conventions: compression positive, triaxial and incompressible, so
gamma = (sqrt(3)/2) * axial strain and mu = q / (sqrt(3) p').
"""

from __future__ import annotations

import math

import numpy as np

from . import kernels, scalar
from .arrays import constant_rows, one_value
from .scalar import NEWTON_RTOL, drained_newton, quasi_static_stress_and_slope_of, quasi_static_stress_of

from .kinematics import GAMMA_PER_AXIAL, SQRT3, StressPath, on_one_side  # noqa: F401  (the model's names too)
from .parameters import NUMERIC_FIELDS, ModelParameters, parameters_at, stack_parameters  # noqa: F401

#: Runaway threshold on r = I/(I0+I): beyond it the flow is collisional (mu -> mu1).
RUNAWAY_R = 1.0 - 1e-6


# The functions below take floats and arrays alike, and give a float the bits it has in an array:
# squares are products, square roots correctly rounded (math.sqrt or np.sqrt), powers, logarithms and
# exponentials numpy's (Python's ** and math round differently). A case is then the same alone and in a
# batch. (ScalarRateLaw, the integrator's form for one state, is the same code alone and in a batch.)


def _is_array(*values) -> bool:
    # A loop, not any() over a generator: this runs on every scalar call of the model.
    for v in values:
        if isinstance(v, np.ndarray):
            return True
    return False


def _minimum(a, b):
    return np.minimum(a, b) if _is_array(a, b) else min(a, b)


def _log(x):
    return np.log(x)  # numpy's for one float too: math.log rounds differently


def _sqrt(x):
    return np.sqrt(x) if _is_array(x) else math.sqrt(x)  # both correctly rounded: the same bits


def _sign(x):
    return np.sign(x) if _is_array(x) else float(x > 0) - float(x < 0)


# --- quasi-static part, Eqs. (9)-(11), (14) ---------------------------------


def exponent_m(par: ModelParameters, gamma):
    """m(gamma) = m0 + (m1 - m0)/(1 + gamma_r1/|gamma|), written so gamma = 0 gives m0."""
    g = abs(gamma)
    return par.m0 + (par.m1 - par.m0) * g / (g + par.gamma_r1)


def shear_modulus(par: ModelParameters, gamma, p):
    """G(gamma, p') of Eq. (9) with A(gamma) of Eq. (10)."""
    g = abs(gamma)
    A = par.A0 / (1.0 + g / par.gamma_r2)
    return A * par.stiffness_scale * np.power(p / par.p_ref, exponent_m(par, gamma))


def small_strain_modulus(par: ModelParameters, p):
    """G0 = G(0, p')."""
    return par.A0 * par.stiffness_scale * np.power(p / par.p_ref, par.m0)


def quasi_static_stress(par: ModelParameters, gamma, p):
    """q^s = sqrt(3) G gamma, bounded by |q^s| <= M p' (Eq. 6) unless the cap is switched off."""
    if isinstance(gamma, float) and isinstance(p, float) and not par.varying:
        return _quasi_static_stress_of_one(par, gamma, p)
    qs = SQRT3 * shear_modulus(par, gamma, p) * gamma
    if not par.cap_quasi_static:
        return qs
    limit = par.M * p
    return _sign(gamma) * _minimum(abs(qs), limit)


def _quasi_static_stress_of_one(par: ModelParameters, gamma: float, p: float) -> float:
    """quasi_static_stress of one float state, inline: the same operations in the same order (the same
    bits, tested), without the calls that cost more than the arithmetic (root finders call it often)."""
    return quasi_static_stress_of(gamma, p, *quasi_static_constants(par), par.cap_quasi_static)


def quasi_static_constants(par: ModelParameters) -> tuple:
    """The model's q^s constants in the order scalar.py's q^s takes them (and the compiled kernels read them):
    A0, stiffness scale, gamma_r2, m0, m1, gamma_r1, p_ref, M."""
    return (par.A0, par.stiffness_scale, par.gamma_r2, par.m0, par.m1, par.gamma_r1, par.p_ref, par.M)


def drained_constants(par: ModelParameters) -> tuple:
    """The constants of the drained Newton in the order scalar.drained_newton takes them (and the compiled kernels
    read them): A0, stiffness scale, gamma_r2, m0, m1, gamma_r1, d50, rho_s, mu1, M, I0, p_ref."""
    return (par.A0, par.stiffness_scale, par.gamma_r2, par.m0, par.m1, par.gamma_r1, par.d50, par.particle_density, par.mu1, par.M, par.I0, par.p_ref)


def quasi_static_slope(par: ModelParameters, gamma, p):
    """d q^s / d gamma at fixed p' (zero on the plateau of the cap)."""
    g = abs(gamma)
    G = shear_modulus(par, gamma, p)
    g_r1 = g + par.gamma_r1
    dm = (par.m1 - par.m0) * par.gamma_r1 / (g_r1 * g_r1)
    slope = SQRT3 * G * (par.gamma_r2 / (par.gamma_r2 + g) + g * dm * _log(p / par.p_ref))
    if not par.cap_quasi_static:
        return slope
    capped = SQRT3 * G * g >= par.M * p
    if _is_array(capped):
        return np.where(capped, 0.0, slope)
    return 0.0 if capped else slope


def quasi_static_stress_and_slope(par: ModelParameters, gamma, p):
    """(q^s, d q^s / d gamma) at fixed p', for Newton's method on q^s = q; the bits of
    quasi_static_stress and quasi_static_slope, computed inline for one float state."""
    if not (isinstance(gamma, float) and isinstance(p, float) and not par.varying):
        return quasi_static_stress(par, gamma, p), quasi_static_slope(par, gamma, p)
    return quasi_static_stress_and_slope_of(gamma, p, *quasi_static_constants(par), par.cap_quasi_static)


def quasi_static_turns(par: ModelParameters, p) -> np.ndarray | tuple[float, ...]:
    """Where |q^s| turns: the |gamma| > 0 at which d|q^s|/d|gamma| changes sign at p' (the cap
    aside, which only flattens), up to two per state, ascending, NaN where there are fewer.

    d ln|q^s| / dg = gr2 / (g (gr2 + g)) + c / (g + gr1)^2 with c = (m1 - m0) gr1 ln(p'/p_ref),
    whose sign is that of the quadratic (gr2 + c) g^2 + gr2 (2 gr1 + c) g + gr2 gr1^2.
    Between turns |q^s| is monotone: a crossing of any q there is one sign change.
    For one float p' and parameters of one case, the turns are a tuple of floats (in plain floats,
    which cost far less than numpy's calls on one value, with the same bits).
    """
    if isinstance(p, float) and not par.varying:
        return _turns_of_one(par, p)
    gr1, gr2 = np.asarray(par.gamma_r1, dtype=float), np.asarray(par.gamma_r2, dtype=float)
    c = (par.m1 - par.m0) * gr1 * np.log(np.asarray(p, dtype=float) / par.p_ref)
    a, b, cc = gr2 + c, gr2 * (2.0 * gr1 + c), gr2 * (gr1 * gr1)
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = b * b - 4.0 * a * cc
        half = -0.5 * (b + np.copysign(np.sqrt(np.maximum(disc, 0.0)), b))  # the root without cancellation
        roots = np.stack(np.broadcast_arrays(half / a, cc / half), axis=-1)
        linear = -cc / b  # a = 0: one root
    roots = np.where((a == 0)[..., None], np.stack(np.broadcast_arrays(linear, np.nan * linear), axis=-1), roots)
    roots = np.where((disc < 0)[..., None] | ~(roots > 0) | ~np.isfinite(roots), np.nan, roots)
    return np.sort(roots, axis=-1)  # NaN last


def _turns_of_one(par: ModelParameters, p: float) -> tuple[float, ...]:
    gr1, gr2 = par.gamma_r1, par.gamma_r2
    c = (par.m1 - par.m0) * gr1 * float(np.log(p / par.p_ref))  # numpy's log, as for many: the same bits
    a, b, cc = gr2 + c, gr2 * (2.0 * gr1 + c), gr2 * (gr1 * gr1)
    if a == 0.0:
        roots = (-cc / b,) if b != 0.0 else ()
    else:
        disc = b * b - 4.0 * a * cc
        if disc < 0.0:
            return ()
        half = -0.5 * (b + math.copysign(math.sqrt(disc), b))
        roots = (half / a, cc / half) if half != 0.0 else ()
    return tuple(sorted(r for r in roots if 0.0 < r < math.inf))


def mobilized_friction(par: ModelParameters, gamma, p):
    return quasi_static_stress(par, gamma, p) / (SQRT3 * p)


# --- viscous part, Eqs. (4), (8), (15), (16) ---------------------------------


def inertial_number(par: ModelParameters, rate, p):
    """I = |gamma_dot| d sqrt(rho_s / p'), Eq. (4), in SI."""
    return abs(rate) * par.d50 * _sqrt(par.particle_density / p)


def rate_fraction(par: ModelParameters, rate, p):
    """r = I/(I0 + I), in [0, 1)."""
    I = inertial_number(par, rate, p)
    return I / (par.I0 + I)


def viscous_stress(par: ModelParameters, gamma, rate, p, qs=None):
    """q^v = sqrt(3) (mu1 - |mu_m|) p' r sign(gamma_dot).

    |mu_m| keeps the law symmetric under a change of loading direction; for
    compression it is the paper's mu_m.
    """
    if not par.viscous:
        return 0.0 * rate
    if qs is None:
        qs = quasi_static_stress(par, gamma, p)
    capacity = SQRT3 * par.mu1 * p - abs(qs)
    return capacity * rate_fraction(par, rate, p) * _sign(rate)


def deviatoric_stress(par: ModelParameters, gamma, rate, p):
    """q = q^s + q^v at a given strain, strain rate and p'."""
    qs = quasi_static_stress(par, gamma, p)
    return qs + viscous_stress(par, gamma, rate, p, qs)


def rate_scale(par: ModelParameters, p):
    """sqrt(p'/rho_s)/d: the rate that makes I = 1."""
    return _sqrt(p / par.particle_density) / par.d50


def stress_fraction(par: ModelParameters, gamma, q, p):
    """r that makes q = q^s + q^v: (q - q^s)/(sqrt(3) p' (mu1 - |mu_m|)), signed.

    Returns (r, qs). |r| >= 1 is runaway; a sign opposite to q - q^s (mu_m above
    mu1) has no physical rate.
    """
    qs = quasi_static_stress(par, gamma, p)
    capacity = SQRT3 * par.mu1 * p - abs(qs)
    return (q - qs) / capacity, qs


def rate_from_fraction(par: ModelParameters, r, p):
    """gamma_dot = sign(r) I0 |r|/(1 - |r|) sqrt(p'/rho_s)/d, the inverse of Eq. (15)."""
    a = abs(r)
    return _sign(r) * par.I0 * a / (1.0 - a) * rate_scale(par, p)


def rate_from_stress(par: ModelParameters, gamma, q, p):
    """Strain rate at which the model carries q at strain gamma (stress control).

    Arrays: NaN where no physical rate exists (|r| >= 1 or mu_m >= mu1).
    """
    r, qs = stress_fraction(par, gamma, q, p)
    # At q = q^s the state is at rest, whatever the viscous capacity.
    if _is_array(r):
        at_rest = q == qs
        valid = ((np.abs(r) < 1.0) & (SQRT3 * par.mu1 * p > np.abs(qs))) | at_rest
        r_safe = np.where(valid & ~at_rest, r, 0.0)
        return np.where(valid, rate_from_fraction(par, r_safe, p), np.nan)
    if q == qs:
        return 0.0
    if abs(r) >= 1.0 or SQRT3 * par.mu1 * p <= abs(qs):
        return math.nan
    return rate_from_fraction(par, r, p)


def rate_jacobian(par: ModelParameters, gamma, q, p):
    """d gamma_dot / d gamma at fixed q and p' (scalar stress control)."""
    qs = quasi_static_stress(par, gamma, p)
    capacity = SQRT3 * par.mu1 * p - abs(qs)
    r = (q - qs) / capacity
    slope = quasi_static_slope(par, gamma, p)
    dr = slope * (-capacity + _sign(qs) * (q - qs)) / (capacity * capacity)
    free = 1.0 - abs(r)
    return par.I0 / (free * free) * rate_scale(par, p) * dr


class ScalarRateLaw:
    """The rate inverse and its derivative for one float state: the stress-control ODE's right-hand side.

    The same equations as `rate_from_stress` and `rate_jacobian`, with the
    constants folded once and plain `math` calls (scalar.py): the integrator calls these
    hundreds of times a stage, where numpy's dispatch would dominate. The
    agreement of the two forms is a test (`tests/test_model.py`).
    """

    __slots__ = ("constants",)

    def __init__(self, par: ModelParameters):
        self.constants = scalar_rate_constants(par)

    def fraction(self, gamma: float, q: float, p: float) -> float:
        """r = (q - q^s)/(sqrt(3) mu1 p' - |q^s|): |r| >= 1 is runaway (inf where mu_m >= mu1 or p' <= 0)."""
        return scalar.fraction_of(gamma, q, p, self.constants)

    def rate(self, gamma: float, q: float, p: float) -> float:
        """gamma_dot at which q is carried at strain gamma; NaN where no physical rate exists."""
        return scalar.rate_of(gamma, q, p, self.constants)

    def jacobian_and_time_slope(self, gamma: float, q: float, p: float, dq_dt: float, dp_dt: float) -> tuple[float, float]:
        """d gamma_dot / d gamma at fixed q and p', and d gamma_dot / dt at fixed gamma while q and p'
        change at dq_dt and dp_dt (a stress ramp): the derivatives the step-by-step integrator needs."""
        return scalar.jacobian_and_time_slope_of(gamma, q, p, dq_dt, dp_dt, self.constants)

    def jacobian(self, gamma: float, q: float, p: float) -> float:
        """d gamma_dot / d gamma at fixed q and p'."""
        return scalar.jacobian_of(gamma, q, p, self.constants)

    def stepping(self, q0: float, rate_q: float, path: "StressPath", p: float | None = None):
        """The step-by-step integrator's right-hand side and Rosenbrock step, compiled (kernels.unified), along
        q = q0 + rate_q t on the path (p' held at p where given: a creep); None where the compiled kernels
        do not run."""
        if not kernels.compiled():
            return None
        from .kernels.unified import StressSteps

        return StressSteps(self.constants, q0, rate_q, path, p)


def scalar_rate_constants(par: ModelParameters) -> tuple[float, ...]:
    """The constants of scalar.py's rate law, folded once, in its order (scalar.A0C ...)."""
    return (
        SQRT3 * par.A0 * par.stiffness_scale,
        par.gamma_r1,
        par.gamma_r2,
        par.m0,
        par.m1 - par.m0,
        par.M if par.cap_quasi_static else math.inf,
        SQRT3 * par.mu1,
        par.I0,
        par.d50,
        par.particle_density,
        par.p_ref,
    )


class RestDistanceRate:
    """The strain rate of creep at held q and p' as a function of the distance d > 0 from rest:
    gamma = gamma_eq - direction * d, where gamma_eq is the quasi-static state (q^s = q).

    Near gamma_eq, q - q^s is the difference of two nearly equal stresses; computed
    as q^s(gamma) expm1(ln q^s(gamma_eq) - ln q^s(gamma)), each term of the log
    difference exact in d, it keeps full precision however close to rest. That form
    is used within |gamma_eq| / 2 of rest, and the direct difference farther away,
    for creeps that stay on one side of gamma = 0 and below the cap; for the others
    the rate is `rate_from_stress` at gamma. Arguments are per case (arrays of one
    size, or a stacked `par`); a call takes d and the case of each d (`owner`,
    broadcast against d, or 0 for one case).
    """

    def __init__(self, par: ModelParameters, q, p, gamma0, gamma_eq, direction):
        self.single = np.size(q) == 1
        if self.single:  # one case: plain floats, no per-sample lookups
            par = parameters_at(par, 0) if par.varying else par
            q, p, gamma0, gamma_eq, direction = (float(x[0]) if isinstance(x, np.ndarray) else float(x) for x in (q, p, gamma0, gamma_eq, direction))
        self.par, self.q, self.p, self.gamma_eq, self.direction = par, q, p, gamma_eq, direction
        G = abs(gamma_eq)
        self.G, self.sigma = G, _sign(gamma_eq)
        self.toward = self.sigma * direction  # +1 where |gamma| grows towards |gamma_eq|
        self.lnp = np.log(p / par.p_ref)  # numpy's log for one case and many: the same bits
        self.K = SQRT3 * par.A0 * par.stiffness_scale
        self.m0, self.dm, self.gr1, self.gr2 = par.m0, par.m1 - par.m0, par.gamma_r1, par.gamma_r2
        self.k_mu1p = SQRT3 * par.mu1 * p
        self.scale = par.I0 * np.sqrt(p / par.particle_density) / par.d50  # rate_scale, by one sqrt for one case and many
        far = np.maximum(abs(gamma0), G) if _is_array(gamma0, G) else max(abs(gamma0), G)
        below_cap = (SQRT3 * shear_modulus(par, far, p) * far < par.M * p) if par.cap_quasi_static else True
        self.exact = on_one_side(gamma0, gamma_eq) & (gamma_eq != 0) & below_cap

    def kernel_constants(self) -> tuple[np.ndarray, np.ndarray]:
        """The constants of the compiled form of `_exact` (kernels.unified.rest_rate), a row per case, and
        where (per case) the form covers the creep."""
        names = ("G", "gr1", "gr2", "lnp", "toward", "dm", "K", "m0", "k_mu1p", "sigma", "q", "scale")
        values = [getattr(self, name) for name in names]
        if self.single:
            return np.array([values], dtype=float), np.array([bool(self.exact)])
        n = max([np.size(v) for v in values] + [np.size(self.exact)])
        return constant_rows(values, (n,)), np.broadcast_to(np.asarray(self.exact, dtype=bool), (n,)).copy()

    def _at(self, name: str, owner):
        value = getattr(self, name)
        return value if self.single or np.ndim(value) == 0 else value[owner]

    def __call__(self, d: np.ndarray, owner) -> np.ndarray:
        if self.single:
            return self._exact(d, owner) if self.exact else self._general(d, owner)
        if np.all(self.exact):
            return self._exact(d, owner)
        return np.where(self.exact[owner], self._exact(d, owner), self._general(d, owner))

    @np.errstate(divide="ignore", invalid="ignore")  # where the form does not apply (a case it does not cover, gamma = 0)
    def _exact(self, d: np.ndarray, owner) -> np.ndarray:
        G, gr1, gr2, lnp = self._at("G", owner), self._at("gr1", owner), self._at("gr2", owner), self._at("lnp", owner)
        delta = self._at("toward", owner) * d  # |gamma_eq| - |gamma|
        g = G - delta
        g_gr1 = g + gr1
        log_ratio = (
            -np.log1p(-delta / G)
            + self._at("dm", owner) * gr1 * delta / ((G + gr1) * g_gr1) * lnp
            - np.log1p(delta / (gr2 + g))
        )
        aqs = self._at("K", owner) * g / (1.0 + g / gr2) * np.exp((self._at("m0", owner) + self._at("dm", owner) * g / g_gr1) * lnp)
        capacity = self._at("k_mu1p", owner) - aqs
        sigma = self._at("sigma", owner)
        excess = sigma * aqs * np.expm1(log_ratio)  # q - q^s
        # Farther than |gamma_eq| / 2 from rest, 1 - d / |gamma_eq| would lose the digits the log difference
        # needs (it is infinite at a creep's start from gamma = 0), and the direct difference is the precise one.
        far = ~(d <= 0.5 * G)  # |delta| = d
        if far.any():
            excess = np.where(far, self._at("q", owner) - sigma * aqs, excess)
        r = excess / capacity
        a = np.abs(r)
        # scale r / (1 - |r|): the inverse of Eq. (15), as rate_from_fraction gives it (sign(r) scale |r|, the same bits)
        return np.where((a < 1.0) & (capacity > 0.0), self._at("scale", owner) * r / (1.0 - a), np.nan)

    def _general(self, d: np.ndarray, owner) -> np.ndarray:
        par = self.par if self.single else parameters_at(self.par, owner)
        gamma = self._at("gamma_eq", owner) - self._at("direction", owner) * d
        # q and p' per sample for one case too, so that numpy computes them the same way alone or among many.
        q, p = (np.broadcast_to(self._at(name, owner), gamma.shape) for name in ("q", "p"))
        return rate_from_stress(par, gamma, q, p)


def stress_at_rate(par: ModelParameters, path: StressPath, gamma, rate, q_guess=None):
    """Solve q = q^s(gamma, p'(q)) + q^v(gamma, rate, p'(q)) for q (strain control).

    Explicit for constant p'. Drained: a vectorised Newton iteration on the
    scalar residual, which is monotone in q for M < 3, solved to 1e-13 relative
    (of |q| + sigma3), each sample stopping by its own test: where its step is below
    NEWTON_RTOL, or where, converging quadratically, the next step would be.
    """
    gamma = np.asarray(gamma, dtype=float)
    if path.kind == "drained" and kernels.compiled():
        return _drained_stress_compiled(par, path.confining, gamma, rate, q_guess)
    if gamma.size == 1 and path.kind == "drained" and not par.varying and np.size(path.confining) == 1 and np.size(rate) == 1:
        # One sample: the same iteration in floats (numpy's cost per call on one value is most of it).
        guess = None if q_guess is None else one_value(q_guess)
        value = _drained_stress_of_one(par, one_value(path.confining), one_value(gamma), one_value(rate), guess)
        return np.full(gamma.shape, value)
    rate = np.broadcast_to(np.asarray(rate, dtype=float), gamma.shape)
    if path.kind != "drained":
        return deviatoric_stress(par, gamma, rate, path.p(0.0 * gamma))
    sigma3 = path.confining
    law = _DrainedResidual(par, gamma, rate, sigma3)
    q = np.array(quasi_static_stress(par, gamma, sigma3 + 0.0 * gamma), dtype=float) if q_guess is None else np.array(q_guess, dtype=float)
    # q must keep p' > 0.
    q_floor = -3.0 * sigma3 * (1.0 - 1e-12)
    q = np.maximum(q, 0.5 * q_floor)
    scale = np.maximum(sigma3, 1e-300)
    # Each sample stops by its own test (a stopped one is held, or, in large arrays, leaves the
    # iteration): a sample's q never depends on the others, so one case solved alone or among
    # thousands gives the same bits.
    out = active = None
    frozen: np.ndarray | bool = False
    last_step = np.full(q.shape, np.nan)  # no step yet: the quadratic test cannot pass
    for _ in range(100):
        h, dh = law(q)
        dh = np.fmax(dh, 1e-3)  # dh where above 1e-3, else 1e-3 (NaN included)
        q_new = q - h / dh
        # Keep p' positive: halve the way to the floor instead of crossing it.
        below = q_new <= q_floor
        if below.any():
            q_new = np.where(below, 0.5 * (q + q_floor), q_new)
        if frozen is not False:
            q_new = np.where(frozen, q, q_new)
        step = np.abs(q_new - q)
        tol = NEWTON_RTOL * (np.abs(q_new) + scale)
        # Converged where the step is at the tolerance, or where the next one would be: Newton's steps
        # shrink quadratically (s' = K s^2, K as the last two steps give it), so the next is s c^2 with
        # c = s / s_last, once the steps are small and contracting.
        c = step / last_step
        done = frozen | (step <= tol) | ((step * c * c <= tol) & (c <= 1e-3) & (last_step <= 1e12 * tol))
        last_step = step + 1e-300  # never 0 (a step of 0 is done): the contraction is a plain division
        q = q_new
        if bool(done.all()):
            break
        if q.ndim == 1 and q.size >= NEWTON_COMPACT and 4 * np.count_nonzero(done) >= q.size:
            if out is None:
                out, active = q.copy(), np.arange(q.size)
                q_floor, scale = (np.broadcast_to(x, q.shape) for x in (q_floor, scale))
            out[active] = q
            keep = np.nonzero(~done)[0]
            law, q, q_floor, scale, active, last_step = law.take(keep), q[keep], q_floor[keep], scale[keep], active[keep], last_step[keep]
            frozen = False
        else:
            frozen = done
    if out is None:
        return q
    out[active] = q
    return out


def _drained_stress_compiled(par: ModelParameters, sigma3, gamma: np.ndarray, rate, q_guess) -> np.ndarray:
    """stress_at_rate's drained Newton iteration by the compiled kernel (drained_newton, sample by sample)."""
    from .kernels.unified import drained_stress

    columns = drained_constants(par)
    if par.varying:  # a stacked batch's parameters, spread over its samples
        c = constant_rows(columns, gamma.shape)
    else:
        c = np.array([columns], dtype=float)
    confining = np.asarray(sigma3, dtype=float)
    confining = confining.reshape(1) if confining.ndim == 0 else np.ascontiguousarray(np.broadcast_to(confining, gamma.shape).reshape(-1))
    rates = np.asarray(rate, dtype=float)
    rates = np.full(gamma.size, float(rates)) if rates.ndim == 0 else np.ascontiguousarray(np.broadcast_to(rates, gamma.shape).reshape(-1))
    guess = np.full(gamma.size, np.nan) if q_guess is None else np.ascontiguousarray(np.broadcast_to(np.asarray(q_guess, dtype=float), gamma.shape).reshape(-1))
    q = drained_stress(np.ascontiguousarray(gamma.reshape(-1)), rates, guess, confining, c, bool(par.cap_quasi_static), bool(par.viscous))
    return q.reshape(gamma.shape)


def _drained_stress_of_one(par: ModelParameters, sigma3: float, gamma: float, rate: float, q_guess: float | None) -> float:
    """stress_at_rate's drained Newton iteration for one float sample (the same bits as the arrays', tested)."""
    q = float(quasi_static_stress(par, gamma, sigma3 + 0.0 * gamma)) if q_guess is None else q_guess
    return drained_newton(q, sigma3, gamma, rate, *drained_constants(par), par.cap_quasi_static, par.viscous)


#: samples from which dropping the stopped ones pays for the copying (below it they are held)
NEWTON_COMPACT = 4096


class _DrainedResidual:
    """h(q) = q - q^s - q^v on a drained path (p' = sigma3 + q/3) and dh/dq, for Newton's method.

    The same equations as `deviatoric_stress`, with everything that depends on the
    strain alone computed once (the agreement of the two is a test). `take` keeps
    the samples still iterating (of a flat array of samples).
    """

    _PER_SAMPLE = ("sign_g", "qs_factor", "m", "sign_r", "I_factor", "sigma3", "p_ref", "M", "I0", "k_mu1")

    def __init__(self, par: ModelParameters, gamma: np.ndarray, rate: np.ndarray, sigma3):
        g = np.abs(gamma)
        self.cap, self.viscous = par.cap_quasi_static, par.viscous
        self.sign_g = np.sign(gamma)
        # |q^s| before the cap = sqrt(3) A(g) (p_a/(1+e)^3) g (p'/p_ref)^m(g)
        self.qs_factor = SQRT3 * par.A0 / (1.0 + g / par.gamma_r2) * par.stiffness_scale * g
        self.m = exponent_m(par, gamma)
        self.sign_r = np.sign(rate)
        self.I_factor = np.abs(rate) * par.d50 * par.particle_density**0.5  # I = I_factor / sqrt(p')
        self.sigma3, self.p_ref, self.M, self.I0, self.k_mu1 = sigma3, par.p_ref, par.M, par.I0, SQRT3 * par.mu1
        self.shape = np.shape(gamma)

    def take(self, keep: np.ndarray) -> "_DrainedResidual":
        """The residual of the samples `keep` alone."""
        out = object.__new__(_DrainedResidual)
        out.cap, out.viscous, out.shape = self.cap, self.viscous, keep.shape
        for name in self._PER_SAMPLE:
            value = getattr(self, name)
            setattr(out, name, np.broadcast_to(value, self.shape)[keep] if np.ndim(value) else value)
        return out

    def __call__(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p = self.sigma3 + q / 3.0
        qs_free = self.qs_factor * np.exp(self.m * np.log(p / self.p_ref))
        d_aqs = qs_free * self.m / p  # d|q^s|/dp' below the cap
        aqs = qs_free
        if self.cap:
            limit = self.M * p
            capped = qs_free >= limit
            if capped.any():
                aqs = np.where(capped, limit, qs_free)
                d_aqs = np.where(capped, self.M, d_aqs)
        h = q - self.sign_g * aqs
        dh_dp = self.sign_g * d_aqs
        if self.viscous:
            I = self.I_factor / np.sqrt(p)
            I0_plus_I = self.I0 + I
            r = I / I0_plus_I
            capacity = self.k_mu1 * p - aqs
            h = h - capacity * r * self.sign_r
            dr_dp = r * (r - 1.0) / (2.0 * p)  # -I0 I / (2 p (I0 + I)^2)
            dh_dp = dh_dp + self.sign_r * ((self.k_mu1 - d_aqs) * r + capacity * dr_dp)
        return h, 1.0 - dh_dp / 3.0
