"""Stage mechanics: exact until-conditions, jumps at stage boundaries, runaway and model limits."""


import numpy as np
import pytest

import triaxlab
from triaxlab import model

from helpers import make_protocol

HEAD = """
triaxlab: 1
material: {material}
initial: {{cell_pressure: {s3}}}
stages:
"""


def run(stages: str, material="miho", s3="50 kPa", extra=""):  # noqa: C901
    text = HEAD.format(material=material, s3=s3) + stages
    if extra:
        text = extra + text.replace("triaxlab: 1\n", "")
        text = "triaxlab: 1\n" + text
    proto = make_protocol(text)
    return proto, triaxlab.run(proto)


def boundary(result, stage):
    """Index of the first sample of `stage`."""
    return int(np.argmax(result["stage"] == stage))


def assert_qs_moves_only_through_p(proto, r, k):
    """At a fixed strain on a drained path q^s changes only through p', as (p'+/p'-)^m(gamma)."""
    m = model.exponent_m(proto.material.model(), r["shear_strain"][k])
    ratio = (r["mean_effective_stress"][k] / r["mean_effective_stress"][k - 1]) ** m
    assert r["quasi_static_stress"][k] / r["quasi_static_stress"][k - 1] == pytest.approx(ratio, rel=1e-12)


def test_until_axial_strain_is_exact():
    _, r = run("  - strain_rate: {rate: 0.1 %/min, until: {axial_strain: 0.7 %}}\n")
    assert r["axial_strain"][-1] == pytest.approx(0.007, rel=1e-13)
    assert r.stages[0].reason == "until: axial_strain"


def test_until_q_in_strain_control_is_located():
    _, r = run("  - strain_rate: {rate: 0.1 %/min, until: {q: 120 kPa}}\n")
    assert r["deviatoric_stress"][-1] == pytest.approx(120e3, rel=1e-9)
    assert np.all(r["deviatoric_stress"][:-1] < 120e3)
    assert r.stages[0].reason == "until: q"


def test_until_strain_rate_below_is_located_in_creep():
    _, r = run("  - creep: {q: 60 kPa, until: {strain_rate_below: 1e-8 1/s}}\n")
    assert abs(r["shear_strain_rate"][-1]) == pytest.approx(1e-8, rel=1e-6)
    assert np.all(np.abs(r["shear_strain_rate"][1:-1]) > 1e-8)
    assert r.stages[0].reason == "until: strain_rate_below"


def test_until_axial_strain_is_located_in_creep():
    _, r = run("  - creep: {q: 100 kPa, until: {axial_strain: 0.05 %}, duration: 1 h}\n")
    assert r["axial_strain"][-1] == pytest.approx(5e-4, rel=1e-9)


def test_rate_jump_makes_q_jump_with_continuous_strain():
    proto, r = run(
        "  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 0.5 %}}\n"
        "  - strain_rate: {rate: 0.625 %/min, until: {axial_strain: 1 %}}\n"
    )
    k = boundary(r, 1)
    assert r["time"][k] == r["time"][k - 1]  # the sample is repeated at the jump
    assert r["shear_strain"][k] == r["shear_strain"][k - 1]
    assert r["deviatoric_stress"][k] > r["deviatoric_stress"][k - 1] + 5e3  # Miho, kPa reading: strong Isotach
    assert_qs_moves_only_through_p(proto, r, k)


def test_load_step_keeps_strain_and_is_carried_by_viscous_part():
    proto, r = run(
        "  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 0.5 %}}\n"
        "  - creep: {dq: 20 kPa, duration: 10 min}\n"
    )
    k = boundary(r, 1)
    assert r["shear_strain"][k] == r["shear_strain"][k - 1]
    dq = r["deviatoric_stress"][k] - r["deviatoric_stress"][k - 1]
    assert dq == pytest.approx(20e3, rel=1e-12)
    # At t = 0+ the strain has not moved: the step is all q^v, apart from the q^s change through p'.
    dqs = r["quasi_static_stress"][k] - r["quasi_static_stress"][k - 1]
    dqv = r["viscous_stress"][k] - r["viscous_stress"][k - 1]
    assert dqs + dqv == pytest.approx(dq, rel=1e-10)
    assert_qs_moves_only_through_p(proto, r, k)
    # ...then creeps away: q^v decays, strain grows monotonically.
    creep = r["stage"] == 1
    assert np.all(np.diff(r["shear_strain"][creep]) >= 0)
    assert r["viscous_stress"][creep][-1] < 0.05 * r["viscous_stress"][creep][0]


