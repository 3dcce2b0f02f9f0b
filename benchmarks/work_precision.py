"""Work against precision: triaxlab's creep solvers against the peers a careful user would write.

The fair peer is scipy's `odeint` (the Fortran LSODA without solve_ivp's Python layer) with a right-hand
side written in plain math (`plain_rate`: the model's equations with the math module, as a user writes
them); solve_ivp's LSODA, Radau, BDF and DOP853 are measured too, with triaxlab's own scalar law.

    python benchmarks/work_precision.py          # prints the table, writes docs/figures/work_precision.png

With numba installed (`triaxlab[fast]`), the quadrature is also timed on the compiled kernels
(`triaxlab-compiled`), in the same process, after a warm-up that compiles or loads them.

Each case is a list of creep IVPs (gamma0, q, p', duration, sample times) taken from a
protocol: every stress-controlled stage, started from the state the reference run
reaches. Every method solves the same IVPs with the same right-hand side
(triaxlab.model.ScalarRateLaw, the law the stage solver uses) and reports its values at the same sample times.
The error is the largest relative error in gamma against the exact quadrature
t(gamma) = integral dgamma/f (triaxlab.solve.quadrature), over all samples.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from types import SimpleNamespace
from pathlib import Path

import numpy as np

import triaxlab
from triaxlab import kernels, model
from triaxlab.laws import LAWS
from triaxlab.protocol import ACCURACY_PRESETS, load_protocol, protocol_from_text
from triaxlab.sampling import SampleClock
from triaxlab.solve.quadrature import CreepQuadrature
from triaxlab.solve.gauss_creep import GaussCreep
from triaxlab.solve.rosenbrock import Rosenbrock4
from triaxlab.solve.equilibrium import equilibrium_strain

ROOT = Path(__file__).resolve().parents[1]
STIFF = """\
triaxlab: 1
name: stiff-extreme
material: {base: toyoura, I0: 1e-12}
initial: {cell_pressure: 10 MPa}
stages:
  - creep: {q: 30 MPa, duration: 1 d}
