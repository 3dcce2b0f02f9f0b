"""Creep under a held q against the exact quadrature t(gamma) = integral dgamma / f(gamma).

The reference here is written independently of the package's solvers: scipy's
quad and brentq on the model's rate function, in u = ln(gamma_eq - gamma) so the
integrand stays finite up to the quasi-static state.
"""

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

import triaxlab
from triaxlab import model

from helpers import make_protocol

CASES = {
    # name: (material, sigma3, stages before the creep, creep step, duration)
    "yurakucho-10kPa": ("yurakucho", "10 kPa", "", "q: 12 kPa", "300 s"),
    "miho-50kPa-after-loading": ("miho", "50 kPa", "- strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 0.5 %}}", "dq: 20 kPa", "1 h"),
    "toyoura-400kPa-big-step": ("toyoura", "400 kPa", "", "q: 600 kPa", "1 d"),
}


def run_case(name, accuracy="default", creep=None):
    mat, s3, before, step, duration = CASES[name]
    method = f", creep: {creep}" if creep else ""
    proto = make_protocol(
        f"""
        triaxlab: 1
        material: {mat}
        initial: {{cell_pressure: {s3}}}
        solver: {{accuracy: {accuracy}{method}}}
        stages:
          {before}
          - creep: {{{step}, duration: {duration}}}
        """
    )
    return proto, triaxlab.run(proto)


def strain_error(par, q, p, times, gamma):
    """Relative error of each solver sample (t_i, gamma_i) against the exact solution.

    The exact time to reach gamma_i is a quadrature (cumulative over the samples);
    a time error dt maps to a strain error f(gamma_i) dt, to first order.
    """
    rate = lambda g: model.rate_from_stress(par, g, q, p)  # noqa: E731
    gamma0 = float(gamma[0])
    gamma_eq = brentq(lambda g: model.quasi_static_stress(par, g, p) - q, gamma0, 1.0, xtol=1e-300, rtol=1e-15)
    slope_eq = abs(model.rate_jacobian(par, gamma_eq, q, p))

    def integrand(u):
        d = math.exp(u)
        if d < 1e-9 * gamma_eq:
            # So close to gamma_eq that q - q^s is rounding noise: the linear limit of the rate takes over.
            return 1.0 / slope_eq
        return d / rate(gamma_eq - d)

    gamma = np.asarray(gamma)
    dist = gamma_eq - gamma
    # Samples within 1e-9 of gamma_eq (or past it): the exact solution is there too.
    near = dist < 1e-9 * gamma_eq
    far = np.nonzero(~near)[0]
    err = np.abs(dist) / np.maximum(np.abs(gamma), 1e-300)  # (a creep from gamma = 0 starts at 0)
    u = np.log(dist[far])
    t_exact = np.zeros(far.size)
    for i in range(1, far.size):
        t_exact[i] = t_exact[i - 1] + quad(integrand, u[i], u[i - 1], epsabs=0, epsrel=1e-13, limit=200)[0]
    f = np.array([rate(g) for g in gamma[far]])
    err[far] = np.abs(f * (np.asarray(times)[far] - t_exact)) / np.maximum(np.abs(gamma[far]), 1e-300)
    err[0] = 0.0  # the start is given, not computed
    return err


def creep_error(name, accuracy, creep=None):
    proto, result = run_case(name, accuracy, creep)
    creep = len(proto.stages) - 1
    # The held q marks the creep samples (stage 0 also holds the isotropic start).
    sel = (result["stage"] == creep) & (result["deviatoric_stress"] == result["deviatoric_stress"][-1])
    t = result["time"][sel] - result.stages[creep].start_time
    gamma = result["shear_strain"][sel]
    q = float(result["deviatoric_stress"][sel][0])
    p = float(result["mean_effective_stress"][sel][0])
    par = proto.material.model()
    return strain_error(par, q, p, t, gamma), t


@pytest.mark.parametrize("name", list(CASES))
@pytest.mark.parametrize("creep", ["quadrature", "stepping"])
def test_default_accuracy_within_1e6_everywhere(name, creep):
    rel, t = creep_error(name, "default", creep)
    assert t.size > 20  # interior samples are checked, not only the end
    assert rel.max() <= 1e-6, f"max relative error {rel.max():.3g}"
    assert rel[-1] <= 1e-6


def test_stepping_error_shrinks_with_tolerance():
    errors = {acc: creep_error("miho-50kPa-after-loading", acc, "stepping")[0].max() for acc in ("fast", "default", "high")}
    assert errors["fast"] > errors["default"] > errors["high"]
    assert errors["fast"] < 1e-3