def test_relaxation_drops_q_to_quasi_static_at_once():
    proto, r = run(
        "  - strain_rate: {rate: 0.625 %/min, until: {axial_strain: 1 %}}\n"
        "  - relaxation: {duration: 10 min}\n"
    )
    k = boundary(r, 1)
    assert r["time"][k] == r["time"][k - 1]
    assert r["deviatoric_stress"][k] < r["deviatoric_stress"][k - 1]
    assert r["viscous_stress"][k] == 0.0
    qs = model.quasi_static_stress(proto.material.model(), r["shear_strain"][k], r["mean_effective_stress"][k])
    assert r["deviatoric_stress"][k] == pytest.approx(qs, rel=1e-12)
    relax = r["stage"] == 1
    assert np.ptp(r["deviatoric_stress"][relax]) == 0.0


def test_q_equals_quasi_static_plus_viscous_everywhere():
    _, r = run(
        "  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 0.5 %}}\n"
        "  - creep: {dq: 20 kPa, duration: 10 min}\n"
        "  - stress_rate: {rate: 5 kPa/min, until: {q: 150 kPa}}\n"
        "  - relaxation: {duration: 1 min}\n"
    )
    q = r["deviatoric_stress"]
    assert np.max(np.abs(q - r["quasi_static_stress"] - r["viscous_stress"]) / np.maximum(q, 1.0)) < 1e-10
    assert r.stages[2].reason == "until: q"
    assert r.stages[2].q_end == pytest.approx(150e3, rel=1e-12)


def test_time_increases_and_everything_is_finite():
    _, r = run(
        "  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 0.5 %}}\n"
        "  - creep: {dq: 20 kPa, duration: 1 h}\n"
        "  - strain_rate: {rate: -0.0625 %/min, until: {q: 20 kPa}}\n"
    )
    assert np.all(np.diff(r["time"]) >= 0)
    for name, values in r.data.items():
        assert np.all(np.isfinite(values)), name


def test_creep_beyond_mu1_is_runaway():
    # mu = q / (sqrt3 p'): drained at 50 kPa, q = 300 kPa gives p' = 150 kPa, mu = 1.155 < mu1 = 1.235;
    # q = 400 kPa gives mu = 1.26 > mu1.
    _, r = run("  - creep: {q: 400 kPa, duration: 1 h}\n  - creep: {q: 100 kPa, duration: 1 h}\n")
    assert r.status == "runaway"
    assert r.exit_code == 3
    assert r.stages[0].reason.startswith("runaway: mu reached mu1")
    assert len(r.stages) == 1  # the run stopped there


def test_ramp_to_runaway_stops_on_the_limit_without_nan():
    proto, r = run("  - stress_rate: {rate: 50 kPa/min, until: {axial_strain: 50 %}}\n")
    assert r.status == "runaway"
    mu = r["friction"][-1]
    assert mu == pytest.approx(proto.material.mu1, rel=1e-3)
    assert all(np.all(np.isfinite(v)) for v in r.data.values())


