"""The unified law's pieces for one float state: q^s, its slope, the drained Newton of strain control, a
bracket's middle for the Newton that finds where creep settles, and the rate law of stress control that the
step-by-step integrator solves.

One source for both routes: model.py runs these in Python for a single state, and the
compiled kernels (kernels.unified) compile these very functions. So they use only
plain floats, tuples and indexing, and operations that Python and numba share (numpy's
power, log and exp on floats, the same bits as on arrays in Python; math's elsewhere),
and call no Python function but one another (the kernels register each for compiled code).
"""

from __future__ import annotations

import math

import numpy as np

from .kinematics import SQRT3

def sign_of(x: float) -> float:
    """np.sign of a float: 1, -1, or 0 (and 0 for NaN, as the comparisons give it)."""
    return (1.0 if x > 0 else 0.0) - (1.0 if x < 0 else 0.0)


def shear_modulus_of(g: float, p: float, A0: float, stiffness_scale: float, gamma_r2: float, m0: float, m1: float, gamma_r1: float,
                     p_ref: float) -> float:
    """G at |gamma| = g (model.shear_modulus), its operations in its order."""
    m = m0 + (m1 - m0) * g / (g + gamma_r1)
    return A0 / (1.0 + g / gamma_r2) * stiffness_scale * float(np.power(p / p_ref, m))


def quasi_static_stress_of(gamma: float, p: float, A0: float, stiffness_scale: float, gamma_r2: float, m0: float, m1: float,
                           gamma_r1: float, p_ref: float, M: float, cap: bool) -> float:
    """q^s at one state (model.quasi_static_stress), its operations in its order."""
    qs = SQRT3 * shear_modulus_of(abs(gamma), p, A0, stiffness_scale, gamma_r2, m0, m1, gamma_r1, p_ref) * gamma
    if not cap:
        return qs
    return sign_of(gamma) * min(abs(qs), M * p)


def quasi_static_stress_and_slope_of(gamma: float, p: float, A0: float, stiffness_scale: float, gamma_r2: float, m0: float,
                                     m1: float, gamma_r1: float, p_ref: float, M: float, cap: bool) -> tuple[float, float]:
    """(q^s, d q^s / d gamma at fixed p') at one state (model.quasi_static_stress and quasi_static_slope)."""
    g = abs(gamma)
    G = shear_modulus_of(g, p, A0, stiffness_scale, gamma_r2, m0, m1, gamma_r1, p_ref)
    g_r1 = g + gamma_r1
    dm = (m1 - m0) * gamma_r1 / (g_r1 * g_r1)
    slope = SQRT3 * G * (gamma_r2 / (gamma_r2 + g) + g * dm * float(np.log(p / p_ref)))
    qs = SQRT3 * G * gamma
    if not cap:
        return qs, slope
    limit = M * p
    return sign_of(gamma) * min(abs(qs), limit), (0.0 if SQRT3 * G * g >= limit else slope)


def halfway(lo: float, hi: float) -> float:
    """A bracket's middle for roots.newton_bracketed: geometric where it spans more than a factor of 4 on one
    side of 0."""
    small, large = min(abs(lo), abs(hi)), max(abs(lo), abs(hi))
    if lo * hi > 0.0 and large > 4.0 * small:
        return math.copysign(math.sqrt(small) * math.sqrt(large), lo)  # (a product of two tiny ones would underflow)
    return 0.5 * (lo + hi)


#: Newton's iteration stops a sample where its step (or the next, as the last two steps foretell it) is at rounding
NEWTON_RTOL = 1e-14


def drained_newton(q: float, sigma3: float, gamma: float, rate: float, A0: float, stiffness_scale: float, gamma_r2: float, m0: float,
                   m1: float, gamma_r1: float, d50: float, particle_density: float, mu1: float, M: float, I0: float, p_ref: float,
                   cap: bool, viscous: bool) -> float:
    """q on a drained path (p' = sigma3 + q/3) at one strain and rate, from q: the operations of
    model._DrainedResidual and of model.stress_at_rate's loop, in the same order."""
    g = abs(gamma)
    sign_g = sign_of(gamma)
    qs_factor = SQRT3 * A0 / (1.0 + g / gamma_r2) * stiffness_scale * g
    m = m0 + (m1 - m0) * g / (g + gamma_r1)
    sign_r = sign_of(rate)
    I_factor = abs(rate) * d50 * particle_density**0.5
    k_mu1 = SQRT3 * mu1
    q_floor = -3.0 * sigma3 * (1.0 - 1e-12)
    q = max(q, 0.5 * q_floor)
    scale = max(sigma3, 1e-300)
    last_step = math.nan
    for _ in range(100):
        p = sigma3 + q / 3.0
        qs_free = qs_factor * float(np.exp(m * float(np.log(p / p_ref))))
        d_aqs = qs_free * m / p
        aqs = qs_free
        if cap:
            limit = M * p
            if qs_free >= limit:
                aqs, d_aqs = limit, M
        h = q - sign_g * aqs
        dh_dp = sign_g * d_aqs
        if viscous:
            I = I_factor / math.sqrt(p)
            I0_plus_I = I0 + I
            r = I / I0_plus_I if I0_plus_I != 0.0 else math.nan  # (as an array's 0 / 0)
            capacity = k_mu1 * p - aqs
            h = h - capacity * r * sign_r
            dr_dp = r * (r - 1.0) / (2.0 * p)
            dh_dp = dh_dp + sign_r * ((k_mu1 - d_aqs) * r + capacity * dr_dp)
        dh = 1.0 - dh_dp / 3.0
        dh = dh if dh > 1e-3 else 1e-3  # as np.fmax: 1e-3 for NaN too
        q_new = q - h / dh
        if q_new <= q_floor:
            q_new = 0.5 * (q + q_floor)
        step = abs(q_new - q)
        tol = NEWTON_RTOL * (abs(q_new) + scale)
        c = step / last_step
        done = step <= tol or (step * c * c <= tol and c <= 1e-3 and last_step <= 1e12 * tol)
        last_step = step + 1e-300
        q = q_new
        if done:
            break
    return q


