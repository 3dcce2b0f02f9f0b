"""--verify error estimates in both directions, and the regime report."""

import json

import h5py
from typer.testing import CliRunner

import triaxlab
from triaxlab.cli import app
from triaxlab.result import regime

from helpers import make_protocol

CREEP = """\
triaxlab: 1
material: yurakucho
initial: {cell_pressure: 10 kPa}
stages:
  - repeat: {times: 3, stages: [{creep: {dq: 8 kPa, duration: 300 s}}]}
"""


def verify_json(tmp_path, *extra):
    protocol = tmp_path / "p.yaml"
    protocol.write_text(CREEP)
    res = CliRunner().invoke(app, ["run", str(protocol), "-o", str(tmp_path / "r.h5"), "--overwrite", "--json", "--verify", *extra])
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout)
    with h5py.File(tmp_path / "r.h5") as f:
        assert json.loads(f.attrs["verify"]) == summary["verify"]
    return summary["verify"]


def test_verify_small_for_a_smooth_case_and_large_when_coarse(tmp_path):
    fine = verify_json(tmp_path)
    # The stepping method's error follows its tolerance: verify must see it. (The default quadrature
    # route for creep stays exact to rounding at any tolerance.)
    coarse = verify_json(tmp_path, "--set", "solver.rtol=1e-3", "--set", "solver.atol=1e-9", "--set", "solver.creep=stepping")
    assert fine["max_axial_strain_difference"] < 1e-9
    assert coarse["max_axial_strain_difference"] > 1e-7
    assert coarse["max_axial_strain_difference"] > 100 * fine["max_axial_strain_difference"]
    assert len(fine["stages"]) == 3


def run_one(material, s3, rate):
    proto = make_protocol(
        f"triaxlab: 1\nmaterial: {material}\ninitial: {{cell_pressure: {s3}}}\nstages:\n"
        f"  - strain_rate: {{rate: 0.01 %/min, until: {{axial_strain: 0.5 %}}}}\n"
        f"  - strain_rate: {{rate: {rate}, until: {{axial_strain: 1 %}}}}\n"
    )
    return triaxlab.run(proto).stages[1]


def test_regime_flags_fast_low_pressure_as_viscous():
    s = run_one("yurakucho", "0.2 kPa", "10 %/min")
    assert s.max_inertial_ratio > 1
    assert s.max_viscous_share > 0.1
    assert "viscous (I > I0)" in regime(s)


def test_regime_calls_slow_high_pressure_negligible():
    s = run_one("toyoura", "1 MPa", "0.0005 %/min")
    assert s.max_viscous_share < 0.01
    assert "rate-independent model" in regime(s)


def test_verify_under_the_reference_preset_reports_rounding_not_solver_error():
    from triaxlab.verify import verify

    from triaxlab.protocol import protocol_from_text

    p = protocol_from_text(
        "triaxlab: 1\nmaterial: yurakucho\ninitial: {cell_pressure: 10 kPa}\nsolver: {accuracy: reference}\n"
        "output: {points_per_decade: 4}\nstages:\n  - creep: {dq: 8 kPa, duration: 100 s}\n"
    )
    v = verify(p, triaxlab.run(p), triaxlab.run)
    assert v.max_axial_strain < 1e-14  # the exact quadrature checked by itself, on the same samples
    assert p.solver.exact_creep


def test_a_custom_tolerance_keeps_the_reference_route():
    from triaxlab.protocol import protocol_from_text

    p = protocol_from_text("triaxlab: 1\nmaterial: miho\ninitial: {cell_pressure: 50 kPa}\nsolver: {accuracy: reference, rtol: 1e-11}\nstages:\n  - creep: {dq: 5 kPa, duration: 1 h}\n")
    assert p.solver.exact_creep and p.solver.rtol == 1e-11


def test_verify_from_python_is_typed_and_written():
    from pathlib import Path

    import pytest

    r = triaxlab.run(Path(__file__).resolve().parent.parent / "protocols" / "fig6a_miho_rate_jumps.yaml", verify=True)
    v = r.verification
    assert v.rtol == pytest.approx(1e-10) and len(v.stages) == len(r.stages)
    assert 0 < v.max_q_relative < 1e-6
    assert r.summary_dict()["verify"] == v.as_dict()
    assert any(line.startswith("verify: largest difference") for line in r.summary_lines())


def test_verify_gives_the_strain_difference_relative_to_the_stages_strain(tmp_path):
    """A stepped ramp at 12.8 Pa, near Miho's mu1: its strains are 1e-7, where a difference that looks
    like nothing (4e-10) may be a large share of them. verify gives the share, as it does for q."""
    text = (
        "triaxlab: 1\nmaterial: {base: miho, A0: 1.701e+04, m0: 0.117}\npath: constant_p\ninitial: {p: 12.8438 Pa}\n"
        "stages:\n  - stress_rate: {rate: 0.002691 Pa/s, until: {q: 15.9063 Pa}, duration: 1e7 s}\n"
    )
    result = triaxlab.run(make_protocol(text), verify=True)
    summary = result.verification_summary()
    (stage,) = summary["stages"]
    largest = float(abs(result["axial_strain"]).max())
    assert stage["max_axial_strain_relative"] == stage["max_axial_strain"] / largest
    assert summary["max_axial_strain_relative_difference"] == stage["max_axial_strain_relative"]
    assert largest < 1e-6
    line = next(x for x in result.summary_lines() if x.startswith("verify:"))
    assert f"({stage['max_axial_strain_relative']:.1e} relative), q" in line
