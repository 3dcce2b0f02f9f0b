"""How close solving a protocol comes to the cost of evaluating the model once at all its samples.

    python benchmarks/solve_vs_eval.py

For each shipped protocol at the `default` preset: the in-process solve time
(triaxlab.run, no file written) against one vectorised evaluation of the model
(triaxlab.api.derive_fields) at all of its output samples, the same solve on the
compiled kernels (where numba is installed, `triaxlab[fast]`), and the same solve
under `model: {law: rate_independent}` (algebraic, no ODE).

Then the same ratio at calibration scale: `triaxlab.run_batch` of CASES cases
(A0 varied by 2 %, inputs validated and results assembled, as `fit` and `sweep`
run them) against one vectorised evaluation at as many samples (the run's own,
CASES times over, with one case's parameters: the cheapest evaluation of them).
"""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

import numpy as np

import triaxlab
from triaxlab import kernels
from triaxlab.api import derive_fields
from triaxlab.model import StressPath
from triaxlab.laws import LAWS
from triaxlab.protocol import load_protocol

ROOT = Path(__file__).resolve().parents[1]
#: cases in one batch, for the ratio at calibration scale
CASES = 1000


def best(fn, repeat: int = 5, min_time: float = 0.02) -> float:
    """The best mean time of `repeat` rounds, each of as many calls as fill min_time (as timeit's
    autorange does: one call of well under a millisecond is at the mercy of one interruption)."""
    t0 = time.perf_counter()
    fn()
    once = time.perf_counter() - t0
    loops = max(1, int(min_time / max(once, 1e-9)))
    result = once
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(loops):
            fn()
        result = min(result, (time.perf_counter() - t0) / loops)
    return result


def main() -> None:
    compiled = kernels.available()
    if compiled:
        with kernels.using("compiled"):  # compiled, or loaded from the cache, before any clock starts
            triaxlab.run(load_protocol(ROOT / "protocols" / "quickstart.yaml"))
    print("| protocol | samples | solve (ms) | one model evaluation (ms) | ratio | solve, compiled kernels (ms) | ratio, compiled | solve under rate_independent (ms) |")
    print("|---|---|---|---|---|---|---|---|")
    protocols = [load_protocol(path) for path in sorted((ROOT / "protocols").glob("*.yaml"))]
    for path, proto in zip(sorted((ROOT / "protocols").glob("*.yaml")), protocols):
        result = triaxlab.run(proto)
        par = proto.model_parameters()
        sp = StressPath(proto.path, proto.confining)
        raw = {k: result[k] for k in ("time", "stage", "shear_strain", "deviatoric_stress", "shear_strain_rate") + tuple(d.name for d in proto.law.state)}
        t_solve = best(lambda: triaxlab.run(proto))
        t_eval = best(lambda: derive_fields(proto.law, par, sp, raw))
        t_qs = best(lambda: triaxlab.run(replace(proto, law=LAWS['rate_independent'])))
        if compiled:
            with kernels.using("compiled"):
                t_fast = best(lambda: triaxlab.run(proto))
            fast = f"{t_fast * 1e3:.1f} | {t_fast / t_eval:.0f}"
        else:
            fast = "(numba not installed) | "
        print(f"| {path.stem} | {result['time'].size} | {t_solve * 1e3:.1f} | {t_eval * 1e3:.2f} | {t_solve / t_eval:.0f} | {fast} | {t_qs * 1e3:.1f} |")
    print()
    print(f"| protocol | {CASES} cases: solve (ms a case) | one model evaluation (ms a case) | ratio |")
    print("|---|---|---|---|")
    for path, proto in zip(sorted((ROOT / "protocols").glob("*.yaml")), protocols):
        if path.stem == "cyclic_loading":
            continue  # stress ramps, stepped case by case: not a batched stage kind
        A0 = proto.material.model().A0
        table = {"material.A0": A0 * (1.0 + 0.02 * np.random.default_rng(1).standard_normal(CASES))}
        result = triaxlab.run(proto)
        par = proto.model_parameters()
        sp = StressPath(proto.path, proto.confining)
        raw = {k: np.tile(result[k], CASES) for k in ("time", "stage", "shear_strain", "deviatoric_stress", "shear_strain_rate") + tuple(d.name for d in proto.law.state)}
        t_solve = best(lambda: triaxlab.run_batch(proto, table), repeat=3, min_time=0.0)
        t_eval = best(lambda: derive_fields(proto.law, par, sp, raw))
        print(f"| {path.stem} | {t_solve / CASES * 1e3:.3f} | {t_eval / CASES * 1e3:.4f} | {t_solve / t_eval:.1f} |")


if __name__ == "__main__":
    main()