def test_steady_flow_above_the_cap_at_low_pressure():
    """Below ~0.4 kPa (Yurakucho) q^s is capped at M p': a creep above it flows steadily (MiDi domain)."""
    proto, r = run("  - creep: {q: 450 Pa, duration: 300 s}\n", material="yurakucho", s3="50 Pa")
    par = proto.material.model()
    p = r["mean_effective_stress"][-1]
    assert r["deviatoric_stress"][-1] > par.M * p  # above the quasi-static capacity
    assert "steady flow" in r.stages[0].notes
    creep = (r["stage"] == 0) & (r["time"] > 100)
    rates = r["shear_strain_rate"][creep]
    assert np.ptp(rates) <= 1e-9 * rates.max()  # constant rate: steady flow
    # the MiDi law: mu = mu_s + (mu1 - mu_s) I/(I0 + I)
    I = r["inertial_number"][-1]
    mu_midi = par.mu_s + (par.mu1 - par.mu_s) * I / (par.I0 + I)
    assert r["friction"][-1] == pytest.approx(mu_midi, rel=1e-9)


def test_rate_independent_creep_is_instant():
    proto, r = run("  - creep: {q: 60 kPa, duration: 1 h}\n", extra="model: {viscous: false}\n")
    creep = r["stage"] == 0
    assert np.ptp(r["shear_strain"][creep][1:]) == 0.0
    par = proto.material.model(viscous=False)
    assert model.quasi_static_stress(par, r["shear_strain"][-1], r["mean_effective_stress"][-1]) == pytest.approx(60e3, rel=1e-12)


def test_the_rate_independent_law_by_name_is_viscous_false_and_is_recorded():
    stages = "  - strain_rate: {rate: 0.0625 %/min, until: {q: 60 kPa}}\n  - creep: {dq: 5 kPa, duration: 1 h}\n"
    _, by_name = run(stages, extra="model: {law: rate_independent}\n")
    _, by_flag = run(stages, extra="model: {viscous: false}\n")
    _, unified = run(stages, extra="model: {law: unified}\n")
    for name in by_flag.data:
        assert np.array_equal(by_name[name], by_flag[name]), name
    assert by_name.attrs["law"] == "rate_independent" and unified.attrs["law"] == "unified"
    assert np.max(np.abs(by_name["viscous_stress"])) == 0.0 < np.max(np.abs(unified["viscous_stress"]))


def test_miho_negative_rate_sensitivity_is_flagged():
    # Miho: mu1 = 1.235 < mu_s = 1.309, so past mu_m = mu1 a faster rate lowers q.
    _, r = run("  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 12 %}}\n")
    assert "negative rate sensitivity" in r.stages[0].notes
    late = r["mobilized_friction"] > 1.235
    assert np.all(r["viscous_stress"][late] < 0)


def test_past_mu1_the_papers_law_keeps_q_above_sqrt3_mu1_p():
    """The bound the negative-rate-sensitivity check rests on: where mu_m > mu1, q^v is negative but
    q = q^s + q^v stays above sqrt(3) mu1 p' (r < 1), at any strain, rate and pressure; and a stage whose
    friction stays below mu1 gets no note."""
    from triaxlab import model
    from triaxlab.materials import load_material_file
    from triaxlab.resources import shipped_dir

    par = load_material_file(shipped_dir("materials") / "miho.yaml").model()
    rng = np.random.default_rng(8)
    past = 0
    for sigma3 in (1.0, 5e3, 5e4, 5e5, 1e7):
        gamma = 10 ** rng.uniform(-4, -0.3, 2000)
        rate = 10 ** rng.uniform(-9, 1, 2000)
        q = model.stress_at_rate(par, model.StressPath("drained", sigma3), gamma, rate)
        p = sigma3 + q / 3.0
        over = model.mobilized_friction(par, gamma, p) > par.mu1
        past += int(over.sum())
        assert np.all(q[over] > model.SQRT3 * par.mu1 * p[over])
    assert past > 100
    _, r = run("  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 2 %}}\n")
    assert np.max(r["friction"]) < 1.235 and "negative rate sensitivity" not in r.stages[0].notes


def test_repeat_expands_stages():
    proto, r = run(
        "  - repeat:\n      times: 3\n      stages:\n        - creep: {dq: 10 kPa, duration: 60 s}\n"
    )
    assert [s.label for s in proto.stages] == [f"stages[0].repeat.stages[0] ({i}/3)" for i in (1, 2, 3)]
    assert r["deviatoric_stress"][-1] == pytest.approx(30e3)


