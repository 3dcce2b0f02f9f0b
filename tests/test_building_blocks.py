"""The building blocks under the solvers, each against an independent form of what it must do."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from triaxlab import model
from triaxlab.overrides import with_values
from triaxlab.sampling import SampleClock, SampleLimit, times_to_ends
from triaxlab.sequencer import StageRun, stitch, stitch_many
from triaxlab.solve.common import StageOutput, ragged, spread
from triaxlab.solve.gauss_creep import _initial_edges, _initial_panels, _segment_cumsum
from triaxlab.solve.roots import illinois, illinois_many, newton_bracketed, newton_bracketed_many
from triaxlab.solve.rosenbrock import Rosenbrock4
from triaxlab.yamlsource import Document


def reference_between(clock: SampleClock, ta: float, tb: float) -> list[float]:
    """The sample times in (ta, tb], written as the plain loop over the clock's definition."""
    n = clock.per_decade
    ratio = 10.0 ** (1.0 / n)
    if math.isfinite(clock.max_dt):
        t_x = clock.max_dt / (ratio - 1.0)
        k_switch = 0 if clock.first >= t_x else math.ceil(n * math.log10(t_x / clock.first))
        t_switch = clock.first if clock.first >= t_x else clock.first * 10.0 ** (k_switch / n)
    else:
        k_switch, t_switch = math.inf, math.inf
    out, k = [], 0
    while k <= k_switch:
        t = clock.first * 10.0 ** (k / n)
        if t > tb:
            break
        if t > ta:
            out.append(t)
        k += 1
    if math.isfinite(t_switch):
        j = 1
        while True:
            t = t_switch + j * clock.max_dt
            if t > tb:
                break
            if t > ta:
                out.append(t)
            j += 1
    return out


#: sample clocks of every kind: a first sample, a density, with and without a largest spacing
CLOCKS = dict(
    first=st.floats(1e-6, 100.0),
    per_decade=st.sampled_from([1, 5, 20, 40]),
    max_dt=st.one_of(st.just(math.inf), st.floats(1e-2, 1e3)),
)


@settings(max_examples=300, deadline=None)
@given(**CLOCKS, ta=st.one_of(st.just(0.0), st.floats(1e-7, 1e4)), span=st.floats(1e-6, 1e5))
def test_sample_clock_gives_the_times_of_its_definition(first, per_decade, max_dt, ta, span):
    clock = SampleClock(first=first, per_decade=per_decade, max_dt=max_dt)
    tb = ta + span
    if clock.estimate(ta, tb) > 2e5:
        return
    assert clock.between(ta, tb) == reference_between(clock, ta, tb)  # the same floats, bit for bit
    # Any window is a slice of the one sequence.
    assert clock.between(ta, tb) == [t for t in clock.between(0.0, tb) if t > ta]


@settings(max_examples=300, deadline=None)
@given(**CLOCKS, t=st.one_of(st.just(0.0), st.floats(1e-7, 1e4)), on_a_sample=st.booleans())
def test_sample_clock_names_the_next_sample(first, per_decade, max_dt, t, on_a_sample):
    clock = SampleClock(first=first, per_decade=per_decade, max_dt=max_dt)
    if clock.estimate(0.0, 10.0 * t + 10.0 * first) > 2e5:
        return
    if on_a_sample:  # exactly at a sample, the next one is the one after it
        t = reference_between(clock, 0.0, t + first)[-1]
    ahead = reference_between(clock, t, 10.0 * t + 10.0 * first + (0.0 if math.isinf(max_dt) else 2 * max_dt))
    assert clock.next_after(t) == ahead[0]


