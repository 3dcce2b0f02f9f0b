"""run_batch: many parameter sets of one protocol solved together give each case's single-run results."""

from __future__ import annotations

import math
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pytest

import triaxlab
from triaxlab.errors import InputError

PROTOCOLS = Path(__file__).resolve().parent.parent / "protocols"

MIXED = textwrap.dedent(
    """
    triaxlab: 1
    material: toyoura
    path: drained
    initial: {cell_pressure: 100 kPa}
    output: {max_interval: 60 s}
    stages:
      - consolidate: {to: 80 kPa, duration: 10 min}
      - strain_rate: {rate: 0.1 %/min, until: {q: 120 kPa}}
      - creep: {dq: 5 kPa, until: {strain_rate_below: 1e-8 1/s}}
      - stress_rate: {rate: 2 kPa/min, until: {axial_strain: 2 %}}
      - relaxation: {duration: 20 min}
      - strain_rate: {rate: -0.05 %/min, until: {q: 20 kPa}}
    """
)


def assert_same_as_single(batch, source, table, rtol=1e-12):
    """Every case of the batch against triaxlab.run with the same values as --set options."""
    for i in range(len(batch)):
        sets = [f"{key}={_text(values[i])}" for key, values in table.items()]
        try:
            single = triaxlab.run(source, overrides=sets)
        except InputError as exc:
            assert batch.status[i] == "failed"
            assert str(exc).split(": ", 1)[-1] in batch.message[i]
            continue
        got = batch[i]
        assert got.status == single.status, (i, got.status, single.status)
        assert [s.reason for s in got.stages] == [s.reason for s in single.stages]
        assert set(got.data) == set(single.data)
        for name, expected in single.data.items():
            assert got.data[name].shape == expected.shape, (i, name)
            scale = max(float(np.max(np.abs(expected))), 1e-300) if expected.size else 1.0
            assert np.max(np.abs(got.data[name] - expected), initial=0.0) <= rtol * scale, (i, name)


def _text(value) -> str:
    return repr(float(value)) if isinstance(value, (float, np.floating, int, np.integer)) else str(value)


def test_rate_jumps_and_creep_equal_single_runs():
    rng = np.random.default_rng(3)
    n = 12
    table = {
        "material.M": rng.uniform(2.0, 2.5, n),
        "material.A0": rng.uniform(900, 1300, n),
        "material.gamma_r1": rng.uniform(1e-3, 4e-3, n),
        "material.I0": 10 ** rng.uniform(-7, -6, n),
    }
    source = PROTOCOLS / "fig6a_miho_rate_jumps.yaml"
    batch = triaxlab.run_batch(source, table)
    assert len(batch) == n and batch.offsets.size == n + 1
    # Several outcomes among the cases: the test covers stops as well as complete runs.
    assert "complete" in set(batch.status)
    assert_same_as_single(batch, source, table)


def test_every_stage_kind_pressure_and_stage_values_vary():
    """Stages solved together and case by case (consolidation, ramps), with the cell pressure and a
    stage's own value varied: the general path, not only the material."""
    table = {
        "initial.cell_pressure": ["100 kPa", "150 kPa", "100 kPa", "0.2 MPa"],
        "stages[1].strain_rate.rate": ["0.1 %/min", "0.1 %/min", "0.5 %/min", "0.02 %/min"],
        "material.mu1": [1.4, 1.2, 1.6, 1.3],
    }
    batch = triaxlab.run_batch(MIXED, table)
    assert_same_as_single(batch, MIXED, table)


@pytest.mark.parametrize(
    "model, path, creep",
    [
        ("{viscous: false}", "drained\ninitial: {cell_pressure: 100 kPa}", "{dq: 5 kPa, duration: 1 h}"),
        ("{viscous: true}", "constant_p\ninitial: {p: 100 kPa}", "{dq: 5 kPa, until: {strain_rate_below: 1e-8 1/s}}"),
    ],
)
def test_rate_independent_and_constant_p(model, path, creep):
    text = (
        f"triaxlab: 1\nmaterial: toyoura\nmodel: {model}\npath: {path}\noutput: {{max_interval: 60 s}}\nstages:\n"
        "  - strain_rate: {rate: 0.1 %/min, until: {q: 120 kPa}}\n"
        f"  - creep: {creep}\n"
        "  - stress_rate: {rate: 2 kPa/min, until: {axial_strain: 2 %}}\n"
        "  - relaxation: {duration: 20 min}\n"
    )
    table = {"material.M": [1.1, 1.3, 1.5], "material.A0": [600.0, 800.0, 1000.0]}
    batch = triaxlab.run_batch(text, table)
    assert_same_as_single(batch, text, table)


