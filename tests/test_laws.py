"""The constitutive-law interface: what each law answers, and that the solvers go through it."""

from __future__ import annotations

import numpy as np
import pytest

import triaxlab
from triaxlab.laws import LAWS, RateIndependentLaw, StageStatus, UnifiedLaw, law_of
from triaxlab.materials import load_material_file
from triaxlab.model import ModelParameters, StressPath
from triaxlab.protocol import protocol_from_text
from triaxlab.resources import shipped_dir
from triaxlab.sequencer import context

UNIFIED, RATE_INDEPENDENT = LAWS["unified"], LAWS["rate_independent"]


def load_material(name: str):
    return load_material_file(shipped_dir("materials") / f"{name}.yaml")


@pytest.fixture(scope="module")
def par():
    return load_material("toyoura").model()


def test_the_registry_names_each_law_by_its_own_name():
    assert {"unified", "rate_independent", "tesra"} <= set(LAWS)
    for law in (UNIFIED, RATE_INDEPENDENT):
        assert law_of(law.rate_dependent) is law
    for name, law in LAWS.items():
        assert law.name == name
        # Every parameter it reads is the paper's or one it describes itself.
        assert set(law.parameters) <= set(ModelParameters.__dataclass_fields__) | {q.name for q in law.own_parameters}
    # The rate-independent law reads none of the viscous parameters.
    assert not {"mu1", "I0", "d50", "particle_density"} & set(RATE_INDEPENDENT.parameters)


def test_rate_at_stress_inverts_stress_at_rate(par):
    path = StressPath("constant_p", 1e5)
    gamma = np.array([1e-4, 1e-3, 5e-3])
    rate = np.array([1e-6, 1e-4, 1e-2])
    q = UNIFIED.stress_at_rate(par, path, gamma, rate)
    back = UNIFIED.rate_at_stress(par, gamma, q, path.p(q))
    assert back == pytest.approx(rate, rel=1e-9)
    # The derivative against a central difference.
    g, h = 1e-3, 1e-9
    qv, p = float(q[1]), float(path.p(q[1]))
    fd = (UNIFIED.rate_at_stress(par, g + h, qv, p) - UNIFIED.rate_at_stress(par, g - h, qv, p)) / (2 * h)
    assert UNIFIED.rate_jacobian(par, g, qv, p) == pytest.approx(fd, rel=1e-5)
    # The scalar form used by the integrator gives the same numbers.
    scalar = UNIFIED.scalar(par)
    assert scalar.rate(g, qv, p) == pytest.approx(float(UNIFIED.rate_at_stress(par, g, qv, p)), rel=1e-13)


def test_the_rate_independent_law_is_the_quasi_static_part_alone(par):
    ri = load_material("toyoura").model(viscous=False)
    path = StressPath("drained", 1e5)
    gamma = np.geomspace(1e-5, 1e-2, 7)
    fast = RATE_INDEPENDENT.stress_at_rate(ri, path, gamma, 1e-2)
    slow = RATE_INDEPENDENT.stress_at_rate(ri, path, gamma, 1e-9)
    assert np.array_equal(fast, slow)
    p = path.p(fast)
    assert fast == pytest.approx(RATE_INDEPENDENT.quasi_static_stress(ri, gamma, p), rel=1e-12)
    assert np.all(RATE_INDEPENDENT.viscous_stress(ri, gamma, np.full(gamma.shape, 1e-2), p) == 0)
    with pytest.raises(TypeError, match="no strain rate at a stress"):
        RATE_INDEPENDENT.rate_at_stress(ri, 1e-3, 5e4, 1e5)
    # Its only limit is its capacity M p'.
    assert RATE_INDEPENDENT.limit_at(ri, 0.0, 0.99 * ri.M * 1e5, 1e5) is None
    status, reason = RATE_INDEPENDENT.limit_at(ri, 0.0, 1.01 * ri.M * 1e5, 1e5)
    assert status == StageStatus.MODEL_LIMIT and "quasi-static capacity M p'" in reason
    assert RATE_INDEPENDENT.stress_ratio_limit(ri) == ri.M


def test_the_unified_laws_limits_name_their_cause(par):
    p = 1e5
    assert UNIFIED.limit_at(par, 1e-3, 0.5 * par.M * p, p) is None
    status, reason = UNIFIED.limit_at(par, 1e-3, 1.001 * np.sqrt(3) * par.mu1 * p, p)
    assert status == StageStatus.RUNAWAY and "mu1" in reason
    # Unloading far below q^s makes the flow run backwards.
    qs = float(UNIFIED.quasi_static_stress(par, 1e-2, p))
    status, reason = UNIFIED.limit_at(par, 1e-2, 0.05 * qs, p)
    assert status == StageStatus.RUNAWAY and "backward flow" in reason
    assert UNIFIED.stress_ratio_limit(par) == pytest.approx(np.sqrt(3) * par.mu1)