@settings(max_examples=300, deadline=None)
@given(**CLOCKS, t=st.one_of(st.just(0.0), st.floats(1e-7, 1e4)), k=st.integers(1, 3000))
def test_sample_clock_reaches_k_samples(first, per_decade, max_dt, t, k):
    """reach(t, k) bounds the k-th sample after t, so a window up to it holds k samples."""
    clock = SampleClock(first=first, per_decade=per_decade, max_dt=max_dt)
    end = clock.reach(t, k)
    if not math.isfinite(end) or clock.estimate(t, end) > 2e5:
        return
    assert len(reference_between(clock, t, end)) >= k


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.floats(1e-6, 100.0), st.sampled_from([1, 5, 20]), st.one_of(st.just(math.inf), st.floats(1e-2, 1e3)), st.floats(1e-7, 1e5)), min_size=1, max_size=12))
def test_many_clocks_give_each_ones_samples_to_its_end(specs):
    """times_to_ends: for many clocks at once, each one's 0, samples before its end, and end, bit for bit."""
    clocks = [SampleClock(first=f, per_decade=n, max_dt=dt) for f, n, dt, _ in specs]
    ends = np.array([end for *_, end in specs])
    if any(clock.estimate(0.0, end) > 2e4 for clock, end in zip(clocks, ends)):
        return
    flat, offsets = times_to_ends(clocks, ends)
    assert offsets.size == len(clocks) + 1 and offsets[-1] == flat.size
    for j, (clock, end) in enumerate(zip(clocks, ends)):
        expected = [0.0] + [t for t in reference_between(clock, 0.0, end) if t < end] + [float(end)]
        assert flat[offsets[j] : offsets[j + 1]].tolist() == expected
        assert clock.to_end(float(end)).tolist() == expected  # one clock alone


def test_many_creeps_start_from_each_ones_panels():
    """_initial_panels for many cases: each case's panels between its _initial_edges, bit for bit, in
    spans of u from under one panel to far more than the template holds, narrow or wide."""
    rng = np.random.default_rng(7)
    u0 = rng.uniform(-20.0, 5.0, 300)
    u_tail = u0 - np.concatenate([rng.uniform(0.01, 3.0, 100), rng.uniform(3.0, 60.0, 100), rng.uniform(60.0, 1450.0, 100)])
    cases = np.sort(rng.choice(300, 250, replace=False))
    wide = rng.random(300) < 0.5
    a, b, owner = _initial_panels(u0, u_tail, cases, wide)
    assert np.array_equal(np.unique(owner), cases)
    for c in cases:
        edges = _initial_edges(float(u0[c]), float(u_tail[c]), bool(wide[c]))
        assert edges[0] == u0[c] and edges[-1] == u_tail[c] and np.all(np.diff(edges) < 0)
        assert np.array_equal(a[owner == c], edges[:-1]) and np.array_equal(b[owner == c], edges[1:])


def test_the_integrator_samples_the_same_with_the_next_sample_known():
    """Steps that end before the next sample skip asking for samples: the samples are those of asking at every step."""
    clock = SampleClock(first=1e-3, per_decade=20, max_dt=0.5)
    solver = lambda: Rosenbrock4(lambda t, y: -(y - math.sin(t)), lambda t, y: -1.0, rtol=1e-10, atol=1e-14, autonomous=False)  # noqa: E731
    asked = solver().solve(0.0, 1.0, 20.0, clock.between)
    cursor = solver().solve(0.0, 1.0, 20.0, clock.between, next_sample=clock.next_after)
    assert asked.nsteps > 10 * len(asked.t)  # most steps end before the next sample
    assert cursor.t == asked.t and cursor.y == asked.y and cursor.y_end == asked.y_end


def test_sample_clock_refuses_too_many_samples():
    clock = SampleClock(first=1e-3, per_decade=20, max_dt=1e-3, max_samples=1000)
    with pytest.raises(SampleLimit):
        clock.between(0.0, 10.0)
    assert len(clock.between(0.0, 0.5)) < 1000


