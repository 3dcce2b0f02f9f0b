"""Which further test would determine a parameter the fit cannot: asked of the law itself.

Each candidate test (a probe) is run on the fitted material, and its sensitivities
to every fitted parameter are added to the fit's own information, with the
data's own relative noise per reading. A probe *determines* a parameter where the
combined 95 % half-width of that parameter (the others free) falls below the
weak-direction threshold. A parameter that no probe determines enters the law
only together with another (d50 and I0 through the inertial number): the note
says so, and never suggests one for the other.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..model import GAMMA_PER_AXIAL
from ..protocol import Protocol, protocol_from_document
from ..batch import solve_protocols
from ..yamlsource import Document
from .determinacy import CHI2_95, WEAK_HALF_WIDTH, Determinacy
from .objective import Objective

#: readings of a probe per stage, where the sensitivities are taken
PROBE_POINTS = 40
#: finite-difference step in the unit coordinates (well above the solver's relative error)
PROBE_STEP = 1e-3


@dataclass(frozen=True)
class Probe:
    """A candidate test: what to call it, and its stages in protocol syntax (rates in 1/s, pressures in Pa)."""

    title: str
    stages: tuple[dict, ...]
    cell_pressure_factor: float = 1.0


def candidate_probes(protocol: Protocol, strain_rate: float, q_failure: float) -> list[Probe]:
    """The tests a lab can add to the ones fitted, on the first test's path and cell pressure."""
    r = f"{strain_rate:.6g} 1/s"
    fast = f"{10 * strain_rate:.6g} 1/s"
    hold = f"{0.85 * q_failure:.6g} Pa"
    return [
        Probe("a x10 strain-rate jump (e.g. at 1 % axial strain)", (
            {"strain_rate": {"rate": r, "until": {"axial_strain": "1 %"}}},
            {"strain_rate": {"rate": fast, "until": {"axial_strain": "2 %"}}},
        )),
        Probe("a creep step held for 1 h close to failure (q at 85 % of M p')", (
            {"strain_rate": {"rate": r, "until": {"q": hold}}},
            {"creep": {"hold": "current", "duration": "1 h"}},
        )),
        Probe("readings in the first 0.1 % of axial strain", ({"strain_rate": {"rate": r, "until": {"axial_strain": "0.1 %"}}},)),
        Probe("a test carried to 10 % axial strain, where q approaches M p'", ({"strain_rate": {"rate": r, "until": {"axial_strain": "10 %"}}},)),
        Probe("a second test at twice the cell pressure", ({"strain_rate": {"rate": r, "until": {"axial_strain": "5 %"}}},), 2.0),
    ]


def suggestions(obj: Objective, z: np.ndarray, det: Determinacy, undetermined: list[int]) -> dict[int, list[str]]:
    """Per undetermined parameter, the probes that would determine it (an empty list where none would)."""
    if not undetermined:
        return {}
    test = obj.spec.tests[0]
    protocol = test.protocol
    material = obj.materials_at(z)[0]
    par = material.model()
    rate = next((s.rate for s in protocol.stages if s.kind == "strain_rate" and s.rate and s.rate > 0), 1e-5)
    q_f = _failure_q(protocol, par.M)
    # The data's own relative noise per reading (see Objective: r = err / scale * sqrt(w / (n W))).
    total = sum(t.weight for t in obj.spec.tests)
    relative_variance = det.residual_variance * obj.models[0].n * total / test.weight
    if not det.residual_variance > 0:
        return {j: [] for j in undetermined}
    fisher = det.information
    out: dict[int, list[str]] = {j: [] for j in undetermined}
    for probe in candidate_probes(protocol, rate, q_f):
        J = _probe_jacobian(obj, z, protocol, probe)
        if J is None:
            continue
        combined = fisher + J.T @ J / max(relative_variance, 1e-300)
        lam, V = np.linalg.eigh(combined)
        lam = np.maximum(lam, 1e-15 * max(float(lam.max()), 1e-300))
        cov = (V / lam) @ V.T
        for j in undetermined:
            if math.sqrt(CHI2_95 * max(cov[j, j], 0.0)) <= WEAK_HALF_WIDTH:
                out[j].append(probe.title)
    return out


def _failure_q(protocol: Protocol, M: float) -> float:
    """q at M p' on the protocol's path."""
    if protocol.path == "drained" and M < 3:
        return 3 * M * protocol.confining / (3 - M)
    return M * protocol.confining


def _probe_jacobian(obj: Objective, z: np.ndarray, base: Protocol, probe: Probe) -> np.ndarray | None:
    """d(reading / scale) / dz of a probe at its fixed readings, for every fitted parameter."""
    key = "cell_pressure" if base.path == "drained" else "p"
    mapping = {
        "triaxlab": 1,
        "name": "probe",
        "material": "miho",
        "path": base.path,
        "initial": {key: f"{base.confining * probe.cell_pressure_factor:.9g} Pa"},
        "model": {"viscous": base.viscous},
        "stages": [dict(s) for s in probe.stages],
    }
    try:
        protocol = protocol_from_document(Document(mapping, "<probe>"), base_dir=Path.cwd()).with_solver(base.solver)
    except Exception:  # noqa: BLE001 - a probe that cannot be set up on this path is simply not offered
        return None
    steps = np.where(z + PROBE_STEP <= 1.0, PROBE_STEP, -PROBE_STEP)
    points = [z] + [z + np.eye(z.size)[k] * steps[k] for k in range(z.size)]
    materials = [obj.materials_at(p)[0] for p in points]
    batch = solve_protocols([replace(protocol, material=m) for m in materials])
    outcomes = [_solution(batch, i) for i in range(len(materials))]
    readings = [_readings(o, outcomes[0]) for o in outcomes]
    if any(r is None for r in readings) or readings[0].size == 0:
        return None
    return np.column_stack([(readings[k + 1] - readings[0]) / steps[k] for k in range(z.size)])


def _solution(batch, i: int):
    """A case's (runs, ctx), or why it could not run: a probe that fails on the fitted material is not offered."""
    try:
        return batch.solution(i)
    except Exception as exc:  # noqa: BLE001 - the probe is a suggestion; the fit's own numbers do not depend on it
        return exc


def _readings(outcome, reference) -> np.ndarray | None:
    """The probe's readings, relative to their scale: q at fixed strains under strain control, strain at fixed times in creep."""
    if isinstance(outcome, Exception) or isinstance(reference, Exception):
        return None
    runs, _ = outcome
    ref_runs, _ = reference
    if len(runs) != len(ref_runs) or any(r.output.status != "ok" or r.output.t.size < 2 for r in runs):
        return None
    parts = []
    for run, ref in zip(runs, ref_runs):
        out, rout = run.output, ref.output
        if run.kind == "strain_rate":
            # Not at the stage's start, where the model jumps (a reading there is never compared).
            grid = np.linspace(rout.gamma[0], rout.gamma[-1], PROBE_POINTS + 1)[1:]
            order = np.argsort(out.gamma, kind="stable")
            scale = max(float(np.max(np.abs(rout.q))), 1e-300)
            parts.append(np.interp(grid, out.gamma[order], out.q[order]) / scale)
        else:
            t0, t1 = rout.t[0], rout.t[-1]
            grid = t0 + np.geomspace(max((t1 - t0) * 1e-4, 1e-6), t1 - t0, PROBE_POINTS)
            span = max(float(np.ptp(rout.gamma)), 1e-4 * GAMMA_PER_AXIAL)
            parts.append(np.interp(grid, out.t, out.gamma) / span)
    return np.concatenate(parts)
