"""Numerical stability at the extremes: every run ends, writes no NaN or inf, and keeps the invariants.

Property-based over pressure (1 Pa to 10 MPa), strain rate (1e-12 to 1 1/s), hold
time (1 s to 1e8 s), load level (up to and just past the mu1 limit), I0 and the
tolerance. A run either completes with the invariants intact or stops with a
recorded model-limit reason and exit code 3.
"""

import math
import signal
from contextlib import contextmanager

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import triaxlab
from triaxlab import model
from triaxlab.materials import load_material_file
from triaxlab.resources import shipped_dir

from helpers import make_protocol

MATERIALS = ("yurakucho", "miho", "toyoura")
SETTINGS = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)
pressures = st.floats(0.0, 7.0).map(lambda x: 10.0**x)  # 1 Pa .. 10 MPa


@contextmanager
def bounded(seconds: int = 30):
    """Fail instead of hanging: a run must end."""

    def alarm(signum, frame):
        raise AssertionError(f"run did not finish within {seconds} s")

    old = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def drained_mu1_limit(mat: str, s3: float) -> float:
    m = load_material_file(shipped_dir("materials") / f"{mat}.yaml")
    k = math.sqrt(3) * m.mu1
    return k * s3 / (1 - k / 3)


def run_text(text: str):
    """Run a protocol given as text, bounded in time, and check the invariants on its result."""
    proto = make_protocol(text)
    with bounded():
        result = triaxlab.run(proto)
    check_invariants(proto, result)
    return proto, result


def run(mat, s3, stages, extra=""):
    return run_text(f"triaxlab: 1\nmaterial: {mat}\ninitial: {{cell_pressure: {s3!r} Pa}}\n{extra}stages:\n{stages}")


def check_invariants(proto, r):
    for name, values in r.data.items():
        assert np.all(np.isfinite(values)), f"{name} has NaN or inf"
    assert np.all(np.diff(r["time"]) >= 0), "time goes backwards"
    q = r["deviatoric_stress"]
    # q = q^s + q^v to rounding of the larger part (q itself may be ~0 after unloading)
    scale = np.maximum.reduce([np.abs(q), np.abs(r["quasi_static_stress"]), np.abs(r["viscous_stress"]), np.full(q.size, 1e-300)])
    assert np.all(np.abs(q - r["quasi_static_stress"] - r["viscous_stress"]) <= 1e-12 * scale), "q != q^s + q^v"
    # gamma is continuous across every stage boundary (repeated samples at one time share gamma)
    same_time = np.diff(r["time"]) == 0
    assert np.all(np.diff(r["shear_strain"])[same_time] == 0)
    par = proto.material.model(viscous=proto.viscous, cap_quasi_static=proto.cap_quasi_static)
    for s in r.stages:
        sel = r["stage"] == s.index
        if s.kind != "creep" or sel.sum() < 2:
            continue
        g = r["shear_strain"][sel][1:] if s.index == 0 else r["shear_strain"][sel]
        d = np.diff(g)
        assert np.all(d >= 0) or np.all(d <= 0), "a held q must give a monotone strain"
        if proto.viscous:
            rate = r["shear_strain_rate"][sel][1:]
            gamma, q_s, p_s = r["shear_strain"][sel][1:], q[sel][1:], r["mean_effective_stress"][sel][1:]
            expect = model.rate_from_stress(par, gamma, q_s, p_s)
            # The stored strain and q are rounded to floats: the rate at them is known only to its slopes in
            # strain and in q times a few units in their last place (next to rest, and next to mu1, where
            # the inverse 1 / (1 - |r|) amplifies them).
            r_s, qs_s = model.stress_fraction(par, gamma, q_s, p_s)
            capacity = np.sqrt(3) * par.mu1 * p_s - np.abs(qs_s)
            d_rate_dq = par.I0 * model.rate_scale(par, p_s) / (1 - np.abs(r_s)) ** 2 / capacity
            slopes = np.abs(gamma * model.rate_jacobian(par, gamma, q_s, p_s)) + np.abs(q_s * d_rate_dq)
            rounding = 8 * np.finfo(float).eps * slopes
            assert np.all(np.abs(rate - expect) <= 1e-12 * np.abs(expect) + rounding), "the creep rate must be the model's inverse"
    if r.complete:
        assert r.exit_code == 0
    else:
        assert r.exit_code == 3
        assert r.stopped_reason and any(k in r.stopped_reason for k in ("runaway", "model limit", "limit", "steady flow"))