def test_illinois_many_takes_the_scalar_methods_steps():
    rng = np.random.default_rng(4)
    roots = rng.uniform(-2, 2, 200)
    powers = rng.integers(1, 6, 200)

    def f_scalar(i):
        return lambda x: math.copysign(abs(x - roots[i]) ** powers[i], x - roots[i]) + 0.01 * (x - roots[i])

    a, b = roots - rng.uniform(0.1, 3, 200), roots + rng.uniform(0.1, 3, 200)
    fa = np.array([f_scalar(i)(a[i]) for i in range(200)])
    fb = np.array([f_scalar(i)(b[i]) for i in range(200)])
    calls = []

    def f_many(x, idx):
        calls.append(np.size(idx))
        return np.array([f_scalar(i)(xi) for i, xi in zip(np.atleast_1d(idx), np.atleast_1d(x))])

    many = illinois_many(f_many, a, b, fa, fb, xtol=1e-15)
    alone = np.array([illinois(f_scalar(i), a[i], b[i], fa[i], fb[i], xtol=1e-15) for i in range(200)])
    assert np.array_equal(many, alone)
    assert max(calls) == 200 and min(calls) < 200  # converged brackets drop out
    # An end that is a root already is returned as it is.
    out = illinois_many(f_many, np.array([0.0, -1.0]), np.array([1.0, 0.0]), np.array([0.0, -1.0]), np.array([1.0, 0.0]))
    assert list(out) == [0.0, 0.0]


def test_bracketed_newton_converges_alone_and_among_many_with_the_same_steps():
    """Roots of x^k = c (k odd) and of a function whose slope vanishes at the root (a step leaves the
    bracket and is halved), from brackets spanning up to ten decades on one side of 0 or across it."""
    rng = np.random.default_rng(7)
    n = 300
    roots = np.where(rng.random(n) < 0.5, 1.0, -1.0) * 10 ** rng.uniform(-6, 2, n)
    powers = rng.choice([1, 3, 5], n)
    flat = rng.random(n) < 0.2  # f = (x - r)^3: the slope vanishes at the root

    def f(i, x):
        if flat[i]:
            return (x - roots[i]) ** 3, 3.0 * (x - roots[i]) ** 2
        return x ** powers[i] - roots[i] ** powers[i], powers[i] * x ** (powers[i] - 1)

    span = 10 ** rng.uniform(0.01, 10, n)
    one_side = rng.random(n) < 0.5
    a = np.where(one_side, roots / span, roots - np.abs(roots) * rng.uniform(0.5, 5, n))
    b = np.where(one_side, roots * 10 ** rng.uniform(0.01, 2, n), roots + np.abs(roots) * rng.uniform(0.5, 5, n))
    fa = np.array([f(i, a[i])[0] for i in range(n)])
    fb = np.array([f(i, b[i])[0] for i in range(n)])
    calls = []

    def f_many(x, idx):
        calls.append(np.size(idx))
        values = [f(i, xi) for i, xi in zip(np.atleast_1d(idx), np.atleast_1d(x))]
        return np.array([v[0] for v in values]), np.array([v[1] for v in values])

    many = newton_bracketed_many(f_many, a, b, fa, fb, xtol=1e-15)
    alone = np.array([newton_bracketed(lambda x, i=i: f(i, x), a[i], b[i], fa[i], fb[i], xtol=1e-15) for i in range(n)])
    assert np.array_equal(many, alone)
    assert max(calls) == n and min(calls) < n  # converged brackets drop out
    # A triple root is found to about the cube root of rounding; the others to rounding.
    err = np.abs(alone - roots) / np.abs(roots)
    assert np.all(err[~flat] < 1e-14), err[~flat].max()
    assert np.all(err[flat] < 1e-4), err[flat].max()
    out = newton_bracketed_many(f_many, np.array([0.0, -1.0]), np.array([1.0, 0.0]), np.array([0.0, -1.0]), np.array([1.0, 0.0]))
    assert list(out) == [0.0, 0.0]


def test_segment_cumsum_is_each_cases_own_cumsum():
    rng = np.random.default_rng(1)
    sizes = [3, 1, 7, 2, 5]
    values = [rng.uniform(0, 1e8 if k % 2 else 1e-3, n) for k, n in enumerate(sizes)]
    owner = np.repeat(np.arange(len(sizes)), sizes)
    got = _segment_cumsum(np.concatenate(values), owner)
    assert np.array_equal(got, np.concatenate([np.cumsum(v) for v in values]))  # exact, not to rounding of others


