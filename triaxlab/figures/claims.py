"""The paper's statements about each figure, as checks on the runs behind it."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..resources import shipped_dir
from .runs import Run, jump, stage_samples

FIG4_PRESSURES = (100.0, 500.0, 1e3, 10e3, 50e3, 100e3, 1e6)
FIG4_RATES = np.logspace(-8, 0, 200)


@dataclass
class Claim:
    statement: str
    measured: str
    holds: bool
    expected: bool = True  # False: the paper says it, the model with Table 1 as printed does not do it
    subject: str = ""  # what the check is about (a pinned curve's protocol), where it names one
    why: str = ""  # where an expected failure comes from: the model, or the check's own assumption

    @property
    def ok(self) -> bool:
        return self.holds == self.expected



def _excess_over_rate(run: Run, index: int, base_rate: float) -> tuple[float, float]:
    """Excess of q over the path at `base_rate` (axial, 1/s), at the start and end of stage `index`."""
    from ..model import GAMMA_PER_AXIAL, StressPath, stress_at_rate

    p = run.protocol
    par = p.material.model()
    path = StressPath(p.path, p.confining)
    sel = run.result["stage"] == index
    gamma = run.result["shear_strain"][sel]
    q = run.result["deviatoric_stress"][sel]
    base = stress_at_rate(par, path, gamma[[0, -1]], GAMMA_PER_AXIAL * base_rate)
    return float(q[0] - base[0]), float(q[-1] - base[1])


def claims_fig3(runs: dict[str, Run]) -> list[Claim]:
    r = runs["fig3_yurakucho_multistage_creep"].result
    decays, increments, t90s, end_rates = [], [], [], []
    for s in r.stages:
        sel = stage_samples(r, s.index)
        rate = np.abs(r["shear_strain_rate"][sel])
        rate0 = rate[rate > 0][0]
        decays.append(rate[-1] / rate0)
        e = r["axial_strain"][sel]
        t = r["time"][sel] - s.start_time
        de = e - e[0]
        increments.append(de[-1])
        t90s.append(float(np.interp(0.9 * de[-1], de, t)))
        end_rates.append(rate[-1])
    return [
        Claim(
            "Fig. 3: each step's strain rate decays",
            f"end/start rate at most {max(decays):.2g}",
            max(decays) < 1e-3,
        ),
        Claim(
            "Fig. 3: the creep strain needed grows from step to step",
            "steps' Δεa " + ", ".join(f"{d * 100:.3g}" for d in increments) + " %",
            bool(np.all(np.diff(increments) > 0)),
        ),
        Claim(
            "Fig. 3: the creep time needed grows from step to step",
            "t90 " + ", ".join(f"{t:.3g}" for t in t90s) + " s",
            bool(np.all(np.diff(t90s) > 0)),
        ),
        Claim(
            "Fig. 3: every step reaches a quasi-static state (γ̇ < 1e-8 1/s) within 300 s",
            "end rates " + ", ".join(f"{x:.1e}" for x in end_rates) + " 1/s",
            bool(max(end_rates) < 1e-8),
            expected=False,
            why="from the assumed load sequence: the paper gives no step sizes; the seven 8 kPa steps assumed here (up to "
            "92 % of the capacity) make the last one too close to failure to settle in 300 s (1.2e-7 1/s at its end)",
        ),
    ]


def fig4_map(runs):
    from ..materials import load_material_file
    from ..rate_map import rate_map

    m = load_material_file(shipped_dir("materials") / "yurakucho.yaml")
    return rate_map(m.model(), FIG4_PRESSURES, FIG4_RATES, 0.0)


#: the thresholds the claims are checked at, stated with them
NEGLIGIBLE = 0.01  # the viscous part is negligible below 1 % of q^s_c (as docs/validation.md defines it)
WEAK = 0.10  # a weak rate effect: the jump changes q by under 10 % (Fig. 6b's reading)
NO_DECAY = 0.20  # "does not decay": a later jump of the same factor within 20 % of the first


def claims_fig4(runs: dict[str, Run]) -> list[Claim]:
    from ..materials import load_material_file
    from ..rate_map import rate_map, threshold_rates

    par = load_material_file(shipped_dir("materials") / "yurakucho.yaml").model()
    pressures = np.asarray(FIG4_PRESSURES)
    lab = (pressures >= 50e3) & (pressures <= 1e6)
    # Exact values at the rates the claims name, not read off the picture's grid.
    exact = rate_map(par, pressures, [1e-5, 1e-4], 0.0)
    at_1e5, at_1e4 = exact.ratio[lab, 0], exact.ratio[lab, 1]
    thresholds = threshold_rates(par, pressures, NEGLIGIBLE)
    p05 = int(np.nonzero(pressures == 500.0)[0][0])
    p50 = int(np.nonzero(pressures == 50e3)[0][0])
    I_lab = float(exact.inertial[int(np.nonzero(pressures == 100e3)[0][0]), 0])
    lab_text = ", ".join(f"{p / 1e3:g} kPa: {v * 100:.3g} %" for p, v in zip(pressures[lab], at_1e4))
    return [
        Claim(
            f"Fig. 4a: q^v/q^s_c is negligible (< {NEGLIGIBLE * 100:g} %) at γ̇ ≤ 1e-5 1/s and 50–1000 kPa",
            f"largest {at_1e5.max() * 100:.3g} % (at 1e-5 1/s, 50 kPa)",
            bool(at_1e5.max() < NEGLIGIBLE),
        ),
        Claim(
            f"Fig. 4a: the rate at which q^v/q^s_c reaches {NEGLIGIBLE * 100:g} % rises with p'",
            ", ".join(f"{p / 1e3:g} kPa: {t:.3g} 1/s" for p, t in zip(pressures, thresholds)),
            bool(np.all(np.diff(thresholds) > 0)),
        ),
        Claim(
            f"Conclusions: the viscous part is negligible (< {NEGLIGIBLE * 100:g} %) for γ̇ ≤ 1e-4 1/s at laboratory stresses (50–1000 kPa)",
            f"q^v/q^s_c at 1e-4 1/s: {lab_text}",
            bool(at_1e4.max() < NEGLIGIBLE),
            expected=False,
            why="from the 1 % threshold this check takes for 'negligible' (the paper gives none): at 1e-4 1/s the "
            "model's viscous part is 0.4 to 1.7 %",
        ),
        Claim(
            f"Fig. 4: at p' ≤ 0.5 kPa the viscous part reaches {NEGLIGIBLE * 100:g} % at rates 10x or more below the laboratory threshold",
            f"{NEGLIGIBLE * 100:g} % reached at {thresholds[p05]:.3g} 1/s at 0.5 kPa against {thresholds[p50]:.3g} 1/s at 50 kPa",
            # I scales as 1/sqrt(p'): a hundredth of the pressure gives exactly a tenth of the rate
            bool(thresholds[p05] <= 0.1 * thresholds[p50] * (1 + 1e-9)),
        ),
        Claim(
            "Text: I ≈ 1e-8 in ordinary soil-mechanics tests (SI reading of I0), i.e. 1e-9 to 1e-7",
            f"I = {I_lab:.2g} at 1e-5 1/s and 100 kPa",
            1e-9 <= I_lab <= 1e-7,
            expected=False,
            why="from the pressure unit of Eq. (4): with p' in kPa (the reading the material files document) I is "
            "sqrt(1000) larger, about 1.2e-8, as the text says",
        ),
    ]


def claims_fig6a(runs: dict[str, Run]) -> list[Claim]:
    run = runs["fig6a_miho_rate_jumps"]
    r = run.result
    stages = run.protocol.stages
    jumps = []
    for i in range(1, len(stages)):
        a, b = stages[i - 1], stages[i]
        if a.kind == b.kind == "strain_rate" and a.rate != b.rate:
            before, after = jump(r, i)
            jumps.append((i, math.copysign(1, b.rate - a.rate), after - before))
    follows = all(sign * dq > 1e3 for _, sign, dq in jumps)
    # The same x10 jump early and late in the test: does its size hold?
    tenfold = [(i, dq) for i, sign, dq in jumps if stages[i].rate == 10 * stages[i - 1].rate]
    ten = [dq for _, dq in tenfold]
    ten_at = [r.stages[i - 1].axial_strain_end for i, _ in tenfold]
    start, end = _excess_over_rate(run, 1, stages[0].rate)
    creep = next(s for s in r.stages if s.kind == "creep")
    sel = r["stage"] == creep.index
    qv = r["viscous_stress"][sel]
    q = r["deviatoric_stress"][sel]
    before, after = jump(r, creep.index + 1)
    reload = r["stage"] == creep.index + 1
    higher = bool(np.all(r["viscous_stress"][reload] > 0))
    return [
        Claim("Fig. 6a: Δq follows every rate jump (> 1 kPa, same sign)", ", ".join(f"{dq / 1e3:+.3g}" for _, _, dq in jumps) + " kPa", follows),
        Claim(
            f"Fig. 6a: the jump does not decay with further strain (Isotach): the x10 jump at 2.5 % within {NO_DECAY * 100:g} % of the one at 0.25 %",
            f"x10 jumps: {ten[0] / 1e3:.3g} kPa at {ten_at[0] * 100:.3g} %, {ten[-1] / 1e3:.3g} kPa at {ten_at[-1] * 100:.3g} % "
            f"({(ten[-1] / ten[0] - 1) * 100:+.0f} %); within the first jump's stage the excess goes from {start / 1e3:.3g} to {end / 1e3:.3g} kPa",
            abs(ten[-1] / ten[0] - 1) <= NO_DECAY,
            expected=False,
            why="from the model: q^v is bounded by the viscous capacity sqrt(3) p' (mu1 - mu_m), which shrinks as loading "
            "mobilises friction, so a later jump is smaller",
        ),
        Claim("Fig. 6a: q^v decays during the one-hour creep", f"q^v from {qv[0] / 1e3:.3g} to {qv[-1] / 1e3:.2g} kPa", qv[-1] < 0.01 * qv[0]),
        Claim("Fig. 6a: εa approaches the reference curve during the creep", f"(q − q^s)/q at the end {abs(qv[-1] / q[-1]):.1e}", abs(qv[-1] / q[-1]) < 1e-3),
        Claim(
            "Fig. 6a: reloading at ε0 jumps back to a higher path",
            f"Δq = {(after - before) / 1e3:+.3g} kPa, q > q^s all along: {higher}",
            after - before > 1e3 and higher,
        ),
    ]


def claims_fig6b(runs: dict[str, Run]) -> list[Claim]:
    run = runs["fig6b_toyoura_rate_jumps"]
    before, after = jump(run.result, 1)
    rel = (after - before) / before
    return [
        Claim(f"Fig. 6b: weak rate effect: the 20x jump changes q by under {WEAK * 100:g} %", f"Δq/q = {rel * 100:.3g} %", 0 < rel < WEAK),
    ]


def claims_fig6b_tesra(runs: dict[str, Run]) -> list[Claim]:
    """Beyond the paper: under tesra each jump's effect fades over a few gamma_d (TESRA); under the unified
    law (isotach) it stays."""
    unified, tesra = runs["fig6b_toyoura_rate_jumps"].result, runs["fig6b_toyoura_tesra"].result
    gamma_d = runs["fig6b_toyoura_tesra"].protocol.model_parameters().gamma_d
    out = []
    for k in range(1, len(tesra.stages)):
        before, after = jump(tesra, k)
        u_before, u_after = jump(unified, k)
        sel = tesra.stage_samples(k)
        g = tesra["shear_strain"][sel]
        excess = (tesra["viscous_stress"][sel])  # q - q^s: what the law still remembers of its viscous stress
        far = g >= g[0] + 5 * gamma_d
        faded = float(np.max(np.abs(excess[far]))) / abs(after - before) if far.any() else math.nan
        u_kept = (u_after - u_before)
        out.append(Claim(
            f"beyond the paper, jump {k}: under tesra the whole viscous stress q - q^s falls below 5 % of the jump's Δq "
            "within 5 gamma_d; the unified law (isotach) keeps its Δq",
            f"tesra Δq = {(after - before) / 1e3:+.3g} kPa, q - q^s after 5 gamma_d up to {faded * 100:.2g} % of it; "
            f"unified Δq = {u_kept / 1e3:+.3g} kPa",
            faded < 0.05 and (after - before) * u_kept > 0,
        ))
    return out


def _relative_jump(run: Run) -> float:
    before, after = jump(run.result, 1)
    return (after - before) / before


def _t50(run: Run) -> float:
    r = run.result
    sel = r["stage"] == 1
    t = r["time"][sel] - r.stages[1].start_time
    e = r["axial_strain"][sel]
    de = e - e[0]
    return float(np.interp(0.5 * de[-1], de, t))


def claims_fig7a(runs: dict[str, Run]) -> list[Claim]:
    j = {k: _relative_jump(v) for k, v in runs.items()}
    return [
        Claim(
            "Fig. 7a: Miho, the relative rate effect Δq/q of the 100x jump falls as p' rises (50 -> 500 kPa)",
            f"{j['fig7a_miho_50kPa'] * 100:.3g} % -> {j['fig7a_miho_500kPa'] * 100:.3g} %",
            j["fig7a_miho_500kPa"] < j["fig7a_miho_50kPa"],
        ),
        Claim(
            f"Fig. 7a: Miho, the rate effect goes from strong to weak (under {WEAK * 100:g} % at 500 kPa)",
            f"Δq/q at 500 kPa: {j['fig7a_miho_500kPa'] * 100:.3g} %",
            j["fig7a_miho_500kPa"] < WEAK,
            expected=False,
        ),
        Claim(
            "Fig. 7a: Toyoura, the relative rate effect rises as p' falls (400 -> 40 kPa)",
            f"{j['fig7a_toyoura_400kPa'] * 100:.3g} % -> {j['fig7a_toyoura_40kPa'] * 100:.3g} %",
            j["fig7a_toyoura_40kPa"] > j["fig7a_toyoura_400kPa"],
        ),
    ]


#: creep strains within this of each other count as the same
SAME_STRAIN = 0.05


def _creep_strain(run: Run) -> float:
    r = run.result
    sel = r["stage"] == 1
    e = r["axial_strain"][sel]
    return float(e[-1] - e[0])


def claims_fig7b(runs: dict[str, Run]) -> list[Claim]:
    t = {k: _t50(v) for k, v in runs.items()}
    de = {k: _creep_strain(v) for k, v in runs.items()}
    return [
        Claim(
            f"Fig. 7b: the creep strain after the step differs with p' (Miho 500 vs 50 kPa, by more than {SAME_STRAIN * 100:g} %), "
            "as the paper's curves do in size, not only in time",
            f"Δεa {de['fig7b_miho_500kPa'] * 100:.3g} % at 500 kPa, {de['fig7b_miho_50kPa'] * 100:.3g} % at 50 kPa",
            abs(de["fig7b_miho_50kPa"] / de["fig7b_miho_500kPa"] - 1) > SAME_STRAIN,
            expected=False,
            why="from the model: a step to the same share of the quasi-static capacity ends on the same strain at any "
            "p'; only the time scale moves with p' (the two checks below)",
        ),
        Claim(
            "Fig. 7b: Miho, creep after a stress step slows as p' falls (t50 of the creep strain, 500 -> 50 kPa)",
            f"{t['fig7b_miho_500kPa']:.3g} s -> {t['fig7b_miho_50kPa']:.3g} s",
            t["fig7b_miho_50kPa"] > t["fig7b_miho_500kPa"],
        ),
        Claim(
            "Fig. 7b: Toyoura, creep slows as p' falls (400 -> 40 kPa)",
            f"{t['fig7b_toyoura_400kPa']:.3g} s -> {t['fig7b_toyoura_40kPa']:.3g} s",
            t["fig7b_toyoura_40kPa"] > t["fig7b_toyoura_400kPa"],
        ),
    ]
