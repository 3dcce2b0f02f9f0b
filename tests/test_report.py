"""Results for a report: help on every option, exports that round-trip, labels, pictures checked by their content."""

import csv

import click
import numpy as np
import pytest
import typer
from typer.testing import CliRunner

import triaxlab
from triaxlab.cli import app

runner = CliRunner()
GOOD = "triaxlab: 1\nmaterial: miho\ninitial: {cell_pressure: 50 kPa}\nstages:\n"


def test_every_option_has_help_and_there_is_a_version():
    missing = []

    def walk(cmd, path):
        for p in cmd.params:
            if isinstance(p, click.Option) and not p.help:
                missing.append((path, p.opts))
        if isinstance(cmd, click.Group):
            for name, sub in cmd.commands.items():
                walk(sub, path + " " + name)

    walk(typer.main.get_command(app), "triaxlab")
    assert missing == []
    res = runner.invoke(app, ["--version"])
    assert res.exit_code == 0 and res.output.strip() == f"triaxlab {triaxlab.__version__}"


def test_stage_labels_and_hold_spellings():
    text = GOOD + (
        "  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 0.5 %}, label: shear to 0.5 %}\n"
        "  - creep: {hold: current, duration: 10 min, label: hold}\n"
        "  - creep: {duration: 10 min}\n"
    )
    r = triaxlab.run(text)
    assert [s.label for s in r.stages] == ["shear to 0.5 %", "hold", ""]
    assert [s.origin for s in r.stages] == ["stages[0]", "stages[1]", "stages[2]"]
    assert r.stages[1].q_end == pytest.approx(r.stages[0].q_end) == pytest.approx(r.stages[2].q_end)
    assert "label: shear to 0.5 %" in "\n".join(r.summary_lines())
    from triaxlab.errors import InputError

    with pytest.raises(InputError, match="hold takes one value, 'current'"):
        triaxlab.run(GOOD + "  - creep: {hold: now, duration: 10 min}\n")
    with pytest.raises(InputError, match="got dq and hold"):
        triaxlab.run(GOOD + "  - creep: {dq: 1 kPa, hold: current, duration: 10 min}\n")


def test_labels_survive_the_file(tmp_path):
    r = triaxlab.run(GOOD + "  - creep: {dq: 5 kPa, duration: 1 min, label: first step}\n")
    back = triaxlab.Result.read_hdf5(r.write_hdf5(tmp_path / "r.h5"))
    assert back.stages[0].label == "first step" and back.stages[0].origin == "stages[0]"
    import h5py

    with h5py.File(tmp_path / "r.h5") as f:
        # One name, one meaning: the user's text is `label`, where it came from `origin`.
        assert f["stages/label"][0].decode() == "first step" and f["stages/origin"][0].decode() == "stages[0]"


