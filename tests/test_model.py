"""The model's limits and identities (Eqs. 4-16)."""

import math

import numpy as np
import pytest

from triaxlab import model
from triaxlab.materials import load_material_file
from triaxlab.model import SQRT3, StressPath
from triaxlab.resources import shipped_dir


def material(name):
    return load_material_file(shipped_dir("materials") / f"{name}.yaml")


@pytest.fixture(params=["yurakucho", "miho", "toyoura"])
def par(request):
    return material(request.param).model()


@pytest.mark.parametrize("p", [1e3, 50e3, 400e3, 2e6])
def test_quasi_static_tends_to_critical_ratio_uncapped_with_eq12(p):
    """With gamma_r2 from Eq. (12) and m1 = 1, q^s -> M p' at large strain for every p' (no cap needed)."""

    m = material("miho")
    par = m.model(cap_quasi_static=False).with_options(gamma_r2=m.gamma_r2_eq12)
    ratios = [model.quasi_static_stress(par, g, p) / (par.M * p) for g in (1.0, 10.0, 100.0)]
    errors = [abs(r - 1) for r in ratios]
    assert errors[2] < 1e-3
    assert errors[0] > errors[1] > errors[2]  # it converges, it does not just sit near 1


@pytest.mark.parametrize("p", [10.0, 1e3, 50e3, 400e3])
def test_quasi_static_never_exceeds_cap(par, p):
    g = np.logspace(-8, 1, 500)
    qs = model.quasi_static_stress(par, g, p)
    assert np.all(qs <= par.M * p * (1 + 1e-15))
    assert abs(qs[-1] / (par.M * p) - 1) < 0.02


def test_low_pressure_peak_above_cap_without_cap():
    """Yurakucho with m0 = 0.49: below ~0.4 kPa the uncapped q^s peaks above M p' (1.9x at 50 Pa)."""
    par = material("yurakucho").model(cap_quasi_static=False)
    g = np.logspace(-8, 0, 4000)
    peak50 = np.max(model.quasi_static_stress(par, g, 50.0)) / (par.M * 50.0)
    peak10 = np.max(model.quasi_static_stress(par, g, 10.0)) / (par.M * 10.0)
    assert 1.7 < peak50 < 2.1
    assert 3.0 < peak10 < 3.6
    assert np.max(model.quasi_static_stress(par, g, 50e3)) < par.M * 50e3 * 1.05


def test_modulus_tends_to_small_strain_modulus(par):
    for p in (1e3, 1e5):
        G0 = model.small_strain_modulus(par, p)
        assert model.shear_modulus(par, 0.0, p) == pytest.approx(G0, rel=1e-15)
        assert model.shear_modulus(par, 1e-12, p) == pytest.approx(G0, rel=1e-8)
        assert abs(model.shear_modulus(par, 1e-3, p) / G0 - 1) > 0.1


def test_exponent_limits(par):
    assert model.exponent_m(par, 0.0) == par.m0
    assert model.exponent_m(par, 1e6) == pytest.approx(par.m1, rel=1e-8)
    assert model.exponent_m(par, par.gamma_r1) == pytest.approx(0.5 * (par.m0 + par.m1))


def test_rate_inverse_round_trip(par):
    rng = np.random.default_rng(1)
    gamma = 10 ** rng.uniform(-6, -1, 400)
    p = 10 ** rng.uniform(1, 6.5, 400)
    rate = np.sign(rng.uniform(-1, 1, 400)) * 10 ** rng.uniform(-12, 0, 400)
    q = model.deviatoric_stress(par, gamma, rate, p)
    back = model.rate_from_stress(par, gamma, q, p)
    # No physical rate exactly where mu_m >= mu1 (Miho), a rate everywhere else.
    capacity = SQRT3 * par.mu1 * p - np.abs(model.quasi_static_stress(par, gamma, p))
    ok = np.isfinite(back)
    assert np.array_equal(ok, capacity > 0)
    # Forward again: q = q^s + q^v at the recovered rate, to rounding.
    q2 = model.deviatoric_stress(par, gamma[ok], back[ok], p[ok])
    assert np.max(np.abs(q2 - q[ok]) / np.abs(q[ok])) < 1e-12
    # The rate itself comes back to within the conditioning of q - q^s.
    qv = np.abs(model.viscous_stress(par, gamma[ok], rate[ok], p[ok]))
    r = model.rate_fraction(par, rate[ok], p[ok])
    bound = 50 * np.finfo(float).eps * np.abs(q[ok]) / qv / (1 - r)
    assert np.all(np.abs(back[ok] / rate[ok] - 1) <= bound + 1e-15)


