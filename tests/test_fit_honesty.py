"""A fit that says exactly what the tests determine: undetermined parameters, data against its protocol,
readings at the model's jumps, systematic misfit, an assumed rate, and the Bayesian route."""

import json
import math
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from triaxlab.calibration import fit, load_fit
from triaxlab.calibration.diagnostics import friction_angle, runs_test
from triaxlab.calibration.output import report_json
from triaxlab.calibration.synthetic import add_noise, logger_readings, write_gdslab_csv
from triaxlab.cli import app
from triaxlab.errors import InputError
from triaxlab.protocol import load_protocol

ROOT = Path(__file__).resolve().parents[1]
SYNTHETIC = ROOT / "examples" / "synthetic"
DOBRANY = ROOT / "examples" / "dobrany"
runner = CliRunner()
TRUTH = {"M": 2.267, "A0": 1105.0, "gamma_r1": 0.002, "I0": 1.2649e-8, "mu1": 1.40}

SLOW = """triaxlab: 1
name: slow
material: MATERIAL
path: drained
initial: {cell_pressure: 80 kPa}
stages:
  - strain_rate: {rate: 0.05 %/min, until: {axial_strain: 5 %}}
"""


def _slow_problem(folder: Path, parameters: str, options: str = "{starts: 8}", slower: float = 1.0) -> Path:
    """One slow monotonic test at 80 kPa (0.05 %/min to 5 %, or `slower` times slower) of a sand whose mu1 is 1.40."""
    sand = (SYNTHETIC / "synthetic_sand.yaml").read_text().replace("mu1: 1.235", "mu1: 1.40")
    (folder / "sand.yaml").write_text(sand)
    # The protocol names a placeholder material: the fit's replaces it in any case.
    text = SLOW.replace("0.05 %/min", f"{0.05 / slower:g} %/min")
    (folder / "slow.yaml").write_text(text)
    truth_protocol = folder / "truth.yaml"
    truth_protocol.write_text(text.replace("MATERIAL", "sand.yaml"))
    readings = add_noise(logger_readings(load_protocol(truth_protocol), 30.0 * slower), np.random.default_rng(3))
    write_gdslab_csv(readings, folder / "slow.csv")
    (folder / "fit.yaml").write_text(
        f"triaxlab_fit: 1\nmaterial: sand.yaml\nparameters:\n{parameters}"
        "tests:\n  - {name: slow, protocol: slow.yaml, data: slow.csv}\n"
        f"options: {options}\n"
    )
    return folder / "fit.yaml"


FIVE = (
    "  M: {bounds: [1.5, 2.9]}\n  A0: {bounds: [300, 5000], scale: log}\n  gamma_r1: {bounds: [0.02 %, 2 %], scale: log}\n"
    "  I0: {bounds: [1e-10, 1e-6], scale: log}\n  mu1: {bounds: [1.2, 2.8]}\n"
)


def test_a_parameter_the_tests_cannot_determine_gets_no_narrow_interval(tmp_path):
    result = fit(_slow_problem(tmp_path, FIVE))
    mu1 = result.parameters["mu1"]
    assert mu1["determined"] is False and mu1["stderr"] is None
    assert mu1["ci95"] == pytest.approx([1.2, 2.8])  # its whole bounds: nothing narrower is supported
    for name in ("M", "A0", "gamma_r1", "I0"):
        p = result.parameters[name]
        assert p["determined"], name
        assert p["ci95"][0] <= TRUTH[name] <= p["ci95"][1], (name, p)
        assert p["bounds"][0] <= p["ci95"][0] and p["ci95"][1] <= p["bounds"][1]
    report = json.loads(report_json(result))
    matrix = report["correlation"]["matrix"]
    names = report["correlation"]["parameters"]
    k = names.index("mu1")
    assert all(matrix[k][j] is None for j in range(len(names)) if j != k)
    assert all(-1 <= x <= 1 for row in matrix for x in row if x is not None)
    note = next(n for n in result.identifiability if n.startswith("mu1 is not determined"))
    assert "would determine it" in note
    assert any("method: saltelli" in n and "mu1" in n for n in result.identifiability)  # how to plan the test
    assert any("NOT DETERMINED" in line and "mu1" in line for line in result.summary_lines())


