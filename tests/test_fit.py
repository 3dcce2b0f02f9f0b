"""Calibration: lab data in, the fit file's errors, recovery of known parameters, the output folder, the Dobrany example."""

import json
import os
import re
import shutil
import signal
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

import triaxlab
from triaxlab.calibration import fit, load_fit
from triaxlab.calibration.synthetic import add_noise, logger_readings, write_gdslab_csv
from triaxlab.cli import app
from helpers import read_terminal, start_on_terminal
from triaxlab.errors import InputError
from triaxlab.labdata import parse_columns, read_lab_data, split_header
from triaxlab.protocol import load_protocol

ROOT = Path(__file__).resolve().parent.parent
SYNTHETIC = ROOT / "examples" / "synthetic"
DOBRANY = ROOT / "examples" / "dobrany"
BAD_DATA = sorted((Path(__file__).parent / "data" / "bad_data").glob("*.csv"))
BAD_FIT = sorted(p for p in (Path(__file__).parent / "data" / "bad_fit").glob("*.yaml") if p.read_text().startswith("# expect: "))
TRUTH = {"M": 2.267, "A0": 1105.0, "gamma_r1": 0.002, "I0": 1.2649e-8}
runner = CliRunner()


def expected(path: Path) -> str:
    return path.read_text(encoding="latin-1").splitlines()[0][len("# expect: "):]


# --- lab data ---------------------------------------------------------------------------


def test_header_names_and_units():
    assert split_header("Axial Strain (%)") == ("axial strain", "%")
    assert split_header("q [kPa]") == ("q", "kPa")
    assert split_header("epv=dV/V0 [%] (dilatancy is negative)") == ("epv=dv/v0", "%")
    assert split_header("Time since start of test (s)") == ("time since start of test", "s")
    assert split_header("Deviator Stress") == ("deviator stress", None)


def test_gdslab_export_reads_without_a_column_map(tmp_path):
    readings = logger_readings(load_protocol(SYNTHETIC / "rate_jumps.yaml"), 60.0)
    path = write_gdslab_csv(readings, tmp_path / "g.csv")
    assert "°".encode("latin-1") in path.read_bytes()
    data = read_lab_data(path)
    assert set(data.values) == {"time", "axial_strain", "q", "cell_pressure", "stage"}
    np.testing.assert_array_equal(data["stage"], readings["stage"] + 1)  # 'Stage Number' needs no unit
    np.testing.assert_allclose(data["q"], readings["q"], rtol=1e-12)
    np.testing.assert_allclose(data["axial_strain"], readings["axial_strain"], rtol=1e-12, atol=1e-15)
    assert data.metadata["Test Name"] == "synthetic"
    assert data.lines[0] == 7  # after the metadata block, a blank line and the header


def test_column_map_with_unit_and_nan_rows_skipped(tmp_path):
    path = tmp_path / "d.csv"
    path.write_text("# my test\nt,strain,dev\n0,0,0\n60,0.001,20\n120,,30\n180,0.003,nan\n240,0.004,55\n")
    cols = parse_columns({"time": {"column": "t", "unit": "min"}, "axial_strain": {"column": "strain", "unit": "-"}, "q": {"column": "dev", "unit": "MPa"}}, "f")
    data = read_lab_data(path, cols)
    assert data.size == 3 and data.skipped == [5, 6]
    np.testing.assert_allclose(data["time"], [0, 3600, 14400])
    np.testing.assert_allclose(data["q"], [0, 20e6, 55e6])
    assert "skipped 2 row(s)" in data.notes()[0]


@pytest.mark.parametrize("path", BAD_DATA, ids=[p.stem for p in BAD_DATA])
def test_bad_data_file(path):
    with pytest.raises(InputError) as info:
        read_lab_data(path)
    text = str(info.value)
    assert expected(path) in text
    assert text.startswith(str(path))
    if "line" in expected(path) or "not a number" in expected(path) or "backwards" in expected(path):
        assert re.match(rf"{re.escape(str(path))}:\d+: ", text)


def test_bad_data_line_numbers():
    with pytest.raises(InputError) as info:
        read_lab_data(Path(__file__).parent / "data" / "bad_data" / "text_in_number.csv")
    assert info.value.line == 4
    with pytest.raises(InputError) as info:
        read_lab_data(Path(__file__).parent / "data" / "bad_data" / "time_backwards.csv")
    assert info.value.line == 5


# --- the fit file -------------------------------------------------------------------------


