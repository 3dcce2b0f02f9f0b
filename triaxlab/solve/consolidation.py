"""Isotropic consolidation: q = 0, and only the pressure changes (the model has no volumetric strain)."""

from __future__ import annotations

import numpy as np

from ..stages import Consolidate, Stage, solves
from .common import Context, StageOutput, State, fmt_stress


@solves(Consolidate)
def solve_consolidation(ctx: Context, stage: Stage, state: State) -> StageOutput:
    """p' (or sigma3) from the current pressure to the stage's `to`, linearly over its duration."""
    start = state.confining if state.confining is not None else ctx.path.confining
    end = stage.q
    duration = stage.duration or 0.0
    t = np.array([0.0, duration]) if duration > 0 else np.array([0.0])
    pressure = np.linspace(start, end, t.size) if t.size > 1 else np.array([end])
    n = t.size
    out = StageOutput(
        t, np.full(n, state.gamma), np.zeros(n), np.zeros(n), "duration" if duration > 0 else "until: consolidated", confining=pressure
    )
    out.notes.append(f"consolidated from {fmt_stress(start)} to {fmt_stress(end)} (no volumetric strain in this model)")
    return out