@SETTINGS
@given(mat=st.sampled_from(MATERIALS), s3=pressures, level=st.floats(0.001, 1.01), hold=st.floats(0.0, 8.0).map(lambda x: 10.0**x))
def test_creep_anywhere(mat, s3, level, hold):
    q = level * drained_mu1_limit(mat, s3)
    run(mat, s3, f"  - creep: {{q: {q!r} Pa, duration: {hold!r} s}}\n")


@pytest.mark.parametrize("mat", MATERIALS)
@pytest.mark.parametrize("level", [0.999, 1.001])
def test_load_steps_at_the_mu1_limit(mat, level):
    proto, r = run(mat, 50e3, f"  - creep: {{q: {level * drained_mu1_limit(mat, 50e3)!r} Pa, duration: 1 d}}\n")
    if level > 1:
        assert r.status == "runaway" and "mu reached mu1" in r.stopped_reason
    else:
        assert r.status != "runaway"


@SETTINGS
@given(mat=st.sampled_from(MATERIALS), s3=pressures, rate=st.floats(-12.0, 0.0).map(lambda x: 10.0**x))
def test_strain_control_any_rate_then_unload_to_zero(mat, s3, rate):
    proto, r = run(
        mat,
        s3,
        f"  - strain_rate: {{rate: {rate!r} 1/s, until: {{axial_strain: 2 %}}}}\n"
        f"  - strain_rate: {{rate: {-rate!r} 1/s, until: {{q: 0 Pa}}}}\n",
    )
    assert r.complete
    assert r["deviatoric_stress"][-1] == pytest.approx(0.0, abs=1e-9 * s3)


@SETTINGS
@given(mat=st.sampled_from(MATERIALS), s3=pressures, level=st.floats(0.05, 0.95), hold=st.floats(0.0, 6.0).map(lambda x: 10.0**x))
def test_unloading_creep_to_zero(mat, s3, level, hold):
    q = level * drained_mu1_limit(mat, s3)
    run(mat, s3, f"  - creep: {{q: {q!r} Pa, duration: {hold!r} s}}\n  - creep: {{q: 0, duration: {hold!r} s}}\n")


@SETTINGS
@given(mat=st.sampled_from(MATERIALS), s3=pressures, minutes=st.floats(-2.0, 4.0).map(lambda x: 10.0**x))
def test_ramps_to_failure(mat, s3, minutes):
    rate = drained_mu1_limit(mat, s3) / (60.0 * minutes)
    run(mat, s3, f"  - stress_rate: {{rate: {rate!r} Pa/s, until: {{axial_strain: 50 %}}}}\n")


@pytest.mark.parametrize("I0", [1e-15, 1e-9, 1e-3, 1e-1])
@pytest.mark.parametrize("mat", MATERIALS)
def test_tiny_and_huge_I0_at_a_tolerance_of_1e12(mat, I0):
    # With a tiny I0 the viscous part saturates (I >> I0): loading carries q close to the mu1 limit,
    # and the 5 kPa step may then be a runaway. Either way the run ends cleanly.
    text = (
        f"triaxlab: 1\nmaterial: {{base: {mat}, I0: {I0!r}}}\ninitial: {{cell_pressure: 20 kPa}}\n"
        "solver: {rtol: 1e-12, atol: 1e-20}\nstages:\n"
        "  - strain_rate: {rate: 0.1 %/min, until: {axial_strain: 0.5 %}}\n  - creep: {dq: 5 kPa, duration: 1 d}\n"
    )
    proto, r = run_text(text)
    assert r.complete or r.status == "runaway"


def test_tiny_strain_near_zero():
    """gamma -> 0, where m(gamma) has gamma_r1/gamma: a step of 1 mPa from the isotropic state."""
    proto, r = run("toyoura", 100e3, "  - creep: {q: 0.001 Pa, duration: 1 h}\n")
    assert r.complete
    g = r["shear_strain"][-1]
    par = proto.material.model()
    G0 = model.small_strain_modulus(par, r["mean_effective_stress"][-1])
    assert g == pytest.approx(0.001 / (math.sqrt(3) * G0), rel=1e-6)  # linear elastic limit


