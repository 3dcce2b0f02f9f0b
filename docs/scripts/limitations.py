"""Draw docs/figures/limitations.png: what the model does not describe, each from a real run.

    python docs/scripts/limitations.py
"""

from dataclasses import replace
from pathlib import Path

import numpy as np

import triaxlab
from triaxlab.calibration import fit
from triaxlab.plot import pyplot

ROOT = Path(__file__).resolve().parents[2]


def run(text: str):
    return triaxlab.run(text)


def main() -> None:
    plt = pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(11, 8.2))

    # (a) creep ends where q meets q^s: a 7-day and a 27-year creep give the same strain
    ax = axes[0, 0]
    for days, style in ((7, "-"), (27 * 365, "--")):
        r = run(
            "triaxlab: 1\nmaterial: miho\ninitial: {cell_pressure: 50 kPa}\nstages:\n"
            "  - strain_rate: {rate: 0.0625 %/min, until: {q: 150 kPa}}\n"
            f"  - creep: {{dq: 20 kPa, duration: {days} d}}\n"
        )
        sel = (r["stage"] == 1) & (r["time"] > r.stages[1].start_time)
        t = r["time"][sel] - r.stages[1].start_time
        ax.semilogx(t / 86400, (r["axial_strain"][sel] - r.stages[0].axial_strain_end) * 100, style, label=f"{days:g} d: final {r.stages[1].axial_strain_end * 100:.4f} %")
    ax.set_xlabel("time since the load step (days)")
    ax.set_ylabel("creep strain $\\Delta\\varepsilon_a$ (%)")
    ax.set_title("(a) creep stops once q reaches q$^s$: no secondary creep")
    ax.legend(fontsize=8)

    # (b) unloading retraces loading: no hysteresis, no permanent strain
    ax = axes[0, 1]
    r = run(
        "triaxlab: 1\nmaterial: miho\ninitial: {cell_pressure: 50 kPa}\nstages:\n"
        "  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 1.5 %}}\n"
        "  - strain_rate: {rate: -0.0625 %/min, until: {q: 0 kPa}}\n"
    )
    for k, label in ((0, "loading"), (1, "unloading")):
        sel = r["stage"] == k
        ax.plot(r["axial_strain"][sel] * 100, r["deviatoric_stress"][sel] / 1e3, "-" if k == 0 else "--", label=label)
    ax.set_xlabel("axial strain $\\varepsilon_a$ (%)")
    ax.set_ylabel("q (kPa)")
    ax.set_title(f"(b) unloading is reversible: back to {r.stages[1].axial_strain_end * 100:.3f} % at q = 0")
    ax.legend(fontsize=8)

    # (c) relaxation: q drops at once to q^s and stays flat
    ax = axes[1, 0]
    r = run(
        "triaxlab: 1\nmaterial: miho\ninitial: {cell_pressure: 50 kPa}\nstages:\n"
        "  - strain_rate: {rate: 0.625 %/min, until: {axial_strain: 1 %}}\n"
        "  - relaxation: {duration: 1 h}\n"
    )
    ax.plot(r["time"] / 60, r["deviatoric_stress"] / 1e3, "k-")
    ax.axvline(r.stages[1].start_time / 60, color="0.6", ls=":", lw=0.8)
    ax.set_xlabel("time (min)")
    ax.set_ylabel("q (kPa)")
    drop = (r.stages[0].q_end - r.stages[1].q_end) / 1e3
    ax.set_title(f"(c) relaxation: an instant drop of {drop:.1f} kPa, then flat")

    # (d) no volumetric strain, no peak, no softening: a dense sand against the fitted model
    ax = axes[1, 1]
    result = fit(ROOT / "examples" / "dobrany" / "dobrany_fit.yaml", starts=8)
    test = result.spec.tests[0]
    model = triaxlab.run(replace(test.protocol, material=test.protocol.material.with_values(**result.values)))
    full = test.all_data
    ax.plot(full["axial_strain"] * 100, full["q"] / 1e3, "o", ms=2.5, mfc="none", color="k", label="Dobrany sand, 50 kPa (measured)")
    ax.plot(model["axial_strain"] * 100, model["deviatoric_stress"] / 1e3, "-", color="C0", label="model fitted up to the peak")
    ax.set_xlabel("axial strain $\\varepsilon_a$ (%)")
    ax.set_ylabel("q (kPa)")
    ax.set_title("(d) no dilatancy, no peak, no softening")
    ax.legend(fontsize=8)

    for ax in axes.flat:
        ax.grid(alpha=0.3)
    fig.suptitle("What the model does not describe (each panel a triaxlab run)")
    out = ROOT / "docs" / "figures" / "limitations.png"
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(out)


if __name__ == "__main__":
    main()
