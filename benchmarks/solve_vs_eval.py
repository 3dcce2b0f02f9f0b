"""How close solving a protocol comes to the cost of evaluating the model once at all its samples.

    python benchmarks/solve_vs_eval.py

For each shipped protocol at the `default` preset: the in-process solve time
(triaxlab.run, no file written) against one vectorised evaluation of the model
(triaxlab.api.derive_fields) at all of its output samples, and, for the creep
protocols, the same solve with `model.viscous: false` (algebraic, no ODE).
"""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

import triaxlab
from triaxlab.api import derive_fields
from triaxlab.model import StressPath
from triaxlab.protocol import load_protocol

ROOT = Path(__file__).resolve().parents[1]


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
    print("| protocol | samples | solve (ms) | one model evaluation (ms) | ratio | solve with viscous: false (ms) |")
    print("|---|---|---|---|---|---|")
    for path in sorted((ROOT / "protocols").glob("*.yaml")):
        proto = load_protocol(path)
        result = triaxlab.run(proto)
        par = proto.material.model()
        sp = StressPath(proto.path, proto.confining)
        raw = {k: result[k] for k in ("time", "stage", "shear_strain", "deviatoric_stress", "shear_strain_rate")}
        t_solve = best(lambda: triaxlab.run(proto))
        t_eval = best(lambda: derive_fields(par, sp, raw))
        t_qs = best(lambda: triaxlab.run(replace(proto, viscous=False)))
        print(f"| {path.stem} | {result['time'].size} | {t_solve * 1e3:.1f} | {t_eval * 1e3:.2f} | {t_solve / t_eval:.0f} | {t_qs * 1e3:.1f} |")


if __name__ == "__main__":
    main()
