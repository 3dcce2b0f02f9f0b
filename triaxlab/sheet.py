"""The test sheet: the numbers a triaxial report quotes, per run and per stage, with their units.

Every name is documented once, here (SHEET_RUN and SHEET_STAGE), and the summary,
`--json`, `export --sheet` and the report all show these. Conventions: compression
positive; strains from the start of shear (the first stage that is not a
consolidation); the mobilised friction angle of triaxial compression,
sin phi' = 3 eta / (6 + eta) with eta = q/p' (extension: 3 |eta| / (6 - |eta|)).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

#: the secant modulus is quoted at this axial strain from the start of shear, unless the user names another
SECANT_STRAIN = 1e-3
#: an axial strain rate below this (1/s, about 1e-10 %/min) is shown as at rest in the sheet's lines (the value is kept)
AT_REST = 1e-14
#: a change of q within this share of q is the rounding of its arithmetic, not a change
ROUNDING = 1e-12

#: run figures: name -> (unit, meaning)
SHEET_RUN: dict[str, tuple[str, str]] = {
    "q_max": ("Pa", "largest deviatoric stress q of the run"),
    "axial_strain_at_q_max": ("1", "axial strain at q_max"),
    "stress_ratio_max": ("1", "largest stress ratio q/p' of the run"),
    "phi_peak": ("deg", "peak mobilised friction angle, from the largest q/p'"),
    "phi_from_M": ("deg", "friction angle the material's critical stress ratio M implies (triaxial compression)"),
    "E50": ("Pa", "secant Young's modulus from the start of shear to q_max/2: (q_max/2 - q0) / (its axial strain)"),
    "E_secant": ("Pa", "secant Young's modulus from the start of shear to the secant strain (0.1 % unless named)"),
    "secant_strain": ("1", "the axial strain (from the start of shear) at which E_secant is taken"),
}
#: stage figures: name -> (unit, meaning)
SHEET_STAGE: dict[str, tuple[str, str]] = {
    "q_max": ("Pa", "largest q in the stage"),
    "axial_strain_at_q_max": ("1", "axial strain at the stage's q_max"),
    "phi_peak": ("deg", "the stage's peak mobilised friction angle"),
    "axial_strain_rate_end": ("1/s", "axial strain rate at the stage's end"),
    "delta_axial_strain": ("1", "axial strain change over the stage (a creep's creep strain)"),
    "t50": ("s", "creep: time after the step at which half the stage's creep strain had happened"),
    "t90": ("s", "creep: time after the step at which nine tenths of it had happened"),
    "delta_q": ("Pa", "q change over the stage (a relaxation's drop is negative)"),
}


def friction_angle(stress_ratio: float) -> float:
    """The mobilised friction angle (degrees) of a triaxial stress ratio eta = q/p' (compression if positive)."""
    eta = float(stress_ratio)
    if not math.isfinite(eta):
        return math.nan
    s = 3.0 * eta / (6.0 + eta) if eta >= 0 else 3.0 * -eta / (6.0 + eta)
    return math.degrees(math.asin(s)) if 0.0 <= s <= 1.0 else math.nan


def material_M(result) -> float | None:
    """The critical stress ratio M of the material a result ran with (from its resolved protocol)."""
    value = result.resolved_protocol().get("material", {}).get("M")
    return float(value) if value is not None else None


def sheet_of(result, M: float | None = None, secant_strain: float = SECANT_STRAIN) -> dict[str, Any]:
    """The sheet of a run: {"run": {name: value}, "stages": [{name: value}, ...], "units": {...}} in SI
    (angles in degrees); NaN where a figure does not apply (no creep, no loading to q_max/2). M is the
    result's material's where not given."""
    if M is None:
        M = material_M(result)
    d = result.data
    q, eps, p = d["deviatoric_stress"], d["axial_strain"], d["mean_effective_stress"]
    shear = [s for s in result.stages if s.kind != "consolidate"]
    first = result.stage_samples(shear[0].index, from_start=True) if shear else np.zeros(0, dtype=int)
    start = int(first[0]) if first.size else 0
    q0, e0 = float(q[start]), float(eps[start])
    run: dict[str, float] = {}
    if q.size:
        k = int(np.argmax(q))
        ratio = q / p
        run["q_max"], run["axial_strain_at_q_max"] = float(q[k]), float(eps[k])
        run["stress_ratio_max"] = float(np.max(ratio))
        run["phi_peak"] = friction_angle(run["stress_ratio_max"])
        run["phi_from_M"] = friction_angle(M) if M is not None else math.nan
        run["E50"] = _secant_to_stress(q[start : k + 1], eps[start : k + 1], q0 + 0.5 * (q[k] - q0), q0, e0)
        run["E_secant"] = _secant_at_strain(q[start:], eps[start:], e0 + secant_strain, q0, e0)
        run["secant_strain"] = secant_strain
    figures = result.stage_figures()
    stages = []
    q_before = q0 if not result.stages or result.stages[0].kind != "consolidate" else 0.0
    for s, f in zip(result.stages, figures):
        sel = result.stage_samples(s.index, from_start=True)
        row = {"index": s.index, "kind": s.kind, "label": s.label}
        if sel.size:
            j = sel[int(np.argmax(q[sel]))]
            row |= {"q_max": float(q[j]), "axial_strain_at_q_max": float(eps[j]), "phi_peak": friction_angle(float(np.max(q[sel] / p[sel])))}
        else:
            row |= {"q_max": math.nan, "axial_strain_at_q_max": math.nan, "phi_peak": math.nan}
        row |= {k: f[k] for k in ("axial_strain_rate_end", "delta_axial_strain", "t50", "t90")}
        # From the state the stage started from: a relaxation's instant drop is part of its change.
        row["delta_q"] = s.q_end - q_before
        q_before = s.q_end
        stages.append(row)
    return {"run": run, "stages": stages, "units": {"run": {k: v[0] for k, v in SHEET_RUN.items()}, "stage": {k: v[0] for k, v in SHEET_STAGE.items()}}}