def test_a_refused_case_fails_alone_with_the_message_run_gives():
    table = {"material.M": [1.3, -1.0, 1.2], "material.A0": [800.0, 800.0, 900.0]}
    batch = triaxlab.run_batch(MIXED, table)
    assert list(batch.status[[0, 2]]) != ["failed", "failed"]
    assert batch.status[1] == "failed"
    assert "table material.M[1]" in batch.message[1] and "M" in batch.message[1]
    assert math.isnan(batch.final("deviatoric_stress")[1])
    assert batch.offsets[2] == batch.offsets[1]  # no samples
    with pytest.raises(InputError, match="M"):
        batch[1]
    assert_same_as_single(batch, MIXED, table)


def test_arrays_indexed_by_case():
    table = {"material.M": [1.2, 1.3, 1.4]}
    batch = triaxlab.run_batch(MIXED, table)
    ends = batch.stage_table["q_end"]
    assert ends.shape == (3, 6)
    for i in range(3):
        single = batch[i]
        assert np.allclose(ends[i, : len(single.stages)], [s.q_end for s in single.stages], rtol=1e-12)
        assert batch.final("axial_strain")[i] == single["axial_strain"][-1]
        assert np.array_equal(batch.samples("time", i), single["time"])
    assert np.array_equal(np.bincount(batch.case, minlength=3), np.diff(batch.offsets))
    assert list(batch.table) == ["material.M"]


def test_datasets_read_lazily_are_each_cases_whatever_is_read_first():
    """The solution is joined and the derived datasets evaluated on first reading: by case, by last
    samples or for all cases at once, the same values; here with two laws in one batch (two groups
    of cases derived apart)."""
    source = PROTOCOLS / "fig6a_miho_rate_jumps.yaml"
    table = {"model.viscous": [True, False, True, False], "material.M": [2.2, 2.3, 2.4, 2.25]}
    singles = [triaxlab.run(source, overrides=[f"model.viscous={str(v).lower()}", f"material.M={m!r}"]) for v, m in zip(*table.values())]
    first = triaxlab.run_batch(source, table)
    finals = first.final("viscous_stress"), first.final("mean_effective_stress"), first.final("time"), first.final("stage")
    by_case = [first[i] for i in range(4)]  # nothing evaluated for all cases yet
    everything = {name: first.data[name] for name in first.data}
    for i, single in enumerate(singles):
        assert by_case[i].attrs["law"] == single.attrs["law"]
        for name, expected in single.data.items():
            assert np.array_equal(by_case[i].data[name], expected), (i, name)
            assert np.array_equal(everything[name][first.offsets[i] : first.offsets[i + 1]], expected), (i, name)
        assert finals[0][i] == single["viscous_stress"][-1] and finals[1][i] == single["mean_effective_stress"][-1]
        assert finals[2][i] == single["time"][-1] and finals[3][i] == single["stage"][-1]
        assert (single["viscous_stress"] == 0).all() == (not table["model.viscous"][i])
    assert set(first.data) == set(singles[0].data)
    with pytest.raises(KeyError):
        first.data["no_such_dataset"]


@pytest.mark.parametrize(
    "table, message",
    [
        ({}, "no cases|must map"),
        ({"material.M": [1.2, 1.3], "material.A0": [800.0]}, "has 1 values where the other columns have 2"),
        ({"material..M": [1.2]}, "bad key"),
        ({"material.M": 1.2}, "a list of values"),
        ({"material.M": [[1.2, 1.3]]}, "one value per case"),
    ],
)
def test_bad_tables_are_refused(table, message):
    with pytest.raises(InputError, match=message):
        triaxlab.run_batch(MIXED, table)


def test_a_base_protocol_that_is_invalid_is_one_error():
    with pytest.raises(InputError, match="stages"):
        triaxlab.run_batch(MIXED.replace("stages:", "stagez:"), {"material.M": [1.2, 1.3]})


