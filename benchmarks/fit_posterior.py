"""The Bayesian route (`triaxlab fit --sample`) measured: coverage of its credible intervals over noise seeds, and cost.

The problem is benchmarks/fit.py's (the synthetic rate-jump and multi-stage creep
tests; M, A0, gamma_r1 and I0 inside the fit file's bounds). For each noise seed the
posterior is sampled (emcee, walkers started from the least-squares optimum's
Laplace approximation) and the truth is checked against each 95 % credible interval.
With GrainLearning importable (run this script with the interpreter that
benchmarks/fit_grainlearning.py --setup makes), GrainLearning's filter runs on the
first seed in the same process, and both wall times and errors are printed side by side.

    python benchmarks/fit_posterior.py --seeds 20                 # 16 walkers x 300 steps, one process
    python benchmarks/fit_posterior.py --seeds 20 --workers 2     # the walkers on two processes
    python benchmarks/fit_posterior.py --seeds 3 --kernels compiled
    benchmarks/.venv-grainlearning/bin/python benchmarks/fit_posterior.py --seeds 1   # with emcee installed there
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from fit import TRUTH, errors, make_problem  # noqa: E402

from triaxlab.calibration import fit, load_fit  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--steps", type=int, default=300, help="sampler steps per walker (the first half is burn-in)")
    ap.add_argument("--walkers", type=int, default=16, help="sampler walkers (the package's default is 8 per parameter and at least 32)")
    ap.add_argument("--workers", type=int, default=1, help="processes for the walkers (triaxlab fit --workers)")
    ap.add_argument("--json", type=Path, help="write the figures to this file too")
    ap.add_argument("--kernels", default="numpy", help="numpy or compiled (triaxlab[fast]): the forward runs' inner loops")
    args = ap.parse_args()
    from triaxlab import kernels

    kernels.use(args.kernels)
    inside = {k: 0 for k in TRUTH}
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n, seed in enumerate(range(100, 100 + args.seeds)):
            sub = Path(tmp) / f"seed{seed}"
            sub.mkdir()
            spec = load_fit(make_problem(sub, seed))
            clock = time.perf_counter()
            result = fit(spec, sample=True, steps=args.steps, walkers=args.walkers, workers=args.workers)
            wall = time.perf_counter() - clock
            post = result.posterior
            medians = {k: post.summary[k]["median"] for k in TRUTH}
            hit = {k: post.summary[k]["ci95"][0] <= TRUTH[k] <= post.summary[k]["ci95"][1] for k in TRUTH}
            for k in TRUTH:
                inside[k] += hit[k]
            rows.append({"seed": seed, "wall_time_s": wall, "posterior_wall_time_s": post.wall_time_s, "forward_runs": post.forward_runs,
                         "median_relative_error": errors(medians), "inside": hit, "rhat": {k: post.summary[k]["rhat"] for k in TRUTH}})
            print(f"seed {seed}: {wall:.1f} s in all ({post.wall_time_s:.1f} s sampling, {post.forward_runs} forward runs); "
                  + ", ".join(f"{k} {'in' if hit[k] else 'OUT'} ({errors(medians)[k]:.1e})" for k in TRUTH), flush=True)
        report = {"kernels": args.kernels, "seeds": args.seeds, "steps": args.steps, "walkers": args.walkers, "workers": args.workers, "coverage": {k: inside[k] / args.seeds for k in TRUTH}, "runs": rows}
        print(f"coverage of the 95 % credible intervals over {args.seeds} seeds: "
              + ", ".join(f"{k} {inside[k] / args.seeds * 100:.0f} %" for k in TRUTH))
        rhats = {k: sorted(r["rhat"][k] for r in rows) for k in TRUTH}
        print("split R-hat over the walkers (median, largest): " + ", ".join(f"{k} {v[len(v) // 2]:.2f}, {v[-1]:.2f}" for k, v in rhats.items()))
        walls = sorted(r["wall_time_s"] for r in rows)
        print(f"wall time per fit with sampling: median {walls[len(walls) // 2]:.1f} s (min {walls[0]:.1f}, max {walls[-1]:.1f})")
        try:
            import grainlearning  # noqa: F401
        except ImportError:
            print("GrainLearning is not importable here: run benchmarks/fit_grainlearning.py for its figures")
        else:
            import subprocess

            clock = time.perf_counter()
            subprocess.run([sys.executable, str(HERE / "fit_grainlearning.py")], check=True)
            report["grainlearning_wall_time_s"] = time.perf_counter() - clock
            print(f"GrainLearning (with its own least-squares reference fit): {report['grainlearning_wall_time_s']:.1f} s")
    if args.json:
        args.json.write_text(json.dumps(report, indent=2, default=float))


if __name__ == "__main__":
    main()
