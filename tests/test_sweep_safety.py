"""A study's results are never stale, lost or corrupted: identity on resume, a torn journal, damaged case
files, one sweep per folder, workers that die with their coordinator, and finished cases kept on SIGTERM."""

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import pytest
from typer.testing import CliRunner

from triaxlab.cli import app
from triaxlab.sweep import PARTIAL, StudyLock

from helpers import rows, write_study as write_study_in

BASE = """\
triaxlab: 1
material: yurakucho
initial: {cell_pressure: 10 kPa}
stages:
  - creep: {q: 10 kPa, duration: 300 s}
"""


def write_study(folder: Path, vary: str, base: str = BASE) -> Path:
    return write_study_in(folder, vary, base)


def sweep(folder: Path, *args, code: int = 0):
    res = CliRunner().invoke(app, ["sweep", str(folder / "study.yaml"), "-o", str(folder / "r"), *args])
    assert res.exit_code == code, res.output
    return res


def test_resume_reruns_the_cases_whose_inputs_changed(tmp_path):
    write_study(tmp_path, "initial.cell_pressure: [5 kPa, 10 kPa, 20 kPa]\n")
    sweep(tmp_path)
    before = {r["case"]: r for r in rows(tmp_path / "r" / "index.csv")}
    write_study(tmp_path, "initial.cell_pressure: [5 kPa, 12 kPa, 20 kPa]\n")
    res = sweep(tmp_path, "--resume")
    assert "1 run, 2 already done" in res.output
    after = {r["case"]: r for r in rows(tmp_path / "r" / "index.csv")}
    assert float(after["1"]["initial.cell_pressure"]) == 12e3 and after["1"]["id"] != before["1"]["id"]
    assert after["0"]["id"] == before["0"]["id"]
    with h5py.File(tmp_path / "r" / "study.h5") as f:  # the old case's samples went with its row
        assert list(f["id"].asstr()[()]) == [after[k]["id"] for k in ("0", "1", "2")]
        assert float(f["initial.cell_pressure"][1]) == 12e3


def test_resume_after_the_base_protocol_changed_reruns_everything(tmp_path):
    write_study(tmp_path, "initial.cell_pressure: [5 kPa, 10 kPa]\n")
    sweep(tmp_path)
    write_study(tmp_path, "initial.cell_pressure: [5 kPa, 10 kPa]\n", base=BASE.replace("300 s", "200 s"))
    res = sweep(tmp_path, "--resume")
    assert "2 run, 0 already done" in res.output and "2 cases changed" in res.output


def test_a_torn_journal_line_is_dropped_and_its_case_rebuilt(tmp_path):
    write_study(tmp_path, "initial.cell_pressure: [5 kPa, 10 kPa, 20 kPa]\n")
    sweep(tmp_path)
    out = tmp_path / "r"
    rows_before = rows(out / "index.csv")
    index = (out / "index.csv").read_bytes()
    (out / "index.csv").unlink()
    (out / PARTIAL).write_bytes(index[: len(index) - 25])  # a crash mid-row
    res = sweep(tmp_path, "--resume")
    assert "0 run, 3 already done" in res.output  # the torn row rebuilt from the study file, not rerun
    final = rows(out / "index.csv")
    assert [r["case"] for r in final] == ["0", "1", "2"] and all(r["status"] == "ok" for r in final)
    assert final == rows_before


