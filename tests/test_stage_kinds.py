"""Stage kinds as classes: each owns its schema and conditions, and a new kind is one class."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

import triaxlab
from triaxlab import units
from triaxlab.errors import format_path
from triaxlab import stages as stage_kinds
from triaxlab.model import GAMMA_PER_AXIAL
from triaxlab.protocol import protocol_from_text
from triaxlab.solve import kinds as _registered_solvers  # noqa: F401  (the package's solvers, registered)
from triaxlab.stages import KINDS, TERMINATIONS, Composition, Condition, Stage, stage_kind

HEAD = "triaxlab: 1\nmaterial: toyoura\ninitial: {cell_pressure: 100 kPa}\nstages:\n"


def test_every_kind_states_what_it_prescribes_and_what_ends_it():
    for name, kind in KINDS.items():
        assert kind.name == name
        if issubclass(kind, Composition):
            with pytest.raises(TypeError, match="expands to other stages"):
                kind.solver()
            continue
        assert kind.prescribes in ("strain path", "stress path", "hold", "pressure")
        assert callable(kind.solver())
        assert set(kind.conditions) <= set(TERMINATIONS)
        assert not (kind.strain_controlled and kind.stress_controlled)


@pytest.mark.parametrize("kind", [k for k in KINDS.values() if not issubclass(k, Composition) and k.keys and "until" in k.keys])
def test_each_kind_refuses_the_conditions_it_can_never_meet_and_says_why(kind):
    never = [t for t in TERMINATIONS if t not in kind.conditions]
    body = {"strain_rate": "rate: 0.1 %/min, ", "stress_rate": "rate: 1 kPa/min, "}.get(kind.name, "")
    for name in never:
        value = {"axial_strain": "1 %", "q": "10 kPa", "p": "10 kPa", "time": "1 h"}.get(name, "1e-6 1/s")
        with pytest.raises(triaxlab.InputError, match=re.escape(f"'{name}' can never end a {kind.name} stage: {kind.why_never}")) as info:
            protocol_from_text(HEAD + f"  - {kind.name}: {{{body}until: {{{name}: {value}}}}}\n")
        assert info.value.line == 5


def test_terminations_events_are_zero_on_their_condition_and_cross_in_their_direction():
    eps = 0.003
    c = Condition("axial_strain", eps)
    assert c.event(eps * GAMMA_PER_AXIAL) == 0 and c.met_at(eps * GAMMA_PER_AXIAL) and not c.met_at(0.0)
    below, above = Condition("strain_rate_below", 1e-6), Condition("strain_rate_above", 1e-6)
    # a rate's sign does not matter, only its size
    assert below.event(-2e-6) == pytest.approx(1e-6) and below.direction == -1 and above.direction == +1
    assert below.met_at(-5e-7) and not below.met_at(2e-6)
    assert above.met_at(-2e-6) and not above.met_at(5e-7)
    assert Condition("q", 5e4).event(6e4) == pytest.approx(1e4)
    assert c.reason == "until: axial_strain"


def test_a_new_kind_is_one_class(monkeypatch):
    """A composition defined outside the package expands to ordinary stages, is counted against
    the stage limit, and runs without any other change."""

    @stage_kind
    class LoadAndHold(Composition):
        name = "load_and_hold"

        @classmethod
        def count(cls, body):
            return 2

        @classmethod
        def expand(cls, check, body, where, tag):
            body = check.mapping(body, where, "q and hold")
            check.keys(body, ("q", "hold"), where, required=("q", "hold"))
            q = check.quantity(body["q"], units.PRESSURE, where + ("q",), positive=True)
            hold = check.quantity(body["hold"], units.TIME, where + ("hold",), positive=True)
            label = format_path(where[:-1]) + tag
            yield Stage(kind="strain_rate", label=label + " (load)", rate=1e-5, until=(Condition("q", q),))
            yield Stage(kind="creep", label=label + " (hold)", q=q, duration=hold)

    monkeypatch.setitem(KINDS, LoadAndHold.name, LoadAndHold)
    try:
        r = triaxlab.run(HEAD + "  - load_and_hold: {q: 120 kPa, hold: 1 h}\n")
        assert [s.kind for s in r.stages] == ["strain_rate", "creep"] and r.complete
        assert r["deviatoric_stress"][-1] == pytest.approx(120e3, rel=1e-12)
        assert r["time"][-1] - r.stages[1].start_time == pytest.approx(3600.0)
        with pytest.raises(triaxlab.InputError, match="expands to 4 stages, more than the limit of 3"):
            protocol_from_text(HEAD.replace("stages:\n", "limits: {stages: 3}\nstages:\n") + "  - load_and_hold: {q: 120 kPa, hold: 1 h}\n" * 2)
        with pytest.raises(triaxlab.InputError, match="missing required key 'hold'"):
            protocol_from_text(HEAD + "  - load_and_hold: {q: 120 kPa}\n")
    finally:
        KINDS.pop(LoadAndHold.name, None)
    with pytest.raises(triaxlab.InputError, match="unknown stage kind 'load_and_hold'"):
        protocol_from_text(HEAD + "  - load_and_hold: {q: 120 kPa, hold: 1 h}\n")


def test_unknown_kinds_list_every_registered_kind_and_suggest_the_nearest():
    with pytest.raises(triaxlab.InputError) as info:
        protocol_from_text(HEAD + "  - cyclc: {cycles: 2}\n")
    message = str(info.value)
    assert "did you mean 'cyclic'?" in message
    for name in KINDS:
        assert name in message


def test_plausibility_warnings_belong_to_the_kind():
    p = protocol_from_text(HEAD + "  - strain_rate: {rate: 5 1/s, until: {axial_strain: 60 %}}\n")
    assert any("faster than any triaxial test" in w for w in p.warnings)
    assert any("beyond what a specimen takes" in w for w in p.warnings)
    assert stage_kinds.StrainRate.implausible(p.stages[0]) and not stage_kinds.Creep.implausible(Stage("creep", "s", q=5e4, duration=1.0))
    assert math.isclose(p.stages[0].condition("axial_strain").value, 0.6) and p.stages[0].condition("q") is None
    assert np.isfinite(p.stages[0].rate)


def test_a_displacement_target_ends_a_stage_at_displacement_over_height():
    spec = "specimen: {height: 76 mm, diameter: 38 mm}\n"
    text = "triaxlab: 1\nmaterial: toyoura\ninitial: {cell_pressure: 100 kPa}\nSPEC" + "stages:\n  - strain_rate: {rate: 0.1 %/min, until: {axial_displacement: 1.5 mm}}\n"
    r = triaxlab.run(text.replace("SPEC", spec))
    assert r.stages[0].reason == "until: axial_strain"
    assert r["axial_displacement"][-1] == pytest.approx(1.5e-3, rel=1e-12)
    with pytest.raises(triaxlab.InputError, match="needs the specimen's height") as info:
        protocol_from_text(text.replace("SPEC", ""))
    assert info.value.line == 5
    with pytest.raises(triaxlab.InputError, match="not both"):
        protocol_from_text(text.replace("SPEC", spec).replace("{axial_displacement", "{axial_strain: 1 %, axial_displacement"))
