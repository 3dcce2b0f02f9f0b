"""A law defined outside the package, in this one file, registers and runs through run, run_batch, sweep and fit;
and fit calibrates tesra's decay strain from synthetic rate-jump data."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest

import triaxlab
from triaxlab import model, units
from triaxlab.calibration.synthetic import add_noise, logger_readings, write_gdslab_csv
from triaxlab.laws import LAWS, Dataset, Parameter, register_law
from triaxlab.protocol import load_protocol, protocol_from_text
from triaxlab.solve.integrated import IntegratedLaw

ROOT = Path(__file__).resolve().parents[1]
SYNTHETIC = ROOT / "examples" / "synthetic"
RATE_REF = 1e-5  # 1/s


@register_law
class PowerViscous(IntegratedLaw):
    """q = q^s + sqrt(3) p' k_v (|rate| / 1e-5 1/s)^n_v sign(rate): the paper's q^s with a power-law viscous stress."""

    name = "power_viscous_test"
    rate_dependent = True
    parameters = ("void_ratio", "M", "A0", "gamma_r1", "gamma_r2", "m0", "m1", "p_ref", "k_v", "n_v")
    own_parameters = (
        Parameter("k_v", units.DIMENSIONLESS, "viscous friction at the reference rate", low=0.0),
        Parameter("n_v", units.DIMENSIONLESS, "rate exponent of the viscous friction", low=0.0, high=1.0, default=0.05),
    )
    datasets = (Dataset("viscous_friction", "1", "q^v / (sqrt(3) p')"),)

    def _qv(self, par, rate, p):
        return math.sqrt(3.0) * p * par.k_v * np.power(np.abs(rate) / RATE_REF, par.n_v) * np.sign(rate)

    def viscous_stress(self, par, gamma, rate, p, qs=None):
        return self._qv(par, rate, p)

    def stress_with_state(self, par, path, gamma, rate, state):
        q = np.zeros(np.shape(gamma))
        for _ in range(60 if path.kind == "drained" else 1):  # a contraction: dq^s/dq, dq^v/dq are small against 1
            p = path.p(q)
            q = model.quasi_static_stress(par, gamma, p) + self._qv(par, rate, p)
        return float(q) if np.ndim(gamma) == 0 else q

    def rate_with_state(self, par, gamma, q, p, state):
        excess = (q - model.quasi_static_stress(par, gamma, p)) / (math.sqrt(3.0) * p * par.k_v)
        r = RATE_REF * np.power(np.abs(excess), 1.0 / par.n_v) * np.sign(excess)
        return float(r) if np.ndim(r) == 0 else r

    def limit_margin(self, par, gamma, q, p, state):
        return abs(q) / p - 0.999 * par.M * 1.2  # well past where any test here goes

    def derived(self, par, gamma, rate, p, q, state):
        qs = model.quasi_static_stress(par, gamma, p)
        qv = self._qv(par, rate, p)
        return {"quasi_static_stress": qs, "viscous_stress": qv, "viscous_friction": qv / (math.sqrt(3.0) * p)}


PROTOCOL = """triaxlab: 1
material: {base: toyoura, k_v: 0.02}
model: {law: power_viscous_test}
path: constant_p
initial: {p: 100 kPa}
stages:
  - strain_rate: {rate: 0.01 %/min, until: {axial_strain: 1 %}}
  - strain_rate: {rate: 1 %/min, until: {axial_strain: 2 %}}
  - creep: {hold: current, duration: 1 h}