@pytest.mark.parametrize("damage", ["truncate", "zero", "random"])
def test_a_damaged_shard_is_run_again(tmp_path, damage):
    from triaxlab.study import load_study
    from triaxlab.sweep import sweep as run_sweep

    write_study(tmp_path, "initial.cell_pressure: [5 kPa, 10 kPa, 20 kPa, 40 kPa]\n")
    tasks = []

    def stop_after_two():
        tasks.append(1)
        if len(tasks) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(load_study(tmp_path / "study.yaml"), tmp_path / "r", progress=False, checkpoint=stop_after_two)
    out = tmp_path / "r"
    done = rows(out / PARTIAL)
    shards = sorted({r["file"] for r in done})
    assert len(done) == 2 and len(shards) == 2
    victim = out / shards[1]
    size = victim.stat().st_size
    victim.write_bytes({"truncate": victim.read_bytes()[: size // 3], "zero": bytes(size), "random": os.urandom(size)}[damage])
    res = sweep(tmp_path, "--resume")
    assert "3 run, 1 already done" in res.output  # the damaged shard's case and the two never run
    final = rows(out / "index.csv")
    assert [r["status"] for r in final] == ["ok"] * 4
    with h5py.File(out / "study.h5") as f:
        assert list(f["id"].asstr()[()]) == [r["id"] for r in final] and (f["row_size"][()] > 0).all()


def test_a_damaged_study_file_is_made_again_from_the_shards(tmp_path):
    write_study(tmp_path, "initial.cell_pressure: [5 kPa, 10 kPa]\n")
    sweep(tmp_path)
    out = tmp_path / "r"
    (out / "study.h5").write_bytes(b"not hdf5")
    res = sweep(tmp_path, "--resume")
    assert "0 run, 2 already done" in res.output  # the study file is a view of the shards: made again, nothing rerun
    with h5py.File(out / "study.h5") as f:
        assert f["case"].shape == (2,)


def test_a_second_sweep_on_a_locked_folder_is_refused(tmp_path):
    write_study(tmp_path, "initial.cell_pressure: [5 kPa]\n")
    (tmp_path / "r").mkdir()
    with StudyLock(tmp_path / "r"):
        res = sweep(tmp_path, code=2)
    assert "is in use by another sweep (pid" in res.output
    sweep(tmp_path)  # released


SLOW = BASE.replace("stages:", "output: {max_interval: 0.02 s}\nstages:")


def _children(pid: int) -> set[int]:
    out = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.add(int(entry.name))
    return out


def _start(tmp_path: Path, *args) -> subprocess.Popen:
    write_study(tmp_path, "initial.cell_pressure: {log: [10 kPa, 50 kPa], num: 200}\n", base=SLOW)
    cmd = [sys.executable, "-m", "triaxlab.cli", "sweep", str(tmp_path / "study.yaml"), "-o", str(tmp_path / "r"), "--quiet", *args]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_rows(path: Path, n: int, timeout: float = 60) -> None:
    deadline = time.time() + timeout
    while time.time() < deadline and (not path.exists() or len(path.read_text().splitlines()) < n):
        time.sleep(0.05)


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs /proc to find the workers")
def test_pool_workers_exit_when_the_coordinator_is_killed(tmp_path):
    proc = _start(tmp_path, "--workers", "2")
    _wait_rows(tmp_path / "r" / PARTIAL, 3)
    workers = _children(proc.pid)
    assert workers
    proc.kill()
    proc.wait(timeout=10)
    deadline = time.time() + 15
    while time.time() < deadline and any(Path(f"/proc/{w}").exists() and "Z" not in Path(f"/proc/{w}/stat").read_text().split()[2] for w in workers):
        time.sleep(0.1)
    alive = [w for w in workers if Path(f"/proc/{w}").exists() and "Z" not in Path(f"/proc/{w}/stat").read_text().split()[2]]
    assert not alive


def test_sigterm_to_a_pool_sweep_keeps_every_finished_case(tmp_path):
    proc = _start(tmp_path, "--workers", "2")
    partial = tmp_path / "r" / PARTIAL
    _wait_rows(partial, 10)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 143, err
    recorded = [r for r in rows(partial) if r["status"] == "ok"]
    shards = {p.name for p in (tmp_path / "r" / "shards").glob("shard*.h5")}
    assert recorded and {r["file"].split("/")[1] for r in recorded} <= shards
    # Tasks finished while others were in flight have a shard, maybe no rows yet: resume verifies and keeps them.
    res = subprocess.run([sys.executable, "-m", "triaxlab.cli", "sweep", str(tmp_path / "study.yaml"), "-o", str(tmp_path / "r"), "--resume", "--workers", "2"],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert len(rows(tmp_path / "r" / "index.csv")) == 200
    done = int(re.search(r"(\d+) already done", res.stdout).group(1))
    assert done >= len(recorded) and f"{200 - done} run" in res.stdout  # none run twice


def test_stale_part_files_of_a_killed_writer_are_removed(tmp_path):
    from triaxlab.atomic import atomic_output

    dest = tmp_path / "out.h5"
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True).stdout.strip()
    stale = tmp_path / f".out.h5.{dead}.abc123.part"
    live = tmp_path / f".out.h5.{os.getpid()}.def456.part"
    stale.write_bytes(b"half")
    live.write_bytes(b"in use")
    with atomic_output(dest) as tmp:
        tmp.write_bytes(b"x")
    assert not stale.exists() and live.exists() and dest.read_bytes() == b"x"


def test_the_protocol_itself_is_never_the_output(tmp_path):
    protocol = tmp_path / "p.yaml"
    protocol.write_text(BASE)
    res = CliRunner().invoke(app, ["run", str(protocol), "-o", str(protocol), "--overwrite"])
    assert res.exit_code == 2 and "is the protocol itself" in res.output
    assert protocol.read_text() == BASE


def test_material_files_resolve_beside_the_protocol_and_are_hashed(tmp_path, monkeypatch):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "sand.yaml").write_text((Path(__file__).parent.parent / "materials" / "miho.yaml").read_text())
    (tmp_path / "sand.yaml").write_text((Path(__file__).parent.parent / "materials" / "toyoura.yaml").read_text())
    protocol = tmp_path / "sub" / "p.yaml"
    protocol.write_text(BASE.replace("material: yurakucho", "material: sand.yaml"))
    monkeypatch.chdir(tmp_path)  # the working folder holds another sand.yaml
    out = tmp_path / "o.h5"
    res = CliRunner().invoke(app, ["run", str(protocol), "-o", str(out)])
    assert res.exit_code == 0, res.output
    with h5py.File(out) as f:
        assert f.attrs["material_file"] == "sub/sand.yaml"  # beside the protocol, recorded relative to the result
        import hashlib

        assert f.attrs["material_sha256"] == hashlib.sha256((tmp_path / "sub" / "sand.yaml").read_bytes()).hexdigest()


@pytest.fixture
def tiny_disk(tmp_path):
    """A real 64 kB tmpfs: a full disk, where the machine lets us mount one."""
    mount = tmp_path / "disk"
    mount.mkdir()
    res = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mount)], capture_output=True)
    if res.returncode != 0:
        pytest.skip("cannot mount a small tmpfs here")
    yield mount
    subprocess.run(["umount", str(mount)], capture_output=True)