@pytest.mark.parametrize("name", list(CASES))
def test_quadrature_meets_the_tightest_preset_at_every_preset(name):
    # The default route for creep that settles: at any preset it is as accurate as the check can tell.
    for accuracy in ("fast", "default", "high"):
        rel, _ = creep_error(name, accuracy, "quadrature")
        assert rel.max() <= 2e-9, (accuracy, rel.max())


def test_reference_preset_matches_quadrature():
    rel, _ = creep_error("yurakucho-10kPa", "reference")
    assert rel.max() < 2e-9  # the floor of this test's own quadrature, not of the preset


def test_reference_creep_settles_at_the_linear_rate_through_a_long_tail_of_samples():
    """A creep held days past its settling, sampled every second (about 86,000 samples, nearly all at
    rest): next to rest the rate is linear in the distance, so ln|gamma_eq - gamma| falls at the
    law's slope there, sample after sample, until the distance is below rounding."""
    proto = make_protocol(
        """
        triaxlab: 1
        material: miho
        path: constant_p
        initial: {p: 2000 Pa}
        solver: {accuracy: reference}
        output: {max_interval: 1 s}
        stages:
          - creep: {q: 2400 Pa, duration: 1 d}
        """
    )
    r = triaxlab.run(proto)
    t, gamma = r["time"], r["shear_strain"]
    assert t.size > 86_000 and r.complete
    par, q, p = proto.material.model(), 2400.0, 2000.0
    gamma_eq = gamma[-1]  # a day on, at rest to rounding
    assert float(model.quasi_static_stress(par, gamma_eq, p)) == pytest.approx(q, rel=1e-13)
    slope = abs(float(triaxlab.laws.LAWS["unified"].rate_jacobian(par, gamma_eq, q, p)))
    distance = np.abs(gamma_eq - gamma)
    # From 1e-10 to 1e-12 of gamma_eq from rest (the strains' own rounding is 1e-16 of it): one exponential.
    a, b = np.argmax(distance < 1e-10 * gamma_eq), np.argmax(distance < 1e-12 * gamma_eq)
    assert b - a > 50
    decay = (np.log(distance[a]) - np.log(distance[b])) / (t[b] - t[a])
    assert decay == pytest.approx(slope, rel=1e-3)
    assert np.all(np.diff(distance[a:]) <= 0)  # monotone to rest
    assert distance[t > t[b] + 30 / slope].max() <= 2e-16 * gamma_eq


@pytest.mark.parametrize("accuracy", ["fast", "default"])
def test_a_creep_back_through_gamma_zero_keeps_the_presets_accuracy(accuracy):
    """An unloading creep leaves the strain just below zero; a loading creep from there settles far
    past zero. By the panels its early strain (1e-7 over 1.85 s, against a creep to 1.2e-3) would be off by
    1e-4 of itself; it is stepped, and meets the preset's bound against the exact quadrature."""
    text = (
        "triaxlab: 1\nmaterial: {base: miho, mu1: 1.605, I0: 1.47e-10}\npath: constant_p\ninitial: {p: 12261.8 Pa}\n"
        f"solver: {{accuracy: {accuracy}}}\nstages:\n"
        "  - creep: {dq: -593.074 Pa, duration: 97.14 s, until: {strain_rate_below: 5.83e-11 1/s}}\n"
        "  - creep: {q: 10318.9 Pa, duration: 1.85 s}\n"
    )
    got = triaxlab.run(make_protocol(text))
    exact = triaxlab.run(make_protocol(text.replace(f"accuracy: {accuracy}", f"accuracy: {accuracy}, creep: exact")))
    g, e = got["shear_strain"][got["stage"] == 1], exact["shear_strain"][exact["stage"] == 1]
    assert g[0] < 0 < got["deviatoric_stress"][-1]  # (it settles where q^s carries q > 0, past gamma = 0)
    bound = {"fast": 1.2e-5, "default": 2.2e-8}[accuracy]  # the stepping rows of the presets table
    assert np.max(np.abs(g - e)) <= bound * np.max(np.abs(e - e[0]))


def test_error_is_proportional_to_tolerance_over_four_decades():
    from dataclasses import replace

    from triaxlab.protocol import SolverSettings

    proto, _ = run_case("toyoura-400kPa-big-step")
    rtols = [1e-5, 1e-6, 1e-7, 1e-8, 1e-9]
    errors = []
    for rtol in rtols:
        p = replace(proto, solver=SolverSettings("custom", rtol, 1e-6 * rtol, creep="stepping"))
        result = triaxlab.run(p)
        sel = (result["stage"] == 0) & (result["deviatoric_stress"] == 600e3)
        t = result["time"][sel]
        gamma = result["shear_strain"][sel]
        errors.append(strain_error(p.material.model(), 600e3, float(result["mean_effective_stress"][sel][0]), t, gamma).max())
    slope = np.polyfit(np.log10(rtols), np.log10(errors), 1)[0]
    assert 0.8 <= slope <= 1.2, f"error ~ rtol^{slope:.2f}: {errors}"
    assert all(e <= 10 * r for e, r in zip(errors, rtols))