@pytest.mark.parametrize("path", BAD_FIT, ids=[p.stem for p in BAD_FIT])
def test_bad_fit_file_exits_2_with_one_line(tmp_path, path):
    out = tmp_path / "out"
    res = runner.invoke(app, ["fit", str(path), "-o", str(out)])
    assert res.exit_code == 2, res.output
    errors = [line for line in res.output.splitlines() if line.startswith("error:")]
    assert len(errors) == 1, res.output
    assert expected(path) in errors[0]
    assert "Traceback" not in res.output
    assert not out.exists()
    assert not list(tmp_path.glob(".*part"))


def test_void_ratio_material():
    m = load_fit(DOBRANY / "dobrany_fit.yaml").tests[1].protocol.material
    assert m.void_ratio == pytest.approx(0.588) and m.e_min is None
    # gamma_r2 follows Eq. (12) with the specimen's own void ratio
    assert m.gamma_r2 == pytest.approx(m.M * 1.588**3 / (3**0.5 * m.A0))


# --- recovery -------------------------------------------------------------------------------


def _problem(folder: Path, noise_seed: int | None) -> Path:
    for name in ("synthetic_fit.yaml", "synthetic_sand.yaml", "rate_jumps.yaml", "multistage_creep.yaml"):
        shutil.copy(SYNTHETIC / name, folder / name)
    rng = np.random.default_rng(noise_seed)
    for name in ("rate_jumps", "multistage_creep"):
        readings = logger_readings(load_protocol(folder / f"{name}.yaml"), 30.0)
        if noise_seed is not None:
            readings = add_noise(readings, rng)
        write_gdslab_csv(readings, folder / f"{name}.csv")
    return folder / "synthetic_fit.yaml"


def test_recovery_from_the_bounds_without_noise(tmp_path):
    result = fit(_problem(tmp_path, None), starts=8)
    for name, truth in TRUTH.items():
        assert result.values[name] == pytest.approx(truth, rel=2e-4), name
    for t in result.tests:
        for figs in t.quantities.values():
            assert figs["r2"] > 0.999999


def test_recovery_with_noise_lies_in_the_intervals(tmp_path):
    result = fit(_problem(tmp_path, 7))
    for name, truth in TRUTH.items():
        p = result.parameters[name]
        assert p["ci95"][0] <= truth <= p["ci95"][1], (name, p)
        assert p["value"] == pytest.approx(truth, rel=0.02), name
        assert 0 < p["stderr"] < 0.05 * truth
    assert abs(result.correlation[0, 0] - 1) < 1e-12
    # The synthetic sand is Miho's, whose mu1 lies below mu_s: the one note, as run and materials show give it.
    assert len(result.identifiability) == 1 and "mu1 = 1.235 is below mu_s" in result.identifiability[0], result.identifiability


def test_unconstrained_viscous_parameter_is_reported(tmp_path):
    spec = load_fit(DOBRANY / "dobrany_fit.yaml")
    from dataclasses import replace

    from triaxlab.calibration.spec import ParameterSpec

    # Slow monotonic tests: with I0 from 1e-7 up, the viscous part stays under 1 % of q.
    spec = replace(spec, parameters=spec.parameters + (ParameterSpec("I0", 1e-7, 1e-4, True),), options=replace(spec.options, starts=4, cross_validate=False))
    result = fit(spec)
    notes = " ".join(result.identifiability)
    assert "I0 is not determined" in notes and "viscous share" in notes and "would determine it" in notes
    assert not result.parameters["I0"]["determined"] and result.parameters["I0"]["stderr"] is None


# --- the command and its folder ------------------------------------------------------------