def test_constant_p_path_keeps_p():
    text = HEAD.format(material="miho", s3="50 kPa").replace("cell_pressure", "p")
    proto = make_protocol("path: constant_p\n" + text + "  - strain_rate: {rate: 0.1 %/min, until: {axial_strain: 1 %}}\n")
    r = triaxlab.run(proto)
    assert np.ptp(r["mean_effective_stress"]) == 0.0


def test_identical_runs_give_identical_data():
    stages = "  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 0.5 %}}\n  - creep: {dq: 20 kPa, duration: 1 h}\n"
    _, a = run(stages)
    _, b = run(stages)
    for name in a.data:
        assert np.array_equal(a[name], b[name]), name


def test_an_unreachable_condition_is_fine_when_another_one_ends_the_stage():
    _, r = run("  - creep: {q: 60 kPa, until: {axial_strain: 50 %, strain_rate_below: 1e-8 1/s}}\n")
    assert r.stages[0].reason == "until: strain_rate_below"


RATE_INDEPENDENT = "triaxlab: 1\nmaterial: miho\nmodel: {viscous: false}\ninitial: {cell_pressure: 50 kPa}\nstages:\n"


@pytest.mark.parametrize(
    "until,check",
    [
        ("{axial_strain: 0.3 %}", lambda r: r["axial_strain"][-1] == pytest.approx(0.003, rel=1e-12)),
        ("{strain_rate_above: 1e-4 1/s}", lambda r: abs(r["shear_strain_rate"][-1]) == pytest.approx(1e-4, rel=1e-6)),
        ("{q: 100 kPa}", lambda r: r["deviatoric_stress"][-1] == pytest.approx(1e5, rel=1e-12)),
        ("{p: 80 kPa}", lambda r: r["mean_effective_stress"][-1] == pytest.approx(8e4, rel=1e-12)),
        ("{time: 1 h}", lambda r: r["time"][-1] == pytest.approx(3600.0, rel=1e-12)),
    ],
)
def test_rate_independent_ramps_end_exactly_on_every_condition(until, check):
    import triaxlab

    r = triaxlab.run(RATE_INDEPENDENT + f"  - stress_rate: {{rate: 2 kPa/min, until: {until}}}\n")
    assert r.stages[0].reason == f"until: {until[1:].split(':')[0]}"
    assert check(r)


def test_rate_independent_ramp_below_threshold_and_strain_limit():
    import triaxlab

    # Unloading stiffens the quasi-static response: the strain rate falls, and the stage ends on the threshold.
    up = RATE_INDEPENDENT + "  - stress_rate: {rate: 2 kPa/min, until: {q: 200 kPa}}\n"
    first = triaxlab.run(up + "  - stress_rate: {rate: -2 kPa/min, until: {q: 1 kPa}}\n")
    rates = np.abs(first["shear_strain_rate"][first["stage"] == 1])
    threshold = float(np.sqrt(rates.max() * rates.min()))
    r = triaxlab.run(up + f"  - stress_rate: {{rate: -2 kPa/min, until: {{strain_rate_below: {threshold!r} 1/s}}}}\n")
    assert r.stages[1].reason == "until: strain_rate_below"
    assert abs(r["shear_strain_rate"][-1]) == pytest.approx(threshold, rel=1e-6)
    r = triaxlab.run(RATE_INDEPENDENT + "  - stress_rate: {rate: 2 kPa/min, duration: 10 h}\n")
    assert r.stages[0].status == "limit" and r["axial_strain"].max() <= 1.0 + 1e-12


CYCLIC_HEAD = "triaxlab: 1\nmaterial: toyoura\ninitial: {cell_pressure: 100 kPa}\noutput: {max_interval: 60 s}\nstages:\n"


