"""The tesra law: the unified law's q^s with a viscous stress that fades over a decay strain gamma_d.

Each check is against an independent computation: the unified law itself (gamma_d -> infinity), a root
of q = q^s + q^v_iso + m found by bisection from the model's equations, the closed-form decay of the
memory, and a protocol split in two.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

import triaxlab
from triaxlab import model
from triaxlab.laws import LAWS
from triaxlab.protocol import protocol_from_text
from triaxlab.resources import shipped_dir

PROTOCOLS = shipped_dir("protocols")
TOYOURA_400 = """
triaxlab: 1
material: {{base: toyoura, gamma_d: {gamma_d}}}
model: {{law: {law}}}
initial: {{cell_pressure: 400 kPa}}
solver: {{accuracy: high}}
stages:
{stages}
"""


def toyoura(stages: str, law: str = "tesra", gamma_d: str = "0.05 %") -> str:
    return TOYOURA_400.format(gamma_d=gamma_d, law=law, stages=stages)


def run_both(path, gamma_d: str):
    unified = triaxlab.run(path, accuracy="high")
    tesra = triaxlab.run(path, accuracy="high", overrides=["model.law=tesra", f"material.gamma_d={gamma_d}"])
    return unified, tesra


def test_an_infinite_decay_strain_gives_the_unified_law_on_fig6a():
    unified, tesra = run_both(PROTOCOLS / "fig6a_miho_rate_jumps.yaml", "1e6")
    assert tesra.complete and [s.reason for s in tesra.stages] == [s.reason for s in unified.stages]
    # Strain-controlled stages sample the same times; their q agree to 1e-9 of the largest q. (After the stage
    # that ends on a q target the strains differ by the law's own O(gamma/gamma_d), 1e-11.)
    strain_stages = [s.index for s in unified.stages if s.kind == "strain_rate" and s.reason == "until: axial_strain"]
    scale = float(np.max(np.abs(unified["deviatoric_stress"])))
    for i in strain_stages:
        a, b = unified.stage_samples(i), tesra.stage_samples(i)
        assert np.allclose(unified["axial_strain"][a], tesra["axial_strain"][b], rtol=0, atol=1e-10)
        assert np.max(np.abs(unified["deviatoric_stress"][a] - tesra["deviatoric_stress"][b])) <= 1e-9 * scale


def test_an_infinite_decay_strain_gives_the_unified_law_on_fig3_and_the_difference_goes_as_one_over_gamma_d():
    path = PROTOCOLS / "fig3_yurakucho_multistage_creep.yaml"
    unified = triaxlab.run(path, accuracy="reference")
    diffs = {}
    for gamma_d in (1e6, 1e7):
        tesra = triaxlab.run(path, accuracy="high", overrides=["model.law=tesra", f"material.gamma_d={gamma_d:g}"])
        assert tesra.complete
        diffs[gamma_d] = np.array([a.axial_strain_end - b.axial_strain_end for a, b in zip(unified.stages, tesra.stages)])
        # Each creep holds its q exactly, as under the unified law.
        assert [s.q_end for s in tesra.stages] == [s.q_end for s in unified.stages]
    # The creep ends agree to 2e-9 in axial strain at gamma_d = 1e6 (the last hold is at 92 % of capacity, where
    # the law's own O(gamma/gamma_d) difference is largest) ...
    assert np.max(np.abs(diffs[1e6])) <= 2e-9
    # ... and that difference is the law's, not the solver's: it falls tenfold with gamma_d.
    last = diffs[1e6][-1] / diffs[1e7][-1]
    assert 9.0 < last < 11.0


def _q_with_memory(par, sigma3: float, gamma: float, rate: float, m: float) -> float:
    """q = q^s(gamma, p') + q^v_iso(gamma, rate, p') + m with p' = sigma3 + q/3, by bisection."""

    def residual(q):
        p = sigma3 + q / 3.0
        qs = model.quasi_static_stress(par, gamma, p)
        return qs + model.viscous_stress(par, gamma, rate, p, qs) + m - q

    return brentq(residual, 0.0, 3.0 * sigma3 * 3, xtol=1e-9, rtol=1e-14)