def test_a_full_disk_is_one_line_exit_5_and_nothing_left(tmp_path, tiny_disk):
    protocol = tmp_path / "p.yaml"
    protocol.write_text(BASE.replace("duration: 300 s", "duration: 300 s}\n  - creep: {dq: 1 kPa, duration: 1 h").replace("stages:", "output: {max_interval: 1 s}\nstages:"))
    out = tiny_disk / "p.h5"
    res = subprocess.run([sys.executable, "-m", "triaxlab.cli", "run", str(protocol), "-o", str(out), "-q"], capture_output=True, text=True)
    assert res.returncode == 5, res.stderr
    assert res.stderr.count("\n") == 1 and "No space left on device" in res.stderr
    assert list(tiny_disk.iterdir()) == []


def test_a_sweep_on_a_full_disk_stops_at_once(tmp_path, tiny_disk):
    slow = BASE.replace("stages:", "output: {max_interval: 0.5 s}\nstages:")
    write_study(tmp_path, "initial.cell_pressure: {log: [10 kPa, 50 kPa], num: 20}\n", base=slow)
    res = subprocess.run([sys.executable, "-m", "triaxlab.cli", "sweep", str(tmp_path / "study.yaml"), "-o", str(tiny_disk / "r"), "--quiet"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 5, res.stderr
    assert "free space and continue with --resume" in res.stderr
    assert res.stderr.count("\n") <= 2 and "Traceback" not in res.stderr


def test_index_and_json_share_the_per_stage_figures(tmp_path):
    import json

    base = BASE.replace("  - creep: {q: 10 kPa, duration: 300 s}\n", "  - creep: {q: 10 kPa, duration: 300 s, label: first}\n  - creep: {dq: 2 kPa, duration: 300 s}\n")
    write_study(tmp_path, "initial.cell_pressure: [10 kPa]\n", base=base)
    sweep(tmp_path)
    row = rows(tmp_path / "r" / "index.csv")[0]
    res = CliRunner().invoke(app, ["run", str(tmp_path / "base.yaml"), "-o", str(tmp_path / "one.h5"), "--json"])
    stages = json.loads(res.output)["stages"]
    for i, stage in enumerate(stages):
        for name in ("axial_strain_start", "axial_strain_end", "delta_axial_strain", "q_start", "axial_strain_rate_end", "t50", "t90"):
            assert float(row[f"{name}_{i}"]) == pytest.approx(stage[name], rel=1e-9), name
    assert row["label_0"] == "first"
    assert 0 < stages[1]["t50"] < stages[1]["t90"] < 300
    assert float(row["axial_strain_end"]) == pytest.approx(json.loads(res.output)["axial_strain_end"])


@pytest.mark.parametrize("content", [os.urandom(300), b"not,a,study,index\n1,2,3,4\n"])
def test_a_corrupt_index_on_resume_is_one_clear_error(tmp_path, content):
    write_study(tmp_path, "initial.cell_pressure: [5 kPa]\n")
    (tmp_path / "r").mkdir()
    (tmp_path / "r" / PARTIAL).write_bytes(content)
    res = sweep(tmp_path, "--resume", code=2)
    assert res.output.startswith("error: ") and "Traceback" not in res.output
    assert "damaged" in res.output or "not a study index" in res.output


def test_study_values_are_bounded(tmp_path):
    for vary, fragment in (
        ("initial.cell_pressure: {log: [5 kPa, 50 kPa], num: 100000000}\n", "'num' must be a whole number from 1 to 10,000,000"),
        ("initial.cell_pressure: {log: [5 kPa, 50 kPa]}\n", "'seed' must be a whole number"),
    ):
        path = write_study(tmp_path, vary)
        if "seed" in fragment:
            path.write_text(path.read_text() + "sample: {method: sobol, n: 8, seed: abc}\n")
        res = CliRunner().invoke(app, ["sweep", str(path), "-o", str(tmp_path / "r2")])
        assert res.exit_code == 2 and fragment in res.output, res.output


def test_a_link_in_place_of_the_lock_or_journal_is_refused_and_its_target_untouched(tmp_path):
    from helpers import write_study as write_study_in
    from typer.testing import CliRunner

    from triaxlab.cli import app

    base = "triaxlab: 1\nmaterial: yurakucho\ninitial: {cell_pressure: 10 kPa}\nstages:\n  - creep: {q: 10 kPa, duration: 300 s}\n"
    study = write_study_in(tmp_path, "    initial.cell_pressure: [5 kPa, 10 kPa]\n", base, "")
    victim = tmp_path / "thesis.tex"
    for name in (".triaxlab-sweep.lock", "index.partial.csv"):
        victim.write_text("years of work")
        out = tmp_path / f"out_{name.strip('.')}"
        out.mkdir()
        (out / name).symlink_to(victim)
        res = CliRunner().invoke(app, ["sweep", str(study), "-o", str(out), "--resume"])
        assert res.exit_code == 2, res.output
        assert "symbolic link" in res.output and "Traceback" not in res.output
        assert victim.read_text() == "years of work"


def test_a_full_disk_while_the_index_is_written_keeps_every_case_and_resumes(tmp_path, monkeypatch):
    from helpers import write_study as write_study_in
    from typer.testing import CliRunner

    from triaxlab import study_store
    from triaxlab.cli import app

    base = "triaxlab: 1\nmaterial: yurakucho\ninitial: {cell_pressure: 10 kPa}\nstages:\n  - creep: {q: 10 kPa, duration: 300 s}\n"
    study = write_study_in(tmp_path, "    initial.cell_pressure: [5 kPa, 10 kPa]\n", base, "")
    out = tmp_path / "out"
    real = study_store.link

    def full(*args, **kwargs):
        # What HDF5 raises through h5py when the disk fills: a RuntimeError with the errno in its text.
        raise RuntimeError("Can't decrement id ref count (file write failed: errno = 28, error message = 'No space left on device')")

    monkeypatch.setattr(study_store, "link", full)
    res = CliRunner().invoke(app, ["sweep", str(study), "-o", str(out)])
    assert res.exit_code == 5, res.output
    assert "No space left on device" in res.output and "--resume" in res.output and "internal error" not in res.output
    assert (out / "index.partial.csv").exists() and not (out / "index.csv").exists()
    monkeypatch.setattr(study_store, "link", real)
    res = CliRunner().invoke(app, ["sweep", str(study), "-o", str(out), "--resume"])
    assert res.exit_code == 0 and "2 cases, 0 run, 2 already done" in res.output, res.output