@pytest.mark.parametrize(
    "cyclic, on, low, high",
    [
        ("{cycles: 3, rate: 0.05 %/min, between: {axial_strain: [0.2 %, 0.4 %]}}", "axial_strain", 0.002, 0.004),
        ("{cycles: 3, rate: 0.05 %/min, between: {q: [60 kPa, 150 kPa]}}", "deviatoric_stress", 60e3, 150e3),
        ("{cycles: 3, stress_rate: 5 kPa/min, between: {q: [60 kPa, 150 kPa]}}", "deviatoric_stress", 60e3, 150e3),
    ],
)
def test_cyclic_legs_end_exactly_on_their_limits_and_are_numbered(cyclic, on, low, high):
    text = CYCLIC_HEAD + "  - strain_rate: {rate: 0.05 %/min, until: {q: 100 kPa}}\n" + f"  - cyclic: {cyclic}\n"
    proto = make_protocol(text)
    r = triaxlab.run(proto)
    assert r.complete and len(r.stages) == 1 + 2 * 3
    legs = r.stages[1:]
    assert [s.cycle for s in legs] == [1, 1, 2, 2, 3, 3] and r.stages[0].cycle == 0
    for s, target in zip(legs, [high, low] * 3):
        end = r[on][r["stage"] == s.index][-1]
        assert end == pytest.approx(target, rel=1e-9)
    # The cycle dataset: each sample numbered by its stage's cycle.
    for s in r.stages:
        assert set(r["cycle"][r["stage"] == s.index]) <= {s.cycle}
    assert "(cycle 2/3, down)" in legs[3].origin


def test_cyclic_held_steps_and_the_cycle_in_files(tmp_path):
    text = CYCLIC_HEAD + "  - strain_rate: {rate: 0.05 %/min, until: {q: 100 kPa}}\n  - cyclic: {cycles: 2, hold: 10 min, between: {q: [60 kPa, 150 kPa]}, label: steps}\n"
    r = triaxlab.run(make_protocol(text))
    legs = r.stages[1:]
    assert [s.kind for s in legs] == ["creep"] * 4 and [s.label for s in legs] == ["steps"] * 4
    assert [s.q_end for s in legs] == pytest.approx([150e3, 60e3, 150e3, 60e3])
    assert [s.end_time - s.start_time for s in legs] == pytest.approx([600.0] * 4)
    path = r.write_hdf5(tmp_path / "c.h5")
    back = triaxlab.Result.read_hdf5(path)
    assert np.array_equal(back["cycle"], r["cycle"]) and [s.cycle for s in back.stages] == [0, 1, 1, 2, 2]
    plain = triaxlab.run(make_protocol(CYCLIC_HEAD + "  - strain_rate: {rate: 0.05 %/min, until: {q: 100 kPa}}\n"))
    assert "cycle" not in plain.data  # only protocols with cycles carry the dataset


@pytest.mark.parametrize(
    "cyclic, fragment",
    [
        ("{cycles: 2, between: {q: [60 kPa, 150 kPa]}}", "driven by one of 'rate'"),
        ("{cycles: 2, rate: 0.1 %/min, hold: 1 min, between: {q: [60 kPa, 150 kPa]}}", "got rate and hold"),
        ("{cycles: 0, rate: 0.1 %/min, between: {q: [60 kPa, 150 kPa]}}", "at least 1"),
        ("{cycles: 2, rate: 0.1 %/min, between: {q: [150 kPa, 60 kPa]}}", "lower limit must be below"),
        ("{cycles: 2, stress_rate: 1 kPa/min, between: {axial_strain: [0.1 %, 0.2 %]}}", "unknown key 'axial_strain'"),
        ("{cycles: 2, rate: 0.1 %/min, between: {q: [60 kPa]}}", "two limits"),
        ("{cycles: 2, rate: 0.1 %/min, between: {q: [60, 150]}}", "kPa"),
    ],
)
def test_bad_cyclic_stages_are_refused(cyclic, fragment):
    with pytest.raises(triaxlab.InputError, match=fragment):
        make_protocol(CYCLIC_HEAD + f"  - cyclic: {cyclic}\n")


