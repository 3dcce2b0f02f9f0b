"""A whole `triaxlab fit` process against a whole hand-written least_squares script doing the same fit, cold.

    python benchmarks/fit_cold_start.py --make DIR      # the synthetic problem's files in DIR
    python benchmarks/fit_cold_start.py --hand DIR      # the script a user writes: least_squares around triaxlab.run
    triaxlab fit DIR/synthetic_fit.yaml -o DIR/out --overwrite -q

Time the last two as processes (e.g. /usr/bin/time, or hyperfine), several runs each.
The hand-written script imports only scipy.optimize and triaxlab, and starts from a
good guess (10 % off, I0 a factor 2 off); `triaxlab fit` starts from the bounds.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--make", type=Path)
    ap.add_argument("--hand", type=Path)
    args = ap.parse_args()
    sys.path.insert(0, str(HERE))
    if args.make:
        from fit import make_problem

        args.make.mkdir(parents=True, exist_ok=True)
        print(make_problem(args.make, seed=1))
    if args.hand:
        from fit import hand_loop

        print(hand_loop(args.hand)["values"])


if __name__ == "__main__":
    main()