def test_dobrany_example_end_to_end(tmp_path):
    out = tmp_path / "fit_out"
    res = runner.invoke(app, ["fit", str(DOBRANY / "dobrany_fit.yaml"), "-o", str(out), "--plot", "--starts", "8"])
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in out.iterdir()) == [".triaxlab-fit", "CID-200kPa.png", "CID-50kPa.png", "correlation.png", "fit.json", "material.yaml"]
    report = json.loads((out / "fit.json").read_text())
    for name in ("M", "A0", "gamma_r1", "gamma_r2", "m0"):
        p = report["parameters"][name]
        assert p["ci95"][0] <= p["value"] <= p["ci95"][1]
    assert report["forward_runs"] > 0 and report["wall_time_s"] > 0
    assert {t["name"] for t in report["tests"]} == {"CID-50kPa", "CID-200kPa"}
    for t in report["tests"]:
        assert t["quantities"]["q"]["r2"] > 0.98  # up to the peak the model follows the data
    assert len(report["cross_validation"]) == 2
    material = yaml.safe_load((out / "material.yaml").read_text())
    assert "SoilModels" in material["source"]["data_source"]  # the attribution travels with the result

    # The fitted material runs as it is, and reproduces the reported residuals.
    data = read_lab_data(DOBRANY / "dobrany_CID_200kPa.csv", parse_columns({"axial_strain": "epax=dh/h0 [%]"}, "t"))
    protocol = tmp_path / "check.yaml"
    protocol.write_text(
        "triaxlab: 1\n"
        f"material: {{base: {out / 'material.yaml'}, void_ratio: 0.588}}\n"
        "initial: {cell_pressure: 200 kPa}\n"
        "stages: [{strain_rate: {rate: 0.05 %/min, until: {axial_strain: 6.5 %}}}]\n"
        "output: {max_strain_interval: 0.001 %}\n"
    )
    run = triaxlab.run(protocol)
    # The reading at the stage's start (zero strain) is not compared: the model jumps there from rest.
    keep = (data["axial_strain"] <= 0.0634) & (data["axial_strain"] > 0)
    assert next(t for t in report["tests"] if t["name"] == "CID-200kPa")["readings_at_discontinuity"] == 1
    model = np.interp(data["axial_strain"][keep], run["axial_strain"], run["deviatoric_stress"])
    rms = float(np.sqrt(np.mean((model - data["q"][keep]) ** 2))) / 1e3
    reported = next(t for t in report["tests"] if t["name"] == "CID-200kPa")["quantities"]["q"]["rms"]
    assert rms == pytest.approx(reported, rel=1e-3)


