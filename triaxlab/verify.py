"""Per-run error estimates: the same protocol again at a tighter tolerance, compared stage by stage."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

from .protocol import Protocol, SolverSettings

TIGHTEN = 100.0  # the verifying run's tolerances are this much tighter
ROUNDING = float(np.finfo(float).eps)


@dataclass
class StageDifference:
    index: int
    max_axial_strain: float  # largest |delta eps_a| (absolute, as a fraction)
    max_q: float  # largest |delta q|, Pa
    max_q_relative: float  # largest |delta q| / max |q| of the stage
    max_axial_strain_relative: float = 0.0  # largest |delta eps_a| / max |eps_a| of the stage


@dataclass
class Verification:
    rtol: float
    atol: float
    stages: list[StageDifference]

    @property
    def max_axial_strain(self) -> float:
        return max((s.max_axial_strain for s in self.stages), default=0.0)

    @property
    def max_q(self) -> float:
        return max((s.max_q for s in self.stages), default=0.0)

    @property
    def max_q_relative(self) -> float:
        return max((s.max_q_relative for s in self.stages), default=0.0)

    @property
    def max_axial_strain_relative(self) -> float:
        return max((s.max_axial_strain_relative for s in self.stages), default=0.0)

    def as_dict(self) -> dict:
        return {
            "against": {"rtol": self.rtol, "atol": self.atol},
            "max_axial_strain_difference": self.max_axial_strain,
            "max_axial_strain_relative_difference": self.max_axial_strain_relative,
            "max_q_difference_Pa": self.max_q,
            "max_q_relative_difference": self.max_q_relative,
            "stages": [s.__dict__ for s in self.stages],
        }


def tighter(solver: SolverSettings) -> SolverSettings:
    # The same method, tighter: a reference run is checked by the exact quadrature again, on the same samples.
    return SolverSettings(f"verify:{solver.accuracy}", max(solver.rtol / TIGHTEN, 1e-14), solver.atol / TIGHTEN, creep=solver.creep)


def verify(protocol: Protocol, result, run: Callable[[Protocol], object]) -> Verification:
    """Rerun `protocol` at tolerances 100x tighter (with `run`, as the result was made: from the same start)
    and compare with `result` on its own samples."""
    settings = tighter(protocol.solver)
    fine = run(replace(protocol, solver=settings))
    diffs = []
    for s in result.stages:
        if s.index >= len(fine.stages):
            break
        a = _stage_curve(result, s.index, s.start_time)
        b = _stage_curve(fine, s.index, fine.stages[s.index].start_time)
        if a is None or b is None:
            continue
        t, eps, q = a
        tb, epsb, qb = b
        # On the coarse run's samples, stage-relative time (event times differ slightly).
        eps_f = np.interp(t, tb, epsb)
        q_f = np.interp(t, tb, qb)
        scale = float(np.max(np.abs(q))) or 1.0
        # No difference can be resolved below rounding: that is the floor of the estimate.
        dq = max(float(np.max(np.abs(q - q_f))), ROUNDING * scale)
        largest = float(np.max(np.abs(eps)))
        de = max(float(np.max(np.abs(eps - eps_f))), ROUNDING * largest)
        # Relative to the stage's own strain too: at low pressure a stage's strains are ~1e-7, where an
        # absolute difference that looks like nothing may be a large share of them.
        diffs.append(StageDifference(s.index, de, dq, dq / scale, de / (largest or 1.0)))
    return Verification(settings.rtol, settings.atol, diffs)


def _stage_curve(result, index: int, start: float):
    sel = result.stage_samples(index)
    if not sel.size:
        return None
    t = result["time"][sel] - start
    keep = t >= 0
    t, eps, q = t[keep], result["axial_strain"][sel][keep], result["deviatoric_stress"][sel][keep]
    # A jump at the stage start repeats t = 0: keep the sample after it.
    if t.size > 1 and t[0] == t[1]:
        t, eps, q = t[1:], eps[1:], q[1:]
    return t, eps, q