@pytest.mark.parametrize(
    "stages, target",
    [
        ("  - strain_rate: {rate: 0.1 %/min, until: {q: 120 kPa}}\n", 120e3),
        ("  - strain_rate: {rate: 1 %/min, until: {axial_strain: 2 %}}\n  - strain_rate: {rate: -0.1 %/min, until: {q: 40 kPa}}\n", 40e3),
        ("  - strain_rate: {rate: 0.1 %/min, until: {p: 80 kPa}}\n", 90e3),
    ],
    ids=["loading to q", "unloading to q", "loading to p'"],
)
def test_a_stress_target_is_met_to_rounding_and_on_the_paths_own_q_alike(monkeypatch, stages, target):
    from triaxlab.laws import UnifiedLaw

    _, r = run(stages)
    assert r["deviatoric_stress"][-1] == pytest.approx(target, rel=1e-12)
    end = r.stages[-1].end_time
    # Where the law's stress at the target's p' does not bracket the crossing (here: made NaN), the
    # crossing is found on the path's own q instead, at the same place.
    monkeypatch.setattr(UnifiedLaw, "viscous_stress", lambda self, *args: np.full(np.shape(args[1]), np.nan))
    _, fallback = run(stages)
    assert fallback.stages[-1].end_time == pytest.approx(end, rel=1e-12)


@pytest.mark.parametrize("accuracy", ["default", "reference"])
def test_a_stage_that_starts_on_its_strain_target_ends_at_once(accuracy):
    """A ramp that ended on 1.24 % leaves the strain there to within the rounding of locating its end,
    on either side. Every stage after it with the same target meets it at its start, whichever side:
    a strain-rate stage does not call it behind, a ramp does not run past it to the strain limit."""
    text = (
        "triaxlab: 1\nmaterial: yurakucho\npath: constant_p\ninitial: {p: 2.87988 Pa}\n"
        f"solver: {{accuracy: {accuracy}}}\nstages:\n"
        "  - stress_rate: {rate: 4.368e-05 Pa/s, until: {axial_strain: 1.24 %}, duration: 1e7 s}\n"
        "  - strain_rate: {rate: 0.1 %/min, until: {axial_strain: 1.24 %}}\n"
        "  - stress_rate: {rate: 4.368e-05 Pa/s, until: {axial_strain: 1.24 %}, duration: 1e7 s}\n"
        "  - creep: {hold: current, until: {axial_strain: 1.24 %}, duration: 1 h}\n"
        "  - strain_rate: {rate: -0.1 %/min, until: {axial_strain: 1.24 %}}\n"
    )
    r = triaxlab.run(make_protocol(text))
    assert r.complete, r.stopped_reason
    assert [s.reason for s in r.stages] == ["until: axial_strain"] * 5
    assert np.all(np.abs(r["axial_strain"][r["stage"] >= 1] - 0.0124) <= 1e-12)


def test_a_strain_target_a_rounding_away_is_met_but_one_step_away_is_not():
    from triaxlab.stages import REACHED_RTOL, reached

    assert reached(0.0124 * (1 + 0.5 * REACHED_RTOL), 0.0124) and reached(0.0124 * (1 - 0.5 * REACHED_RTOL), 0.0124)
    assert not reached(0.0124 * (1 + 2 * REACHED_RTOL), 0.0124)
    assert reached(0.0, 0.0) and not reached(1e-300, 0.0)
    # A real step behind the target is still refused.
    proto, r = run("  - strain_rate: {rate: 0.1 %/min, until: {axial_strain: 1 %}}\n  - strain_rate: {rate: 0.1 %/min, until: {axial_strain: 0.999999 %}}\n")
    assert r.status == "unreachable" and "is behind the current" in r.stopped_reason


