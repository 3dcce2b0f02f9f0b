"""10^5 forward runs of the posterior: the sampler of `fit --sample` run long, timed.

    python benchmarks/posterior_runs.py                              # numpy, one process
    python benchmarks/posterior_runs.py --kernels compiled --workers 2

The problem is benchmarks/fit.py's (two tests, four parameters), its least-squares
optimum found first (not timed). The sampler then runs 64 walkers over 780 steps from
it: 100,490 forward runs with the noise summary. The chain is the same on any number
of processes (its R-hat is printed, to show it); only the time changes.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from fit import make_problem  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--kernels", default="numpy", help="numpy or compiled (triaxlab[fast])")
    ap.add_argument("--workers", type=int, default=1, help="processes for the walkers")
    ap.add_argument("--walkers", type=int, default=64)
    ap.add_argument("--steps", type=int, default=780)
    args = ap.parse_args()
    from triaxlab import kernels
    from triaxlab.calibration import fit, load_fit
    from triaxlab.calibration.objective import Objective
    from triaxlab.calibration.posterior import sample

    kernels.use(args.kernels)
    with tempfile.TemporaryDirectory() as tmp:
        spec = load_fit(make_problem(Path(tmp), seed=100))
        z = np.array([p.to_unit(v) for p, v in zip(spec.parameters, fit(spec).values.values())])
        obj = Objective(spec)
        clock = time.perf_counter()
        post = sample(obj, z, [], steps=args.steps, walkers=args.walkers, workers=args.workers)
        wall = time.perf_counter() - clock
    print(f"{obj.forward_runs:,} forward runs in {wall:.1f} s ({args.kernels}, {args.workers} process{'es' if args.workers > 1 else ''}, "
          f"{args.walkers} walkers x {args.steps} steps); R-hat " + ", ".join(f"{k} {v['rhat']:.3f}" for k, v in post.summary.items()))


if __name__ == "__main__":
    main()