def test_ragged_and_spread():
    parts = [np.arange(3.0), np.arange(2.0) + 10, np.zeros(0), np.ones(1)]
    flat, labels, offsets = ragged(parts, [7, 8, 9, 10])
    assert list(flat) == [0, 1, 2, 10, 11, 1] and list(labels) == [7, 7, 7, 8, 8, 10] and list(offsets) == [0, 3, 5, 5, 6]
    assert list(spread([1.5, 2.5, 9.0, 4.0], np.diff(offsets))) == [1.5] * 3 + [2.5] * 2 + [4.0]
    one, label, _ = ragged([np.arange(4.0)], [3])
    assert one.size == 4 and list(label) == [3] * 4 and label.strides == (0,)  # one part: no label array


def test_stacked_parameters_keep_shared_fields_as_floats():
    a = model.ModelParameters(0.7, 1.6e-4, 2650.0, 1.3, 1000.0, 2e-3, 5e-3, 0.5, 1.0, 101325.0, 1.2, 1e-7)
    b = a.with_options(M=1.4, I0=2e-7)
    stacked = model.stack_parameters([a, b, a])
    assert stacked.varying == ("M", "I0")
    assert isinstance(stacked.A0, float) and list(stacked.M) == [1.3, 1.4, 1.3]
    picked = model.parameters_at(stacked, np.array([1, 1, 0]))
    assert list(picked.M) == [1.4, 1.4, 1.3] and picked.A0 == 1000.0
    assert model.stack_parameters([a]) == a  # one case computes exactly as alone
    with pytest.raises(ValueError, match="switches"):
        model.stack_parameters([a, a.with_options(viscous=False)])


def _run(index, t_start, t, gamma, q, rate, confining=None, cycle=0):
    out = StageOutput(np.array(t), np.array(gamma), np.array(q), np.array(rate), "duration", confining=None if confining is None else np.array(confining))
    return StageRun(index, "creep", f"stages[{index}]", t_start, out, cycle=cycle)


def test_stitch_keeps_a_stage_start_only_where_something_jumps():
    runs = [
        _run(0, 0.0, [0, 1, 2], [0.0, 1e-3, 2e-3], [0.0, 5e3, 6e3], [1e-4, 1e-4, 1e-4]),
        # starts where stage 0 ended, to rounding: no jump, its first sample is dropped
        _run(1, 2.0, [0, 1], [2e-3 * (1 + 1e-15), 3e-3], [6e3, 6e3], [1e-4, 1e-5]),
        # a rate jump: kept (two samples at t = 3)
        _run(2, 3.0, [0, 1], [3e-3, 4e-3], [6e3, 7e3], [1e-3, 1e-3], cycle=2),
        # a consolidation's pressure per sample
        _run(3, 4.0, [0, 2], [4e-3, 4e-3], [7e3, 7e3], [1e-3, 1e-3], confining=[5e4, 8e4]),
    ]
    raw = stitch(runs, 5e4, 5e4)
    assert list(raw["time"]) == [0, 0, 1, 2, 3, 3, 4, 6]
    assert list(raw["stage"]) == [0, 0, 0, 0, 1, 2, 2, 3] and raw["stage"].dtype == np.int32
    assert list(raw["cycle"]) == [0, 0, 0, 0, 0, 2, 2, 0]
    assert list(raw["confining"]) == [5e4] * 7 + [8e4]
    # Many runs stitched in one go (as a batch does) give each run's arrays, end to end.
    other = runs[:1] + [_run(1, 2.0, [0, 1], [2.5e-3, 3e-3], [6e3, 6e3], [1e-4, 1e-5])]
    alone = stitch(other, 4e4, 4e4)
    together, sizes = stitch_many([(runs, 5e4, 5e4), ([], 1e4, 1e4), (other, 4e4, 4e4)])
    assert list(sizes) == [8, 1, 6]
    for name, values in raw.items():
        assert together[name].dtype == values.dtype
        assert np.array_equal(together[name], np.concatenate([values, [1e4 if name == "confining" else 0], alone[name]]))


