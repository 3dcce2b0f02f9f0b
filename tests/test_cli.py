"""The command line: exit codes, summaries, overrides and what is written (bad input: tests/data/bad, test_bad_input.py)."""

import json

import h5py
import pytest
from typer.testing import CliRunner

from triaxlab.cli import app
from triaxlab.resources import shipped_dir

runner = CliRunner()
QUICKSTART = shipped_dir("protocols") / "quickstart.yaml"

GOOD = """\
triaxlab: 1
material: miho
initial: {cell_pressure: 50 kPa}
stages:
  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 0.5 %}}
  - creep: {dq: 10 kPa, duration: 10 min}
"""


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


def test_run_writes_result_and_summary(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = invoke("run", QUICKSTART)
    assert res.exit_code == 0, res.output
    assert (tmp_path / "quickstart.h5").exists()  # default name: <stem>.h5 in the working directory
    assert "until: axial_strain" in res.output
    assert "creep" in res.output and "relaxation" in res.output
    with h5py.File(tmp_path / "quickstart.h5") as f:
        assert f.attrs["status"] == "complete"


def test_existing_output_is_refused_and_untouched(tmp_path):
    out = tmp_path / "r.h5"
    out.write_bytes(b"precious")
    res = invoke("run", QUICKSTART, "-o", out)
    assert res.exit_code == 2
    assert "--overwrite" in res.output
    assert out.read_bytes() == b"precious"
    res = invoke("run", QUICKSTART, "-o", out, "--overwrite", "--quiet")
    assert res.exit_code == 0 and res.output.strip() == ""
    assert h5py.is_hdf5(out)
    assert [p.name for p in tmp_path.iterdir()] == ["r.h5"]  # no temporary file left behind


def test_json_summary(tmp_path):
    res = invoke("run", QUICKSTART, "-o", tmp_path / "r.h5", "--json")
    assert res.exit_code == 0
    summary = json.loads(res.stdout)
    assert summary["status"] == "complete"
    assert len(summary["stages"]) == 6
    assert summary["stages"][0]["reason"] == "until: axial_strain"


def test_set_override_with_units(tmp_path):
    res = invoke("run", QUICKSTART, "-o", tmp_path / "r.h5", "--json", "--set", "initial.cell_pressure=20 kPa")
    assert res.exit_code == 0, res.output
    with h5py.File(tmp_path / "r.h5") as f:
        p0 = f["mean_effective_stress"][0]
        assert p0 == pytest.approx(20e3)
        assert "20 kPa" in f.attrs["protocol_document"]


def test_runaway_exits_3_and_keeps_partial_results(tmp_path, write_protocol):
    path = write_protocol(GOOD.replace("dq: 10 kPa", "q: 400 kPa"))
    out = tmp_path / "r.h5"
    res = invoke("run", path, "-o", out)
    assert res.exit_code == 3
    assert "runaway: mu reached mu1" in res.output
    with h5py.File(out) as f:
        assert f.attrs["status"] == "runaway"
        assert f.attrs["complete"] == 0
        assert "runaway" in f["stages/reason"][-1].decode()


def test_plot_writes_pngs(tmp_path, write_protocol):
    res = invoke("run", write_protocol(GOOD), "-o", tmp_path / "r.h5", "--plot")
    assert res.exit_code == 0, res.output
    for suffix in ("q_strain", "strain_time", "rate_time"):
        png = tmp_path / f"r_{suffix}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_validate(write_protocol):
    res = invoke("validate", write_protocol(GOOD))
    assert res.exit_code == 0 and "ok:" in res.output
    res = invoke("validate", write_protocol(GOOD.replace("{rate:", "{rat:")))
    assert res.exit_code == 2 and "did you mean 'rate'" in res.output


def test_materials_list_and_show():
    res = invoke("materials")
    assert res.exit_code == 0
    for name in ("miho", "toyoura", "yurakucho"):
        assert name in res.output
    res = invoke("materials", "show", "yurakucho")
    assert res.exit_code == 0
    assert "0.24 mm" in res.output and "G0 at 100 kPa" in res.output
    assert "implies a critical ratio" in res.output  # the gamma_r2 / Eq. (12) warning
    res = invoke("materials", "show", "mihoo")
    assert res.exit_code == 2 and "did you mean 'miho'" in res.output




@pytest.mark.parametrize("debug", [False, True])
def test_a_fault_of_the_program_is_one_line_and_exit_code_1_without_a_traceback(tmp_path, debug):
    import subprocess
    import sys

    script = (
        "import sys, triaxlab.api\n"
        "def fault(*a, **k):\n"
        "    raise ZeroDivisionError('float division by zero')\n"
        "triaxlab.api.run = fault\n"
        "from triaxlab.cli import main\n"
        "sys.argv = ['triaxlab', 'run', sys.argv[1], '-o', sys.argv[2]] + sys.argv[3:]\n"
        "main()\n"
    )
    dest = tmp_path / "out.h5"
    args = [sys.executable, "-c", script, str(shipped_dir("protocols") / "quickstart.yaml"), str(dest)] + (["--debug"] if debug else [])
    done = subprocess.run(args, capture_output=True, text=True, timeout=60)
    assert done.returncode == 1
    assert not dest.exists() and list(tmp_path.iterdir()) == []
    if debug:
        assert "Traceback" in done.stderr and "ZeroDivisionError" in done.stderr
    else:
        assert "Traceback" not in done.stderr
        assert done.stderr.strip().splitlines() == ["error: internal error (ZeroDivisionError: float division by zero); the input is not at fault. --debug shows where it arose"]


def test_a_sample_limit_gives_the_estimate_as_a_count(tmp_path):
    import re

    res = runner.invoke(app, ["run", str(shipped_dir("protocols") / "quickstart.yaml"), "-o", str(tmp_path / "o.h5"), "--set", "limits.samples=10"])
    assert res.exit_code == 2 and not (tmp_path / "o.h5").exists()
    assert re.search(r"would produce about \d+ samples, more than the limit of 10 a stage", res.output), res.output
