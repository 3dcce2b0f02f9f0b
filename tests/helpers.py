import csv
import textwrap

import numpy as np

import pytest

from triaxlab.protocol import protocol_from_text


def make_protocol(body: str, **kw):
    """A protocol from YAML text (dedented)."""
    return protocol_from_text(textwrap.dedent(body), **kw)


@pytest.fixture
def write_protocol(tmp_path):
    def _write(body: str, name: str = "p.yaml"):
        path = tmp_path / name
        path.write_text(textwrap.dedent(body))
        return path

    return _write


def write_study(folder, vary: str, base: str, extra: str = ""):
    """base.yaml and a study.yaml varying `vary` (YAML lines) over it, in folder; returns the study's path."""
    (folder / "base.yaml").write_text(base)
    path = folder / "study.yaml"
    path.write_text(f"triaxlab_study: 1\nname: s\nprotocol: base.yaml\n{extra}vary:\n" + textwrap.indent(textwrap.dedent(vary), "  "))
    return path


def rows(path) -> list[dict]:
    """The rows of a study's index (or journal) CSV."""
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def start_on_terminal(cmd: list[str]):
    """Start cmd with its stderr on a pseudo-terminal, where triaxlab shows its progress; returns (process, terminal)."""
    import os
    import pty
    import subprocess

    terminal, child = pty.openpty()
    proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=child)
    os.close(child)
    return proc, terminal


def read_terminal(terminal: int, until: str | None = None, timeout: float = 60.0) -> str:
    """What the process wrote to the terminal: up to the first `until`, or everything once it closes."""
    import os
    import select
    import time

    seen = b""
    deadline = time.monotonic() + timeout
    while until is None or until.encode() not in seen:
        ready, _, _ = select.select([terminal], [], [], max(0.0, deadline - time.monotonic()))
        if not ready:
            raise TimeoutError(f"nothing like {until!r} within {timeout} s; got {seen[-500:]!r}")
        try:
            chunk = os.read(terminal, 65536)
        except OSError:  # the process closed its end
            break
        if not chunk:
            break
        seen += chunk
    return seen.decode("utf-8", errors="replace")


#: a stepped case of every stage kind, against the reference (benchmarks/stage_kind_errors.py and the tests)
STEPPED_HEAD = "triaxlab: 1\nmaterial: {m}\npath: {path}\ninitial: {{{key}: {p}}}\n{extra}stages:\n"
STEPPED_CASES = {
    "stress ramp, Yurakucho, constant p' = 26.5 Pa": ("yurakucho", "constant_p", "26.5 Pa", "", [
        "stress_rate: {rate: 0.0005 Pa/s, until: {q: 33 Pa}}",
    ]),
    "stress ramp, Miho, drained 6.4 MPa": ("miho", "drained", "6.4 MPa", "", [
        "stress_rate: {rate: 100 kPa/min, until: {q: 12 MPa}}",
    ]),
    "stepped creep, Yurakucho, 5 kPa, three steps": ("yurakucho", "drained", "5 kPa", "solver: {creep: stepping}\n", [
        "creep: {dq: 3.0454545 kPa, duration: 300 s}",
        "creep: {dq: 3.0454545 kPa, duration: 300 s}",
        "creep: {dq: 3.0454545 kPa, duration: 300 s}",
    ]),
    "creep past rest (steady flow), Miho, 50 kPa": ("miho", "drained", "50 kPa", "", [
        "strain_rate: {rate: 0.1 %/min, until: {axial_strain: 1 %}}",
        "creep: {dq: 10 kPa, duration: 10 min}",
    ]),
    "cyclic, held q, Toyoura, 100 kPa": ("toyoura", "drained", "100 kPa", "", [
        "strain_rate: {rate: 0.1 %/min, until: {q: 150 kPa}}",
        "cyclic: {cycles: 2, hold: 5 min, between: {q: [100 kPa, 200 kPa]}}",
    ]),
    "cyclic, stress rate, Miho, 50 kPa": ("miho", "drained", "50 kPa", "", [
        "strain_rate: {rate: 0.1 %/min, until: {q: 60 kPa}}",
        "cyclic: {cycles: 2, stress_rate: 5 kPa/min, between: {q: [40 kPa, 90 kPa]}}",
    ]),
    "relaxation and loading, Miho, 50 kPa": ("miho", "drained", "50 kPa", "", [
        "strain_rate: {rate: 1 %/min, until: {axial_strain: 1 %}}",
        "relaxation: {duration: 10 min}",
        "strain_rate: {rate: 0.01 %/min, until: {axial_strain: 1.2 %}}",
    ]),
}


def stepped_protocol(case) -> str:
    """The protocol text of one of STEPPED_CASES."""
    m, path, p, extra, stages = case
    key = "cell_pressure" if path == "drained" else "p"
    return STEPPED_HEAD.format(m=m, path=path, key=key, p=p, extra=extra) + "".join(f"  - {s}\n" for s in stages)


def sample_error(run, ref) -> float:
    """The largest axial-strain difference on the samples two runs share, relative to each stage's largest strain."""
    worst = 0.0
    for s, r in zip(run.stages, ref.stages):
        a, b = run.stage_samples(s.index), ref.stage_samples(r.index)
        ta, tb = run["time"][a], ref["time"][b]
        common, ia, ib = np.intersect1d(ta, tb, return_indices=True)
        if not common.size:
            continue
        ea, eb = run["axial_strain"][a][ia], ref["axial_strain"][b][ib]
        scale = max(float(np.max(np.abs(ref["axial_strain"][b]))), 1e-12)
        worst = max(worst, float(np.max(np.abs(ea - eb))) / scale)
    return worst