def test_a_rate_jump_changes_q_by_the_unified_law_s_jump_and_fades_over_five_decay_strains():
    gamma_d = 0.0005  # 0.05 %
    slow, fast = "0.005 %/min", "0.1 %/min"
    jumped = triaxlab.run(toyoura(f"  - strain_rate: {{rate: {slow}, until: {{axial_strain: 0.5 %}}}}\n  - strain_rate: {{rate: {fast}, until: {{axial_strain: 1.0 %}}}}"))
    steady = triaxlab.run(toyoura(f"  - strain_rate: {{rate: {slow}, until: {{axial_strain: 0.5 %}}}}\n  - strain_rate: {{rate: {slow}, until: {{axial_strain: 1.0 %}}}}"))
    proto = protocol_from_text(toyoura("  - strain_rate: {rate: 1 %/min, until: {axial_strain: 1 %}}"))
    par = proto.model_parameters()
    before, after = jumped.stage_samples(0)[-1], jumped.stage_samples(1)[0]
    gamma = float(jumped["shear_strain"][after])
    m = float(jumped["viscous_memory"][before])
    assert float(jumped["viscous_memory"][after]) == m  # the memory does not jump
    rates = [float(jumped["shear_strain_rate"][i]) for i in (before, after)]
    independent = [_q_with_memory(par, 400e3, gamma, r, m) for r in rates]
    dq = float(jumped["deviatoric_stress"][after] - jumped["deviatoric_stress"][before])
    assert dq == pytest.approx(independent[1] - independent[0], rel=1e-7)
    assert dq > 0
    # The jump's effect against the same test without it fades: below 5 % of itself after 5 gamma_d of shear.
    g = jumped["shear_strain"]
    where = jumped.stage_samples(1)
    effect = jumped["deviatoric_stress"][where] - np.interp(g[where], steady["shear_strain"], steady["deviatoric_stress"])
    assert effect[0] == pytest.approx(dq, rel=1e-6)
    past = g[where] >= gamma + 5 * gamma_d
    assert past.any() and np.all(np.abs(effect[past]) < 0.05 * dq)
    # Unlike the isotach (unified) law, which keeps the whole jump.
    unified = triaxlab.run(toyoura(f"  - strain_rate: {{rate: {slow}, until: {{axial_strain: 0.5 %}}}}\n  - strain_rate: {{rate: {fast}, until: {{axial_strain: 1.0 %}}}}", law="unified"))
    u_steady = triaxlab.run(toyoura(f"  - strain_rate: {{rate: {slow}, until: {{axial_strain: 1.0 %}}}}", law="unified"))
    u_effect = unified["deviatoric_stress"][-1] - u_steady["deviatoric_stress"][-1]
    assert u_effect > 0.5 * dq


def test_the_memory_matches_an_independent_integration_along_the_strain():
    # From rest at one rate: dm/dgamma = -(q - q^s)/gamma_d, with q found by bisection at each strain (no
    # part of the package's solver), integrated by scipy at a tight tolerance.
    from scipy.integrate import solve_ivp

    gamma_d, rate_axial = 0.0005, 0.1 / 100 / 60
    r = triaxlab.run(toyoura("  - strain_rate: {rate: 0.1 %/min, until: {axial_strain: 1 %}}", gamma_d="0.05 %"))
    par = protocol_from_text(toyoura("  - strain_rate: {rate: 1 %/min, until: {axial_strain: 1 %}}")).model_parameters()
    rate = rate_axial * model.GAMMA_PER_AXIAL

    def dm(gamma, m):
        q = _q_with_memory(par, 400e3, gamma, rate, float(m[0]))
        qs = model.quasi_static_stress(par, gamma, 400e3 + q / 3.0)
        return [-(q - qs) / gamma_d]

    g = r["shear_strain"][r.stage_samples(0)]
    ref = solve_ivp(dm, (0.0, float(g[-1])), [0.0], rtol=1e-11, atol=1e-6, dense_output=True, method="DOP853")
    m_ref = ref.sol(g)[0]
    m = r["viscous_memory"][r.stage_samples(0)]
    assert m[0] == 0.0  # at the first sample nothing is forgotten yet
    assert np.max(np.abs(m - m_ref)) <= 1e-6 * np.max(np.abs(m_ref))
    # q^v = q^v_iso + m, and after 17 gamma_d almost all of q^v_iso is forgotten.
    assert np.allclose(r["viscous_stress"], r["isotach_viscous_stress"] + r["viscous_memory"], rtol=1e-9, atol=1e-6)
    assert abs(r["viscous_stress"][-1]) < 0.05 * abs(r["isotach_viscous_stress"][-1])


def test_creep_under_tesra_comes_to_rest_with_its_own_time_scale():
    stages = "  - strain_rate: {rate: 0.05 %/min, until: {q: 900 kPa}}\n  - creep: {hold: current, until: {strain_rate_below: 1e-12 1/s}}"
    tesra = triaxlab.run(toyoura(stages, gamma_d="0.2 %"))
    unified = triaxlab.run(toyoura(stages, law="unified"))
    for r in (tesra, unified):
        assert r.complete and r.stages[1].reason == "until: strain_rate_below"
    # At rest the isotach viscous stress has vanished: q is q^s plus the viscous stress the law still remembers.
    end = tesra.stage_samples(1)[-1]
    q, qs, m = (float(tesra[k][end]) for k in ("deviatoric_stress", "quasi_static_stress", "viscous_memory"))
    assert abs(float(tesra["isotach_viscous_stress"][end])) < 1e-4 * abs(m)
    assert q == pytest.approx(qs + m, rel=1e-8)
    # The unified law settles on q^s itself.
    u_end = unified.stage_samples(1)[-1]
    assert unified["deviatoric_stress"][u_end] == pytest.approx(unified["quasi_static_stress"][u_end], rel=1e-6)
    # Different time scales: the creep strains and the times to rest differ.
    t_tesra, t_unified = tesra.stages[1].end_time - tesra.stages[1].start_time, unified.stages[1].end_time - unified.stages[1].start_time
    assert not math.isclose(t_tesra, t_unified, rel_tol=0.05)