# --- the rate law of stress control (model.ScalarRateLaw) ------------------------------------------------------------
# Its constants folded once, in this order (model.scalar_rate_constants): a tuple of floats in Python, an array compiled.
A0C, GR1, GR2, M0, DM, CAP_M, K_MU1, I0, D50, RHO, P_REF = range(11)  # CAP_M: M where q^s is capped at M p', else inf


def quasi_static_abs(gamma: float, lnp: float, p: float, c) -> tuple[float, float]:
    """(|q^s|, d|q^s|/d|gamma|) at |gamma|, ln(p'/p_ref) = lnp."""
    g = abs(gamma)
    m = c[M0] + c[DM] * g / (g + c[GR1])
    G3 = c[A0C] / (1.0 + g / c[GR2]) * math.exp(m * lnp)  # sqrt(3) G
    qs = G3 * g
    if qs >= c[CAP_M] * p:
        return c[CAP_M] * p, 0.0
    slope = G3 * (c[GR2] / (c[GR2] + g) + g * c[DM] * c[GR1] / (g + c[GR1]) ** 2 * lnp)
    return qs, slope


def rate_of(gamma: float, q: float, p: float, c) -> float:
    """gamma_dot at which q is carried at strain gamma; NaN where no physical rate exists."""
    if not p > 0.0:
        return math.nan
    lnp = math.log(p / c[P_REF])
    aqs, _ = quasi_static_abs(gamma, lnp, p, c)
    qs = aqs if gamma >= 0 else -aqs
    if q == qs:
        return 0.0
    capacity = c[K_MU1] * p - aqs
    if capacity <= 0.0:
        return math.nan
    r = (q - qs) / capacity
    a = abs(r)
    if a >= 1.0:
        return math.nan
    rate = c[I0] * a / (1.0 - a) * math.sqrt(p / c[RHO]) / c[D50]
    return rate if r >= 0 else -rate


def fraction_of(gamma: float, q: float, p: float, c) -> float:
    """r = (q - q^s)/(sqrt(3) mu1 p' - |q^s|): |r| >= 1 is runaway (inf where mu_m >= mu1 or p' <= 0)."""
    if not p > 0.0:
        return math.inf
    aqs, _ = quasi_static_abs(gamma, math.log(p / c[P_REF]), p, c)
    capacity = c[K_MU1] * p - aqs
    if capacity <= 0.0:
        return math.inf
    return (q - (aqs if gamma >= 0 else -aqs)) / capacity


def rate_state(gamma: float, q: float, p: float, c) -> tuple[float, float, float, float, float, float]:
    """|q^s|, d|q^s|/d|gamma|, the sign of gamma, q - q^s, the viscous capacity and r at a state."""
    aqs, slope = quasi_static_abs(gamma, math.log(p / c[P_REF]), p, c)
    sign = 1.0 if gamma >= 0 else -1.0
    excess = q - sign * aqs
    capacity = c[K_MU1] * p - aqs
    return aqs, slope, sign, excess, capacity, excess / capacity


def jacobian_at(state: tuple[float, float, float, float, float, float], p: float, c) -> float:
    """d gamma_dot / d gamma at fixed q and p', from rate_state."""
    _, slope, sign, excess, capacity, r = state
    dr = slope * (-capacity + sign * excess) / capacity**2
    return c[I0] / (1.0 - abs(r)) ** 2 * math.sqrt(p / c[RHO]) / c[D50] * dr


def jacobian_of(gamma: float, q: float, p: float, c) -> float:
    """d gamma_dot / d gamma at fixed q and p'."""
    return jacobian_at(rate_state(gamma, q, p, c), p, c)


def jacobian_and_time_slope_of(gamma: float, q: float, p: float, dq_dt: float, dp_dt: float, c) -> tuple[float, float]:
    """d gamma_dot / d gamma at fixed q and p', and d gamma_dot / dt at fixed gamma while q and p' change at
    dq_dt and dp_dt (a stress ramp)."""
    state = rate_state(gamma, q, p, c)
    aqs, _, sign, _, capacity, r = state
    a = abs(r)
    scale = c[I0] * math.sqrt(p / c[RHO]) / c[D50]
    g = abs(gamma)
    capped = aqs >= c[CAP_M] * p
    d_aqs_dp = c[CAP_M] if capped else (c[M0] + c[DM] * g / (g + c[GR1])) * aqs / p  # d|q^s|/dp' at fixed gamma
    dr_dp = (-sign * d_aqs_dp - r * (c[K_MU1] - d_aqs_dp)) / capacity
    rate = math.copysign(scale * a / (1.0 - a), r)
    # d gamma_dot / d r = scale / (1 - |r|)^2, and the scale itself grows as sqrt(p')
    slope_t = scale / (1.0 - a) ** 2 * (dq_dt / capacity + dr_dp * dp_dt) + rate * dp_dt / (2.0 * p)
    return jacobian_at(state, p, c), slope_t
