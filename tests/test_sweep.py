"""Studies: expansion, the index, process pool and Dask giving the same answer, resume after a kill."""

import os
import re
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from triaxlab.cli import app
from triaxlab.study import load_study

from helpers import rows, write_study as write_study_in

BASE = """\
triaxlab: 1
material: yurakucho
initial: {cell_pressure: 10 kPa}
stages:
  - creep: {q: 10 kPa, duration: 300 s}
  - creep: {dq: 5 kPa, until: {strain_rate_below: 1e-8 1/s}, duration: 1 h}
"""


def write_study(tmp_path, vary: str, extra: str = "", base: str = BASE):
    return write_study_in(tmp_path, vary, base, extra)


def test_expansion_product_zip_and_ranges(tmp_path):
    study = load_study(write_study(tmp_path, """\
        initial.cell_pressure: {log: [1 kPa, 100 kPa], num: 3}
        zip:
          material: [miho, toyoura]
          material.I0: [1e-7, 1e-8]
    """))
    cases = list(study.cases())
    assert len(cases) == study.size == 6
    assert [round(dict(c.values)["initial.cell_pressure"]) for c in cases[::2]] == [1000, 10000, 100000]
    assert dict(cases[1].values)["material"] == "toyoura" and dict(cases[1].values)["material.I0"] == 1e-8


def test_sobol_and_latin_hypercube_samples(tmp_path):
    for method in ("sobol", "latin_hypercube"):
        study = load_study(write_study(tmp_path, """\
            initial.cell_pressure: {log: [1 kPa, 100 kPa]}
            material.mu1: {linear: [1.3, 1.5]}
        """, extra=f"sample: {{method: {method}, n: 16, seed: 3}}\n"))
        values = [dict(c.values) for c in study.cases()]
        assert len(values) == 16
        assert all(1e3 <= v["initial.cell_pressure"] <= 1e5 and 1.3 <= v["material.mu1"] <= 1.5 for v in values)
        assert values == [dict(c.values) for c in study.cases()]  # seeded: reproducible


SMALL = """\
    initial.cell_pressure: [5 kPa, 10 kPa, 20 kPa]
    material.I0: [4e-7, 4e-8]
"""


def run_sweep(tmp_path, name, *args, code=0):
    out = tmp_path / name
    res = CliRunner().invoke(app, ["sweep", str(tmp_path / "study.yaml"), "-o", str(out), "--quiet", *args])
    assert res.exit_code == code, res.output
    return out


def test_serial_pool_and_dask_give_the_same_index(tmp_path):
    pytest.importorskip("distributed")
    write_study(tmp_path, SMALL)
    serial = rows(run_sweep(tmp_path, "serial") / "index.csv")
    pool = rows(run_sweep(tmp_path, "pool", "--workers", "2") / "index.csv")
    dask = rows(run_sweep(tmp_path, "dask", "--workers", "2", "--scheduler", "local") / "index.csv")
    assert len(serial) == 6
    assert serial == pool == dask
    assert all(r["status"] == "ok" for r in serial)
    assert len({r["id"] for r in serial}) == 6
    for r in serial:
        assert r["file"].startswith("shards/shard") and (tmp_path / "serial" / r["file"]).exists()
        assert float(r["time_to_quasi_static_1"]) > 0
        assert float(r["q_end_1"]) == pytest.approx(15e3)


def test_index_h5_and_outputs(tmp_path):
    write_study(tmp_path, SMALL)
    out = run_sweep(tmp_path, "r")
    with h5py.File(out / "index.h5") as f:
        assert f["case"].shape == (6,)
        assert list(f["status"].asstr()[()]) == ["ok"] * 6
        assert f["axial_strain_end"][()].min() > 0


def test_a_failing_case_is_recorded_and_the_rest_finish(tmp_path):
    write_study(tmp_path, "initial.cell_pressure: [5 kPa, -5 kPa, 20 kPa]\n")
    out = run_sweep(tmp_path, "r", code=4)
    r = rows(out / "index.csv")
    assert [x["status"] for x in r] == ["ok", "failed", "ok"]
    assert "must be positive" in r[1]["message"]


