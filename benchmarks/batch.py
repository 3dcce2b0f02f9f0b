"""Many cases at once: `triaxlab.run_batch` against single runs, side by side in one process.

    python benchmarks/batch.py                     # 10,000 Fig. 6a cases, and the cost curve
    python benchmarks/batch.py --cases 2000 --curve 1,10,100,1000
    python benchmarks/batch.py --kernels compiled   # on the compiled kernels (triaxlab[fast])

- Fig. 6a: the rate-jump protocol with M, A0, gamma_r1 and I0 drawn at random for
  each case (one core). The batch's time per case (then the time to read every
  derived dataset of every case, which a batch evaluates when first read) against `triaxlab.run` in a loop
  over the first --single cases, and the largest difference between the two on
  those cases (relative to each dataset's largest value).
- cost curve: time per case of a batch against its size, for Fig. 6a and for the
  small creep protocol of the study benchmarks (protocols/studies/creep_base.yaml).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import triaxlab

ROOT = Path(__file__).resolve().parents[1]
FIG6A = ROOT / "protocols" / "fig6a_miho_rate_jumps.yaml"
CREEP = ROOT / "protocols" / "studies" / "creep_base.yaml"


def fig6a_table(n: int, seed: int = 1) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {
        "material.M": rng.uniform(2.0, 2.5, n),
        "material.A0": rng.uniform(900.0, 1300.0, n),
        "material.gamma_r1": rng.uniform(1e-3, 4e-3, n),
        "material.I0": 10 ** rng.uniform(-7.0, -6.0, n),
    }


def creep_table(n: int) -> dict[str, np.ndarray]:
    return {"initial.cell_pressure": np.logspace(4, 5, n)}


def batch_seconds(source: Path, table: dict) -> tuple[float, object]:
    t0 = time.perf_counter()
    batch = triaxlab.run_batch(source, table)
    return time.perf_counter() - t0, batch


def single_seconds(source: Path, table: dict, n: int) -> tuple[float, list]:
    results = []
    t0 = time.perf_counter()
    for i in range(n):
        sets = [f"{key}={float(values[i])!r}" for key, values in table.items()]
        if "initial.cell_pressure" in table:
            sets = [f"initial.cell_pressure={float(table['initial.cell_pressure'][i])!r} Pa"]
        results.append(triaxlab.run(source, overrides=sets))
    return time.perf_counter() - t0, results


def largest_difference(batch, singles: list) -> float:
    worst = 0.0
    for i, single in enumerate(singles):
        got = batch[i]
        for name, expected in single.data.items():
            if got.data[name].shape != expected.shape:
                return float("inf")
            scale = max(float(np.max(np.abs(expected))), 1e-300)
            worst = max(worst, float(np.max(np.abs(got.data[name] - expected))) / scale)
    return worst


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", type=int, default=10_000)
    ap.add_argument("--single", type=int, default=200)
    ap.add_argument("--curve", default="1,10,100,1000,10000")
    ap.add_argument("--creep-curve", default="1,10,100,1000,10000,100000")
    ap.add_argument("--kernels", default="numpy", help="numpy or compiled")
    args = ap.parse_args()
    from triaxlab import kernels

    kernels.use(args.kernels)
    if args.kernels == "compiled":  # the kernels compiled (or loaded from the cache) before the clock starts
        triaxlab.run_batch(FIG6A, fig6a_table(2, seed=9))

    table = fig6a_table(args.cases)
    t_batch, batch = batch_seconds(FIG6A, table)
    # The derived datasets are evaluated when first read: reading all of them, for every case.
    t0 = time.perf_counter()
    for name in batch.data:
        batch.data[name]
    t_read = time.perf_counter() - t0
    t_single, singles = single_seconds(FIG6A, table, args.single)
    out = {
        "kernels": args.kernels,
        "fig6a": {
            "cases": args.cases,
            "batch_ms_per_case": t_batch / args.cases * 1e3,
            "reading_every_dataset_ms_per_case": t_read / args.cases * 1e3,
            "single_ms_per_case": t_single / args.single * 1e3,
            "speedup": (t_single / args.single) / (t_batch / args.cases),
            "statuses": {s: int(np.sum(batch.status == s)) for s in sorted(set(batch.status))},
            "samples_per_case": float(np.mean(np.diff(batch.offsets))),
            "largest_difference_to_single_runs": largest_difference(batch, singles),
        }
    }
    del batch, singles
    curve = {}
    for n in [int(x) for x in args.curve.split(",") if x]:
        seconds, _ = batch_seconds(FIG6A, fig6a_table(n, seed=2))
        curve[n] = seconds / n * 1e3
    creep = {}
    for n in [int(x) for x in args.creep_curve.split(",") if x]:
        seconds, _ = batch_seconds(CREEP, creep_table(n))
        creep[n] = seconds / n * 1e3
    out["ms_per_case_by_batch_size"] = {"fig6a": curve, "creep_base": creep}
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