def test_a_protocol_runs_the_law_it_names():
    head = "triaxlab: 1\nmaterial: toyoura\ninitial: {cell_pressure: 100 kPa}\n"
    stages = "stages:\n  - strain_rate: {rate: 1 %/min, until: {axial_strain: 1 %}}\n"
    for spelling, law in (("", UnifiedLaw), ("model: {law: rate_independent}\n", RateIndependentLaw), ("model: {viscous: false}\n", RateIndependentLaw)):
        proto = protocol_from_text(head + spelling + stages)
        assert isinstance(context(proto).law, law) and proto.law is LAWS[law.name]
        r = triaxlab.run(proto)
        assert r.attrs["law"] == law.name
        if law is RateIndependentLaw:
            assert np.all(r["viscous_stress"] == 0)
        else:
            assert r["viscous_stress"].max() > 0


def _rest_state(par, q, p, gamma0):
    from scipy.optimize import brentq

    from triaxlab import model

    gamma_eq = brentq(lambda g: model.quasi_static_stress(par, g, p) - q, 1e-12 * np.sign(q), 0.5 * np.sign(q), xtol=1e-300, rtol=1e-15)
    return gamma_eq, np.sign(gamma_eq - gamma0)


@pytest.mark.parametrize(
    "q, gamma0",
    [(150e3, 1e-4), (150e3, 2e-2), (-120e3, -1e-4), (20e3, -1e-3)],
    ids=["loading creep", "unloading creep", "extension creep", "creep across gamma = 0"],
)
def test_the_rate_near_rest_is_the_rate_at_stress_and_exact_next_to_rest(par, q, gamma0):
    from triaxlab import model

    p = 100e3
    gamma_eq, direction = _rest_state(par, q, p, gamma0)
    rate = UNIFIED.rate_near_rest(par, q, p, gamma0, gamma_eq, direction)
    # Away from rest the two forms are the same equations.
    d = abs(gamma_eq - gamma0) * np.array([1.0 - 1e-9, 0.5, 0.1, 1e-2, 1e-3])
    general = model.rate_from_stress(par, gamma_eq - direction * d, q, p)
    assert np.allclose(rate(d, 0), general, rtol=1e-9, atol=0)
    # Next to rest the rate is k d (k the slope at gamma_eq) to first order in d; the direct form
    # loses it to rounding there, the rate near rest keeps it.
    k = model.rate_jacobian(par, gamma_eq, q, p)
    if gamma0 * gamma_eq > 0:  # the creep stays on one side of gamma = 0: the exact form applies
        d = abs(gamma_eq) * np.array([1e-9, 1e-11, 1e-13])
        assert np.allclose(rate(d, 0) / (-direction * d), k, rtol=1e-7, atol=0)


def test_the_rate_near_rest_of_many_cases_is_each_cases_own(par):
    from triaxlab.model import stack_parameters

    pars = [par.with_options(M=par.M * f) for f in (1.0, 1.05, 0.97)]
    q, p, gamma0 = np.array([150e3, -120e3, 20e3]), np.full(3, 100e3), np.array([1e-4, -1e-4, -1e-3])
    states = [_rest_state(pk, qk, pk_p, g0) for pk, qk, pk_p, g0 in zip(pars, q, p, gamma0)]
    gamma_eq, direction = np.array([s[0] for s in states]), np.array([s[1] for s in states])
    many = UNIFIED.rate_near_rest(stack_parameters(pars), q, p, gamma0, gamma_eq, direction)
    owner = np.repeat(np.arange(3), 4)
    d = np.abs(gamma_eq - gamma0)[owner] * np.tile([0.9, 0.1, 1e-4, 1e-8], 3)
    together = many(d, owner)
    for k in range(3):
        alone = UNIFIED.rate_near_rest(pars[k], q[k], p[k], gamma0[k], gamma_eq[k], direction[k])
        assert np.array_equal(together[owner == k], alone(d[owner == k], 0))


def test_the_creep_equilibrium_is_the_laws_own(par):
    """Creep settles where the law's q^s carries q: a law with its own q^s gets its own rest strain,
    alone and among many cases."""
    from types import SimpleNamespace

    from triaxlab.model import quasi_static_stress
    from triaxlab.solve.equilibrium import equilibrium_strain, equilibrium_strains

    class Stiffer(UnifiedLaw):
        def quasi_static_stress(self, par, gamma, p):
            return 1.25 * quasi_static_stress(par, gamma, p)

    stiffer, p = Stiffer(), 1e5
    gamma0 = np.array([1e-4, 2e-4])
    q = np.array([60e3, 80e3])
    alone = [equilibrium_strain(SimpleNamespace(par=par, law=stiffer), float(g), float(x), p) for g, x in zip(gamma0, q)]
    many = equilibrium_strains(par, gamma0, q, np.full(2, p), stiffer)
    own = equilibrium_strains(par, gamma0, q, np.full(2, p))
    np.testing.assert_allclose(stiffer.quasi_static_stress(par, many, p), q, rtol=1e-12)
    np.testing.assert_allclose(alone, many, rtol=1e-14)
    assert np.all(many < own)  # a stiffer q^s carries the same q at a smaller strain