def test_existing_study_folder_needs_resume(tmp_path):
    write_study(tmp_path, SMALL)
    run_sweep(tmp_path, "r")
    res = CliRunner().invoke(app, ["sweep", str(tmp_path / "study.yaml"), "-o", str(tmp_path / "r")])
    assert res.exit_code == 2 and "--resume" in res.output


@pytest.mark.parametrize(
    "text,fragment",
    [
        ("triaxlab_study: 2\nprotocol: base.yaml\nvary: {a: [1]}\n", "starts with 'triaxlab_study: 1'"),
        ("triaxlab_study: 1\nprotocol: base.yaml\nvarry: {a: [1]}\n", "did you mean 'vary'"),
        ("triaxlab_study: 1\nprotocol: nowhere.yaml\nvary: {a: [1]}\n", "not found"),
        ("triaxlab_study: 1\nprotocol: base.yaml\nvary: {material.I0: {log: [1e-8]}}\n", "takes two end points"),
        ("triaxlab_study: 1\nprotocol: base.yaml\nvary: {zip: {material.I0: [1, 2], material.mu1: [1]}}\n", "equal lengths"),
        ("triaxlab_study: 1\nprotocol: base.yaml\nvary: {material.I0: [1e-8]}\nsample: {method: halton, n: 3}\n", "sobol, latin_hypercube or saltelli"),
    ],
)
def test_malformed_study(tmp_path, text, fragment):
    (tmp_path / "base.yaml").write_text(BASE)
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    res = CliRunner().invoke(app, ["sweep", str(path), "-o", str(tmp_path / "out")])
    assert res.exit_code == 2, res.output
    assert fragment in res.output
    assert res.output.startswith(f"error: {path}")
    assert "Traceback" not in res.output


