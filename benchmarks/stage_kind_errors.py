"""The error each accuracy preset delivers on every stage kind, against an independent reference.

    python benchmarks/stage_kind_errors.py

Each case runs at fast, default and high, and under `reference` (rtol 1e-12, the exact
creep quadrature). A run's samples lie on a clock that does not depend on the solver's
steps, so the two share their sample times; on each shared sample the axial strain is
compared, relative to the stage's largest axial strain. The figure per case is the
largest over its stages and samples: what the presets table in docs/performance.md bounds.
"""

from __future__ import annotations

import sys

import numpy as np

import triaxlab

HEAD = "triaxlab: 1\nmaterial: {m}\npath: {path}\ninitial: {{{key}: {p}}}\n{extra}stages:\n"
CASES = {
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


def protocol(case) -> str:
    m, path, p, extra, stages = case
    key = "cell_pressure" if path == "drained" else "p"
    return HEAD.format(m=m, path=path, key=key, p=p, extra=extra) + "".join(f"  - {s}\n" for s in stages)


def error(run, ref) -> float:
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


def main() -> None:
    presets = ("fast", "default", "high")
    print("| case | " + " | ".join(presets) + " |")
    print("|---|" + "---|" * len(presets))
    largest = dict.fromkeys(presets, 0.0)
    for name, case in CASES.items():
        text = protocol(case)
        ref = triaxlab.run(text, accuracy="reference")
        row = []
        for preset in presets:
            e = error(triaxlab.run(text, accuracy=preset), ref)
            largest[preset] = max(largest[preset], e)
            row.append(f"{e:.2g}")
        print(f"| {name} | " + " | ".join(row) + " |", flush=True)
    print("| largest | " + " | ".join(f"{largest[p]:.2g}" for p in presets) + " |")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