def test_miho_stress_control_past_mu1_is_a_model_limit():
    proto, r = run("miho", 100e3, "  - stress_rate: {rate: 1 kPa/s, until: {axial_strain: 20 %}}\n")
    assert r.status == "model_limit"
    assert "is at or above mu1" in r.stopped_reason


def test_low_pressure_creep_above_the_peak_never_settles():
    proto, r = run("yurakucho", 50.0, "  - creep: {q: 450 Pa, until: {strain_rate_below: 1e-8 1/s}}\n")
    assert r.status == "limit"
    assert "steady flow" in r.stopped_reason


def test_extension_ramp_longer_than_its_runaway_stops_cleanly():
    """A negative ramp whose duration outlasts mu = -mu1 stops at the runaway, before p' could vanish."""
    proto, r = run("miho", 24.51, "  - stress_rate: {rate: -80.3 kPa/s, until: {axial_strain: 0.283 %}, duration: 7.93e5 s}\n")
    assert r.status == "runaway"


MIHO_PAST_MU1 = {
    # Past mu_m = mu1 at constant p': relaxation leaves q = q^s, then a stress ramp has no physical rate.
    "unloading ramp after a relaxation": (
        "initial: {p: 683.7 Pa}\nstages:\n"
        "  - strain_rate: {rate: 1.35e-06 1/s, until: {axial_strain: 2 %}}\n"
        "  - relaxation: {duration: 24 s}\n"
        "  - stress_rate: {rate: -0.0886 kPa/s, until: {time: 600 s}}\n",
        3,
    ),
    # After unloading creeps and a relaxation, a ramp's event is located by sub-steps that reach
    # mu_m = mu1, where the rate has no value: the step is retried smaller, as one that fails by itself.
    "an event located next to the limit": (
        "initial: {p: 309.443 Pa}\nstages:\n"
        "  - repeat: {times: 2, stages: [{creep: {dq: -45.6104 Pa, duration: 20.76 s, until: {strain_rate_below: 5.95e-11 1/s}}}]}\n"
        "  - relaxation: {duration: 368.7 s}\n"
        "  - stress_rate: {rate: 0.05147 Pa/s, until: {axial_strain: 0.97 %}, duration: 1e7 s}\n",
        4,
    ),
}


@pytest.mark.parametrize("case", MIHO_PAST_MU1)
def test_miho_past_mu1_under_stress_control_is_a_model_limit(case):
    body, stages = MIHO_PAST_MU1[case]
    proto, r = run_text("triaxlab: 1\nmaterial: miho\npath: constant_p\n" + body)
    assert r.status == "model_limit"
    assert "is at or above mu1" in r.stopped_reason
    assert len(r.stages) == stages and np.all(np.isfinite(r["shear_strain_rate"]))


@pytest.mark.parametrize("accuracy", ["default", "reference"])
def test_a_creep_that_would_settle_past_the_strain_limit_stops_at_it_under_every_preset(accuracy):
    """A soft Toyoura (gamma_r1 raised, m0 lowered) held at 5.2 MPa at constant p' settles beyond 100 %
    axial strain. Every preset stops at the limit, `reference` too, whose exact quadrature alone would go on to 154 %."""
    text = (
        "triaxlab: 1\nmaterial: {base: toyoura, m0: 0.059, gamma_r1: 0.0985, I0: 2.15e-10}\npath: constant_p\n"
        f"initial: {{p: 3.67478e+06 Pa}}\nsolver: {{accuracy: {accuracy}}}\nstages:\n"
        "  - creep: {q: 5.24653e+06 Pa, duration: 626.6 s}\n"
        "  - creep: {hold: current, duration: 2.099e+06 s, until: {axial_strain: 1.77 %}}\n"
    )
    proto, r = run_text(text)
    assert r.status == "limit" and "axial strain reached 100 %" in r.stopped_reason
    assert np.max(np.abs(r["axial_strain"])) == pytest.approx(1.0, rel=1e-12)


def test_a_stage_out_of_solver_steps_is_a_limit_that_says_what_to_change():
    from types import SimpleNamespace

    from triaxlab.solve.rosenbrock import Solution
    from triaxlab.solve.stress import _solver_failure

    ctx = SimpleNamespace(solver=SimpleNamespace(rtol=1e-12))
    status, reason = _solver_failure(ctx, Solution(status="failed", message="more than 1,000,000 steps", out_of_steps=True))
    assert status == "limit"
    assert reason == "limit: more than 1,000,000 steps at rtol = 1e-12; a looser solver accuracy takes far fewer"
    status, reason = _solver_failure(ctx, Solution(status="failed", message="step size underflow at t = 3 s"))
    assert status == "model_limit" and reason == "solver failure: step size underflow at t = 3 s"