def test_stitch_joins_a_creep_that_ended_at_rest_to_a_stage_that_starts_at_rest():
    # The creep's rate fell from 1e-4 to 1e-57 (at rest, far below the rounding of its start); a
    # relaxation starting there at rate 0 makes no jump, so its first sample is not repeated.
    runs = [
        _run(0, 0.0, [0, 1, 2], [1e-3, 2e-3, 2e-3], [6e3, 6e3, 6e3], [1e-4, 1e-30, 1e-57]),
        _run(1, 2.0, [0, 1], [2e-3, 2e-3], [6e3, 6e3], [0.0, 0.0]),
        # a real jump of the rate, from 1e-4 to 0, keeps its sample
        _run(2, 3.0, [0, 1], [2e-3, 3e-3], [6e3, 7e3], [1e-4, 1e-4]),
        _run(3, 4.0, [0, 1], [3e-3, 3e-3], [7e3, 7e3], [0.0, 0.0]),
    ]
    raw = stitch(runs, 5e4, 5e4)
    assert list(raw["time"]) == [0, 0, 1, 2, 3, 3, 4, 4, 5]
    assert list(raw["stage"]) == [0, 0, 0, 0, 1, 2, 2, 3, 3]


def test_with_values_copies_only_what_it_changes():
    doc = Document({"material": "miho", "initial": {"cell_pressure": "50 kPa"}, "stages": [{"creep": {"dq": "1 kPa"}}]}, "p.yaml")
    changed = with_values(doc, [(("material", "M"), 1.3, "table M[0]"), (("stages", 0, "creep", "dq"), "2 kPa", "table dq[0]")])
    assert changed.data["material"] == {"base": "miho", "M": 1.3}
    assert changed.data["stages"][0]["creep"]["dq"] == "2 kPa"
    assert doc.data == {"material": "miho", "initial": {"cell_pressure": "50 kPa"}, "stages": [{"creep": {"dq": "1 kPa"}}]}
    assert changed.data["initial"] is doc.data["initial"]  # untouched parts are shared
    assert changed.origin_of(("stages", 0, "creep", "dq")) == "table dq[0]" and doc.origins == {}