def test_the_internal_state_is_in_the_result_file_and_a_split_protocol_gives_the_same_curve(tmp_path):
    stages = [
        "  - strain_rate: {rate: 0.005 %/min, until: {axial_strain: 0.5 %}}",
        "  - strain_rate: {rate: 0.1 %/min, until: {axial_strain: 1.0 %}}",
        "  - creep: {hold: current, duration: 1 h}",
        "  - strain_rate: {rate: 0.005 %/min, until: {axial_strain: 2.0 %}}",
        "  - relaxation: {duration: 10 min}",
        "  - stress_rate: {rate: 5 kPa/min, until: {axial_strain: 2.5 %}}",
    ]
    whole = triaxlab.run(toyoura("\n".join(stages), gamma_d="0.2 %"))
    assert whole.complete
    path = whole.write_hdf5(tmp_path / "whole.h5")
    back = triaxlab.Result.read_hdf5(path)
    import h5py

    with h5py.File(path) as f:
        assert f["viscous_memory"].attrs["units"] == "Pa"
        assert "inertial_number" in f
    assert np.array_equal(back["viscous_memory"], whole["viscous_memory"])
    for cut in (2, 3, 5):
        first = triaxlab.run(toyoura("\n".join(stages[:cut]), gamma_d="0.2 %"))
        if cut == 3:  # from the file, as a user goes on from a result written earlier
            first = triaxlab.Result.read_hdf5(first.write_hdf5(tmp_path / "first.h5"))
        second = triaxlab.run(toyoura("\n".join(stages[cut:]), gamma_d="0.2 %"), start=first)
        assert second.complete
        mine = np.concatenate([whole.stage_samples(i) for i in range(cut, len(stages))])
        for name in ("time", "axial_strain", "deviatoric_stress", "viscous_memory"):
            assert np.allclose(second[name][1:], whole[name][np.unique(mine)][-second[name][1:].size:], rtol=1e-9, atol=1e-12), (cut, name)


def test_the_rate_independent_law_writes_no_inertial_number_and_says_so():
    r = triaxlab.run(toyoura("  - strain_rate: {rate: 1 %/min, until: {axial_strain: 1 %}}", law="rate_independent"))
    assert "inertial_number" not in r.data
    assert math.isnan(r.stages[0].max_inertial_ratio)


def test_tesra_needs_its_decay_strain_and_checks_it():
    bad = "triaxlab: 1\nmaterial: toyoura\nmodel: {law: tesra}\ninitial: {cell_pressure: 100 kPa}\nstages:\n  - strain_rate: {rate: 1 %/min, until: {axial_strain: 1 %}}\n"
    with pytest.raises(triaxlab.InputError, match="gamma_d"):
        triaxlab.run(bad)
    with pytest.raises(triaxlab.InputError, match="must be above"):
        triaxlab.run(bad.replace("material: toyoura", "material: {base: toyoura, gamma_d: -1 %}"))
    # Its own parameter is no concern of the other laws, and is not part of their case id.
    a = protocol_from_text(bad.replace("model: {law: tesra}", "model: {law: unified}"))
    b = protocol_from_text(bad.replace("model: {law: tesra}", "model: {law: unified}").replace("material: toyoura", "material: {base: toyoura, gamma_d: 1 %}"))
    assert a.identity() == b.identity()
    c = protocol_from_text(bad.replace("material: toyoura", "material: {base: toyoura, gamma_d: 1 %}"))
    assert c.identity() != b.identity() and "tesra" in str(c.identity())
    assert LAWS["tesra"].version in str(c.identity())


def test_creep_past_the_law_s_domain_ends_with_its_reason_and_only_physical_samples():
    # Near failure on Yurakucho at 10 kPa, a short decay strain leaves no rate that carries the held q (or makes the
    # creep run away): the stage ends with the law's reason, every sample written is finite, and nothing raises.
    path = PROTOCOLS / "fig3_yurakucho_multistage_creep.yaml"
    for gamma_d, status in (("0.1 %", "model_limit"), ("0.01 %", "runaway")):
        r = triaxlab.run(path, overrides=["model.law=tesra", f"material.gamma_d={gamma_d}"])
        assert r.status == status, (gamma_d, r.stopped_reason)
        for name in ("shear_strain", "shear_strain_rate", "viscous_memory", "deviatoric_stress"):
            assert np.all(np.isfinite(r[name])), name
    assert "remembered viscous stress m" in r.stopped_reason