def test_samples_where_a_ramps_strain_reverses_inside_a_step_are_not_clipped():
    """Miho at 787 kPa, a cyclic stress ramp: on the way down the strain rate turns inside a step. The
    samples there are not clipped to the step's ends, as for a monotone solution (that would put them 4e-6
    of the largest strain off): every sample shared with the reference run is within 1e-7 of it."""
    text = (
        "triaxlab: 1\nmaterial: miho\npath: constant_p\ninitial: {p: 786929 Pa}\noutput: {max_interval: 1 s}\n{solver}stages:\n"
        "  - cyclic: {cycles: 2, stress_rate: 3.386e+04 Pa/s, between: {q: [146725 Pa, 386017 Pa]}}\n"
    )
    got = triaxlab.run(make_protocol(text.replace("{solver}", "")))
    ref = triaxlab.run(make_protocol(text.replace("{solver}", "solver: {accuracy: reference}\n")))
    assert got.complete and ref.complete
    scale, worst, turned = float(np.max(np.abs(ref["axial_strain"]))), 0.0, False
    for stage in np.unique(got["stage"]):
        a, b = np.nonzero(got["stage"] == stage)[0], np.nonzero(ref["stage"] == stage)[0]
        _, mine, theirs = np.intersect1d(got["time"][a], ref["time"][b], return_indices=True)
        worst = max(worst, float(np.max(np.abs(got["axial_strain"][a[mine]] - ref["axial_strain"][b[theirs]]))))
        turned |= bool(np.any(np.diff(np.sign(got["shear_strain_rate"][a])) != 0))
    assert turned  # (the case has a strain that reverses within a leg)
    assert worst <= 1e-7 * scale


BACKWARD_RUNAWAY = """\
triaxlab: 1
material: yurakucho
initial: {cell_pressure: 20 Pa}
model: {cap_quasi_static: false}
stages:
  - strain_rate: {rate: 0.001 %/min, until: {axial_strain: 1 %}}
  - relaxation: {duration: 1 min}
  - creep: {dq: -0.01 kPa, duration: 10 min}
"""


@pytest.mark.parametrize("accuracy,creep", [("default", None), ("reference", None), ("default", "exact"), ("fast", "exact")])
def test_every_creep_route_meets_a_backward_runaway(accuracy, creep):
    # The independent integration (Radau at rtol 1e-12) and the stepped routes stop at tau = 9.0966 s, 0.7780 %.
    import triaxlab

    text = BACKWARD_RUNAWAY if creep is None else BACKWARD_RUNAWAY.replace("model:", f"solver: {{creep: {creep}}}\nmodel:")
    result = triaxlab.run(text, accuracy=accuracy)
    stage = result.stages[2]
    assert stage.status == "runaway" and "backward flow" in stage.reason, stage.reason
    assert stage.end_time - stage.start_time == pytest.approx(9.0966, rel=1e-3)
    assert stage.axial_strain_end == pytest.approx(0.007780, abs=1e-6)


def test_a_rate_independent_creep_ends_on_the_strain_target_its_step_passes():
    import triaxlab

    text = """\
triaxlab: 1
material: yurakucho
path: constant_p
initial: {p: 1 kPa}
model: {law: rate_independent}
stages:
  - strain_rate: {rate: 0.1 %/min, until: {axial_strain: 0.3 %}}
  - creep: {dq: 0.2 kPa, until: {axial_strain: 0.5 %}, duration: 10 min}
"""
    result = triaxlab.run(text)
    stage = result.stages[1]
    assert stage.reason == "until: axial_strain" and stage.end_time == stage.start_time
    assert stage.axial_strain_end == pytest.approx(0.005, rel=1e-12)
    # There q is what the quasi-static curve carries at the target, short of the held q it was stepping to.
    assert stage.q_end < result.stages[0].q_end + 200.0
    batch = triaxlab.run_batch(text, {"material.A0": [2300.0, 2400.0]})  # the batch takes the same route
    assert all(batch[i].stages[1].reason == "until: axial_strain" for i in range(2))