def test_d50_and_I0_are_never_suggested_for_each_other(tmp_path):
    shutil.copy(SYNTHETIC / "synthetic_sand.yaml", tmp_path / "synthetic_sand.yaml")
    shutil.copy(SYNTHETIC / "rate_jumps.yaml", tmp_path / "rate_jumps.yaml")
    readings = add_noise(logger_readings(load_protocol(tmp_path / "rate_jumps.yaml"), 60.0), np.random.default_rng(3))
    write_gdslab_csv(readings, tmp_path / "rate_jumps.csv")
    (tmp_path / "fit.yaml").write_text(
        "triaxlab_fit: 1\nmaterial: synthetic_sand.yaml\nparameters:\n  M: {bounds: [1.5, 2.9]}\n  A0: {bounds: [300, 5000], scale: log}\n"
        "  I0: {bounds: [1e-10, 1e-6], scale: log}\n  d50: {bounds: [0.05 mm, 2 mm], scale: log}\n"
        "tests:\n  - {protocol: rate_jumps.yaml, data: rate_jumps.csv}\noptions: {starts: 4}\n"
    )
    result = fit(tmp_path / "fit.yaml")
    notes = " ".join(result.identifiability)
    assert "trade off" in notes and "d50" in notes and "I0" in notes
    undetermined = [n for n, p in result.parameters.items() if not p["determined"]]
    assert undetermined and set(undetermined) <= {"d50", "I0"}
    for name in undetermined:
        other = ({"d50", "I0"} - {name}).pop()
        note = next(n for n in result.identifiability if n.startswith(f"{name} is"))
        assert f"separates it from {other}" in note and "would determine it" not in note


def test_a_single_tests_weight_does_not_move_the_optimum(tmp_path):
    path = _slow_problem(tmp_path, "  M: {bounds: [1.5, 2.9]}\n  A0: {bounds: [300, 5000], scale: log}\n", "{starts: 4}")
    one = fit(path)
    path.write_text(path.read_text().replace("data: slow.csv}", "data: slow.csv, weight: 1000}"))
    heavy = fit(path)
    for name in ("M", "A0"):
        assert heavy.values[name] == pytest.approx(one.values[name], rel=1e-9)
        assert heavy.parameters[name]["ci95"] == pytest.approx(one.parameters[name]["ci95"], rel=1e-6)


# --- data against its protocol ---------------------------------------------------------------------


def _fit_error(path: Path) -> str:
    res = runner.invoke(app, ["fit", str(path), "-o", str(path.parent / "out")])
    assert res.exit_code == 2, res.output
    assert "Traceback" not in res.output and not (path.parent / "out").exists()
    return res.output


def test_data_from_another_cell_pressure_is_refused(tmp_path):
    for name in ("dobrany_fit.yaml", "dobrany_start.yaml", "dobrany_CID_50kPa.yaml", "dobrany_CID_50kPa.csv", "dobrany_CID_200kPa.csv"):
        shutil.copy(DOBRANY / name, tmp_path / name)
    path = tmp_path / "dobrany_fit.yaml"
    path.write_text((DOBRANY / "dobrany_fit.yaml").read_text().replace("protocol: dobrany_CID_200kPa.yaml", "protocol: dobrany_CID_50kPa.yaml"))
    out = _fit_error(path)
    assert "dobrany_CID_200kPa.csv" in out and "sigrad' [kPa]" in out and "200 kPa" in out and "50 kPa" in out
    # The user can allow what they know to be so.
    path.write_text(path.read_text().replace("options: {", "options: {data_tolerance: 400 %, "))
    load_fit(path)


def test_a_strain_column_100x_off_its_unit_is_refused(tmp_path):
    path = _slow_problem(tmp_path, "  M: {bounds: [1.5, 2.9]}\n")
    csv = tmp_path / "slow.csv"
    csv.write_bytes(csv.read_bytes().replace(b"Axial Strain (%)", b"Axial Strain (-)"))
    out = _fit_error(path)
    assert "x100 too large" in out and "Axial Strain (-)" in out  # fractions read as 5.0 = 500 %