def test_a_creep_from_rest_refined_at_its_start_is_each_cases_own():
    # A creep from the isotropic state starts far from rest: its first panel is cut towards the start,
    # alone and in a batch the same.
    text = "triaxlab: 1\nmaterial: {base: toyoura, I0: 1e-12}\ninitial: {cell_pressure: 10 MPa}\nstages:\n  - creep: {q: 30 MPa, duration: 1 d}\n"
    values = [1e-12, 3e-12, 1e-11]
    batch = triaxlab.run_batch(text, {"material.I0": values})
    for i, value in enumerate(values):
        alone = triaxlab.run(text, overrides=[f"material.I0={value!r}"])
        for name, expected in alone.data.items():
            assert np.array_equal(batch[i][name], expected), (i, name)


def test_the_garbage_collector_is_paused_for_a_batch_and_restored(monkeypatch):
    """A batch runs without the collector's pauses, and leaves it as it found it: on, off, after an error,
    and when batches nest."""
    import gc

    from triaxlab import sequencer
    from triaxlab.gcpause import collector_paused

    seen = []
    advance = sequencer._advance
    monkeypatch.setattr(sequencer, "_advance", lambda *args: seen.append(gc.isenabled()) or advance(*args))
    table = {"material.M": [2.2, 2.3]}
    was = gc.isenabled()
    try:
        gc.enable()
        triaxlab.run_batch(PROTOCOLS / "fig7a_miho_50kPa.yaml", table)
        assert seen == [False] and gc.isenabled()
        gc.disable()  # a user who turned it off keeps it off
        triaxlab.run_batch(PROTOCOLS / "fig7a_miho_50kPa.yaml", table)
        assert not gc.isenabled()
        gc.enable()
        with pytest.raises(ZeroDivisionError):
            with collector_paused():
                1 / 0
        assert gc.isenabled()
        with collector_paused():
            with collector_paused():
                pass
            assert not gc.isenabled()  # the inner block leaves it to the outer
        assert gc.isenabled()
    finally:
        (gc.enable if was else gc.disable)()


def test_a_march_to_a_stress_samples_the_clock_alone_or_among_many():
    """A strain-rate stage aimed at a stress evaluates its chunks in more or fewer rounds with the
    number of cases marching; its samples are the clock's (and the crossing) either way."""
    from triaxlab.protocol import load_protocol
    from triaxlab.sampling import SampleClock

    source = PROTOCOLS / "creep_24h.yaml"
    table = {"material.M": np.linspace(1.9, 2.1, 100)}
    batch = triaxlab.run_batch(source, table)
    for i in (0, 57, 99):
        single = triaxlab.run(source, overrides=[f"material.M={float(table['material.M'][i])!r}"])
        assert np.array_equal(batch[i]["time"], single["time"]) and np.array_equal(batch[i]["deviatoric_stress"], single["deviatoric_stress"])
    proto = load_protocol(source)
    shear = single.stages[1]
    assert shear.reason == "until: q"
    times = single["time"][single.stage_samples(1, from_start=True)] - shear.start_time
    rate = proto.stages[1].rate  # the axial strain rate of 0.1 mm/min on the specimen's height
    clock = SampleClock(first=1e-6 / rate, per_decade=proto.output.points_per_decade, max_dt=proto.output.max_strain_interval / rate)
    # The crossing is the last sample; before it, the clock's (from the run's start time, to its rounding).
    np.testing.assert_allclose(times[1:-1], clock.times(0.0, times[-1] * (1 - 1e-12)), rtol=1e-12, atol=4 * np.spacing(shear.end_time))


def test_a_march_whose_rounds_fall_between_samples(monkeypatch):
    """One sample a decade and no largest spacing: a round of the march may hold no sample of the clock,
    and takes the next one. The samples are still the clock's, alone or among 100 cases."""
    from triaxlab.sampling import SampleClock

    text = textwrap.dedent(
        """
        triaxlab: 1
        material: toyoura
        path: drained
        initial: {cell_pressure: 100 kPa}
        output: {points_per_decade: 1, max_strain_interval: 50 %}
        stages:
          - strain_rate: {rate: 0.1 %/min, until: {q: 200 kPa}}
          - strain_rate: {rate: -0.1 %/min, until: {q: 20 kPa}}
        """
    )
    asked = []
    next_after = SampleClock.next_after
    monkeypatch.setattr(SampleClock, "next_after", lambda self, t: asked.append(t) or next_after(self, t))
    table = {"material.M": np.linspace(2.5, 2.7, 100)}
    batch = triaxlab.run_batch(text, table)
    assert asked  # some round fell between two samples
    for i in (0, 99):
        single = triaxlab.run(text, overrides=[f"material.M={float(table['material.M'][i])!r}"])
        assert [s.reason for s in single.stages] == ["until: q", "until: q"]
        assert np.array_equal(batch[i]["time"], single["time"]) and np.array_equal(batch[i]["deviatoric_stress"], single["deviatoric_stress"])