def test_a_runaway_is_called_backward_only_where_the_flow_is_backward():
    from triaxlab.laws import SQRT3, UnifiedLaw
    from triaxlab.materials import load_material_file
    from triaxlab.resources import shipped_dir

    law = UnifiedLaw()
    miho = load_material_file(shipped_dir("materials") / "miho.yaml").model()  # mu1 < mu_s
    p = 10e3
    # Unloading below q^s with mu_m under mu1: the viscous part carries q^s - q backwards.
    qs_low = 0.8 * SQRT3 * miho.mu1 * p
    assert "backward flow" in law.runaway_reason(miho, 0.9 * qs_low, qs_low, p)
    # Loading with mu_m past mu1: q below q^s is forward flow (the viscous stress opposes the rate).
    qs_high = 1.02 * SQRT3 * miho.mu1 * p
    assert "backward" not in law.runaway_reason(miho, 0.99 * qs_high, qs_high, p)


def test_a_rate_independent_material_needs_no_viscous_parameters(tmp_path):
    (tmp_path / "dry.yaml").write_text("name: dry\nvoid_ratio: 0.7\nM: 1.3\nA0: 900\ngamma_r1: 0.2 %\nm0: 0.5\nm1: 1.0\np_ref: 100 kPa\n")
    text = "triaxlab: 1\nmaterial: dry.yaml\nmodel: {law: LAW}\ninitial: {cell_pressure: 100 kPa}\nstages:\n  - strain_rate: {rate: 1 %/min, until: {axial_strain: 2 %}}\n"
    (tmp_path / "p.yaml").write_text(text.replace("LAW", "rate_independent"))
    r = triaxlab.run(tmp_path / "p.yaml")
    assert r.complete and "inertial_number" not in r.data
    assert r.summary_lines()[1].strip() == "regime: rate-independent law: q = q^s at every rate"
    (tmp_path / "p.yaml").write_text(text.replace("LAW", "unified"))
    with pytest.raises(triaxlab.InputError) as info:
        triaxlab.run(tmp_path / "p.yaml")
    message = str(info.value)
    assert "law unified needs the material parameters" in message and info.value.line == 2
    for name in ("d50", "particle_density", "mu1", "I0"):
        assert name in message


def test_a_law_name_is_taken_once():
    from triaxlab.laws import register_law

    class Impostor(RateIndependentLaw):
        name = "unified"

    with pytest.raises(ValueError, match="registered already"):
        register_law(Impostor)
    assert isinstance(LAWS["unified"], UnifiedLaw)
    with pytest.raises(TypeError, match="needs a name"):
        register_law(type("Nameless", (RateIndependentLaw,), {"name": "not an identifier"}))


def test_the_laws_command_lists_and_shows_each_law():
    from typer.testing import CliRunner

    from triaxlab.cli import app

    runner = CliRunner()
    listed = runner.invoke(app, ["laws"])
    assert listed.exit_code == 0
    assert [line.split()[0] for line in listed.output.splitlines()] == list(LAWS)
    shown = runner.invoke(app, ["laws", "show", "tesra"])
    assert shown.exit_code == 0 and "gamma_d" in shown.output and "viscous_memory" in shown.output and "[Pa]" in shown.output
    ri = runner.invoke(app, ["laws", "show", "rate_independent"])
    assert "mu1" not in ri.output and "I0" not in ri.output
    wrong = runner.invoke(app, ["laws", "show", "tesro"])
    assert wrong.exit_code == 2 and "did you mean 'tesra'" in wrong.output


def test_an_uncapped_rate_independent_ramp_without_a_time_limit_ends_on_its_target(recwarn):
    text = (
        "triaxlab: 1\nmaterial: toyoura\nmodel: {law: rate_independent, cap_quasi_static: false}\ninitial: {cell_pressure: 100 kPa}\n"
        "stages:\n  - stress_rate: {rate: 10 kPa/min, until: {axial_strain: 2 %}}\n"
    )
    r = triaxlab.run(text)
    assert r.complete and r.stages[0].reason == "until: axial_strain"
    assert r.stages[0].axial_strain_end == pytest.approx(0.02, rel=1e-9)
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]
