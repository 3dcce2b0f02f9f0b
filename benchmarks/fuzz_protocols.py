"""Random protocols, run three ways and checked against each other and against the invariants.

    python benchmarks/fuzz_protocols.py                     # 300 protocols from seed 0
    python benchmarks/fuzz_protocols.py --seed 5000 --count 1000
    python benchmarks/fuzz_protocols.py --batch --count 200  # random material tables instead
    python benchmarks/fuzz_protocols.py --kernels --count 400  # numpy against the compiled kernels

Each protocol mixes the stage kinds (strain rate to a strain, q, p' or a time; creep to
a q, a step or the current q, with strain and rate conditions; stress ramps; relaxation;
cyclic stages of all three drives; repeats), on either path, at 1 Pa to 10 MPa, with
the shipped sands and random overrides of their parameters, and sometimes the
rate-independent law or no cap. For each:

- it runs to an outcome: an input error with a message, a complete run, or a stop
  with its reason (no other exception, nothing non-finite, time never decreasing);
- the same protocol under `reference` ends the same way, at the same strain and q to
  1e-6 and 1e-7 of the run's largest;
- two copies of it in one batch give the run's samples to 1e-12.

With --batch, each protocol runs as a batch over a table of random M, A0, I0 and
γr1 (and sometimes the confining pressure), each case against itself as a batch of
one. With --kernels, each protocol runs on numpy and on the compiled kernels: the
same outcome, the same stage statuses, and εa and q within KERNEL_AGREEMENT of the
run's largest (stepped stages carry a rounding difference to their tolerance); the
largest difference is printed. A line is printed for each disagreement, and a summary
of the outcomes.
"""

from __future__ import annotations

import argparse
import signal
import time
import traceback

import numpy as np

import triaxlab
from triaxlab.batch import solve_protocols
from triaxlab.errors import InputError
from triaxlab.protocol import protocol_from_text

MATERIALS = ("yurakucho", "miho", "toyoura")
#: a case that takes longer than this (all its runs) is reported, and left
TIMEOUT_S = 120


def random_stage(rng: np.random.Generator, cap: float, s3: float) -> str:
    """One stage (or a repeat of one), its loads scaled by the path's capacity `cap`."""
    kind = rng.choice(["strain", "strain", "creep", "creep", "ramp", "relax", "cyclic", "repeat"])
    level = rng.uniform(0.05, 1.05)
    if kind == "strain":
        rate = 10 ** rng.uniform(-8, 0) * rng.choice([1, 1, -1])
        ends = {
            "eps": f"until: {{axial_strain: {rng.uniform(0, 5):.4g} %}}",
            "q": f"until: {{q: {level * cap:.6g} Pa}}, duration: 1e6 s",
            "p": f"until: {{p: {s3 + level * cap / 3:.6g} Pa}}, duration: 1e6 s",
            "time": f"duration: {10 ** rng.uniform(-2, 4):.4g} s",
        }
        return f"  - strain_rate: {{rate: {rate:.4g} 1/s, {ends[rng.choice(list(ends))]}}}\n"
    if kind == "creep":
        duration = 10 ** rng.uniform(-1, 7)
        extra = rng.choice(["", f", until: {{strain_rate_below: {10 ** rng.uniform(-12, -5):.3g} 1/s}}", f", until: {{axial_strain: {rng.uniform(0.1, 10):.3g} %}}"])
        load = rng.choice([f"q: {level * cap:.6g} Pa", f"dq: {rng.uniform(-0.3, 0.3) * cap:.6g} Pa", "hold: current"])
        return f"  - creep: {{{load}, duration: {duration:.4g} s{extra}}}\n"
    if kind == "ramp":
        rate = 10 ** rng.uniform(-3, 3) * rng.choice([1, -1]) * cap / 100
        ends = {
            "q": f"until: {{q: {level * cap:.6g} Pa}}, duration: 1e7 s",
            "eps": f"until: {{axial_strain: {rng.uniform(0, 5):.3g} %}}, duration: 1e7 s",
            "time": f"duration: {10 ** rng.uniform(0, 4):.4g} s",
        }
        return f"  - stress_rate: {{rate: {rate:.4g} Pa/s, {ends[rng.choice(list(ends))]}}}\n"
    if kind == "relax":
        return f"  - relaxation: {{duration: {10 ** rng.uniform(0, 5):.4g} s}}\n"
    if kind == "cyclic":
        low, high = sorted(rng.uniform(0.1, 0.9, 2) * cap)
        drive = rng.choice(
            [f"rate: {10 ** rng.uniform(-7, -3):.3g} 1/s", f"stress_rate: {cap / 100 * 10 ** rng.uniform(-2, 1):.4g} Pa/s", f"hold: {10 ** rng.uniform(0, 3):.3g} s"]
        )
        return f"  - cyclic: {{cycles: {rng.integers(1, 3)}, {drive}, between: {{q: [{low:.6g} Pa, {high:.6g} Pa]}}}}\n"
    inner = random_stage(rng, cap, s3)
    if inner.startswith(("  - repeat", "  - cyclic")):
        inner = f"  - creep: {{dq: {0.05 * cap:.6g} Pa, duration: 10 s}}\n"
    return f"  - repeat:\n      times: {rng.integers(1, 4)}\n      stages:\n    {inner}"


