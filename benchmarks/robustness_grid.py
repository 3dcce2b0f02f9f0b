"""Run the grid of extreme cases and write docs/robustness.md: what each case returned.

    python benchmarks/robustness_grid.py            # writes docs/robustness.md
"""

from __future__ import annotations

import math
import platform
import sys
import time
from pathlib import Path

import numpy as np

import triaxlab
from triaxlab.errors import InputError
from triaxlab.materials import load_material_file
from triaxlab.protocol import protocol_from_text
from triaxlab.resources import shipped_dir

ROOT = Path(__file__).resolve().parents[1]
MATERIALS = ("yurakucho", "miho", "toyoura")
PRESSURES = (1.0, 50.0, 1e3, 100e3, 10e6)


def mu1_limit(mat: str, s3: float) -> float:
    m = load_material_file(shipped_dir("materials") / f"{mat}.yaml")
    k = math.sqrt(3) * m.mu1
    return k * s3 / (1 - k / 3)


def scenarios(mat: str, s3: float):
    lim = mu1_limit(mat, s3)
    yield "strain rate 1e-12 then 1 1/s, unload to q = 0", (
        "  - strain_rate: {rate: 1e-12 1/s, until: {axial_strain: 1e-6}}\n"
        "  - strain_rate: {rate: 1 1/s, until: {axial_strain: 2 %}}\n"
        "  - strain_rate: {rate: -1e-3 1/s, until: {q: 0 Pa}}\n"
    )
    for level in (0.3, 0.9, 0.999, 1.001):
        yield f"creep at {level:g} of the mu1 limit, 1e8 s", f"  - creep: {{q: {level * lim!r} Pa, duration: 1e8 s}}\n"
    yield "creep at 0.5 of the limit for 1 s, unload to q = 0", f"  - creep: {{q: {0.5 * lim!r} Pa, duration: 1 s}}\n  - creep: {{q: 0 Pa, duration: 100 s}}\n"
    yield "ramp to failure at 1 kPa/s", "  - stress_rate: {rate: 1 kPa/s, until: {axial_strain: 20 %}}\n"


def run_case(mat: str, s3: float, stages: str, extra: str = "") -> tuple[str, float, int, bool]:
    text = f"triaxlab: 1\nmaterial: {mat}\ninitial: {{cell_pressure: {s3!r} Pa}}\n{extra}stages:\n{stages}"
    t0 = time.perf_counter()
    try:
        r = triaxlab.run(protocol_from_text(text))
    except InputError as exc:
        return f"input error: {exc.message}", time.perf_counter() - t0, 0, True
    dt = time.perf_counter() - t0
    finite = all(np.all(np.isfinite(v)) for v in r.data.values())
    outcome = "complete" if r.complete else r.stopped_reason.split(": ", 1)[1]
    return outcome, dt, int(r["time"].size), finite


def main() -> None:
    rows = []
    for mat in MATERIALS:
        for s3 in PRESSURES:
            for label, stages in scenarios(mat, s3):
                rows.append((mat, s3, label) + run_case(mat, s3, stages))
    for mat in MATERIALS:
        for I0 in (1e-15, 1e-1):
            stages = "  - strain_rate: {rate: 0.1 %/min, until: {axial_strain: 0.5 %}}\n  - creep: {dq: 5 kPa, duration: 1 d}\n"
            extra = "solver: {rtol: 1e-12, atol: 1e-20}\n"
            text_mat = f"{{base: {mat}, I0: {I0!r}}}"
            rows.append((f"{mat}, I0 = {I0:g}, rtol 1e-12", 20e3, "loading then 5 kPa step held 1 d") + run_case(text_mat, 20e3, stages, extra))
    lines = [
        "# Robustness at the extremes",
        "",
        "Each row is one protocol run from the isotropic state on a drained path.",
        "\"finite\" means no NaN or inf in any dataset. Runs that stop early do so with",
        "exit code 3 and the recorded reason shown. The property-based tests in",
        "`tests/test_robustness.py` cover the same ranges at random, and check the",
        "invariants: time increases, γ is continuous across steps, q = q^s + q^v to",
        "rounding, a held q gives a monotone γ, and the creep rate equals the model's",
        "inverse.",
        "",
        "Hostile inputs (tags, alias bombs, infinite values, pipes, full disks, ...) and what each",
        "returned are in [robustness_attacks.md](robustness_attacks.md), produced by `python benchmarks/attacks.py`.",
        "",
        "Random multi-stage protocols (every stage kind, either path, 1 Pa to 10 MPa, random",
        "overrides of the sands' parameters, the rate-independent law, no cap) are run alone, under",
        "`reference` and in a batch, and checked against each other and the invariants by",
        "`python benchmarks/fuzz_protocols.py` (`--batch`: random material tables, each case",
        "against itself alone). It prints each disagreement it finds.",
        "The disagreements it still finds lie next to Miho's μ1 (below its μs) under stress control,",
        "where the rate inverse ceases to exist: where a run stops there (at the step that fails,",
        "which moves with the tolerance), and, under `reference`, stepping at rtol 1e-12 running",
        "out of its 1,000,000 steps (the stop says so). `--verify` shows the first.",
        "",
        f"Produced by `python benchmarks/robustness_grid.py` on {platform.machine()}, Python {sys.version.split()[0]}.",
        "",
        "| material | σ3 | case | outcome | wall time | samples | finite |",
        "|---|---|---|---|---|---|---|",
    ]
    for mat, s3, label, outcome, dt, n, finite in rows:
        lines.append(f"| {mat} | {s3:g} Pa | {label} | {outcome} | {dt * 1e3:.0f} ms | {n} | {'yes' if finite else 'NO'} |")
    ok = sum(1 for r in rows if r[-1])
    lines += ["", f"{len(rows)} cases; {ok} ended with finite results; the slowest took {max(r[4] for r in rows) * 1e3:.0f} ms.", ""]
    (ROOT / "docs" / "robustness.md").write_text("\n".join(lines))
    print(f"{len(rows)} cases, {ok} finite, slowest {max(r[4] for r in rows):.2f} s -> docs/robustness.md")


if __name__ == "__main__":
    main()