def test_fixed_step_rosenbrock_is_fourth_order_on_creep():
    """The integrator's observed order on the model's own creep ODE, against the exact quadrature."""
    from triaxlab.solve.rosenbrock import Rosenbrock4

    proto, _ = run_case("miho-50kPa-after-loading")
    par = proto.material.model()
    q, p, gamma0 = 130e3, 50e3 + 130e3 / 3, 2e-3
    f = lambda t, y: model.rate_from_stress(par, y, q, p)  # noqa: E731
    J = lambda t, y: model.rate_jacobian(par, y, q, p)  # noqa: E731
    T = 5.0
    ref = None
    # Exact gamma at T from the quadrature, by bisection on the strain.
    from scipy.optimize import brentq

    gamma_eq = brentq(lambda g: model.quasi_static_stress(par, g, p) - q, gamma0, 1.0, xtol=1e-300, rtol=1e-15)
    t_of = lambda g: quad(lambda x: 1.0 / f(0, x), gamma0, g, epsabs=0, epsrel=1e-13, limit=200)[0]  # noqa: E731
    ref = brentq(lambda g: t_of(g) - T, gamma0, gamma0 + 0.999999 * (gamma_eq - gamma0), xtol=1e-300, rtol=1e-15)
    errors = []
    for n in (25, 50, 100, 200):
        y = Rosenbrock4(f, J, rtol=1, atol=1).fixed_steps(0.0, gamma0, T, n)
        errors.append(abs(y - ref))
    orders = [math.log2(a / b) for a, b in zip(errors, errors[1:])]
    assert all(3.5 <= o <= 4.6 for o in orders), orders


def test_the_creep_rate_is_exact_through_the_approach_to_rest():
    # Next to rest, q - q^s at the stored strain is rounding: the rate comes from the distance to rest the
    # solver holds, so it decays as k |gamma_eq - gamma| (exactly exponential in time) far below rounding.
    text = "triaxlab: 1\nmaterial: toyoura\ninitial: {cell_pressure: 100 kPa}\nstages:\n  - creep: {q: 150 kPa, duration: 1e5 s}\n"
    proto = make_protocol(text)
    r = triaxlab.run(proto)
    idx = r.stage_samples(0, from_start=True)
    t, rate = r["time"][idx][1:], r["shear_strain_rate"][idx][1:]
    par, p = proto.material.model(), float(r["mean_effective_stress"][idx][-1])
    gamma_eq = brentq(lambda g: model.quasi_static_stress(par, g, p) - 150e3, 1e-9, 0.5, xtol=1e-300, rtol=1e-15)
    k = abs(model.rate_jacobian(par, gamma_eq, 150e3, p))
    assert np.all(np.diff(rate) <= 0) and np.all(rate >= 0)
    assert rate[rate > 0].min() < 1e-100  # not stopped at rounding (the strain itself reached gamma_eq long before)
    tail = np.nonzero((rate < 1e-8 * k * gamma_eq) & (rate > 1e-280))[0]
    assert tail.size > 10
    ratio = rate[tail[1:]] / rate[tail[:-1]]
    expected = np.exp(-k * (t[tail[1:]] - t[tail[:-1]]))
    assert np.allclose(ratio, expected, rtol=1e-7, atol=0)  # the tail is linear in the distance to 1e-7


@pytest.mark.parametrize("case", ["stress ramp, Yurakucho, constant p' = 26.5 Pa", "stepped creep, Yurakucho, 5 kPa, three steps", "cyclic, stress rate, Miho, 50 kPa"])
def test_stepped_stages_meet_the_presets_bounds_on_every_sample(case):
    # Against the independent reference (rtol 1e-12) on every shared sample, interpolated ones included:
    # the presets table's bounds (fast 1.2e-5, default 2.2e-8) hold for every stepped stage kind.
    from helpers import STEPPED_CASES, sample_error, stepped_protocol

    import triaxlab

    text = stepped_protocol(STEPPED_CASES[case])
    ref = triaxlab.run(text, accuracy="reference")
    assert sample_error(triaxlab.run(text, accuracy="fast"), ref) <= 1.2e-5
    assert sample_error(triaxlab.run(text, accuracy="default"), ref) <= 2.2e-8