"""


def test_a_law_of_ones_own_runs_and_describes_itself():
    assert LAWS["power_viscous_test"].own_parameters[0].name == "k_v"
    r = triaxlab.run(PROTOCOL)
    assert r.complete and r.attrs["law"] == "power_viscous_test"
    # Its own dataset, and none it does not have.
    assert "viscous_friction" in r.data and "inertial_number" not in r.data
    # The jump of rate (x100) raises q by sqrt(3) p' k_v (100^n_v - 1) at once (n_v by its default, 0.05).
    before, after = r.stage_samples(0)[-1], r.stage_samples(1)[0]
    p = float(r["mean_effective_stress"][after])
    jump = float(r["deviatoric_stress"][after] - r["deviatoric_stress"][before])
    expected_qv = math.sqrt(3.0) * 0.02 * (100 ** 0.05 - 1.0) * (0.01 / 100 / 60 * model.GAMMA_PER_AXIAL / RATE_REF) ** 0.05
    assert p == 100e3 and jump / p == pytest.approx(expected_qv, rel=1e-12)
    # Its parameters are checked as it describes them; a missing one without a default is named.
    with pytest.raises(triaxlab.InputError, match="n_v.*must be above 0 and below 1"):
        protocol_from_text(PROTOCOL.replace("k_v: 0.02}", "k_v: 0.02, n_v: 2}"))
    with pytest.raises(triaxlab.InputError, match="needs the material parameter k_v"):
        protocol_from_text(PROTOCOL.replace("{base: toyoura, k_v: 0.02}", "toyoura"))


def test_a_law_of_ones_own_runs_in_a_batch_as_alone_and_in_a_sweep(tmp_path):
    table = {"material.k_v": [0.01, 0.03]}
    batch = triaxlab.run_batch(PROTOCOL, table)
    for i, k in enumerate(table["material.k_v"]):
        alone = triaxlab.run(PROTOCOL, overrides=[f"material.k_v={k}"])
        case = batch.result(i)
        for name in ("time", "axial_strain", "deviatoric_stress", "viscous_friction"):
            assert np.array_equal(case[name], alone[name]), name
    (tmp_path / "base.yaml").write_text(PROTOCOL)
    (tmp_path / "study.yaml").write_text("triaxlab_study: 1\nprotocol: base.yaml\nvary:\n  material.k_v: [0.01, 0.03]\n")
    from triaxlab.study import load_study
    from triaxlab.sweep import sweep

    summary = sweep(load_study(tmp_path / "study.yaml"), tmp_path / "out", progress=False)
    assert summary.failed == 0 and summary.ran == 2


def test_fit_calibrates_a_law_of_ones_own_parameter(tmp_path):
    truth = PROTOCOL.replace("k_v: 0.02", "k_v: 0.025")
    (tmp_path / "truth.yaml").write_text(truth)
    (tmp_path / "test.yaml").write_text(PROTOCOL)
    readings = add_noise(logger_readings(load_protocol(tmp_path / "truth.yaml"), 60.0), np.random.default_rng(5), q_relative=0.001, strain=1e-6)
    write_gdslab_csv(readings, tmp_path / "test.csv")
    (tmp_path / "fit.yaml").write_text(
        "triaxlab_fit: 1\nmaterial: {base: toyoura, k_v: 0.02}\nparameters:\n  k_v: {bounds: [0.005, 0.1], scale: log}\n"
        "tests:\n  - {protocol: test.yaml, data: test.csv}\noptions: {starts: 4}\n"
    )
    result = triaxlab.fit(tmp_path / "fit.yaml")
    assert result.values["k_v"] == pytest.approx(0.025, rel=0.02)


def test_fit_recovers_tesra_decay_strain_from_a_rate_jump_test(tmp_path):
    shutil.copy(SYNTHETIC / "synthetic_sand.yaml", tmp_path / "sand.yaml")
    jumps = (
        "triaxlab: 1\nmaterial: MATERIAL\nmodel: {law: tesra}\ninitial: {cell_pressure: 100 kPa}\nstages:\n"
        "  - strain_rate: {rate: 0.01 %/min, until: {axial_strain: 0.5 %}}\n"
        "  - strain_rate: {rate: 0.5 %/min, until: {axial_strain: 1.0 %}}\n"
        "  - strain_rate: {rate: 0.01 %/min, until: {axial_strain: 1.5 %}}\n"
        "  - strain_rate: {rate: 0.5 %/min, until: {axial_strain: 2.0 %}}\n"
    )
    (tmp_path / "truth.yaml").write_text(jumps.replace("MATERIAL", "{base: sand.yaml, gamma_d: 0.1 %}"))
    (tmp_path / "jumps.yaml").write_text(jumps.replace("MATERIAL", "{base: sand.yaml, gamma_d: 0.5 %}"))
    readings = add_noise(logger_readings(load_protocol(tmp_path / "truth.yaml"), 2.0), np.random.default_rng(11), q_relative=0.001, strain=1e-6)
    write_gdslab_csv(readings, tmp_path / "jumps.csv")
    (tmp_path / "fit.yaml").write_text(
        "triaxlab_fit: 1\nmaterial: {base: sand.yaml, gamma_d: 0.5 %}\nparameters:\n  gamma_d: {bounds: [0.01 %, 2 %], scale: log}\n"
        "tests:\n  - {protocol: jumps.yaml, data: jumps.csv, compare: q_vs_time}\noptions: {starts: 4}\n"
    )
    result = triaxlab.fit(tmp_path / "fit.yaml")
    assert result.values["gamma_d"] == pytest.approx(0.001, rel=0.02)
    lo, hi = result.parameters["gamma_d"]["ci95"]
    assert lo <= 0.001 <= hi