def test_existing_folder_refused_then_replaced(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    (out / "keep").write_text("x")
    fit_file = str(DOBRANY / "dobrany_fit.yaml")
    res = runner.invoke(app, ["fit", fit_file, "-o", str(out), "--starts", "2"])
    assert res.exit_code == 2 and "pass --overwrite" in res.output
    # A folder a fit did not write is never replaced, --overwrite or not: the user's file stays.
    res = runner.invoke(app, ["fit", fit_file, "-o", str(out), "--starts", "2", "--overwrite"])
    assert res.exit_code == 2 and "'keep', which a fit does not write" in res.output
    assert (out / "keep").read_text() == "x"
    (out / "keep").unlink()
    out.rmdir()
    res = runner.invoke(app, ["fit", fit_file, "-o", str(out), "--starts", "2", "--json"])
    assert res.exit_code == 0, res.output
    res = runner.invoke(app, ["fit", fit_file, "-o", str(out), "--starts", "2", "--overwrite", "--json"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.output)["name"] == "dobrany"
    assert sorted(p.name for p in out.iterdir()) == [".triaxlab-fit", "fit.json", "material.yaml"]
    assert [p.name for p in tmp_path.iterdir()] == ["o"]


def test_overwrite_never_deletes_the_fits_own_inputs(tmp_path):
    work = tmp_path / "thesis"
    shutil.copytree(DOBRANY, work)
    (work / "chapter1.tex").write_text("years of work")
    for target in (work, tmp_path):
        res = runner.invoke(app, ["fit", str(work / "dobrany_fit.yaml"), "-o", str(target), "--starts", "2", "--overwrite"])
        assert res.exit_code == 2, res.output
        assert "fit's own input" in res.output and "--overwrite would delete it" in res.output
    assert (work / "chapter1.tex").read_text() == "years of work"
    assert (work / "dobrany_fit.yaml").exists() and (work / "dobrany_CID_50kPa.csv").exists()


def test_sigint_leaves_no_output(tmp_path):
    fit_file = _problem(tmp_path, 3)
    out = tmp_path / "out"
    proc, terminal = start_on_terminal([sys.executable, "-m", "triaxlab.cli", "fit", str(fit_file), "-o", str(out), "--starts", "4096"])
    read_terminal(terminal, until="screening starts")  # the fit's progress: it is screening its starts
    proc.send_signal(signal.SIGINT)
    err = read_terminal(terminal)
    proc.communicate(timeout=60)
    os.close(terminal)
    assert proc.returncode == 130, err
    assert "was not written" in err and "Traceback" not in err
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_run_with_data_overlay(tmp_path):
    out = tmp_path / "r.h5"
    res = runner.invoke(app, ["run", str(SYNTHETIC / "rate_jumps.yaml"), "-o", str(out), "--plot", "--data", str(SYNTHETIC / "rate_jumps.csv"), "-q"])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "r_q_strain.png").exists()
    res = runner.invoke(app, ["run", str(SYNTHETIC / "rate_jumps.yaml"), "-o", str(tmp_path / "s.h5"), "--data", str(SYNTHETIC / "rate_jumps.csv")])
    assert res.exit_code == 2 and "add --plot" in res.output
    assert not (tmp_path / "s.h5").exists()


def test_workers_give_the_same_optimum(tmp_path):
    spec = load_fit(_problem(tmp_path, 11))
    one = fit(spec, starts=4)
    two = fit(spec, starts=4, workers=2)
    # Refined side by side, the starts are judged as in turn (a start ending next to an earlier optimum joins
    # it): the same optimum, not merely one within the optimiser's tolerance of it.
    for name in TRUTH:
        assert two.values[name] == pytest.approx(one.values[name], rel=1e-12)
    assert [s["refined"] for s in two.as_dict()["starts"]] == [s["refined"] for s in one.as_dict()["starts"]]


def _one_test_fit(folder: Path) -> Path:
    """A one-test fit of M and A0 to noise-free rate-jump data (a minute between readings)."""
    shutil.copy(SYNTHETIC / "synthetic_sand.yaml", folder / "synthetic_sand.yaml")
    shutil.copy(SYNTHETIC / "rate_jumps.yaml", folder / "rate_jumps.yaml")
    write_gdslab_csv(logger_readings(load_protocol(folder / "rate_jumps.yaml"), 60.0), folder / "rate_jumps.csv")
    (folder / "fit.yaml").write_text(
        "triaxlab_fit: 1\nmaterial: synthetic_sand.yaml\n"
        "parameters:\n  M: {bounds: [1.5, 2.9]}\n  A0: {bounds: [300, 5000], scale: log}\n"
        "tests:\n  - {protocol: rate_jumps.yaml, data: rate_jumps.csv}\n"
        "options: {starts: 4}\n"
    )
    return folder / "fit.yaml"


@pytest.mark.parametrize("compare", ["q_vs_time", "axial_strain_vs_time", "q_vs_axial_strain"])
def test_every_comparison_recovers_noise_free_data(tmp_path, compare):
    path = _one_test_fit(tmp_path)
    text = path.read_text().replace("data: rate_jumps.csv}", f"data: rate_jumps.csv, compare: {compare}}}")
    path.write_text(text)
    result = fit(path)
    if compare == "axial_strain_vs_time":
        # Strain control prescribes the strain: it carries no information on the parameters.
        assert not result.parameters["M"]["determined"] and not result.parameters["A0"]["determined"]
        assert any("M is not determined" in n for n in result.identifiability), result.identifiability
        return
    assert result.values["M"] == pytest.approx(2.267, rel=1e-4)
    assert result.values["A0"] == pytest.approx(1105.0, rel=1e-4)


def test_a_robust_loss_discounts_an_outlier(tmp_path):
    path = _one_test_fit(tmp_path)
    data = (tmp_path / "rate_jumps.csv").read_bytes().decode("latin-1").splitlines()
    fields = data[40].split(",")
    fields[3] = repr(float(fields[3]) * 3.0)  # one reading of q three times too large
    data[40] = ",".join(fields)
    (tmp_path / "rate_jumps.csv").write_bytes(("\r\n".join(data) + "\r\n").encode("latin-1"))
    plain = fit(path)
    path.write_text(path.read_text().replace("options: {starts: 4", "options: {starts: 4, loss: soft_l1"))
    robust = fit(path)
    err = lambda r: abs(r.values["A0"] / 1105.0 - 1)  # noqa: E731
    assert err(robust) < 0.2 * err(plain)


def test_trial_parameters_that_cannot_run_are_penalised_not_fatal(tmp_path):
    # Low M puts the q target out of reach: those trial runs stop early; the fit must still find the truth.
    path = _one_test_fit(tmp_path)
    proto = tmp_path / "rate_jumps.yaml"
    proto.write_text(proto.read_text().replace("until: {axial_strain: 8 %}", "until: {q: 300 kPa}"))
    readings = logger_readings(load_protocol(proto), 60.0)
    write_gdslab_csv(readings, tmp_path / "rate_jumps.csv")
    path.write_text(path.read_text().replace("M: {bounds: [1.5, 2.9]}", "M: {bounds: [1.0, 2.9]}"))
    result = fit(path)
    assert result.values["M"] == pytest.approx(2.267, rel=1e-3)


def test_semicolons_and_decimal_commas_read(tmp_path):
    path = tmp_path / "eu.csv"
    path.write_text("# Prüfung\nZeit (s);Axial Strain (%);Deviator Stress (kPa)\n0;0,0;0,0\n60;0,25;41,5\n120;0,5;60,25\n", encoding="utf-8")
    data = read_lab_data(path)
    np.testing.assert_allclose(data["axial_strain"], [0, 0.0025, 0.005])
    np.testing.assert_allclose(data["q"], [0, 41.5e3, 60.25e3])


def test_material_file_numbers_read_back_as_the_fitted_values():
    from triaxlab import units
    from triaxlab.calibration import material_mapping
    from triaxlab.materials import material_from_mapping
    from triaxlab.yamlsource import Document

    base = load_material_file_of("toyoura")
    rng = np.random.default_rng(3)
    for _ in range(200):
        # Values as an optimiser leaves them (numpy floats among them), in SI.
        m = base.with_values(
            d50=np.float64(10 ** rng.uniform(-5, -2)),
            p_ref=float(10 ** rng.uniform(3, 6)),
            gamma_r1=np.float64(10 ** rng.uniform(-4, -1)),
            M=np.float64(rng.uniform(1, 2)),
        )
        mapping = material_mapping(m)
        for key in ("d50", "p_ref", "gamma_r1"):
            assert isinstance(mapping[key], str) and "np." not in mapping[key]
        back = material_from_mapping({k: v for k, v in mapping.items() if k != "source"}, Document({}, "x.yaml"), ("material",))
        for key in ("d50", "p_ref", "gamma_r1", "M"):
            assert getattr(back, key) == pytest.approx(float(getattr(m, key)), rel=4e-16, abs=0)
    # The shortest number that reads back exactly: what a person would write.
    d50 = units.to_si("0.45 mm", units.LENGTH)
    assert material_mapping(base.with_values(d50=d50))["d50"] == "0.45 mm"


def load_material_file_of(name: str):
    from triaxlab.materials import load_material_file
    from triaxlab.resources import shipped_dir

    return load_material_file(shipped_dir("materials") / f"{name}.yaml")


def test_summary_gives_every_figure_of_a_parameter_its_unit():
    from triaxlab.calibration.report import FitResult

    class Stub:
        name, tests, parameters, forward_runs, wall_time_s, cross_validation, identifiability, posterior, total_time_s = "s", [], {}, 1, 0.1, [], [], None, 0.0

    stub = Stub()
    shared = {"determined": True, "bounded": "both", "ci95_method": "linearised"}
    stub.parameters = {
        "gamma_r1": {"value": 0.2363, "stderr": 0.0449, "ci95": [0.1623, 0.3441], "at_bound": False} | shared,
        "M": {"value": 1.98, "stderr": 0.004, "ci95": [1.975, 1.99], "at_bound": True} | shared,
        "d50": {"value": 4.5e-4, "stderr": None, "ci95": [1e-4, 1e-3], "at_bound": False, "determined": False, "bounded": "neither", "ci95_method": "profile"},
    }
    lines = FitResult.summary_lines(stub)
    assert "  gamma_r1   = 23.63 % +/- 4.49 %, 95 % interval [16.23 %, 34.41 %]" in lines
    assert "  M          = 1.98 +/- 0.004, 95 % interval [1.975, 1.99]  (at a bound)" in lines
    assert "  d50        = 0.45 mm: NOT DETERMINED by these tests (any value in [0.1 mm, 1 mm] fits within the noise)" in lines


def test_lab_data_is_read_in_bounded_memory(tmp_path):
    # Python's own allocations, measured the same on every machine: the rows are never held as lists of
    # fields (that took 23x the file's size), so a file at the size limit fits a small machine.
    import tracemalloc

    n = 100_000
    t = np.arange(n, dtype=float)
    path = tmp_path / "big.csv"
    with open(path, "w") as fh:
        fh.write("Time (s),Axial Strain (%),Deviator Stress (kPa)\n")
        np.savetxt(fh, np.column_stack([t, t * 1e-6, 50 + t * 1e-3]), delimiter=",", fmt="%.10g")
    tracemalloc.start()
    try:
        data = read_lab_data(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert data.size == n and data["q"][-1] == pytest.approx((50 + (n - 1) * 1e-3) * 1e3)
    assert peak < 12 * path.stat().st_size, peak / path.stat().st_size