@pytest.mark.parametrize("cap", [True, False])
@pytest.mark.parametrize("viscous", [True, False])
def test_the_drained_newton_residual_is_the_law(cap, viscous):
    """stress_at_rate's residual and derivative against q - q^s - q^v from the law's own functions."""
    par = model.ModelParameters(0.7, 1.6e-4, 2650.0, 1.3, 1000.0, 2e-3, 5e-3, 0.5, 1.0, 101325.0, 1.2, 1e-7, viscous=viscous, cap_quasi_static=cap)
    sigma3 = 50e3
    gamma = np.array([-3e-3, -1e-5, 0.0, 1e-6, 2e-4, 4e-3, 5e-2])
    rate = np.array([-1e-4, -1e-6, 1e-5, 1e-7, 1e-5, 1e-3, 1e-2])
    q = np.array([-20e3, -1e2, 0.0, 5e2, 30e3, 80e3, 120e3])
    h, dh = model._DrainedResidual(par, gamma, rate, sigma3)(q)
    p = sigma3 + q / 3.0
    expected = q - model.deviatoric_stress(par, gamma, rate, p)
    assert np.allclose(h, expected, rtol=1e-12, atol=1e-9)
    step = 1e-3 * (np.abs(q) + sigma3)
    h_up, _ = model._DrainedResidual(par, gamma, rate, sigma3)(q + step)
    h_down, _ = model._DrainedResidual(par, gamma, rate, sigma3)(q - step)
    assert np.allclose(dh, (h_up - h_down) / (2 * step), rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("cap", [True, False])
@pytest.mark.parametrize("viscous", [True, False])
def test_one_drained_sample_in_floats_has_the_bits_of_one_among_many(cap, viscous):
    """stress_at_rate for one sample (a float iteration) against the same sample in an array, from
    strains on both sides of 0 to the cap's plateau, rates of either sign, and with a starting guess."""
    rng = np.random.default_rng(11)
    par = model.ModelParameters(0.7, 1.6e-4, 2650.0, 1.3, 1000.0, 2e-3, 5e-3, 0.5, 1.0, 101325.0, 1.2, 1e-7, viscous=viscous, cap_quasi_static=cap)
    n = 400
    gamma = rng.choice([-1.0, 1.0], n) * 10 ** rng.uniform(-8, -0.5, n)
    gamma[:3] = 0.0
    rate = rng.choice([-1.0, 1.0], n) * 10 ** rng.uniform(-9, 0, n)
    sigma3 = 10 ** rng.uniform(1, 7, n)
    guess = (rng.random(n) < 0.3) * rng.uniform(-1, 2, n) * sigma3
    for i in range(n):
        path = model.StressPath("drained", float(sigma3[i]))
        q_guess = np.array([guess[i]]) if guess[i] else None
        one = model.stress_at_rate(par, path, np.array([gamma[i]]), float(rate[i]), q_guess=q_guess)
        pair = model.stress_at_rate(par, path, np.array([gamma[i], gamma[i]]), float(rate[i]), q_guess=None if q_guess is None else np.repeat(q_guess, 2))
        assert one.shape == (1,)
        assert np.array_equal(one, pair[:1], equal_nan=True), (gamma[i], rate[i], sigma3[i], guess[i])


def test_a_creep_panels_tabled_times_integrate_polynomials_exactly():
    from triaxlab.solve import gauss_creep as gc

    # t from the upper edge (x = 1) to each node of the polynomial through h at the nodes: exact up to degree 15.
    x = gc._X16_DOWN
    for degree in (0, 3, 15):
        h = x**degree
        exact = (1.0 - x ** (degree + 1)) / (degree + 1)
        assert np.allclose(gc._S @ h, exact, rtol=0, atol=1e-14)
    # Between the tabled points, the barycentric form is the same polynomial.
    h = 1.0 + x**7
    table = np.concatenate([[0.0], gc._S @ h, [gc._W16 @ h]])[:, None].repeat(3, axis=1)
    at = np.array([0.95, 0.123, -0.77])
    # h at the upper edge from the polynomial through the nodes, then at the nodes; one panel a column.
    assert abs(gc._L1 @ h - 2.0) < 1e-13
    time, slope = gc._time_and_slope(at, table, np.concatenate([[gc._L1 @ h], h])[:, None].repeat(3, axis=1))
    assert np.allclose(time, (1.0 - at) + (1.0 - at**8) / 8, rtol=0, atol=1e-14)
    assert np.allclose(slope, 1.0 + at**7, rtol=0, atol=1e-13)


def test_the_creep_quadratures_strain_and_time_are_each_others_inverse():
    from scipy.optimize import brentq

    from triaxlab.materials import load_material_file
    from triaxlab.resources import shipped_dir
    from triaxlab.solve.gauss_creep import GaussCreep

    par = load_material_file(shipped_dir("materials") / "toyoura.yaml").model()
    q, p, gamma0 = 150e3, 100e3, 2e-4
    gamma_eq = brentq(lambda g: model.quasi_static_stress(par, g, p) - q, 1e-9, 0.5, xtol=1e-300, rtol=1e-15)
    quad = GaussCreep(par, q, p, gamma0, gamma_eq, 1e-8)
    assert quad.ok[0]
    # Strains from next to the start to inside the closed-form tail.
    gamma = gamma_eq - (gamma_eq - gamma0) * np.logspace(-0.001, -9, 40)
    times = np.array([quad.time(g) for g in gamma])
    assert np.all(np.diff(times) > 0)
    back = quad.strain_at(times)
    assert np.allclose(back, gamma, rtol=1e-13, atol=0)


def test_a_creep_from_rounding_either_side_of_zero_is_the_same_creep():
    """A start at gamma = +-1e-17 (what a step from the isotropic state may leave) is a start at 0: the same
    times, one evaluation of the law each, where the far side's direct difference would take several."""
    from scipy.optimize import brentq

    from triaxlab.materials import load_material_file
    from triaxlab.resources import shipped_dir
    from triaxlab.solve.gauss_creep import GaussCreep

    par = load_material_file(shipped_dir("materials") / "toyoura.yaml").model().with_options(I0=1e-12)
    q, p = 30e6, 20e6  # the drained state of a step to 30 MPa from 10 MPa
    gamma_eq = brentq(lambda g: model.quasi_static_stress(par, g, p) - q, 1e-9, 0.5, xtol=1e-300, rtol=1e-15)
    times = np.logspace(-3, 5, 50)
    at_zero = GaussCreep(par, q, p, 0.0, gamma_eq, 1e-10)
    for gamma0 in (-1e-17, 1e-17):
        quad = GaussCreep(par, q, p, gamma0, gamma_eq, 1e-10)
        assert quad.evaluations == at_zero.evaluations == 1
        np.testing.assert_allclose(quad.strain_at(times), at_zero.strain_at(times), rtol=1e-13, atol=3e-17)  # the starts differ by 1e-17


@pytest.mark.parametrize("p", [1e2, 1e3])
def test_the_quasi_static_strain_at_a_stress_up_to_the_cap(p):
    from types import SimpleNamespace

    from scipy.optimize import brentq

    from triaxlab.laws import LAWS
    from triaxlab.materials import load_material_file
    from triaxlab.resources import shipped_dir
    from triaxlab.solve.equilibrium import strain_at_stress

    par = load_material_file(shipped_dir("materials") / "miho.yaml").model(viscous=False)
    ctx = SimpleNamespace(par=par, law=LAWS["rate_independent"])
    uncapped = par.with_options(cap_quasi_static=False)
    q = np.array([0.3, 0.9, 0.999, 1.0]) * par.M * p
    found = strain_at_stress(ctx, np.concatenate([q, -q]), np.full(2 * q.size, p))
    # Each is the first strain where q^s reaches |q|: below the cap the root of q^s, at it the plateau's start.
    expected = [brentq(lambda g: model.quasi_static_stress(uncapped, g, p) - qk, 1e-12, 1.0, xtol=1e-300, rtol=1e-15) for qk in q]
    # (to 1e-12: next to the cap q^s is flat, and the root is only as sharp as q^s's rounding over its slope)
    assert np.allclose(found[: q.size], expected, rtol=1e-12, atol=0)
    assert np.array_equal(found[q.size :], -found[: q.size])
    # Sought next to a nearby strain: the same roots, whether the hint holds (within 0.1 %), is far off or is
    # zero (to 1e-12 again, as sharp as the roots are next to the cap).
    q_all, p_all = np.concatenate([q, -q]), np.full(2 * q.size, p)
    for hint in (found * (1 + 3e-4), found * 1.5, np.zeros_like(found)):
        again = strain_at_stress(ctx, q_all, p_all, near=hint)
        np.testing.assert_allclose(again, found, rtol=1e-12, atol=0)
        assert np.array_equal(again[q.size :], -again[: q.size])


def test_the_integrator_is_of_order_four_with_the_time_slope_given():
    """A problem that is not autonomous, y' = lam (y - sin t) + cos t (y = sin t + y0 e^(lam t)), with df/dt
    given exactly: the error at T falls as h^4."""
    lam, y0, T = -2.0, 1.0, 2.0
    f = lambda t, y: lam * (y - math.sin(t)) + math.cos(t)  # noqa: E731
    jac = lambda t, y: lam  # noqa: E731
    slopes = lambda t, y: (lam, -lam * math.cos(t) - math.sin(t))  # noqa: E731
    exact = math.sin(T) + y0 * math.exp(lam * T)
    errors = [abs(Rosenbrock4(f, jac, rtol=1, atol=1, autonomous=False, jac_and_time_slope=slopes).fixed_steps(0.0, y0, T, n) - exact) for n in (20, 40, 80, 160)]
    orders = [math.log2(a / b) for a, b in zip(errors, errors[1:])]
    assert all(3.7 <= o <= 4.4 for o in orders), orders


def test_the_laws_limits_flag_one_state_as_among_many():
    """UnifiedLaw.limited for one state (computed in floats) against the same state among others, across
    states at rest, far from the limits, past mu1 and with no viscous capacity left."""
    from triaxlab.laws import LAWS
    from triaxlab.materials import load_material_file
    from triaxlab.resources import shipped_dir

    law = LAWS["unified"]
    rng = np.random.default_rng(2)
    flags = []
    for name in ("toyoura", "miho", "yurakucho"):
        par = load_material_file(shipped_dir("materials") / f"{name}.yaml").model()
        for _ in range(1500):
            p = float(10 ** rng.uniform(0, 7))
            g = float(rng.choice([-1, 1]) * 10 ** rng.uniform(-8, 0))
            qs = float(model.quasi_static_stress(par, g, p))
            q = float(rng.choice([qs, qs + rng.normal() * p, model.SQRT3 * par.mu1 * p * rng.uniform(-1.2, 1.2)]))
            one = law.limited(par, np.array([g]), np.array([q]), np.array([p]))
            many = law.limited(par, np.array([g, 0.0]), np.array([q, 0.0]), np.array([p, 1e5]))
            assert one.shape == (1,) and bool(one[0]) == bool(many[0]), (name, g, q, p)
            flags.append(bool(one[0]))
    assert 0 < sum(flags) < len(flags)  # both answers occurred


def test_creep_samples_are_made_monotone_only_where_rounding_reverses_them():
    """_reversed_somewhere names exactly the parts that the running max of the strain (along its
    direction) or the running min of the distance from rest would change, NaN included."""
    from triaxlab.solve.stress import _reversed_somewhere

    rng = np.random.default_rng(11)
    sizes = rng.integers(1, 30, 400)
    offsets = np.concatenate([[0], np.cumsum(sizes)])
    direction = rng.choice([-1.0, 1.0], sizes.size)
    gamma = np.concatenate([d * np.sort(rng.uniform(0, 1e-2, n)) for d, n in zip(direction, sizes)])
    distance = np.concatenate([np.sort(rng.uniform(0, 1e-2, n))[::-1] for n in sizes])
    flip = rng.random(gamma.size) < 0.01
    gamma[flip] *= 0.5  # a step back (unless first in its part)
    grow = rng.random(gamma.size) < 0.01
    distance[grow] *= 2.0
    gamma[rng.integers(0, gamma.size, 3)] = np.nan
    expected = []
    for i in range(sizes.size):
        g, d = gamma[offsets[i] : offsets[i + 1]], distance[offsets[i] : offsets[i + 1]]
        changed = not np.array_equal(direction[i] * np.maximum.accumulate(direction[i] * g), g, equal_nan=True) or not np.array_equal(np.minimum.accumulate(d), d)
        if changed or np.isnan(g).any():
            expected.append(i)
    assert 10 < len(expected) < 390
    assert _reversed_somewhere(gamma, distance, offsets, direction) == expected


def test_wide_creep_panels_give_the_strains_of_one_unit_panels(monkeypatch):
    """Where the rate keeps its precision next to rest, the panels after the first grow to four units of u:
    over creeps of every size (from next to rest to from gamma = 0, 1 kPa to 10 MPa), the strains at the
    samples are those of one-unit panels to 1e-11 of the strain, at the tightest panel tolerance."""
    from scipy.optimize import brentq

    from triaxlab.materials import load_material_file
    from triaxlab.resources import shipped_dir
    from triaxlab.solve import gauss_creep

    rng = np.random.default_rng(3)
    times = np.logspace(-4, 8, 120)
    wide_seen = 0
    for name in ("toyoura", "miho", "yurakucho"):
        base = load_material_file(shipped_dir("materials") / f"{name}.yaml").model()
        for _ in range(12):
            par = base.with_options(I0=10 ** rng.uniform(-8, -3), gamma_r1=base.gamma_r1 * 10 ** rng.uniform(-1, 1))
            p = 10 ** rng.uniform(3, 7)
            q = rng.uniform(0.05, 0.95) * par.M * p
            gamma_eq = brentq(lambda g: model.quasi_static_stress(par, g, p) - q, 1e-12, 0.5, xtol=1e-300, rtol=1e-15)
            gamma0 = gamma_eq * rng.choice([0.0, rng.uniform(0.01, 0.999)])
            wide = gauss_creep.GaussCreep(par, q, p, gamma0, gamma_eq, 1e-12)
            with monkeypatch.context() as m:
                m.setattr(gauss_creep.GaussCreep, "_wide", lambda self: np.zeros(self.ok.shape, bool))
                narrow = gauss_creep.GaussCreep(par, q, p, gamma0, gamma_eq, 1e-12)
            assert wide.ok[0] and narrow.ok[0]
            wide_seen += wide.edges.size < narrow.edges.size
            np.testing.assert_allclose(wide.strain_at(times), narrow.strain_at(times), rtol=1e-11, atol=0)
    assert wide_seen == 36  # every one of them took the wide panels