def test_friction_split(par):
    gamma, rate, p = 2e-3, 1e-4, 20e3
    q = model.deviatoric_stress(par, gamma, rate, p)
    mu_m = model.mobilized_friction(par, gamma, p)
    r = model.rate_fraction(par, rate, p)
    mu_v = (par.mu1 - mu_m) * r
    assert q / (SQRT3 * p) == pytest.approx(mu_m + mu_v, rel=1e-14)


def test_i0_readings_differ_by_sqrt1000():
    from dataclasses import replace

    m = material("miho")
    assert m.I0_pressure_unit == "kPa"
    as_pa = replace(m, I0_pressure_unit="Pa")
    assert as_pa.I0_si / m.I0_si == pytest.approx(math.sqrt(1000.0), rel=1e-14)


def test_inertial_number_is_dimensionless_si():
    par = material("toyoura").model()
    I = model.inertial_number(par, 1e-3, 100e3)
    assert I == pytest.approx(1e-3 * 0.196e-3 * math.sqrt(2640 / 100e3))


def test_slopes_match_finite_differences(par):
    for gamma in (1e-6, 1e-4, 3e-3):
        for p in (1e3, 100e3):
            h = gamma * 1e-6
            fd = (model.quasi_static_stress(par, gamma + h, p) - model.quasi_static_stress(par, gamma - h, p)) / (2 * h)
            assert model.quasi_static_slope(par, gamma, p) == pytest.approx(fd, rel=1e-6)
            capacity = SQRT3 * par.mu1 * p - model.quasi_static_stress(par, gamma, p)
            if capacity <= 0:  # mu_m above mu1: no rate to differentiate
                continue
            q = model.quasi_static_stress(par, gamma, p) + 0.3 * capacity
            fdr = (model.rate_from_stress(par, gamma + h, q, p) - model.rate_from_stress(par, gamma - h, q, p)) / (2 * h)
            assert model.rate_jacobian(par, gamma, q, p) == pytest.approx(fdr, rel=1e-5)


def test_drained_strain_control_solves_equation(par):
    path = StressPath("drained", 50e3)
    gamma = np.logspace(-6, -1, 300)
    for rate in (1e-7, 1e-5, 1e-2, -1e-5):
        q = model.stress_at_rate(par, path, gamma, rate)
        p = 50e3 + q / 3
        residual = q - model.deviatoric_stress(par, gamma, rate, p)
        assert np.max(np.abs(residual) / np.maximum(np.abs(q), 1.0)) < 1e-10


def test_drained_newton_reaches_rounding_and_each_sample_is_its_own(par):
    """Every sample converges to the root at rounding; a sample's q is the same bits alone, in a small
    array and in a large one (where stopped samples leave the iteration)."""
    rng = np.random.default_rng(3)
    n = 3 * model.NEWTON_COMPACT
    gamma = np.concatenate([rng.choice([-1, 1], n) * 10 ** rng.uniform(-8, -0.5, n), [0.0]])
    rate = rng.choice([-1, 1], gamma.size) * 10 ** rng.uniform(-9, -1, gamma.size)
    sigma3 = 10 ** rng.uniform(2, 6.5, gamma.size)
    path = StressPath("drained", sigma3)
    q = model.stress_at_rate(par, path, gamma, rate)
    p = sigma3 + q / 3
    residual = q - model.deviatoric_stress(par, gamma, rate, p)
    assert np.max(np.abs(residual) / (np.abs(q) + sigma3)) < 1e-13
    for i in rng.choice(gamma.size, 40, replace=False):
        alone = model.stress_at_rate(par, StressPath("drained", sigma3[i]), gamma[i : i + 1], rate[i])
        few = model.stress_at_rate(par, StressPath("drained", sigma3[i : i + 3]), gamma[i : i + 3], rate[i : i + 3])
        assert alone[0] == q[i] and (i + 3 > q.size or np.array_equal(few, q[i : i + 3]))


