"""The posterior's walkers on one process and on several, side by side (fit --sample --workers).

    python benchmarks/posterior_workers.py                 # 32 walkers a move, 2 processes
    python benchmarks/posterior_workers.py --walkers 16 --rounds 30

The problem is benchmarks/fit.py's (two tests, four parameters), its least-squares
optimum found first. Each round evaluates one move's walkers (emcee evaluates half
the ensemble at a time: 32 of the default 64) near the optimum, once in this process
and once split over the workers, in alternating order; the figure is the median of
the rounds' ratios, which a machine whose speed drifts leaves meaningful. The values
are checked to be the same bits both ways.
"""

from __future__ import annotations

import argparse
import statistics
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
    ap.add_argument("--walkers", type=int, default=32, help="walkers evaluated together (one move's half of the ensemble)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=20)
    ap.add_argument("--kernels", default="numpy", help="numpy or compiled (triaxlab[fast])")
    args = ap.parse_args()
    from triaxlab import kernels
    from triaxlab.calibration import fit, load_fit
    from triaxlab.calibration.objective import Objective
    from triaxlab.calibration.posterior import LogPosterior
    from triaxlab.memory import keep_freed_memory

    kernels.use(args.kernels)
    keep_freed_memory()  # as fit --sample does
    with tempfile.TemporaryDirectory() as tmp:
        spec = load_fit(make_problem(Path(tmp), seed=100))
        z = np.array([p.to_unit(v) for p, v in zip(spec.parameters, fit(spec).values.values())])
        alone, spread = LogPosterior(Objective(spec), {}, z), LogPosterior(Objective(spec), {}, z)
        rng = np.random.default_rng(1)
        with spread.spread_over(args.workers):
            first = np.clip(z + 0.002 * rng.standard_normal((args.walkers, z.size)), 0.0, 1.0)
            assert np.array_equal(alone(first), spread(first)), "the processes changed a value"
            ratios, times = [], {"alone": [], "spread": []}
            for k in range(args.rounds):
                zs = np.clip(z + 0.002 * rng.standard_normal((args.walkers, z.size)), 0.0, 1.0)
                took = {}
                for name in (("alone", "spread") if k % 2 else ("spread", "alone")):
                    lp = alone if name == "alone" else spread
                    clock = time.perf_counter()
                    lp(zs)
                    took[name] = time.perf_counter() - clock
                    times[name].append(took[name])
                ratios.append(took["spread"] / took["alone"])
    med = {k: statistics.median(v) * 1e3 for k, v in times.items()}
    print(f"{args.walkers} walkers a move, kernels {args.kernels}: one process {med['alone']:.1f} ms, "
          f"{args.workers} processes {med['spread']:.1f} ms (medians of {args.rounds} rounds)")
    print(f"ratio, {args.workers} processes / one: median {statistics.median(ratios):.2f} (min {min(ratios):.2f}, max {max(ratios):.2f}); the same values both ways")


if __name__ == "__main__":
    main()