"""


@dataclass
class Ivp:
    par: object
    gamma0: float
    q: float
    p: float
    times: np.ndarray
    exact: np.ndarray


def ivps_of(protocol) -> list[Ivp]:
    """The creep stages of a protocol as IVPs, with their exact solutions."""
    ref = triaxlab.run(protocol.with_solver(protocol.solver.__class__.preset("reference")))
    par = protocol.material.model()
    out = []
    for s in ref.stages:
        if s.kind != "creep":
            continue
        sel = ref["stage"] == s.index
        gamma = ref["shear_strain"][sel]
        q = float(ref["deviatoric_stress"][sel][-1])
        g0 = float(gamma[np.nonzero(ref["deviatoric_stress"][sel] == q)[0][0]])
        p = float(ref["mean_effective_stress"][sel][-1])
        J0 = abs(model.rate_jacobian(par, g0, q, p))
        T = s.end_time - s.start_time
        clock = SampleClock(first=min(1e-2 / J0, T * 1e-3), per_decade=20, max_dt=protocol.output.max_interval or math.inf)
        times = np.array(clock.between(0.0, T) + [T])
        times = np.unique(times)

        gamma_eq = equilibrium_strain(SimpleNamespace(par=par, law=LAWS["unified"]), g0, q, p)
        exact = CreepQuadrature(par, q, p, g0, gamma_eq).strain_at(times)
        out.append(Ivp(par, g0, q, p, times, exact))
    return out


def triaxlab_solve(ivp: Ivp, rtol: float, atol: float):
    law = model.ScalarRateLaw(ivp.par)
    fun = lambda t, y: law.rate(y, ivp.q, ivp.p)  # noqa: E731
    jac = lambda t, y: law.jacobian(y, ivp.q, ivp.p)  # noqa: E731
    solver = Rosenbrock4(fun, jac, rtol=rtol, atol=atol)
    times = list(ivp.times)
    idx = {"i": 0}

    def between(ta, tb):
        out = []
        while idx["i"] < len(times) and times[idx["i"]] <= tb:
            if times[idx["i"]] > ta:
                out.append(times[idx["i"]])
            idx["i"] += 1
        return out

    sol = solver.solve(0.0, ivp.gamma0, float(ivp.times[-1]), between, [])
    y = np.array(sol.y + [sol.y_end])[: ivp.times.size]
    return y, sol.nfev + sol.njev


def triaxlab_quadrature(ivp: Ivp, rtol: float):
    """The default route for creep that settles: vectorised Gauss-Legendre quadrature, inverted at the samples."""
    gamma_eq = equilibrium_strain(SimpleNamespace(par=ivp.par, law=LAWS["unified"]), ivp.gamma0, ivp.q, ivp.p)
    quad = GaussCreep(ivp.par, ivp.q, ivp.p, ivp.gamma0, gamma_eq, rtol)
    return quad.strain_at(ivp.times), quad.evaluations


def scipy_solve(ivp: Ivp, method: str, rtol: float, atol: float):
    from scipy.integrate import solve_ivp

    law = model.ScalarRateLaw(ivp.par)
    fun = lambda t, y: [law.rate(float(y[0]), ivp.q, ivp.p)]  # noqa: E731
    jac = lambda t, y: [[law.jacobian(float(y[0]), ivp.q, ivp.p)]]  # noqa: E731
    kw = {"jac": jac} if method in ("Radau", "BDF", "LSODA") else {}
    sol = solve_ivp(fun, (0.0, float(ivp.times[-1])), [ivp.gamma0], method=method, rtol=rtol, atol=atol, t_eval=ivp.times, **kw)
    y = sol.y[0] if sol.success and sol.y.shape[1] == ivp.times.size else np.full(ivp.times.size, np.nan)
    return y, sol.nfev + getattr(sol, "njev", 0)


def plain_rate(par, q: float, p: float):
    """The creep rate at held q and p' as a user writes it from the paper's equations: plain math, floats."""
    sqrt3, M, A0, g1, g2, m0, m1, pa, mu1, I0 = math.sqrt(3.0), par.M, par.A0, par.gamma_r1, par.gamma_r2, par.m0, par.m1, par.p_ref, par.mu1, par.I0
    scale = pa / (1.0 + par.void_ratio) ** 3
    speed = math.sqrt(p / par.particle_density) / par.d50
    limit = M * p

    def rate(gamma: float) -> float:
        g = abs(gamma)
        m = m0 + (m1 - m0) * g / (g + g1)
        qs = min(sqrt3 * A0 / (1.0 + g / g2) * scale * (p / pa) ** m * g, limit)
        r = (q - qs) / (sqrt3 * mu1 * p - qs)
        return I0 * r / (1.0 - abs(r)) * speed

    return rate


def odeint_solve(ivp: Ivp, rtol: float, atol: float):
    """The fair peer: scipy.integrate.odeint with the plain-math right-hand side, at the same sample times."""
    from scipy.integrate import odeint

    rate = plain_rate(ivp.par, ivp.q, ivp.p)
    times = np.concatenate([[0.0], ivp.times]) if ivp.times[0] > 0 else ivp.times
    y, info = odeint(lambda y, t: rate(float(y[0])), ivp.gamma0, times, rtol=rtol, atol=atol, full_output=True, mxstep=100000)
    y = y[:, 0][-ivp.times.size :]
    return y, int(info["nfe"][-1]) + int(info["nje"][-1])


def measure(ivps: list[Ivp], solve, repeat: int = 3, min_time: float = 0.02):
    """Best mean wall time of `repeat` rounds, each round as many solves of every IVP as fill
    `min_time` (as timeit's autorange does: a single solve of a few hundred microseconds is at the
    mercy of one interruption), with the error and evaluations of one solve."""
    t0 = time.perf_counter()
    results = [solve(ivp) for ivp in ivps]
    once = time.perf_counter() - t0
    loops = max(1, int(min_time / max(once, 1e-9)))
    best = once
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(loops):
            for ivp in ivps:
                solve(ivp)
        best = min(best, (time.perf_counter() - t0) / loops)
    err = max(float(np.max(np.abs(y - ivp.exact) / np.abs(ivp.exact))) if np.all(np.isfinite(y)) else math.inf for (y, _), ivp in zip(results, ivps))
    return best, sum(n for _, n in results), err


def main() -> None:
    cases = {
        "Fig. 3 multi-stage creep": ivps_of(load_protocol(ROOT / "protocols/fig3_yurakucho_multistage_creep.yaml")),
        "Fig. 6a one-hour creep": ivps_of(load_protocol(ROOT / "protocols/fig6a_miho_rate_jumps.yaml")),
        "stiff: 10 MPa, I0 = 1e-12, step to 30 MPa": ivps_of(protocol_from_text(STIFF)),
    }
    rows = []
    for case, ivps in cases.items():
        for preset in ("fast", "default", "high"):
            tol = ACCURACY_PRESETS[preset]
            w, n, e = measure(ivps, lambda ivp: triaxlab_solve(ivp, tol["rtol"], tol["atol"]))
            rows.append((case, f"triaxlab {preset}", tol["rtol"], w, n, e))
            w, n, e = measure(ivps, lambda ivp: triaxlab_quadrature(ivp, tol["rtol"]))
            rows.append((case, f"triaxlab-quadrature {preset}", tol["rtol"], w, n, e))
            if kernels.available():
                with kernels.using("compiled"):
                    w, n, e = measure(ivps, lambda ivp: triaxlab_quadrature(ivp, tol["rtol"]))
                rows.append((case, f"triaxlab-compiled {preset}", tol["rtol"], w, n, e))
        for rtol in (1e-6, 1e-7):
            w, n, e = measure(ivps, lambda ivp: triaxlab_solve(ivp, rtol, rtol * 1e-6))
            rows.append((case, "triaxlab rtol", rtol, w, n, e))
        for rtol in (1e-4, 1e-6, 1e-8, 1e-10, 1e-12):
            w, n, e = measure(ivps, lambda ivp: odeint_solve(ivp, rtol, rtol * 1e-6))
            rows.append((case, "odeint (plain math)", rtol, w, n, e))
        for method in ("LSODA", "Radau", "BDF", "DOP853"):
            for rtol in (1e-4, 1e-6, 1e-8, 1e-10):
                w, n, e = measure(ivps, lambda ivp: scipy_solve(ivp, method, rtol, rtol * 1e-6), repeat=1 if method == "DOP853" else 3, min_time=0.0 if method == "DOP853" else 0.02)
                rows.append((case, f"scipy {method}", rtol, w, n, e))
    lines = ["| case | method | rtol | wall time (ms) | RHS + Jacobian evaluations | max relative error in γ |", "|---|---|---|---|---|---|"]
    for case, method, rtol, w, n, e in rows:
        lines.append(f"| {case} | {method} | {rtol:.0e} | {w * 1e3:.2f} | {n} | {e:.1e} |")
    summary = []
    for case in cases:
        for bound in (1e-6, 1e-9):
            for route in ("triaxlab-quadrature", "triaxlab-compiled"):
                ours = [r for r in rows if r[0] == case and r[1].startswith(route) and r[5] <= bound]
                for peer in ("odeint (plain math)", "scipy LSODA"):
                    theirs = [r for r in rows if r[0] == case and r[1] == peer and r[5] <= bound]
                    if ours and theirs:
                        a, b = min(ours, key=lambda r: r[3]), min(theirs, key=lambda r: r[3])
                        summary.append(f"- {case}, max error ≤ {bound:.0e}: {a[1]} {a[3] * 1e3:.3f} ms (error {a[5]:.1e}); {peer} at best {b[3] * 1e3:.3f} ms (error {b[5]:.1e}, rtol {b[2]:.0e}): ratio {a[3] / b[3]:.2f}")
                    elif ours:
                        summary.append(f"- {case}, max error ≤ {bound:.0e}: {peer} reaches it at no tolerance tried")
    table = "\n".join(lines)
    print(table)
    print("\n".join(summary))
    _plot(rows, cases)


def _plot(rows, cases) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(cases), figsize=(5 * len(cases), 4.2))
    for ax, case in zip(axes, cases):
        for method in sorted({r[1] for r in rows if r[0] == case}):
            pts = [(r[3], r[5]) for r in rows if r[0] == case and r[1] == method and math.isfinite(r[5])]
            if pts:
                x, y = zip(*pts)
                ax.loglog(x, np.maximum(y, 1e-16), "o-" if method.startswith("triaxlab") else ".--", label=method)
        ax.set_xlabel("wall time (s)")
        ax.set_ylabel("max relative error in γ")
        ax.set_title(case, fontsize=9)
        ax.grid(alpha=0.3, which="both")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(ROOT / "docs" / "figures" / "work_precision.png", dpi=110)


if __name__ == "__main__":
    main()