def _secant_to_stress(q: np.ndarray, eps: np.ndarray, q_half: float, q0: float, e0: float) -> float:
    """(q_half - q0) / (eps - e0) at the first sample pair where q reaches q_half on the way to q_max."""
    above = np.nonzero(q >= q_half)[0]
    if not above.size or above[0] == 0 or q_half <= q0:
        return math.nan
    i = int(above[0])
    e_half = np.interp(q_half, [q[i - 1], q[i]], [eps[i - 1], eps[i]])
    return float((q_half - q0) / (e_half - e0)) if e_half != e0 else math.nan


def _secant_at_strain(q: np.ndarray, eps: np.ndarray, e_at: float, q0: float, e0: float) -> float:
    """(q - q0) / (e_at - e0) where the strain first reaches e_at (NaN where it never does)."""
    reached = np.nonzero(eps >= e_at)[0]
    if not reached.size or reached[0] == 0:
        return math.nan
    i = int(reached[0])
    q_at = np.interp(e_at, [eps[i - 1], eps[i]], [q[i - 1], q[i]])
    return float((q_at - q0) / (e_at - e0))


def sheet_lines(sheet: dict[str, Any]) -> list[str]:
    """The sheet as a report's lines, in kPa, MPa, % and degrees."""
    r = sheet["run"]
    if not r:
        return []
    lines = [
        "test sheet:",
        f"  q_max = {r['q_max'] / 1e3:.4g} kPa at eps_a = {r['axial_strain_at_q_max'] * 100:.4g} %; largest q/p' = {r['stress_ratio_max']:.4g}",
        f"  phi'_peak = {_deg(r['phi_peak'])}; phi' from M = {_deg(r['phi_from_M'])}",
        f"  E50 = {_mpa(r['E50'])}; E_secant at {r['secant_strain'] * 100:g} % = {_mpa(r['E_secant'])}",
    ]
    for s in sheet["stages"]:
        rate = s["axial_strain_rate_end"]
        # A creep that settled ends at a rate far below anything a load frame resolves: shown as at rest.
        shown = "at rest" if abs(rate) < AT_REST else f"{rate * 100 * 60:.3g} %/min"
        parts = [f"q_max {s['q_max'] / 1e3:.4g} kPa", f"phi'_peak {_deg(s['phi_peak'])}", f"rate at end {shown}"]
        if s["kind"] == "creep":
            parts += [f"creep {s['delta_axial_strain'] * 100:.4g} %", f"t50 {_s(s['t50'])}", f"t90 {_s(s['t90'])}"]
        if s["kind"] == "relaxation":
            # A relaxation from rest holds q: a change at the rounding of q itself is shown as none.
            dq = 0.0 if abs(s["delta_q"]) <= ROUNDING * abs(s["q_max"]) else s["delta_q"]
            parts.append(f"delta q {dq / 1e3:.4g} kPa")
        lines.append(f"  {s['index']:3d} {s['kind']:<12} " + ", ".join(parts))
    return lines


def _deg(x: float) -> str:
    return "n/a" if not math.isfinite(x) else f"{x:.2f} deg"


def _mpa(x: float) -> str:
    return "n/a" if not math.isfinite(x) else f"{x / 1e6:.4g} MPa"


def _s(x: float) -> str:
    return "n/a" if not math.isfinite(x) else f"{x:.4g} s"