def test_csv_export_round_trips_through_the_lab_data_reader(tmp_path):
    from triaxlab.labdata import read_lab_data

    r = triaxlab.run(GOOD + "  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 0.5 %}, label: shear}\n  - creep: {dq: 5 kPa, duration: 10 min}\n")
    path = tmp_path / "r.h5"
    r.write_hdf5(path)
    res = runner.invoke(app, ["export", str(path), "--units", "lab"])
    assert res.exit_code == 0, res.output
    data = read_lab_data(tmp_path / "r.csv")
    np.testing.assert_allclose(data["q"], r["deviatoric_stress"], rtol=1e-12)
    np.testing.assert_allclose(data["axial_strain"], r["axial_strain"], rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(data["time"], r["time"])
    with open(tmp_path / "r.csv", newline="") as fh:
        rows = list(csv.reader(line for line in fh if not line.startswith("#")))
    assert rows[0][:3] == ["stage", "stage kind", "stage label"] and rows[1][2] == "shear"
    res = runner.invoke(app, ["export", str(path)])
    assert res.exit_code == 2 and "exists already" in res.output


def test_xarray_and_dataframe_views():
    r = triaxlab.run(GOOD + "  - creep: {dq: 5 kPa, duration: 10 min, label: step}\n")
    ds = r.to_xarray()
    assert ds["deviatoric_stress"].dims == ("sample",) and ds["deviatoric_stress"].attrs["units"] == "Pa"
    np.testing.assert_array_equal(ds["time"].values, r["time"])
    df = r.to_dataframe(units="lab")
    assert "deviatoric_stress [kPa]" in df.columns and set(df["stage label"]) == {"step"}
    np.testing.assert_allclose(df["axial_strain [%]"].to_numpy(), r["axial_strain"] * 100)


def test_long_results_are_compressed_and_read_back_exactly(tmp_path):
    import h5py

    r = triaxlab.run(GOOD.replace("stages:", "output: {max_interval: 0.2 s}\nstages:") + "  - creep: {dq: 5 kPa, duration: 1 h}\n")
    assert r["time"].size > 8192
    path = r.write_hdf5(tmp_path / "r.h5")
    with h5py.File(path) as f:
        assert f["deviatoric_stress"].compression == "gzip" and f["deviatoric_stress"].chunks == (8192,)
    back = triaxlab.Result.read_hdf5(path)
    np.testing.assert_array_equal(back["axial_strain"], r["axial_strain"])


def _lines_at(ax):
    return [line for line in ax.get_lines() if line.get_linestyle() == ":"]


def test_report_pictures_by_their_content(tmp_path):
    from triaxlab.labdata import read_lab_data
    from triaxlab.plot import report_figures

    text = GOOD + (
        "  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 0.5 %}}\n"
        "  - creep: {dq: 5 kPa, duration: 24 h, label: long creep}\n"
        "  - relaxation: {duration: 1 h}\n"
        "  - strain_rate: {rate: -0.0625 %/min, until: {q: 20 kPa}}\n"
    )
    r = triaxlab.run(text)
    csv_path = tmp_path / "m.csv"
    csv_path.write_text("Time since start of test (s),Axial Strain (%),Deviator Stress (kPa)\n0,0,0\n3600,0.2,40\n7200,0.4,60\n")
    figs = report_figures(r, data=read_lab_data(csv_path))
    assert set(figs) == {"q_strain", "stress_path", "stress_ratio", "friction_angle", "strain_time", "q_time", "rate_time", "creep"}
    ax = figs["strain_time"].axes[0]
    assert len(_lines_at(ax)) == 3  # a boundary at each of the three stage changes
    labels = [t.get_text() for t in ax.texts]
    assert any("long creep" in t for t in labels) and any("relaxation" in t for t in labels)
    assert ax.get_xlabel() == "time t (h)"  # a 26 h test in hours
    assert figs["q_strain"].axes[0].get_ylabel() == "deviatoric stress q (kPa)"
    assert figs["q_strain"].axes[0].get_xlabel() == "axial strain εa (%)"
    assert "σ3 = 50 kPa" in figs["q_strain"].axes[0].get_title()
    measured = [line for line in figs["q_strain"].axes[0].get_lines() if "measured" in str(line.get_label())]
    assert len(measured) == 1 and len(measured[0].get_xdata()) == 3
    rates = figs["rate_time"].axes[0]
    # The rate's size on a log scale, unloading drawn apart from loading.
    assert rates.get_yscale() == "log" and {"loading", "unloading"} <= {line.get_label() for line in rates.get_lines()}
    assert figs["creep"].axes[0].get_xscale() == "log"
    si = report_figures(r, units="si")
    assert si["q_strain"].axes[0].get_ylabel() == "deviatoric stress q (Pa)"


def test_pictures_in_vector_formats_and_a_style(tmp_path):
    style = tmp_path / "mine.mplstyle"
    style.write_text("axes.facecolor: 0.9\n")
    path = tmp_path / "p.yaml"
    path.write_text(GOOD + "  - creep: {dq: 5 kPa, duration: 1 min}\n")
    res = runner.invoke(app, ["run", str(path), "-o", str(tmp_path / "p.h5"), "--plot", "--format", "svg", "--style", str(style)])
    assert res.exit_code == 0, res.output
    svg = (tmp_path / "p_q_strain.svg").read_text()
    assert svg.lstrip().startswith("<?xml") and "#e6e6e6" in svg  # the style's face colour
    res = runner.invoke(app, ["run", str(path), "-o", str(tmp_path / "x.h5"), "--plot", "--format", "gif"])
    assert res.exit_code == 2 and "png, pdf or svg" in res.output


def test_study_pictures_speak_user_units_and_show_failures(tmp_path):
    from triaxlab.study_plot import study_figure

    (tmp_path / "base.yaml").write_text(GOOD + "  - creep: {q: 10 kPa, duration: 300 s}\n")
    (tmp_path / "study.yaml").write_text(
        "triaxlab_study: 1\nname: s\nprotocol: base.yaml\nvary:\n  initial.cell_pressure: [5 kPa, -5 kPa, 50 kPa, 500 kPa]\n"
    )
    res = runner.invoke(app, ["sweep", str(tmp_path / "study.yaml"), "-o", str(tmp_path / "r"), "-q"])
    assert res.exit_code == 4
    ax = study_figure(tmp_path / "r" / "index.csv").axes[0]
    assert ax.get_xlabel() == "cell pressure σ3 (kPa)" and ax.get_ylabel() == "axial strain end (%)"
    assert ax.get_title() == "axial strain end against cell pressure σ3: 4 cases, 3 ok, 1 failed"
    marked = [line for line in ax.get_lines() if str(line.get_label()).startswith("not ok")]
    assert len(marked) == 1 and len(marked[0].get_xdata()) == 1
    assert ax.get_xscale() == "linear"  # 5, 50, 500 with a negative: not a log axis


def test_specimen_rates_in_mm_per_min_and_forces():
    text = (
        "triaxlab: 1\nmaterial: miho\ninitial: {cell_pressure: 50 kPa}\nspecimen: {height: 100 mm, diameter: 50 mm}\nstages:\n"
        "  - strain_rate: {rate: 0.1 mm/min, until: {axial_strain: 1 %}}\n"
    )
    r = triaxlab.run(text)
    reference = triaxlab.run(text.replace("0.1 mm/min", "0.1 %/min").replace("specimen: {height: 100 mm, diameter: 50 mm}\n", ""))
    np.testing.assert_allclose(r["deviatoric_stress"], reference["deviatoric_stress"], rtol=1e-12)  # 0.1 mm/min on 100 mm is 0.1 %/min
    np.testing.assert_allclose(r["axial_displacement"], r["axial_strain"] * 0.1)
    area = np.pi * 0.05**2 / 4 / (1 - r["axial_strain"][-1])
    assert r["deviator_force"][-1] == pytest.approx(r["deviatoric_stress"][-1] * area)
    assert r["axial_force"][-1] == pytest.approx((r["deviatoric_stress"][-1] + 50e3) * area)
    from triaxlab.errors import InputError

    with pytest.raises(InputError, match="needs the specimen's height"):
        triaxlab.run(text.replace("specimen: {height: 100 mm, diameter: 50 mm}\n", ""))


def test_consolidation_changes_the_pressure_the_shear_starts_from():
    text = (
        "triaxlab: 1\nmaterial: miho\ninitial: {cell_pressure: 20 kPa}\nstages:\n"
        "  - consolidate: {to: 100 kPa, duration: 1 h, label: consolidation}\n"
        "  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 1 %}}\n"
    )
    r = triaxlab.run(text)
    direct = triaxlab.run(GOOD.replace("50 kPa", "100 kPa") + "  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 1 %}}\n")
    cons = r["stage"] == 0
    assert r["mean_effective_stress"][cons][0] == pytest.approx(20e3) and r["mean_effective_stress"][cons][-1] == pytest.approx(100e3)
    assert np.all(r["deviatoric_stress"][cons] == 0) and np.all(r["axial_strain"][cons] == 0)
    shear = r["stage"] == 1
    same = direct["stage"] == 0
    same[0] = False  # the direct run's isotropic start is the consolidation's last sample here
    np.testing.assert_allclose(r["deviatoric_stress"][shear], direct["deviatoric_stress"][same], rtol=1e-12)
    np.testing.assert_allclose(r["time"][shear] - 3600.0, direct["time"][same])
    from triaxlab.errors import InputError

    with pytest.raises(InputError, match="comes before any shearing"):
        triaxlab.run(GOOD + "  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 1 %}}\n  - consolidate: {to: 100 kPa}\n")


def test_study_index_export_in_lab_units(tmp_path):
    (tmp_path / "base.yaml").write_text(GOOD + "  - creep: {q: 10 kPa, duration: 300 s}\n")
    (tmp_path / "study.yaml").write_text("triaxlab_study: 1\nname: s\nprotocol: base.yaml\nvary:\n  initial.cell_pressure: {log: [5 kPa, 500 kPa], num: 3}\n")
    assert runner.invoke(app, ["sweep", str(tmp_path / "study.yaml"), "-o", str(tmp_path / "r"), "-q"]).exit_code == 0
    res = runner.invoke(app, ["export", str(tmp_path / "r" / "index.csv")])
    assert res.exit_code == 0, res.output
    with open(tmp_path / "r" / "index_lab.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [float(r["initial.cell_pressure [kPa]"]) for r in rows] == [5.0, 50.0, 500.0]
    with open(tmp_path / "r" / "index.csv", newline="") as fh:
        si = list(csv.DictReader(fh))
    assert float(rows[1]["axial_strain_end [%]"]) == pytest.approx(100 * float(si[1]["axial_strain_end"]))