def random_protocol(rng: np.random.Generator, overrides: bool = True) -> str:
    material = str(rng.choice(MATERIALS))
    s3 = 10 ** rng.uniform(0, 7)
    path = str(rng.choice(["drained", "constant_p"]))
    M = 1.5  # about the sands' own: the loads span their capacity and a little past it
    cap = M * s3 / (1 - M / 3) if path == "drained" else M * s3
    stages = "".join(random_stage(rng, cap, s3) for _ in range(rng.integers(1, 5)))
    if path == "constant_p":
        stages = stages.replace("until: {p:", "until: {q:")  # p' never moves there
    initial = f"{{cell_pressure: {s3:.6g} Pa}}" if path == "drained" else f"{{p: {s3:.6g} Pa}}"
    model = rng.choice(["", "model: {cap_quasi_static: false}\n", "model: {law: rate_independent}\n"], p=[0.7, 0.15, 0.15])
    if overrides and rng.random() < 0.5:
        values = {
            "M": f"{rng.uniform(0.8, 2.8):.4g}",
            "A0": f"{10 ** rng.uniform(2, 4.3):.4g}",
            "I0": f"{10 ** rng.uniform(-12, -3):.3g}",
            "mu1": f"{rng.uniform(0.5, 2.0):.4g}",
            "gamma_r1": f"{10 ** rng.uniform(-4, -1):.3g}",
            "m0": f"{rng.uniform(0, 1):.3g}",
        }
        keys = rng.choice(list(values), size=rng.integers(1, 4), replace=False)
        material = "{base: " + material + ", " + ", ".join(f"{k}: {values[k]}" for k in keys) + "}"
    output = rng.choice(["", "output: {max_interval: 1 s}\n", "output: {points_per_decade: 3}\n"], p=[0.8, 0.1, 0.1])
    return f"triaxlab: 1\nmaterial: {material}\npath: {path}\ninitial: {initial}\n{model}{output}stages:\n{stages}"


def outcome(result) -> str:
    return "complete" if result.complete else str(result.status)


def check_one(text: str, report) -> str:
    try:
        protocol = protocol_from_text(text)
        result = triaxlab.run(protocol)
    except InputError as exc:
        if not str(exc).strip():
            report("an input error without a message")
        return "input error"
    for name, values in result.data.items():
        if values.dtype.kind == "f" and not np.all(np.isfinite(values)):
            report(f"non-finite {name}")
    if np.any(np.diff(result["time"]) < 0):
        report("time runs backwards")
    reference = triaxlab.run(protocol_from_text(text.replace("stages:\n", "solver: {accuracy: reference}\nstages:\n", 1)))
    if reference.status != result.status or len(reference.stages) != len(result.stages):
        report(f"under reference: {outcome(reference)} after {len(reference.stages)} stages, against {outcome(result)} after {len(result.stages)}")
    else:
        strain_scale = max(np.max(np.abs(reference["axial_strain"])), 1e-9)
        q_scale = max(np.max(np.abs(reference["deviatoric_stress"])), 1.0)
        d_strain = abs(result["axial_strain"][-1] - reference["axial_strain"][-1])
        d_q = abs(result["deviatoric_stress"][-1] - reference["deviatoric_stress"][-1])
        if d_strain > 1e-6 * strain_scale + 1e-12 or d_q > 1e-7 * q_scale:
            report(f"under reference the end differs by {d_strain / strain_scale:.2g} in strain, {d_q / q_scale:.2g} in q")
        # At the sample times both runs share (the same stage and time), every strain to 1e-6 of the largest.
        worst = 0.0
        for stage in np.unique(result["stage"]):
            a, b = np.nonzero(result["stage"] == stage)[0], np.nonzero(reference["stage"] == stage)[0]
            _, mine, theirs = np.intersect1d(result["time"][a], reference["time"][b], return_indices=True)
            if mine.size:
                worst = max(worst, float(np.max(np.abs(result["axial_strain"][a[mine]] - reference["axial_strain"][b[theirs]]))))
        if worst > 1e-6 * strain_scale + 1e-12:
            report(f"under reference a shared sample differs by {worst / strain_scale:.2g} of the largest strain")
    pair = solve_protocols([protocol, protocol])
    if pair.status[1] != outcome(result):
        report(f"in a batch: {pair.status[1]}, alone: {outcome(result)}")
    else:
        for name in ("time", "axial_strain", "deviatoric_stress"):
            x = pair.samples(name, 1)
            if x.shape != result[name].shape or not np.allclose(x, result[name], rtol=1e-12, atol=0):
                report(f"in a batch, {name} differs from the run alone")
                break
    return outcome(result)


