"""The test sheet (the numbers a report quotes) and exports a spreadsheet opens without options."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq
from typer.testing import CliRunner

import triaxlab
from triaxlab import model
from triaxlab.cli import app
from triaxlab.protocol import protocol_from_text
from triaxlab.sheet import SHEET_RUN, SHEET_STAGE, friction_angle

runner = CliRunner()
MONOTONIC = """triaxlab: 1
material: toyoura
model: {law: rate_independent}
initial: {cell_pressure: 100 kPa}
output: {max_strain_interval: 0.005 %}
stages:
  - strain_rate: {rate: 0.1 %/min, until: {axial_strain: 4 %}}
"""


def test_friction_angles_of_compression_and_extension():
    assert friction_angle(1.2) == pytest.approx(30.0, abs=1e-12)  # sin phi = 3.6/7.2
    assert friction_angle(-6 * 0.5 / 3.5) == pytest.approx(30.0, abs=1e-12)  # extension: 3|eta|/(6 - |eta|)
    assert friction_angle(0.0) == 0.0 and math.isnan(friction_angle(math.nan))


def test_e50_and_the_secant_modulus_against_the_quasi_static_curve_solved_alone():
    proto = protocol_from_text(MONOTONIC)
    r = triaxlab.run(proto)
    sheet = r.sheet()
    par = proto.model_parameters()

    def q_at(eps):  # q = q^s(gamma, sigma3 + q/3), by bisection
        g = eps * model.GAMMA_PER_AXIAL
        return brentq(lambda q: model.quasi_static_stress(par, g, 1e5 + q / 3) - q, 0.0, 1e6, xtol=1e-9)

    q_max = q_at(0.04)
    assert sheet["run"]["q_max"] == pytest.approx(q_max, rel=1e-9)
    eps_half = brentq(lambda e: q_at(e) - q_max / 2, 1e-7, 0.04, xtol=1e-14)
    assert sheet["run"]["E50"] == pytest.approx((q_max / 2) / eps_half, rel=1e-3)
    assert sheet["run"]["E_secant"] == pytest.approx(q_at(1e-3) / 1e-3, rel=1e-3)
    eta = np.max(r["deviatoric_stress"] / r["mean_effective_stress"])
    assert sheet["run"]["phi_peak"] == pytest.approx(friction_angle(eta))
    assert sheet["run"]["phi_from_M"] == pytest.approx(friction_angle(proto.material.M), rel=1e-12)
    # A strain the user names.
    assert r.sheet(secant_strain=0.01)["run"]["E_secant"] == pytest.approx(q_at(0.01) / 0.01, rel=1e-3)


def test_creep_and_relaxation_figures():
    r = triaxlab.run("protocols/quickstart.yaml")
    sheet = r.sheet()
    rows = {row["kind"]: row for row in sheet["stages"]}
    creep = rows["creep"]
    assert 0 < creep["t50"] < creep["t90"] and creep["delta_axial_strain"] > 0
    assert all(math.isnan(row["t50"]) for row in sheet["stages"] if row["kind"] != "creep")
    # A relaxation's change of q is the drop of the viscous part at its start: q^v just before it.
    k = next(row["index"] for row in sheet["stages"] if row["kind"] == "relaxation")
    before = r.stage_samples(k - 1)[-1]
    assert rows["relaxation"]["delta_q"] == pytest.approx(-float(r["viscous_stress"][before]), abs=1e-6)
    assert set(sheet["run"]) == set(SHEET_RUN) and set(SHEET_STAGE) <= set(creep)
    # Here the creep before it settled, so the relaxation holds q: its line says so, not a rounding's -1.7e-13 kPa.
    from triaxlab.sheet import sheet_lines

    line = next(text for text in sheet_lines(sheet) if " relaxation " in text)
    assert line.endswith("delta q 0 kPa"), line
    # A relaxation straight after loading drops by its viscous part, and says how much.
    loaded = triaxlab.run(protocol_from_text(
        "triaxlab: 1\nmaterial: miho\ninitial: {cell_pressure: 50 kPa}\nstages:\n"
        "  - strain_rate: {rate: 1 %/min, until: {axial_strain: 1 %}}\n  - relaxation: {duration: 1 min}\n"
    ))
    drop = loaded.sheet()["stages"][1]["delta_q"]
    assert drop < -1e3 and f"delta q {drop / 1e3:.4g} kPa" in sheet_lines(loaded.sheet())[-1]


def test_the_sheet_is_in_the_summary_and_in_strict_json(tmp_path):
    res = runner.invoke(app, ["run", "protocols/quickstart.yaml", "-o", str(tmp_path / "q.h5"), "--json"])
    assert res.exit_code == 0
    data = json.loads(res.output, parse_constant=lambda c: (_ for _ in ()).throw(ValueError(c)))
    assert data["sheet"]["run"]["q_max"] > 0 and data["sheet"]["stages"][0]["t50"] is None
    res = runner.invoke(app, ["run", "protocols/quickstart.yaml", "-o", str(tmp_path / "q.h5"), "--overwrite"])
    assert "test sheet:" in res.output and "E50 =" in res.output


def test_an_export_starts_with_its_header_and_keeps_its_provenance_beside_it(tmp_path):
    r = triaxlab.run("protocols/quickstart.yaml")
    h5 = r.write_hdf5(tmp_path / "q.h5")
    res = runner.invoke(app, ["export", str(h5)])
    assert res.exit_code == 0, res.output
    csv = tmp_path / "q.csv"
    first = csv.read_text(encoding="utf-8").splitlines()[0]
    assert first.startswith("stage,stage kind,stage label,time [s],axial_strain [%]")
    about = json.loads((tmp_path / "q.csv.json").read_text())
    assert about["name"] == "quickstart" and about["law"] == "unified" and about["columns"]["deviatoric_stress [kPa]"]
    # It reads back as lab data, as a fit or --data reads it.
    back = triaxlab.read_lab_data(csv)
    assert np.allclose(back["q"], r["deviatoric_stress"], rtol=1e-12)
    # European spreadsheets: ';' and ',', time in minutes.
    res = runner.invoke(app, ["export", str(h5), "-o", str(tmp_path / "eu.csv"), "--sep", ";", "--decimal", ",", "--time-unit", "min"])
    assert res.exit_code == 0, res.output
    rows = (tmp_path / "eu.csv").read_text().splitlines()
    assert rows[0].split(";")[3] == "time [min]"
    last = rows[-1].split(";")
    assert float(last[3].replace(",", ".")) == pytest.approx(r["time"][-1] / 60, rel=1e-15)
    # The provenance above the header where asked, and no sidecar then.
    res = runner.invoke(app, ["export", str(h5), "-o", str(tmp_path / "c.csv"), "--comments"])
    text = (tmp_path / "c.csv").read_text().splitlines()
    assert text[0].startswith("# name: quickstart") and not (tmp_path / "c.csv.json").exists()
    # A decimal comma cannot also separate the columns; an existing file is not replaced.
    res = runner.invoke(app, ["export", str(h5), "-o", str(tmp_path / "x.csv"), "--decimal", ","])
    assert res.exit_code == 2 and "--sep ';'" in res.output and not (tmp_path / "x.csv").exists()
    res = runner.invoke(app, ["export", str(h5)])
    assert res.exit_code == 2 and "--overwrite" in res.output
    # The sheet as its own CSV.
    res = runner.invoke(app, ["export", str(h5), "--sheet"])
    assert res.exit_code == 0 and (tmp_path / "q_sheet.csv").read_text().startswith("figure,value,unit,meaning")


def test_a_report_is_one_pdf_of_the_run_its_sheet_and_its_pictures(tmp_path):
    import re

    from triaxlab.plot import PANELS
    from triaxlab.report import report_lines

    r = triaxlab.run("protocols/quickstart.yaml", verify=True)
    h5 = r.write_hdf5(tmp_path / "q.h5")
    res = runner.invoke(app, ["report", str(h5)])
    assert res.exit_code == 0, res.output
    pdf = (tmp_path / "q_report.pdf").read_bytes()
    assert pdf.startswith(b"%PDF") and b"/Type3" not in pdf
    pages = len(re.findall(rb"/Type /Page[^s]", pdf))
    assert pages == 5 + len(PANELS)  # run, material, stages, sheet, verify, and every picture
    text = report_lines(triaxlab.Result.read_hdf5(h5))
    assert list(text) == ["The run", "The material (SI)", "The stages as run", "The test sheet", "The error estimate (--verify)"]
    assert any("protocol sha256: " + r.attrs["protocol_sha256"] in line for line in text["The run"])
    assert any(line.startswith("  E50 = ") for line in text["The test sheet"])
    assert any("relaxation" in line for line in text["The stages as run"])
    # An existing report is not replaced, a folder is refused, and neither leaves a file.
    assert runner.invoke(app, ["report", str(h5)]).exit_code == 2
    res = runner.invoke(app, ["report", str(tmp_path)])
    assert res.exit_code == 2 and "a result file" in res.output


def test_an_ags4_export_passes_the_ags4_checker(tmp_path):
    from python_ags4 import AGS4

    r = triaxlab.run("protocols/creep_24h.yaml")
    h5 = r.write_hdf5(tmp_path / "c.h5")
    res = runner.invoke(app, ["export", str(h5), "--ags4"])
    assert res.exit_code == 0, res.output
    path = tmp_path / "c.ags"
    errors = AGS4.check_file(str(path))
    assert AGS4.count_errors(errors) == (0, 0, 0), {k: v for k, v in errors.items() if k not in ("Metadata", "Summary of data")}
    tables, headings = AGS4.AGS4_to_dataframe(str(path))
    assert {"PROJ", "TRAN", "LOCA", "SAMP", "TREG", "TRET"} <= set(tables)
    tret = tables["TRET"].iloc[2:]  # after the UNIT and TYPE rows
    shear = [s for s in r.stages if s.kind in ("strain_rate", "stress_rate", "creep")]
    assert len(tret) == len(shear)
    sheet = r.sheet()
    q_max = max(row["q_max"] for row in sheet["stages"] if row["kind"] in ("strain_rate", "creep"))
    assert max(float(x) for x in tret["TRET_DEVF"]) == pytest.approx(q_max / 1e3, abs=0.5)  # 0DP, kPa
    assert float(tables["TREG"].iloc[2]["TREG_PHI"]) == pytest.approx(sheet["run"]["phi_peak"], abs=0.05)
    assert float(tret.iloc[0]["TRET_SDIA"]) > 0  # this protocol gives its specimen


def test_a_study_folder_and_a_fit_folder_have_reports(tmp_path):
    import re

    (tmp_path / "base.yaml").write_text(
        "triaxlab: 1\nmaterial: toyoura\ninitial: {cell_pressure: 100 kPa}\nstages:\n  - strain_rate: {rate: 1 %/min, until: {axial_strain: 1 %}}\n"
    )
    (tmp_path / "study.yaml").write_text("triaxlab_study: 1\nprotocol: base.yaml\nvary:\n  material.M: [1.2, 1.4, 1.6]\n")
    assert runner.invoke(app, ["sweep", str(tmp_path / "study.yaml"), "-o", str(tmp_path / "s"), "--plot"]).exit_code == 0
    res = runner.invoke(app, ["report", str(tmp_path / "s")])
    assert res.exit_code == 0, res.output
    pdf = (tmp_path / "s" / "report.pdf").read_bytes()
    pictures = len(list((tmp_path / "s").glob("*.png")))
    assert pictures >= 1 and len(re.findall(rb"/Type /Page[^s]", pdf)) == 1 + 3 + pictures  # the study, a page a case, its pictures
    fit_dir = tmp_path / "f"
    fit_dir.mkdir()
    (fit_dir / "fit.json").write_text(json.dumps({"name": "x", "parameters": {"M": {"value": 1.3, "unit": "1", "ci95": [1.2, 1.4], "determined": True},
                                                                             "mu1": {"value": 2.0, "unit": "1", "ci95": [1.2, 2.8], "determined": False}},
                                                  "identifiability": ["mu1 is not determined"]}))
    from triaxlab.report import _fit_pages

    (title, lines), = _fit_pages(fit_dir)[0]
    assert any("NOT DETERMINED" in line and line.startswith("mu1") for line in lines) and any("[1.2, 1.4]" in line for line in lines)
    assert runner.invoke(app, ["report", str(fit_dir)]).exit_code == 0 and (fit_dir / "report.pdf").is_file()
    res = runner.invoke(app, ["report", str(tmp_path)])
    assert res.exit_code == 2 and "neither a study's index.csv nor a fit's fit.json" in res.output


def test_every_sheet_figure_is_documented_once():
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "protocol.md").read_text()
    section = text[text.index("## The test sheet") :]
    for name in list(SHEET_RUN) + list(SHEET_STAGE):
        assert f"| `{name}` |" in section, name