def test_viscous_false_gives_zero_viscous_stress():
    par = material("miho").model(viscous=False)
    assert model.viscous_stress(par, 1e-3, 1.0, 1e4) == 0.0


def test_scalar_rate_law_agrees_with_vectorised_model(par):
    law = model.ScalarRateLaw(par)
    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(300):
        gamma = math.copysign(10 ** rng.uniform(-7, -0.5), rng.uniform(-1, 1))
        p = 10 ** rng.uniform(0, 7)
        qs = model.quasi_static_stress(par, gamma, p)
        capacity = SQRT3 * par.mu1 * p - abs(qs)
        q = qs + rng.uniform(-0.99, 0.99) * capacity
        a, b = law.rate(gamma, q, p), model.rate_from_stress(par, gamma, q, p)
        if math.isnan(b):
            assert math.isnan(a)
            continue
        # Both forms round q^s differently (a few ulp); q - q^s amplifies that by |q^s|/|q - q^s|,
        # and 1/(1 - |r|) amplifies the error of r.
        r, _ = model.stress_fraction(par, gamma, q, p)
        conditioning = (1.0 + abs(qs) / abs(q - qs)) / (1.0 - abs(r))
        assert a == pytest.approx(b, rel=1e-13 * conditioning, abs=1e-300)
        assert law.jacobian(gamma, q, p) == pytest.approx(model.rate_jacobian(par, gamma, q, p), rel=1e-13 * conditioning)
        checked += 1
    assert checked > 100


def test_the_rates_change_along_a_ramp_is_its_derivative(par):
    """jacobian_and_time_slope: d rate / d gamma is the jacobian, and d rate / dt at fixed gamma, with q and
    p' ramping (drained: p' moves by a third of q), is the central difference of the rate in time,
    below the cap and on it, in compression and extension."""
    law = model.ScalarRateLaw(par)
    rng = np.random.default_rng(11)
    checked = capped = 0
    # Random states, then states on the cap (at 100 Pa, q^s reaches M p' by gamma = 1e-3 in every shipped sand).
    states = [(math.copysign(10 ** rng.uniform(-6, -0.5), rng.uniform(-1, 1)), 10 ** rng.uniform(1, 7)) for _ in range(300)]
    states += [(g, 100.0) for g in (1e-2, -1e-2, 0.1, -0.1)] * 5
    for gamma, p in states:
        qs = model.quasi_static_stress(par, gamma, p)
        capacity = SQRT3 * par.mu1 * p - abs(qs)
        q = qs + rng.uniform(-0.9, 0.9) * capacity
        dq_dt = rng.uniform(-1, 1) * 1e-3 * p
        dp_dt = dq_dt * rng.choice([0.0, 1.0 / 3.0])
        if math.isnan(law.rate(gamma, q, p)):
            continue
        jacobian, slope = law.jacobian_and_time_slope(gamma, q, p, dq_dt, dp_dt)
        assert jacobian == pytest.approx(law.jacobian(gamma, q, p), rel=1e-12, abs=1e-300)
        h = 1e-4  # s: q and p' move by 1e-7 of p'
        difference = (law.rate(gamma, q + dq_dt * h, p + dp_dt * h) - law.rate(gamma, q - dq_dt * h, p - dp_dt * h)) / (2 * h)
        r = abs(law.fraction(gamma, q, p))
        assert slope == pytest.approx(difference, rel=1e-6 / (1.0 - r), abs=1e-12 * abs(law.rate(gamma, q, p)) / h)
        checked += 1
        capped += abs(qs) >= par.M * p
    # (With mu1 below mu_s, as Miho's, the law has no rate on the cap: nothing to check there.)
    assert checked > 150 and (capped > 10 or par.mu1 < par.mu_s)


def test_scalar_fraction_agrees_with_vectorised_model(par):
    law = model.ScalarRateLaw(par)
    for gamma in (1e-6, 1e-3, -2e-3, 0.05):
        for p in (10.0, 1e4, 1e6):
            q = 0.5 * SQRT3 * par.mu1 * p
            r, qs = model.stress_fraction(par, gamma, q, p)
            if SQRT3 * par.mu1 * p > abs(qs):
                assert law.fraction(gamma, q, p) == pytest.approx(r, rel=1e-12)
            else:
                assert law.fraction(gamma, q, p) == math.inf