def test_resume_after_a_kill_runs_every_case_once(tmp_path):
    # Dense output makes each case take a while, so the kill lands mid-study (about 2 s of cases after
    # the tenth, room for a busy machine's delays).
    slow = BASE.replace("stages:", "output: {max_interval: 0.01 s}\nstages:")
    write_study(tmp_path, "initial.cell_pressure: {log: [10 kPa, 50 kPa], num: 60}\n", base=slow)
    out = tmp_path / "r"
    cmd = [sys.executable, "-m", "triaxlab.cli", "sweep", str(tmp_path / "study.yaml"), "-o", str(out), "--quiet"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    partial = out / "index.partial.csv"
    deadline = time.time() + 60
    while time.time() < deadline and (not partial.exists() or len(partial.read_text().splitlines()) < 10):
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    done_before = [r for r in rows(partial) if r["status"] == "ok"]
    assert 5 <= len(done_before) < 60
    shards = {r["file"]: os.stat(out / r["file"]).st_mtime_ns for r in done_before}
    assert all(name.startswith("shards/") for name in shards)
    res = subprocess.run([c for c in cmd if c != "--quiet"] + ["--resume"], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    done = int(re.search(r"(\d+) already done", res.stdout).group(1))
    assert done >= len(done_before) and f"{60 - done} run" in res.stdout  # the finished cases were not run again
    final = rows(out / "index.csv")
    assert [int(r["case"]) for r in final] == list(range(60))
    assert len({r["id"] for r in final}) == 60
    assert all(r["status"] == "ok" and r["file"].startswith("shards/") for r in final)
    # A few files in the end: the index (and its stages in long form), the study file, and the shards it reads (none left over).
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == ["index.csv", "index.h5", "shards", "stages.csv", "study.h5"]
    assert {p.name for p in (out / "shards").iterdir()} == {r["file"].split("/")[1] for r in final}
    with h5py.File(out / "study.h5") as f:
        assert list(f["id"].asstr()[()]) == [r["id"] for r in final]
        assert (f["row_size"][()] > 0).all() and f["time"].shape == (f["row_size"][()].sum(),)


def test_dry_run_and_plot(tmp_path):
    write_study(tmp_path, SMALL)
    res = CliRunner().invoke(app, ["sweep", str(tmp_path / "study.yaml"), "-o", str(tmp_path / "dry"), "--dry-run"])
    assert res.exit_code == 0, res.output
    assert "6 cases; 6 would run, 0 are invalid; nothing was written" in res.output
    assert not (tmp_path / "dry").exists()
    out = run_sweep(tmp_path, "r")
    res = CliRunner().invoke(app, ["plot", str(out / "index.csv"), "--y", "axial_strain_end"])
    assert res.exit_code == 0, res.output
    png = out / "index_axial_strain_end.png"
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_a_study_whose_first_case_is_invalid_stops_before_anything_runs(tmp_path):
    write_study(tmp_path, "material.Mm: [1.5, 2.0]\n")
    res = CliRunner().invoke(app, ["sweep", str(tmp_path / "study.yaml"), "-o", str(tmp_path / "r")])
    assert res.exit_code == 2
    assert "the first case (material.Mm=1.5) is invalid" in res.output and "did you mean 'M'" in res.output
    assert not (tmp_path / "r").exists()
    res = CliRunner().invoke(app, ["sweep", str(tmp_path / "study.yaml"), "-o", str(tmp_path / "r"), "--dry-run"])
    assert res.exit_code == 2 and not (tmp_path / "r").exists()


def test_dry_run_counts_the_invalid_cases(tmp_path):
    write_study(tmp_path, "initial.cell_pressure: [5 kPa, -5 kPa, 20 kPa, -1 kPa]\n")
    res = CliRunner().invoke(app, ["sweep", str(tmp_path / "study.yaml"), "-o", str(tmp_path / "d"), "--dry-run"])
    assert res.exit_code == 2
    assert "4 cases; 2 would run, 2 are invalid" in res.output and "case 1:" in res.output
    assert not (tmp_path / "d").exists()


def test_resume_reruns_failed_cases_unless_kept(tmp_path):
    write_study(tmp_path, "initial.cell_pressure: [5 kPa, -5 kPa]\n")
    out = run_sweep(tmp_path, "r", code=4)
    # The user fixes the study's value; the failed case runs again on resume, the done one does not.
    write_study(tmp_path, "initial.cell_pressure: [5 kPa, -5 kPa]\n")
    res = CliRunner().invoke(app, ["sweep", str(tmp_path / "study.yaml"), "-o", str(out), "--resume", "--keep-failed"])
    assert res.exit_code == 4 and "0 run, 2 already done" in res.output
    res = CliRunner().invoke(app, ["sweep", str(tmp_path / "study.yaml"), "-o", str(out), "--resume"])
    assert res.exit_code == 4 and "1 run, 1 already done, 1 failed" in res.output


def test_open_study_gives_one_dataset_with_inputs_outputs_and_samples(tmp_path):
    pytest.importorskip("xarray")
    import triaxlab
    from triaxlab.study_store import case_samples

    write_study(tmp_path, SMALL)
    out = run_sweep(tmp_path, "r")
    ds = triaxlab.open_study(out)
    index = rows(out / "index.csv")
    assert ds.sizes["case"] == 6 and list(ds["case"].values) == list(range(6))
    assert ds.sizes["sample"] == int(ds["row_size"].sum())
    assert list(ds["status"].values) == [r["status"] for r in index]
    assert np.allclose(ds["initial.cell_pressure"].values, [float(r["initial.cell_pressure"]) for r in index])
    assert np.allclose(ds["axial_strain_end"].values, [float(r["axial_strain_end"]) for r in index], rtol=1e-12)
    assert ds["time"].attrs["units"] == "s"
    # Case 3's samples are those of running it alone.
    values = dict(list(load_study(tmp_path / "study.yaml").cases())[3].values)
    alone = triaxlab.run(tmp_path / "base.yaml", overrides=[f"initial.cell_pressure={values['initial.cell_pressure']} Pa", f"material.I0={values['material.I0']}"])
    mine = case_samples(ds, 3)
    for name in ("time", "axial_strain", "deviatoric_stress", "inertial_number"):
        assert np.allclose(mine[name].values, alone[name], rtol=1e-12, atol=0), name
    assert float(ds["axial_strain_end"][3]) == pytest.approx(alone["axial_strain"][-1], rel=1e-12)
    ds.close()
    with pytest.raises(triaxlab.InputError, match="holds no study.h5"):
        triaxlab.open_study(tmp_path)


def test_case_ids_follow_values_not_the_yaml_layout(tmp_path):
    write_study(tmp_path, SMALL)
    out = run_sweep(tmp_path, "r")
    first = {r["case"]: r["id"] for r in rows(out / "index.csv")}
    # A comment, another key order and another spelling of the same values: the same cases.
    base = tmp_path / "base.yaml"
    base.write_text(
        "# a comment line moves every line below it\n"
        "material: yurakucho\n"
        "triaxlab: 1\n"
        "initial: {cell_pressure: 10000 Pa}\n"
        "stages:\n"
        "  - creep: {duration: 5 min, q: 0.01 MPa}\n"
        "  - creep: {duration: 3600 s, dq: 5000 Pa, until: {strain_rate_below: 1e-8 1/s}}\n"
    )
    res = CliRunner().invoke(app, ["sweep", str(tmp_path / "study.yaml"), "-o", str(out), "--resume"])
    assert res.exit_code == 0, res.output
    assert "changed" not in res.output and {r["case"]: r["id"] for r in rows(out / "index.csv")} == first
    assert "6 cases, 0 run, 6 already done" in res.output, res.output
    # A changed value is another case: only the cases it reaches run again.
    base.write_text(base.read_text().replace("dq: 5000 Pa", "dq: 6 kPa"))
    res = CliRunner().invoke(app, ["sweep", str(tmp_path / "study.yaml"), "-o", str(out), "--resume"])
    assert res.exit_code == 0, res.output
    again = {r["case"]: r["id"] for r in rows(out / "index.csv")}
    assert all(again[c] != first[c] for c in first)
    assert "6 cases, 6 run" in res.output, res.output


def test_a_status_a_finished_case_cannot_have_is_run_again(tmp_path):
    write_study(tmp_path, SMALL)
    out = run_sweep(tmp_path, "r")
    index = out / "index.csv"
    text = index.read_text().splitlines()
    text[1] = text[1].replace(",ok,", ",planned,", 1)
    index.write_text("\n".join(text) + "\n")
    res = CliRunner().invoke(app, ["sweep", str(tmp_path / "study.yaml"), "-o", str(out), "--resume"])
    assert res.exit_code == 0, res.output
    assert {r["status"] for r in rows(index)} == {"ok"} and len(rows(index)) == 6
    assert "6 cases, 1 run, 5 already done" in res.output, res.output


def test_every_index_column_keeps_its_own_quantity_and_unit(tmp_path):
    base = (
        "triaxlab: 1\nmaterial: miho\nspecimen: {height: 76 mm, diameter: 38 mm}\ninitial: {cell_pressure: 50 kPa}\n"
        "stages:\n  - strain_rate: {rate: 0.1 mm/min, until: {axial_strain: 0.5 %}}\n"
        "  - strain_rate: {rate: 1 mm/min, until: {axial_strain: 1 %}}\n"
    )
    write_study(tmp_path, "    stages[0].strain_rate.rate: [0.1 mm/min, 1 mm/min, 10 mm/min]\n", base=base)
    out = run_sweep(tmp_path, "r")
    res = CliRunner().invoke(app, ["export", str(out / "index.csv"), "-o", str(tmp_path / "x.csv")])
    assert res.exit_code == 0, res.output
    import csv

    with open(tmp_path / "x.csv", newline="") as fh:
        table = list(csv.DictReader(fh))
    # A displacement rate stays one, in mm/min (not a strain rate 13.2x too low in %/min).
    assert [float(r["stages[0].strain_rate.rate [mm/min]"]) for r in table] == pytest.approx([0.1, 1.0, 10.0])
    # A relative jump is a ratio, shown in % (not kPa divided by 1000).
    jumps = [float(r["q_jump_1 [%]"]) for r in table]
    raw = [float(r["q_jump_1"]) for r in rows(out / "index.csv")]
    assert jumps == pytest.approx([100 * j for j in raw]) and any(abs(j) > 1 for j in jumps)
    # Pictures: their format, their labels, and the one overwrite rule.
    res = CliRunner().invoke(app, ["plot", str(out / "index.csv"), "--y", "q_jump_1", "-o", str(tmp_path / "mine"), "--format", "pdf"])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "mine.pdf").read_bytes()[:4] == b"%PDF"
    res = CliRunner().invoke(app, ["plot", str(out / "index.csv"), "--y", "q_jump_1", "-o", str(tmp_path / "mine"), "--format", "pdf"])
    assert res.exit_code == 2 and "--overwrite" in res.output
    from triaxlab.study_plot import study_figure

    fig = study_figure(out / "index.csv", "q_jump_1")
    ax = fig.axes[0]
    assert "(mm/min)" in ax.get_xlabel() and "(%)" in ax.get_ylabel()


def test_names_along_x_are_drawn_not_lost(tmp_path):
    write_study(tmp_path, "    material: [miho, toyoura]\n")
    out = run_sweep(tmp_path, "r")
    from triaxlab.study_plot import study_figure

    fig = study_figure(out / "index.csv", "axial_strain_end", "material")
    ax = fig.axes[0]
    line = ax.get_lines()[0]
    assert np.all(np.isfinite(line.get_ydata())) and len(line.get_xdata()) == 2
    assert [t.get_text() for t in ax.get_xticklabels()] == ["miho", "toyoura"]


def test_a_protocol_of_hundreds_of_stages_sweeps(tmp_path):
    # 2 + 2 x 190 stages: past the ~370 at which the index's scale could not hold its references.
    base = (
        "triaxlab: 1\nmaterial: miho\ninitial: {cell_pressure: 50 kPa}\nstages:\n"
        "  - strain_rate: {rate: 1 %/min, until: {q: 60 kPa}}\n"
        "  - cyclic: {cycles: 190, rate: 1 %/min, between: {q: [40 kPa, 90 kPa]}}\n"
    )
    write_study(tmp_path, "    initial.cell_pressure: [50 kPa]\n", base=base)
    out = run_sweep(tmp_path, "r")
    assert [r["status"] for r in rows(out / "index.csv")] == ["ok"]
    # Chunks no larger than the study: one case writes megabytes, not the 127 MB of 4,096-row blocks.
    assert (out / "index.h5").stat().st_size < 20e6 and (out / "study.h5").stat().st_size < 20e6
    with h5py.File(out / "index.h5") as f:
        assert f["q_jump_200"].shape == (1,) and f["q_jump_200"].attrs["quantity"] == "ratio"


def test_the_per_stage_figures_also_come_as_a_long_table(tmp_path):
    import csv

    from triaxlab.sweep import STAGE_TABLE, sweep

    (tmp_path / "base.yaml").write_text(
        "triaxlab: 1\nmaterial: toyoura\ninitial: {cell_pressure: 100 kPa}\nstages:\n"
        "  - strain_rate: {rate: 0.1 %/min, until: {axial_strain: 1 %}, label: shear}\n  - creep: {dq: 5 kPa, duration: 10 min}\n"
    )
    (tmp_path / "study.yaml").write_text("triaxlab_study: 1\nprotocol: base.yaml\nvary:\n  material.M: [1.2, 1.4]\n")
    summary = sweep(load_study(tmp_path / "study.yaml"), tmp_path / "out", progress=False)
    with open(summary.index_csv, newline="") as fh:
        wide = list(csv.DictReader(fh))
    with open(tmp_path / "out" / STAGE_TABLE, newline="") as fh:
        long = list(csv.DictReader(fh))
    assert len(long) == 2 * len(wide)
    for row in long:
        source = wide[int(row["case"])]
        i = row["stage"]
        assert row["q_end"] == source[f"q_end_{i}"] and row["material.M"] == source["material.M"]
        assert row["label"] == ("shear" if i == "0" else "")
