"""Calibration measured: `triaxlab fit` against the loop a user writes by hand, side by side.

The problem: the synthetic example (examples/synthetic), a rate-jump test and a
multi-stage creep test of a sand with known parameters, read every 10 s with 0.5 %
noise on q and 1e-5 on axial strain, fitted for M, A0, gamma_r1 and log I0.

The hand-written loop is scipy.optimize.least_squares around triaxlab.run, reloading
the protocol on every call, started from a reasonable guess (every parameter 10 %
off, I0 a factor 2 off). `triaxlab fit` starts from the bounds alone.

    python benchmarks/fit.py                 # recovery and cost, 50-seed coverage
    python benchmarks/fit.py --seeds 10      # quicker coverage
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import triaxlab
from triaxlab.calibration import fit, load_fit
from triaxlab.calibration.synthetic import add_noise, logger_readings, write_gdslab_csv
from triaxlab.labdata import read_lab_data
from triaxlab.protocol import load_protocol

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "synthetic"
TRUTH = {"M": 2.267, "A0": 1105.0, "gamma_r1": 0.002, "I0": 1.2649e-8}
TESTS = ("rate_jumps", "multistage_creep")


def make_problem(folder: Path, seed: int) -> Path:
    """Copy the example's protocols and fit file into folder, with fresh noisy data for this seed."""
    for name in ("synthetic_fit.yaml", "synthetic_sand.yaml") + tuple(f"{t}.yaml" for t in TESTS):
        shutil.copy(EXAMPLE / name, folder / name)
    rng = np.random.default_rng(seed)
    for name in TESTS:
        readings = add_noise(logger_readings(load_protocol(folder / f"{name}.yaml"), 10.0), rng)
        write_gdslab_csv(readings, folder / f"{name}.csv", test_name=name)
    return folder / "synthetic_fit.yaml"


def hand_loop(folder: Path) -> dict:
    """What a user writes today: least_squares around triaxlab.run, the protocol reloaded on each call."""
    from scipy.optimize import least_squares

    data = {name: read_lab_data(folder / f"{name}.csv") for name in TESTS}
    runs = [0]

    def residuals(x):
        M, A0, g1, log_I0 = x
        sets = [f"material.M={M}", f"material.A0={A0}", f"material.gamma_r1={g1}", f"material.I0={10 ** log_I0}"]
        out = []
        for name in TESTS:
            runs[0] += 1
            r = triaxlab.run(folder / f"{name}.yaml", overrides=sets)
            d = data[name]
            if name == "rate_jumps":
                model = np.interp(d["axial_strain"], r["axial_strain"], r["deviatoric_stress"])
                out.append((model - d["q"]) / 1e3)
            else:
                model = np.interp(d["time"], r["time"], r["axial_strain"])
                out.append((model - d["axial_strain"]) * 1e3)
        return np.concatenate(out)

    x0 = [TRUTH["M"] * 1.1, TRUTH["A0"] * 0.9, TRUTH["gamma_r1"] * 1.1, math.log10(TRUTH["I0"] * 2)]
    clock = time.perf_counter()
    res = least_squares(residuals, x0, bounds=([1.5, 300, 2e-4, -10], [2.9, 5000, 0.02, -6]))
    wall = time.perf_counter() - clock
    values = {"M": res.x[0], "A0": res.x[1], "gamma_r1": res.x[2], "I0": 10 ** res.x[3]}
    return {"values": values, "forward_runs": runs[0], "wall_time_s": wall}


def errors(values: dict) -> dict:
    return {k: abs(values[k] / TRUTH[k] - 1) for k in TRUTH}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=50, help="noise seeds for the coverage figure")
    ap.add_argument("--json", type=Path, help="write the figures to this file too")
    args = ap.parse_args()
    report: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        fit_file = make_problem(folder, seed=1)
        hand = hand_loop(folder)  # first, so that both see warm caches alike
        hand = hand_loop(folder)
        spec = load_fit(fit_file)
        fit(spec)  # warm-up: one-off imports (scipy.stats for the Sobol points) are not part of either figure
        result = fit(spec)
        ours = {
            "values": result.values,
            "forward_runs": result.forward_runs,
            "wall_time_s": result.wall_time_s,
            "inside_ci95": {k: p["ci95"][0] <= TRUTH[k] <= p["ci95"][1] for k, p in result.parameters.items()},
        }
        report["recovery"] = {
            "hand_loop": hand | {"relative_error": errors(hand["values"])},
            "triaxlab_fit": ours | {"relative_error": errors(result.values)},
            "wall_time_ratio_fit_over_hand": result.wall_time_s / hand["wall_time_s"],
        }
        print("recovery (seed 1)         hand loop (good start)    triaxlab fit (bounds only)")
        for k in TRUTH:
            print(f"  {k:<10} error      {errors(hand['values'])[k]:>12.2e}              {errors(result.values)[k]:>12.2e}"
                  f"   truth inside 95 %: {ours['inside_ci95'][k]}")
        print(f"  forward runs           {hand['forward_runs']:>12d}              {result.forward_runs:>12d}")
        print(f"  wall time (s)          {hand['wall_time_s']:>12.3f}              {result.wall_time_s:>12.3f}"
              f"   ratio {result.wall_time_s / hand['wall_time_s']:.2f}")

        inside = {k: 0 for k in TRUTH}
        worst = {k: 0.0 for k in TRUTH}
        for seed in range(100, 100 + args.seeds):
            sub = folder / f"seed{seed}"
            sub.mkdir()
            r = fit(load_fit(make_problem(sub, seed)))
            for k, p in r.parameters.items():
                inside[k] += p["ci95"][0] <= TRUTH[k] <= p["ci95"][1]
                worst[k] = max(worst[k], abs(p["value"] / TRUTH[k] - 1))
            print(f"\rcoverage: seed {seed - 99}/{args.seeds}", end="", file=sys.stderr)
        print("", file=sys.stderr)
        report["coverage"] = {"seeds": args.seeds, "inside_ci95": {k: inside[k] / args.seeds for k in TRUTH}, "worst_relative_error": worst}
        print(f"coverage over {args.seeds} noise seeds (truth inside the 95 % interval):")
        for k in TRUTH:
            print(f"  {k:<10} {inside[k] / args.seeds * 100:5.1f} %   worst error {worst[k]:.2e}")
    if args.json:
        args.json.write_text(json.dumps(report, indent=2, default=float))


if __name__ == "__main__":
    main()
