"""How the cost of a run grows: with the creep duration, the stages, the samples and the cases of a batch.

    python benchmarks/cost_growth.py        # prints the tables, writes docs/figures/cost_growth.png

Each point is the median of 5 in-process solves (triaxlab.run on a parsed protocol).
Expected: flat in the creep duration (the solver's steps grow with time), linear in
the stage count and in the samples. A batch (triaxlab.run_batch) of the creep study's
base protocol, its cell pressure varied: the time per case should fall with the batch
size and then stay flat (one timing each; the larger batches are long enough).
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path


import numpy as np

import triaxlab
from triaxlab.protocol import protocol_from_text

ROOT = Path(__file__).resolve().parent.parent
HEAD = "triaxlab: 1\nmaterial: miho\ninitial: {cell_pressure: 50 kPa}\nlimits: {stages: 100000, samples: 5000000}\n"


def timed(text: str) -> tuple[float, int]:
    proto = protocol_from_text(text)
    triaxlab.run(proto)
    times = []
    for _ in range(5):
        clock = time.perf_counter()
        r = triaxlab.run(proto)
        times.append(time.perf_counter() - clock)
    return statistics.median(times), int(r["time"].size)


def main() -> None:
    durations = [1.0, 1e2, 1e4, 1e6, 1e8]
    by_duration = [timed(HEAD + f"stages:\n  - creep: {{dq: 100 kPa, duration: {d:g} s}}\n") for d in durations]
    counts = [1, 10, 100, 1000]
    by_stages = [timed(HEAD + f"stages:\n  - repeat: {{times: {n}, stages: [{{creep: {{dq: 0.05 kPa, duration: 10 s}}}}]}}\n") for n in counts]
    spacings = [1e-4, 1e-5, 1e-6, 1e-7, 1e-8]
    by_samples = [
        timed(HEAD + f"output: {{max_strain_interval: {s:g}}}\nstages:\n  - strain_rate: {{rate: 0.1 %/min, until: {{axial_strain: 1 %}}}}\n")
        for s in spacings
    ]

    base = ROOT / "protocols" / "studies" / "creep_base.yaml"
    batch_sizes = [1, 10, 100, 1000, 10_000, 100_000]
    by_batch = []
    for n in batch_sizes:
        clock = time.perf_counter()
        triaxlab.run_batch(base, {"initial.cell_pressure": np.logspace(4, 5, n)})
        by_batch.append((time.perf_counter() - clock) / n)

    print("| creep duration | solve (ms) | samples |\n|---|---|---|")
    for d, (t, n) in zip(durations, by_duration):
        print(f"| {d:.0e} s | {t * 1e3:.2f} | {n} |")
    print("\n| stages | solve (ms) | per stage (ms) |\n|---|---|---|")
    for c, (t, n) in zip(counts, by_stages):
        print(f"| {c} | {t * 1e3:.1f} | {t * 1e3 / c:.2f} |")
    print("\n| samples | solve (ms) | per 1000 samples (ms) |\n|---|---|---|")
    for s, (t, n) in zip(spacings, by_samples):
        print(f"| {n:,} | {t * 1e3:.1f} | {t * 1e6 / n:.2f} |")

    print("\n| cases in a batch | per case (ms) |\n|---|---|")
    for n, t in zip(batch_sizes, by_batch):
        print(f"| {n:,} | {t * 1e3:.3f} |")

    from triaxlab.plot import pyplot

    plt = pyplot()
    fig, axes = plt.subplots(1, 4, figsize=(17, 3.8))
    axes[0].semilogx(durations, [t * 1e3 for t, _ in by_duration], "o-")
    axes[0].set_ylim(0, 2 * max(t * 1e3 for t, _ in by_duration))  # flat: a linear axis from 0 shows it
    axes[0].set_xlabel("creep duration (s)")
    axes[1].loglog(counts, [t * 1e3 for t, _ in by_stages], "o-", label="measured")
    axes[1].loglog(counts, [by_stages[0][0] * 1e3 * c for c in counts], ":", color="0.5", label="linear")
    axes[1].set_xlabel("stages")
    axes[1].legend(fontsize=8)
    n_samples = [n for _, n in by_samples]
    axes[2].loglog(n_samples, [t * 1e3 for t, _ in by_samples], "o-", label="measured")
    axes[2].loglog(n_samples, [by_samples[-1][0] * 1e3 * n / n_samples[-1] for n in n_samples], ":", color="0.5", label="linear")
    axes[2].set_xlabel("samples")
    axes[2].legend(fontsize=8)
    axes[3].loglog(batch_sizes, [t * 1e3 for t in by_batch], "o-")
    axes[3].set_xlabel("cases in one run_batch")
    for ax in axes[:3]:
        ax.set_ylabel("solve (ms)")
    axes[3].set_ylabel("per case (ms)")
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
    fig.suptitle("How the cost of a run grows (median of 5 solves)")
    fig.tight_layout()
    fig.savefig(ROOT / "docs" / "figures" / "cost_growth.png", dpi=110)
    print("\n-> docs/figures/cost_growth.png")


if __name__ == "__main__":
    main()