def test_rate_independent_creep_above_every_state_short_of_the_strain_limit_is_a_model_limit():
    """A soft sand (A0 lowered, gamma_r2 as given) whose q^s stays below q up to 100 % axial strain, though
    q < M p': no quasi-static state carries q, so the stage stops with nothing past the limit recorded
    (no strain past it, and no stage after it that starts there)."""
    text = (
        "triaxlab: 1\nmaterial: {base: yurakucho, A0: 116.2}\npath: constant_p\ninitial: {p: 23921.5 Pa}\n"
        "model: {law: rate_independent}\nstages:\n"
        "  - creep: {q: 30894 Pa, duration: 4966 s}\n"
        "  - strain_rate: {rate: 1.88e-05 1/s, until: {q: 31398.4 Pa}}\n"
    )
    proto = make_protocol(text)
    assert 30894 < proto.material.M * 23921.5
    r = triaxlab.run(proto)
    assert r.status == "model_limit" and len(r.stages) == 1
    assert "no quasi-static state carries q = 30.89 kPa short of 100 % axial strain" in r.stopped_reason
    assert np.all(np.abs(r["axial_strain"]) <= 1.0) and np.all(np.diff(r["time"]) >= 0)
    # Where a state exists, the same creep settles on it at once.
    r = triaxlab.run(make_protocol(text.replace("{base: yurakucho, A0: 116.2}", "yurakucho")))
    assert r.complete and abs(r["quasi_static_stress"][r["stage"] == 0][-1] - 30894) < 1e-6 * 30894


def test_a_stage_that_starts_on_its_stress_target_ends_at_once():
    """Repeated q and p targets, under stress and strain control, from either side of the rounding the
    stage before left; a change of rate that carries q off the target says so."""
    text = (
        "triaxlab: 1\nmaterial: toyoura\ninitial: {cell_pressure: 100 kPa}\nstages:\n"
        "  - stress_rate: {rate: 1 kPa/min, until: {q: 150 kPa}}\n"
        "  - stress_rate: {rate: 1 kPa/min, until: {q: 150 kPa}}\n"
        "  - strain_rate: {rate: 0.1 %/min, until: {q: 150 kPa}}\n"
        "  - strain_rate: {rate: 0.1 %/min, until: {q: 200 kPa}}\n"
        "  - strain_rate: {rate: 0.1 %/min, until: {q: 200 kPa}}\n"
        "  - stress_rate: {rate: -1 kPa/min, until: {q: 200 kPa}}\n"
        "  - strain_rate: {rate: -1 %/min, until: {q: 0 kPa}}\n"
        "  - strain_rate: {rate: -1 %/min, until: {q: 0 kPa}}\n"
        "  - stress_rate: {rate: 1 kPa/min, until: {q: 0 kPa}}\n"
        "  - stress_rate: {rate: 1 kPa/min, until: {p: 100 kPa}}\n"
    )
    r = triaxlab.run(make_protocol(text))
    assert r.complete, r.stopped_reason
    assert [s.reason for s in r.stages] == ["until: q"] * 9 + ["until: p"]
    assert [s.index for s in r.stages if s.notes] == [2]
    assert "carried q from 150 kPa to 165.2 kPa, away from the target 150 kPa" in r.stages[2].notes
    for k in (1, 4, 5, 7, 8, 9):  # met at once: no time passes, no strain accrues
        assert r.stages[k].end_time == r.stages[k].start_time
    # A repeated strain-rate stage to q at constant p', on a softened Toyoura.
    text = (
        "triaxlab: 1\nmaterial: {base: toyoura, m0: 0.536, gamma_r1: 0.00864}\npath: constant_p\ninitial: {p: 4461.32 Pa}\nstages:\n"
        "  - creep: {q: 1043.89 Pa, duration: 63.08 s}\n"
        "  - repeat: {times: 3, stages: [{strain_rate: {rate: 3.093e-08 1/s, until: {q: 5105.12 Pa}, duration: 1e6 s}}]}\n"
    )
    for accuracy in ("default", "reference"):
        r = triaxlab.run(make_protocol(text.replace("\nstages:\n", f"\nsolver: {{accuracy: {accuracy}}}\nstages:\n")))
        assert [s.reason for s in r.stages] == ["duration"] + ["until: q"] * 3
        assert np.all(np.abs(r["deviatoric_stress"][r["stage"] >= 2] - 5105.12) <= 1e-6)


