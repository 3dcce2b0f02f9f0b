"""`triaxlab fit` against GrainLearning's iterative Bayesian filter on the same problem.

GrainLearning is installed for this comparison only, in its own environment:

    python benchmarks/fit_grainlearning.py --setup     # makes benchmarks/.venv-grainlearning
    benchmarks/.venv-grainlearning/bin/python benchmarks/fit_grainlearning.py

The problem is benchmarks/fit.py's: the synthetic rate-jump and multi-stage creep
tests, four parameters (M, A0, gamma_r1, log10 I0) inside the same bounds. GrainLearning
drives triaxlab's forward model through its callback (the same parsed protocols and
the same comparison of each measured point as `triaxlab fit`); after each of its
iterations the most probable parameter set is compared with the truth. The figure is
the number of forward runs each needs to bring every parameter within the error that
`triaxlab fit` reaches.
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
VENV = HERE / ".venv-grainlearning"


def setup() -> None:
    subprocess.run([sys.executable, "-m", "venv", str(VENV)], check=True)
    pip = [str(VENV / "bin" / "python"), "-m", "pip", "install", "-q"]
    subprocess.run(pip + ["grainlearning==2.0.5"], check=True)
    subprocess.run(pip + ["-e", str(HERE.parent)], check=True)
    print(f"ready: {VENV}/bin/python {Path(__file__).name}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--setup", action="store_true", help="create the environment with GrainLearning, then stop")
    ap.add_argument("--samples", type=int, default=20, help="GrainLearning samples per iteration")
    ap.add_argument("--iterations", type=int, default=12)
    args = ap.parse_args()
    if args.setup:
        setup()
        return
    try:
        from grainlearning import BayesianCalibration
        from grainlearning.dynamic_systems import DynamicSystem
    except ImportError:
        sys.exit(f"GrainLearning is not installed here; run: python {sys.argv[0]} --setup")

    sys.path.insert(0, str(HERE))
    from fit import TRUTH, errors, make_problem

    from triaxlab.calibration import fit, load_fit
    from triaxlab.calibration.forward import Q
    from triaxlab.calibration.objective import Objective

    with tempfile.TemporaryDirectory() as tmp:
        spec = load_fit(make_problem(Path(tmp), seed=1))
        ours = fit(spec)
        target = errors(ours.values)
        obj = Objective(spec)
        names = [p.name for p in spec.parameters]
        # GrainLearning sees one observable: every compared point, scaled like triaxlab's residuals.
        first = obj.predictions(np.full(len(names), 0.5))
        measured = np.concatenate([m.measured(p.quantity) / np.where(p.quantity == Q, s[Q], s[1]) for m, p, s in zip(obj.models, first, obj.scales)])
        lows = [math.log10(p.low) if p.log else p.low for p in spec.parameters]
        highs = [math.log10(p.high) if p.log else p.high for p in spec.parameters]
        history = []

        def callback(calib):
            sims = []
            for row in calib.system.param_data:
                z = [p.to_unit(10**v if p.log else v) for p, v in zip(spec.parameters, row)]
                preds = obj.predictions(np.array(z))
                sim = np.concatenate([np.nan_to_num(p.value, nan=1e3) / np.where(p.quantity == Q, s[Q], s[1]) for p, s in zip(preds, obj.scales)])
                sims.append(sim[None, :])
            calib.system.set_sim_data(np.array(sims))

        calib = BayesianCalibration.from_dict({
            "num_iter": args.iterations,
            "callback": callback,
            "system": {
                "system_type": DynamicSystem,
                "param_names": names,
                "param_min": lows,
                "param_max": highs,
                "num_samples": args.samples,
                "obs_data": measured[None, :],
                "ctrl_data": np.arange(measured.size, dtype=float),
                "sim_name": "triaxlab",
            },
            "inference": {"Bayes_filter": {"ess_target": 0.3}, "sampling": {"max_num_components": 2}},
            "save_fig": -1,
        })
        calib.system.backup_sim_data = lambda: None  # nothing on disk to move
        reached = None
        for it in range(args.iterations):
            stop = calib.run_one_iteration()
            best = calib.get_most_prob_params()
            values = {n: (10**v if p.log else v) for n, p, v in zip(names, spec.parameters, best)}
            err = errors(values)
            history.append((obj.forward_runs, err))
            print(f"GrainLearning iteration {it + 1}: {obj.forward_runs} forward runs, errors "
                  + ", ".join(f"{k} {v:.2e}" for k, v in err.items()))
            if reached is None and all(err[k] <= target[k] for k in TRUTH):
                reached = obj.forward_runs
            if stop:
                break
        print()
        print(f"triaxlab fit: {ours.forward_runs} forward runs, errors " + ", ".join(f"{k} {v:.2e}" for k, v in target.items()))
        if reached is None:
            worst = history[-1][1]
            print(f"GrainLearning: not within those errors after {history[-1][0]} forward runs "
                  f"(last errors: " + ", ".join(f"{k} {v:.2e}" for k, v in worst.items()) + ")")
        else:
            print(f"GrainLearning: within those errors after {reached} forward runs")


if __name__ == "__main__":
    main()