def test_a_rate_that_is_not_the_protocols_is_refused(tmp_path):
    path = _slow_problem(tmp_path, "  M: {bounds: [1.5, 2.9]}\n")
    (tmp_path / "slow.yaml").write_text(SLOW.replace("0.05 %/min", "0.1 %/min"))
    out = _fit_error(path)
    assert "0.05 %/min" in out and "0.1 %/min" in out and "Time since start of test (s)" in out


def test_more_logged_stages_than_the_protocol_has_is_refused(tmp_path):
    path = _slow_problem(tmp_path, "  M: {bounds: [1.5, 2.9]}\n")
    csv = tmp_path / "slow.csv"
    lines = csv.read_bytes().decode("latin-1").split("\r\n")
    half = len(lines) // 2
    lines = lines[:half] + [ln.replace("1,", "2,", 1) if ln[:2] == "1," else ln for ln in lines[half:]]
    csv.write_bytes("\r\n".join(lines).encode("latin-1"))
    out = _fit_error(path)
    assert "numbers 2 stages" in out and "has 1" in out


# --- readings, misfit, plausibility ------------------------------------------------------------------


def test_readings_at_a_jump_of_the_model_are_not_compared(tmp_path):
    # Noise-free rate jumps: the logger's readings at t = 0 and at each change of rate lie on one side of
    # the model's jump; compared, they biased I0 (by 4.9 % with the reading at t = 0).
    shutil.copy(SYNTHETIC / "synthetic_sand.yaml", tmp_path / "synthetic_sand.yaml")
    shutil.copy(SYNTHETIC / "rate_jumps.yaml", tmp_path / "rate_jumps.yaml")
    write_gdslab_csv(logger_readings(load_protocol(tmp_path / "rate_jumps.yaml"), 30.0), tmp_path / "rate_jumps.csv")
    (tmp_path / "fit.yaml").write_text(
        "triaxlab_fit: 1\nmaterial: synthetic_sand.yaml\nparameters:\n  I0: {bounds: [1e-10, 1e-6], scale: log}\n"
        "tests:\n  - {protocol: rate_jumps.yaml, data: rate_jumps.csv}\noptions: {starts: 4}\n"
    )
    result = fit(tmp_path / "fit.yaml")
    assert result.tests[0].at_discontinuity >= 1  # t = 0 at least; a change of rate where a reading falls on it
    assert result.values["I0"] == pytest.approx(TRUTH["I0"], rel=1e-4)


def test_runs_test_tells_noise_from_a_missed_shape():
    rng = np.random.default_rng(0)
    noise = runs_test(rng.standard_normal(400))
    assert not noise["systematic"] and abs(noise["runs_z"]) < 3
    assert noise["runs_expected"] == pytest.approx(201, abs=15)  # 2 n1 n2 / n + 1 with n1 ~ n2 ~ 200
    shape = runs_test(np.sin(np.linspace(0, 6 * np.pi, 400)) + 0.01 * rng.standard_normal(400))
    assert shape["systematic"] and shape["runs"] < 20
    assert friction_angle(1.2) == pytest.approx(30.0, abs=0.01)  # M = 6 sin 30 / (3 - sin 30)


def test_dobrany_says_its_residuals_are_systematic_and_how_much_the_assumed_rate_matters():
    spec = load_fit(DOBRANY / "dobrany_fit.yaml")
    from dataclasses import replace

    result = fit(replace(spec, options=replace(spec.options, cross_validate=False, starts=8)))
    notes = " ".join(result.identifiability)
    assert "residuals of test CID-50kPa are systematic" in notes and "understate the uncertainty" in notes
    shifts = result.assumed_rate
    assert set(shifts["factors"]) == {"10", "0.1"} and shifts["tests"] == ["CID-50kPa", "CID-200kPa"]
    a0 = result.parameters["A0"]
    at_10 = shifts["factors"]["10"]["A0"]["value"]
    assert not a0["ci95"][0] <= at_10 <= a0["ci95"][1]  # at 10x the rate A0 leaves its own interval
    assert "rate_independent" in notes and "no time column" in notes


# --- the Bayesian route -------------------------------------------------------------------------------