@pytest.mark.parametrize("path", ["drained", "constant_p"])
def test_a_march_ends_its_chunk_just_past_the_crossing_it_foresees(monkeypatch, path):
    """One case marching looks MARCH_AT_ONCE samples ahead, and evaluates q by Newton's method only up to
    just past where the stress at the target's p' says q crosses: the same samples and crossing as
    marching by the chunks' spans alone, for a fraction of the evaluations."""
    from triaxlab.solve import common, strain

    text = textwrap.dedent(
        f"""
        triaxlab: 1
        material: toyoura
        path: {path}
        initial: {{{"cell_pressure" if path == "drained" else "p"}: 100 kPa}}
        stages:
          - strain_rate: {{rate: 0.1 %/min, until: {{q: 150 kPa}}}}
          - strain_rate: {{rate: -0.1 %/min, until: {{q: 20 kPa}}}}
        """
    )
    sizes = []
    q_at = common.Cases.q_at
    monkeypatch.setattr(common.Cases, "q_at", lambda self, owner, gamma, rate, q_guess=None: sizes.append(np.size(gamma)) or q_at(self, owner, gamma, rate, q_guess))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        foreseen = triaxlab.run(text)
    marched, sizes[:] = sizes[:], []
    monkeypatch.setattr(strain, "MARCH_AT_ONCE", 0)  # no case looks ahead: chunks by their spans alone
    by_spans = triaxlab.run(text)
    assert [s.reason for s in foreseen.stages] == ["until: q", "until: q"]
    for name in ("time", "shear_strain", "deviatoric_stress"):
        assert np.array_equal(foreseen[name], by_spans[name])
    samples = [foreseen.stage_samples(i, from_start=True).size for i in (0, 1)]
    assert not [w for w in caught if issubclass(w.category, RuntimeWarning)]
    # Per stage: q at its start, one chunk to just past the crossing (not MARCH_AT_ONCE samples), and q at
    # the crossing itself; the stage's samples are its start, the chunk's up to the crossing, and the crossing.
    big = [n for n in marched if n > 1]
    assert len(big) == 2 and all(s - 2 <= n <= s + strain.FORESIGHT for n, s in zip(big, samples)), (marched, samples)


def test_a_march_to_a_target_beyond_any_positive_p_foresees_nothing_and_warns_of_nothing():
    """Unloading on a drained path towards a q whose p' would be negative: the stress at that p' has no
    number, the march foresees no crossing there, and goes to the strain limit as it did without
    foresight, with no numpy warning on the way."""
    from triaxlab.solve import strain

    text = textwrap.dedent(
        """
        triaxlab: 1
        material: toyoura
        path: drained
        initial: {cell_pressure: 100 kPa}
        stages:
          - strain_rate: {rate: -0.1 %/min, until: {q: -400 kPa}}
        """
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = triaxlab.run(text)
    assert result.stages[0].reason.startswith("limit: axial strain reached 100 % before q reached -400 kPa")
    with pytest.MonkeyPatch.context() as m:
        m.setattr(strain, "MARCH_AT_ONCE", 0)
        by_spans = triaxlab.run(text)
    assert np.array_equal(result["time"], by_spans["time"]) and np.array_equal(result["deviatoric_stress"], by_spans["deviatoric_stress"])


def test_a_batch_where_one_case_alone_creeps_by_quadrature():
    """Three sands under one held q: M = 1.5 settles (the quadrature), the two weaker ones carry it on no
    quasi-static state (stepped). The one settling case is the quadrature's only case, with the batch's
    parameters picked for it, as arrays of one."""
    source = "triaxlab: 1\nmaterial: toyoura\ninitial: {cell_pressure: 100 kPa}\nstages:\n  - creep: {q: 250 kPa, duration: 60 s}\n"
    table = {"material.M": np.array([1.2, 1.5, 1.1])}
    batch = triaxlab.run_batch(source, table)
    assert list(batch.status) == ["complete"] * 3
    assert "steady flow" in batch[0].stages[0].notes and "steady flow" not in batch[1].stages[0].notes
    assert_same_as_single(batch, source, table)
