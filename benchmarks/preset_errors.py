"""The creep error each accuracy preset delivers on the samples users get, for both creep methods.

    python benchmarks/preset_errors.py

Every output sample of each creep stage is compared with the exact solution: the
time the exact quadrature t(gamma) = integral dgamma / f needs to reach the
sample's strain (tests/test_creep_accuracy.py's independent reference). The cases
are that test's three, the seven steps of Fig. 3 and the creep of Fig. 6a.
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

import warnings  # noqa: E402

import numpy as np  # noqa: E402

from test_creep_accuracy import CASES, creep_error, strain_error  # noqa: E402

import triaxlab  # noqa: E402
from triaxlab.protocol import SolverSettings, load_protocol  # noqa: E402


def protocol_errors(name: str, preset: str, creep: str) -> float:
    proto = load_protocol(ROOT / "protocols" / f"{name}.yaml")
    proto = replace(proto, solver=replace(SolverSettings.preset(preset), creep=creep))
    r = triaxlab.run(proto)
    par = proto.material.model()
    worst = 0.0
    for s in r.stages:
        if s.kind != "creep":
            continue
        # From the stage's start (its first state may be the previous stage's last sample), at the held q.
        sel = r.stage_samples(s.index, from_start=True)
        q = r["deviatoric_stress"][sel]
        keep = np.abs(q - q[-1]) <= 1e-12 * abs(q[-1])
        t = r["time"][sel][keep] - s.start_time
        err = strain_error(par, float(q[-1]), float(r["mean_effective_stress"][sel][keep][0]), t, r["shear_strain"][sel][keep])
        worst = max(worst, float(err.max()))
    return worst


def main() -> None:
    # The independent reference's own quad reports when it reaches rounding: that is its floor, not news.
    warnings.simplefilter("ignore")
    print("| creep method | preset | " + " | ".join(list(CASES) + ["fig3 (7 steps)", "fig6a creep"]) + " | largest |")
    print("|---" * (len(CASES) + 5) + "|")
    for creep in ("quadrature", "stepping"):
        for preset in ("fast", "default", "high"):
            errors = [float(creep_error(name, preset, creep)[0].max()) for name in CASES]
            errors += [protocol_errors("fig3_yurakucho_multistage_creep", preset, creep), protocol_errors("fig6a_miho_rate_jumps", preset, creep)]
            print(f"| {creep} | {preset} | " + " | ".join(f"{e:.2g}" for e in errors) + f" | **{max(errors):.2g}** |")


if __name__ == "__main__":
    main()