def test_posterior_covers_the_truth_and_spans_the_prior_of_an_undetermined_parameter(tmp_path):
    params = "  M: {bounds: [1.5, 2.9]}\n  A0: {bounds: [300, 5000], scale: log}\n  mu1: {bounds: [1.2, 2.8]}\n"
    # 100x slower than the others: the viscous part is a few 1e-5 of q, far below the noise, so nothing
    # in the data constrains mu1.
    path = _slow_problem(tmp_path, params, "{starts: 4, steps: 300, walkers: 12}", slower=100.0)
    out = tmp_path / "out"
    from triaxlab import kernels

    chosen_before = kernels.chosen()
    res = runner.invoke(app, ["fit", str(path), "-o", str(out), "--sample", "--plot"])
    assert res.exit_code == 0, res.output
    report = json.loads((out / "fit.json").read_text())
    # The sampler's forward runs take the compiled kernels where numba is installed and no choice was made.
    expected = kernels.in_use() if chosen_before else ("compiled" if kernels.available() else "numpy")
    assert report["posterior"]["kernels"] == expected
    assert kernels.chosen() == chosen_before  # for the sampling only
    post = report["posterior"]["parameters"]
    for name in ("M", "A0"):
        low, high = post[name]["ci95"]
        assert low <= TRUTH[name] <= high, (name, post[name])
        assert not post[name]["spans_prior"]
    assert post["mu1"]["spans_prior"]  # not a spike: the data say nothing of mu1
    assert math.isfinite(post["M"]["ess"]) and post["M"]["ess"] > 10
    assert "R-hat" in res.output and "95 % credible" in res.output
    with h5py.File(out / "posterior.h5") as f:
        assert f["chain"].shape == (300, 12, 3)
        assert list(f["chain"].attrs["parameters"]) == ["M", "A0", "mu1"]
        chain = f["chain"][...]
    assert np.all((chain[..., 0] >= 1.5) & (chain[..., 0] <= 2.9))  # the prior's support
    assert (out / "posterior_corner.png").read_bytes()[:4] == b"\x89PNG"
    assert (out / "posterior_slow.png").exists()


def test_the_walkers_on_two_processes_give_the_same_chain(tmp_path):
    from triaxlab.calibration.objective import Objective
    from triaxlab.calibration.posterior import sample

    spec = load_fit(_slow_problem(tmp_path, "  M: {bounds: [1.5, 2.9]}\n  A0: {bounds: [300, 5000], scale: log}\n", "{starts: 2}"))
    z = np.array([p.to_unit(v) for p, v in zip(spec.parameters, fit(spec).values.values())])
    alone = Objective(spec)
    one = sample(alone, z, [], steps=12, walkers=8)
    spread = Objective(spec)
    two = sample(spread, z, [], steps=12, walkers=8, workers=2)
    # Each walker's value depends on its own parameters only (a batch case is the same bits as alone), so
    # splitting the walkers over processes changes nothing; the workers' runs are counted.
    np.testing.assert_array_equal(one.log_prob, two.log_prob)
    np.testing.assert_array_equal(one.chain, two.chain)
    assert two.forward_runs == one.forward_runs > 12 * 8
    assert (one.as_dict()["processes"], two.as_dict()["processes"]) == (1, 2)  # fit.json says where it ran
    assert spread.forward_runs == alone.forward_runs


def test_given_noise_is_read_with_its_unit(tmp_path):
    path = _slow_problem(tmp_path, "  M: {bounds: [1.5, 2.9]}\n", "{starts: 2, noise: {q: 2 kPa, axial_strain: 0.01 %}}")
    spec = load_fit(path)
    assert dict(spec.options.noise) == {"q": 2000.0, "axial_strain": pytest.approx(1e-4)}
    path.write_text(path.read_text().replace("2 kPa", "-2 kPa"))
    with pytest.raises(InputError, match="must be positive"):
        load_fit(path)


def test_data_past_the_protocols_last_strain_target_is_refused(tmp_path):
    path = _slow_problem(tmp_path, "  M: {bounds: [1.5, 2.9]}\n")
    (tmp_path / "slow.yaml").write_text(SLOW.replace("until: {axial_strain: 5 %}", "until: {axial_strain: 2 %}"))
    out = _fit_error(path)
    assert "past the protocol's last target 2 %" in out and "window" in out