def test_a_ramp_ending_on_a_strain_target_at_a_high_rate_ends_on_it_exactly():
    """Near the runaway the strain rate is ~10 1/s where the ramp meets 1.29 %: the time's rounding alone
    puts the strain 1e-10 past the target. The last sample sits on the target, and the stage repeated
    after it meets it at its start."""
    text = (
        "triaxlab: 1\nmaterial: {base: yurakucho, gamma_r1: 0.00493, M: 1.331}\npath: constant_p\ninitial: {p: 378.341 Pa}\nstages:\n"
        "  - repeat: {times: 2, stages: [{stress_rate: {rate: 214.5 Pa/s, until: {axial_strain: 1.29 %}, duration: 1e7 s}}]}\n"
    )
    r = triaxlab.run(make_protocol(text))
    assert r.complete and [s.reason for s in r.stages] == ["until: axial_strain"] * 2
    last = r["stage"] == 0
    assert r["axial_strain"][last][-1] == pytest.approx(0.0129, rel=1e-15, abs=0)
    assert r["shear_strain_rate"][last][-1] > 1.0  # (the rate the target is met at)
    assert r.stages[1].end_time == r.stages[1].start_time


@pytest.mark.parametrize("law", ["unified", "rate_independent"])
def test_a_ramp_met_at_its_start_with_a_longest_sample_spacing(law):
    """A repeated ramp to q is met at once: a stage of no time, one sample, with output.max_interval set
    (a sample clock of no first interval would divide by zero)."""
    text = (
        f"triaxlab: 1\nmaterial: yurakucho\ninitial: {{cell_pressure: 642107 Pa}}\nmodel: {{law: {law}}}\noutput: {{max_interval: 1 s}}\nstages:\n"
        "  - repeat: {times: 3, stages: [{stress_rate: {rate: 6006 Pa/s, until: {q: 1.28487e+06 Pa}, duration: 1e7 s}}]}\n"
    )
    r = triaxlab.run(make_protocol(text))
    assert r.complete and [s.reason for s in r.stages] == ["until: q"] * 3
    assert r.stages[2].end_time == r.stages[1].end_time == r.stages[0].end_time


def test_a_cyclic_stage_takes_a_displacement_rate_with_a_specimen():
    head = "triaxlab: 1\nmaterial: miho\n{specimen}initial: {{cell_pressure: 50 kPa}}\nstages:\n"
    body = "  - strain_rate: {rate: 0.1 mm/min, until: {q: 60 kPa}}\n  - cyclic: {cycles: 1, rate: 0.1 mm/min, between: {q: [40 kPa, 90 kPa]}}\n"
    proto = make_protocol(head.format(specimen="specimen: {height: 76 mm, diameter: 38 mm}\n") + body)
    legs = [s for s in proto.stages if s.cycle]
    assert [s.rate for s in legs] == pytest.approx([0.1e-3 / 60 / 0.076, -0.1e-3 / 60 / 0.076])
    with pytest.raises(triaxlab.InputError, match="needs the specimen's height"):
        make_protocol(head.format(specimen="") + body)


def test_a_consolidation_detour_the_model_cannot_remember_is_noted():
    proto = make_protocol(
        "triaxlab: 1\nmaterial: miho\ninitial: {cell_pressure: 20 kPa}\nstages:\n"
        "  - consolidate: {to: 200 kPa}\n  - consolidate: {to: 100 kPa}\n"
        "  - strain_rate: {rate: 0.1 %/min, until: {axial_strain: 1 %}}\n"
    )
    assert any("20 kPa -> 200 kPa -> 100 kPa" in w and "no memory" in w for w in proto.warnings), proto.warnings
