"""The unified law's pieces for one float state: q^s, its slope, the drained Newton of strain control, and
a bracket's middle for the Newton that finds where creep settles.

One source for both routes: model.py runs these in Python for a single state, and the
compiled kernels (kernels.unified) compile these very functions. So they use only
plain floats and operations that Python and numba share (numpy's power, log and exp
on floats, the same bits as on arrays in Python), and call no other Python function
(numba compiles only the function it is given).
"""

from __future__ import annotations

import math

import numpy as np

from .kinematics import SQRT3

def quasi_static_stress_of(gamma: float, p: float, A0: float, stiffness_scale: float, gamma_r2: float, m0: float, m1: float,
                           gamma_r1: float, p_ref: float, M: float, cap: bool) -> float:
    """q^s at one state (model.quasi_static_stress), its operations in its order."""
    g = abs(gamma)
    m = m0 + (m1 - m0) * g / (g + gamma_r1)
    G = A0 / (1.0 + g / gamma_r2) * stiffness_scale * float(np.power(p / p_ref, m))
    qs = SQRT3 * G * gamma
    if not cap:
        return qs
    return ((1.0 if gamma > 0 else 0.0) - (1.0 if gamma < 0 else 0.0)) * min(abs(qs), M * p)


def quasi_static_stress_and_slope_of(gamma: float, p: float, A0: float, stiffness_scale: float, gamma_r2: float, m0: float,
                                     m1: float, gamma_r1: float, p_ref: float, M: float, cap: bool) -> tuple[float, float]:
    """(q^s, d q^s / d gamma at fixed p') at one state (model.quasi_static_stress and quasi_static_slope), G
    computed as quasi_static_stress_of computes it."""
    g = abs(gamma)
    m = m0 + (m1 - m0) * g / (g + gamma_r1)
    G = A0 / (1.0 + g / gamma_r2) * stiffness_scale * float(np.power(p / p_ref, m))
    g_r1 = g + gamma_r1
    dm = (m1 - m0) * gamma_r1 / (g_r1 * g_r1)
    slope = SQRT3 * G * (gamma_r2 / (gamma_r2 + g) + g * dm * float(np.log(p / p_ref)))
    qs = SQRT3 * G * gamma
    if not cap:
        return qs, slope
    limit = M * p
    return ((1.0 if gamma > 0 else 0.0) - (1.0 if gamma < 0 else 0.0)) * min(abs(qs), limit), (0.0 if SQRT3 * G * g >= limit else slope)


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
    sign_g = (1.0 if gamma > 0 else 0.0) - (1.0 if gamma < 0 else 0.0)
    qs_factor = SQRT3 * A0 / (1.0 + g / gamma_r2) * stiffness_scale * g
    m = m0 + (m1 - m0) * g / (g + gamma_r1)
    sign_r = (1.0 if rate > 0 else 0.0) - (1.0 if rate < 0 else 0.0)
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
