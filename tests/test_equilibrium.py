"""Where creep settles: the first strain, in the direction of creep, at which q^s carries the held q."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from triaxlab import model
from triaxlab.laws import LAWS, UnifiedLaw
from triaxlab.materials import load_material_file
from triaxlab.resources import shipped_dir
from triaxlab.solve import equilibrium
from triaxlab.solve.equilibrium import _equilibrium_strain_alone, equilibrium_strains

UNIFIED = LAWS["unified"]


def random_states(n: int, seed: int):
    """Parameters far from any sand's, pressures from 1 Pa to 30 MPa, starts on either side of 0, and
    q anywhere up to beyond the largest q^s: every shape |q^s| can take (rising, one turn, two)."""
    base = load_material_file(shipped_dir("materials") / "miho.yaml").model()
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        par = dataclasses.replace(
            base,
            gamma_r1=10 ** rng.uniform(-5, -2),
            gamma_r2=10 ** rng.uniform(-4, 0),
            m0=rng.uniform(0.2, 0.9),
            m1=rng.uniform(0.2, 1.2),
            M=rng.uniform(0.8, 1.8),
            cap_quasi_static=bool(rng.integers(2)),
        )
        p = 10 ** rng.uniform(0, 7.5)
        gamma0 = float(rng.choice([0.0, 10 ** rng.uniform(-8, -1), -(10 ** rng.uniform(-8, -1))]))
        peak = float(np.max(np.abs(model.quasi_static_stress(par, np.logspace(-10, 0, 400), p))))
        out.append((par, gamma0, float(rng.uniform(-1.1, 1.1) * peak), p))
    return out


def test_the_turns_of_q_s_are_where_its_slope_changes_sign():
    seen = {0: 0, 1: 0, 2: 0}
    g = np.logspace(-9, 0.5, 400001)
    for par, _, _, p in random_states(300, seed=3):
        turns = model.quasi_static_turns(par, p)
        assert turns == tuple(t for t in model.quasi_static_turns(par, np.array([p])).ravel() if t == t)
        qs = np.abs(model.SQRT3 * model.shear_modulus(par, g, p) * g)  # without the cap, which only flattens
        rising = np.diff(qs) > 0
        changes = g[1:-1][rising[1:] != rising[:-1]]
        changes = changes[(changes > 2e-9) & (changes < 2.0)]
        seen[len(turns)] += 1
        assert len(changes) == len([t for t in turns if 2e-9 < t < 2.0]), (par, p, turns, changes)
        for t, c in zip([t for t in turns if 2e-9 < t < 2.0], changes):
            assert abs(math.log(c / t)) < 1e-4
    assert all(seen.values())  # each shape occurred


def test_the_root_is_the_first_crossing_even_where_a_grid_would_step_over_it():
    """From a start far on one side of 0 towards a q of the other sign, |q^s| rises and falls again
    within one step of a grid of distances from the start: its first crossing is found all the same."""
    found = 0
    for par, gamma0, q, p in random_states(3000, seed=4):
        root = _equilibrium_strain_alone(UNIFIED, par, gamma0, q, p)
        if math.isnan(root):
            continue
        found += 1
        excess = lambda x: model.quasi_static_stress(par, x, p) - q  # noqa: E731
        assert abs(excess(root)) <= 1e-9 * max(abs(q), 1e-300) + 1e-12
        # No sign change before it: a dense grid from the start to the root, linear and log in the distance.
        span = root - gamma0
        between = gamma0 + span * np.concatenate([np.linspace(0, 1, 20001)[1:-1], np.logspace(-14, 0, 2001)[:-1]])
        values = excess(between)
        start = excess(gamma0)
        keep = np.abs(between - root) > 1e-9 * abs(span)
        assert np.all(values[keep] * start > 0), (par, gamma0, q, p, root)
    assert found > 2000


def test_one_case_alone_and_among_many_settle_at_the_same_bits():
    states = random_states(400, seed=5)
    for cap in (True, False):
        chosen = [s for s in states if s[0].cap_quasi_static == cap]
        par = model.stack_parameters([s[0] for s in chosen])
        gamma0, q, p = (np.array([s[i] for s in chosen]) for i in (1, 2, 3))
        many = equilibrium_strains(par, gamma0, q, p)
        alone = np.array([_equilibrium_strain_alone(UNIFIED, *s) for s in chosen])
        assert np.array_equal(np.isnan(many), np.isnan(alone))
        assert np.array_equal(many[~np.isnan(many)], alone[~np.isnan(alone)])


def test_q_s_of_one_float_has_the_bits_of_q_s_of_an_array():
    par = load_material_file(shipped_dir("materials") / "toyoura.yaml").model()
    gamma = np.concatenate([np.logspace(-9, 0, 3000), -np.logspace(-9, 0, 3000)])
    slopes = []
    for p in (1.0, 5e3, 1.08e5, 3e7):
        one = np.array([float(model.quasi_static_stress(par, float(x), p)) for x in gamma])
        assert np.array_equal(one, model.quasi_static_stress(par, gamma, p))
        # With its slope (for Newton's method), below the cap and on it.
        both = np.array([model.quasi_static_stress_and_slope(par, float(x), p) for x in gamma])
        assert np.array_equal(both[:, 0], one)
        assert np.array_equal(both[:, 1], model.quasi_static_slope(par, gamma, p))
        slopes.append(both[:, 1])
    assert np.any(np.concatenate(slopes) == 0.0) and np.any(np.concatenate(slopes) > 0.0)


def test_a_law_of_its_own_q_s_is_searched_on_the_grid():
    class Stiffer(UnifiedLaw):
        def quasi_static_stress(self, par, gamma, p):
            return 1.25 * model.quasi_static_stress(par, gamma, p)

    par = load_material_file(shipped_dir("materials") / "toyoura.yaml").model()
    law = Stiffer()
    assert law.quasi_static_turns(par, 1e5) is None
    assert UNIFIED.quasi_static_turns(par, 1e5) == model.quasi_static_turns(par, 1e5)
    root = _equilibrium_strain_alone(law, par, 1e-4, 60e3, 1e5)
    assert law.quasi_static_stress(par, root, 1e5) == pytest.approx(60e3, rel=1e-12)


def test_a_law_of_its_own_q_s_that_says_where_it_turns_settles_on_its_own_q_s():
    """Newton's method on the pieces takes such a law's own q^s (its slope by a central difference),
    alone and among many."""

    class Stiffer(UnifiedLaw):
        def quasi_static_stress(self, par, gamma, p):
            return 1.25 * model.quasi_static_stress(par, gamma, p)

        def quasi_static_turns(self, par, p):  # a constant factor leaves the turns where they are
            return model.quasi_static_turns(par, p)

    par = load_material_file(shipped_dir("materials") / "toyoura.yaml").model()
    law = Stiffer()
    qs, slope = law.quasi_static_stress_and_slope(par, 2e-3, 1e5)
    assert qs == law.quasi_static_stress(par, 2e-3, 1e5)
    assert slope == pytest.approx(1.25 * model.quasi_static_slope(par, 2e-3, 1e5), rel=1e-6)
    for q in (60e3, 150e3):
        root = _equilibrium_strain_alone(law, par, 1e-4, q, 1e5)
        assert law.quasi_static_stress(par, root, 1e5) == pytest.approx(q, rel=1e-12)
        assert model.quasi_static_stress(par, root, 1e5) != pytest.approx(q, rel=1e-3)  # not the model's q^s
    many = equilibrium_strains(par, np.array([1e-4, 1e-4]), np.array([60e3, 150e3]), np.array([1e5, 1e5]), law)
    assert law.quasi_static_stress(par, many, 1e5) == pytest.approx([60e3, 150e3], rel=1e-12)


def test_at_the_caps_plateau_its_start_is_found_alone_and_among_many():
    """q = M p' is carried by every strain past the plateau's start: the start is the first to carry it."""
    par = load_material_file(shipped_dir("materials") / "yurakucho.yaml").model()
    p = 1e5  # q^s reaches M p' at about 11 % shear strain, and keeps it
    q = par.M * p
    root = equilibrium.equilibrium_strain(type("Ctx", (), {"par": par, "law": UNIFIED})(), 1e-3, q, p)
    assert model.quasi_static_stress(par, root, p) == q
    assert model.quasi_static_stress(par, root * (1 - 1e-12), p) < q
    stiffer = [dataclasses.replace(par, A0=par.A0 * f) for f in (1.0, 1.1, 1.3)]
    many = equilibrium_strains(model.stack_parameters(stiffer), np.full(3, 1e-3), np.full(3, q), np.full(3, p))
    alone = [_equilibrium_strain_alone(UNIFIED, s, 1e-3, q, p) for s in stiffer]
    assert many[0] == root and np.array_equal(many, alone)
    assert np.all(np.diff(many) < 0)  # a stiffer sand reaches the plateau sooner
