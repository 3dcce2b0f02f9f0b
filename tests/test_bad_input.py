"""The bad-input catalogue in tests/data/bad: every case exits 2 with one clear line and writes nothing."""

import re
import shlex
from pathlib import Path

import pytest
from typer.testing import CliRunner

from triaxlab.cli import app
from triaxlab.resources import shipped_dir

BAD = Path(__file__).parent / "data" / "bad"
PROTOCOLS = sorted(BAD.glob("*.yaml"))
OPTIONS = [line.split(" | ") for line in (BAD / "options.txt").read_text().splitlines() if line and not line.startswith("#")]
#: the line an error must name, for the protocols where a line is known
LINES = dict(line.split() for line in (BAD / "lines.txt").read_text().splitlines() if line and not line.startswith("#"))
runner = CliRunner()


def expected_fragment(path: Path) -> str:
    first = path.read_text().splitlines()[0]
    assert first.startswith("# expect: ")
    return first[len("# expect: "):]


def check_refused(res, fragment: str, origin: str, out: Path):
    assert res.exit_code == 2, res.output
    assert fragment in res.output, res.output
    errors = [line for line in res.output.splitlines() if line.startswith("error:")]
    assert len(errors) == 1, res.output
    # names where: the file (with its line where known) or the option
    assert re.match(rf"error: {re.escape(origin)}(:\d+)?: ", errors[0]), errors[0]
    assert "Traceback" not in res.output
    assert not out.exists()
    assert not list(out.parent.glob(".*part"))


def test_catalogue_is_large_enough():
    assert len(PROTOCOLS) + len(OPTIONS) >= 40


@pytest.mark.parametrize("path", PROTOCOLS, ids=[p.stem for p in PROTOCOLS])
def test_bad_protocol(tmp_path, path):
    out = tmp_path / "out.h5"
    res = runner.invoke(app, ["run", str(path), "-o", str(out)])
    check_refused(res, expected_fragment(path), str(path), out)
    if path.stem in LINES:
        assert f"error: {path}:{LINES[path.stem]}: " in res.output, res.output


@pytest.mark.parametrize("args,fragment", OPTIONS, ids=[a for a, _ in OPTIONS])
def test_bad_option(tmp_path, args, fragment):
    out = tmp_path / "out.h5"
    quickstart = shipped_dir("protocols") / "quickstart.yaml"
    argv = shlex.split(args)
    res = runner.invoke(app, ["run", str(quickstart), "-o", str(out), *argv])
    origin = f"--set {argv[1]}" if argv[0] == "--set" else str(quickstart)
    check_refused(res, fragment, origin, out)


def test_binary_and_missing_files(tmp_path):
    out = tmp_path / "out.h5"
    binary = tmp_path / "b.yaml"
    binary.write_bytes(bytes(range(256)))
    check_refused(runner.invoke(app, ["run", str(binary), "-o", str(out)]), "binary file", str(binary), out)
    missing = tmp_path / "missing.yaml"
    check_refused(runner.invoke(app, ["run", str(missing), "-o", str(out)]), "file not found", str(missing), out)
    latin = tmp_path / "l.yaml"
    latin.write_bytes("name: caf\xe9\n".encode("latin-1"))
    check_refused(runner.invoke(app, ["run", str(latin), "-o", str(out)]), "not UTF-8", str(latin), out)


def test_existing_output_untouched_on_bad_input(tmp_path):
    out = tmp_path / "out.h5"
    out.write_bytes(b"keep me")
    res = runner.invoke(app, ["run", str(PROTOCOLS[0]), "-o", str(out), "--overwrite"])
    assert res.exit_code == 2
    assert out.read_bytes() == b"keep me"


# --- input that once was reported as a fault of the program ------------------------------------------


def test_inputs_that_are_the_users_fault_exit_2_not_1(tmp_path):
    root = Path(__file__).resolve().parents[1]
    runner = CliRunner()
    long_field = tmp_path / "long.csv"
    long_field.write_text("axial_strain [%],q [kPa]\n1," + "2" * 140_000 + "\n")
    a_file = tmp_path / "a_file"
    a_file.write_text("mine")
    folder_index = tmp_path / "study"
    (folder_index / "index.csv").mkdir(parents=True)
    study = root / "protocols" / "studies" / "rate_effect_three_sands.yaml"
    cases = [
        (["run", str(root / "protocols" / "quickstart.yaml"), "-o", str(tmp_path / "q.h5"), "--plot", "--data", str(long_field)], "cannot be read as CSV"),
        (["fit", str(root / "examples" / "dobrany" / "dobrany_fit.yaml"), "-o", str(tmp_path / "f"), "--starts", "100000000"], "from 1 to 4096"),
        (["sweep", str(study), "-o", str(a_file)], "is not a folder"),
        (["sweep", str(study), "-o", str(folder_index), "--resume"], "is not a file"),
        (["sweep", str(study), "-o", str(tmp_path / "s"), "--scheduler", "junk::addr"], "cannot reach a dask scheduler"),
    ]
    for args, fragment in cases:
        res = runner.invoke(app, args)
        assert res.exit_code == 2, (args, res.output)
        assert fragment in res.output and "internal error" not in res.output, (args, res.output)
    assert a_file.read_text() == "mine"
    assert not (tmp_path / "s").exists()  # the refused sweep leaves no folder it made
    # A NUL in a --set value is refused before the run (argv cannot carry one: the library's overrides can).
    import triaxlab

    with pytest.raises(triaxlab.InputError, match="NUL"):
        triaxlab.run(root / "protocols" / "quickstart.yaml", overrides=["name=a\x00b"])


@pytest.mark.parametrize(
    "stage,fragments",
    [
        ("strain_rate: {rate: 0,1 %/min, until: {axial_strain: 1 %}}", ["a decimal comma?", "decimal point"]),
        ("strain_rate: {rate: 0.1 %/min, until: {axial_strain: 2}}", ["would be 200 %", "write '2 %'"]),
        ("strain_rate: {rate: 0.1 %/mn, until: {axial_strain: 1 %}}", ["did you mean '0.1 %/min'"]),
        ("creep: {dq: 1 kPa, until: {strain_rate_below: 1e-8}, duration: 1 h}", ["as '1e-08 1/s' it is 6e-05 %/min", "as '1e-08 %/min' it is 1.67e-12 1/s"]),
        ("creep: {dq: 1 kPa, duration: 24}", ["'24 s', '24 min' or '24 h'"]),
    ],
)
def test_messages_that_cannot_mislead(tmp_path, stage, fragments):
    path = tmp_path / "p.yaml"
    path.write_text(f"triaxlab: 1\nmaterial: miho\ninitial: {{cell_pressure: 50 kPa}}\nstages:\n  - {stage}\n")
    res = CliRunner().invoke(app, ["validate", str(path)])
    assert res.exit_code == 2, res.output
    for fragment in fragments:
        assert fragment in res.output, res.output