def check_table(rng: np.random.Generator, text: str, report) -> str:
    try:
        protocol = protocol_from_text(text)
    except InputError:
        return "input error"
    m, k = protocol.material, int(rng.integers(2, 12))
    table = {
        "material.M": m.M * rng.uniform(0.8, 1.2, k),
        "material.A0": m.A0 * rng.uniform(0.7, 1.3, k),
        "material.I0": m.I0 * 10 ** rng.uniform(-1, 1, k),
        "material.gamma_r1": m.gamma_r1 * rng.uniform(0.5, 2, k),
    }
    if rng.random() < 0.3:
        table["initial.cell_pressure" if protocol.path == "drained" else "initial.p"] = protocol.confining * 10 ** rng.uniform(-1, 1, k)
    batch = triaxlab.run_batch(protocol, table)
    for i in range(k):
        one = triaxlab.run_batch(protocol, {key: values[i : i + 1] for key, values in table.items()})
        if one.status[0] != batch.status[i]:
            report(f"case {i}: {batch.status[i]} in the batch, {one.status[0]} alone")
            continue
        if batch.status[i] == "failed":
            continue
        for name in ("time", "axial_strain", "deviatoric_stress", "shear_strain_rate"):
            x, y = batch.samples(name, i), one.samples(name, 0)
            if x.shape != y.shape or not np.allclose(x, y, rtol=1e-12, atol=0, equal_nan=True):
                report(f"case {i}: {name} differs from the case alone")
                break
    return "batch"


class _Timeout(Exception):
    pass


#: numpy against the compiled kernels: rounding where the steps are the same, up to the tolerance where a
#: stepped stage's step choices take another path
KERNEL_AGREEMENT = 1e-6


def check_kernels(text: str, report, worst: list[float]) -> str:
    """One protocol on numpy and on the compiled kernels: the same outcome, statuses and samples."""
    from triaxlab import kernels

    outcomes = []
    for choice in ("numpy", "compiled"):
        with kernels.using(choice):
            try:
                outcomes.append(triaxlab.run(protocol_from_text(text)))
            except InputError as exc:
                outcomes.append(exc)
    a, b = outcomes
    if isinstance(a, InputError) or isinstance(b, InputError):
        if not (isinstance(a, InputError) and isinstance(b, InputError) and str(a) == str(b)):
            report(f"numpy gives {a!r:.200}, compiled {b!r:.200}")
        return "input error"
    if [s.status for s in a.stages] != [s.status for s in b.stages]:
        report(f"statuses differ: {[str(s.status) for s in a.stages]} against {[str(s.status) for s in b.stages]}")
        return outcome(a)
    for name in ("axial_strain", "deviatoric_stress"):
        x, y = a[name], b[name]
        if x.shape != y.shape:
            report(f"{name}: {x.size} samples against {y.size}")
            continue
        d = float(np.max(np.abs(x - y))) / max(float(np.max(np.abs(x))), 1e-300)
        worst[0] = max(worst[0], d)
        if d > KERNEL_AGREEMENT:
            report(f"{name} differs by {d:.2e} of its largest value")
    return outcome(a)


def _alarm(signum, frame):
    raise _Timeout


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=0, help="the first protocol's seed")
    ap.add_argument("--count", type=int, default=300)
    ap.add_argument("--batch", action="store_true", help="random material tables as batches, each case against itself alone")
    ap.add_argument("--kernels", action="store_true", help="each protocol on numpy and on the compiled kernels (needs numba)")
    args = ap.parse_args()
    worst = [0.0]
    signal.signal(signal.SIGALRM, _alarm)
    outcomes: dict[str, int] = {}
    findings = 0
    started = time.perf_counter()
    for seed in range(args.seed, args.seed + args.count):
        rng = np.random.default_rng(seed)
        text = random_protocol(rng, overrides=not args.batch)

        def report(what: str, seed=seed) -> None:
            nonlocal findings
            findings += 1
            print(f"seed {seed}: {what}")

        signal.alarm(TIMEOUT_S)
        try:
            if args.kernels:
                key = check_kernels(text, report, worst)
            else:
                key = check_table(rng, text, report) if args.batch else check_one(text, report)
        except _Timeout:
            report(f"took more than {TIMEOUT_S} s")
            key = "timeout"
        except Exception as exc:  # the finding itself: anything but an input error or an outcome
            report(f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=-3)}")
            key = "exception"
        finally:
            signal.alarm(0)
        outcomes[key] = outcomes.get(key, 0) + 1
    print(f"{args.count} protocols in {time.perf_counter() - started:.0f} s: " + ", ".join(f"{k} {v}" for k, v in sorted(outcomes.items())))
    print(f"{findings} findings")
    if args.kernels:
        print(f"largest difference between numpy and the compiled kernels: {worst[0]:.2e} of a run's largest value")


if __name__ == "__main__":
    main()
