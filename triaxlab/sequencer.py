"""Runs a protocol's stages in order, carrying the state from one to the next."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .errors import InputError
from .model import StressPath
from .protocol import Protocol
from .sampling import SampleLimit
from .solve.common import Context, StageOutput, State, stage_error
from .solve.consolidation import solve_consolidation
from .solve.strain import solve_relaxation, solve_strain_rate
from .solve.stress import solve_creep, solve_stress_rate

SOLVERS = {
    "consolidate": solve_consolidation,
    "strain_rate": solve_strain_rate,
    "relaxation": solve_relaxation,
    "creep": solve_creep,
    "stress_rate": solve_stress_rate,
}

Progress = Callable[[int, int, str], None]


@dataclass
class StageRun:
    index: int
    kind: str
    label: str
    t_start: float
    output: StageOutput
    name: str = ""  # the user's label


def run_stages(protocol: Protocol, progress: Progress | None = None) -> tuple[list[StageRun], Context]:
    par = protocol.material.model(viscous=protocol.viscous, cap_quasi_static=protocol.cap_quasi_static)
    ctx = Context(par, StressPath(protocol.path, protocol.confining), protocol.solver, protocol.output, protocol.source_file)
    state = State(confining=protocol.initial_pressure)
    runs: list[StageRun] = []
    n = len(protocol.stages)
    for i, stage in enumerate(protocol.stages):
        if progress:
            progress(i, n, stage.kind)
        try:
            try:
                out = SOLVERS[stage.kind](ctx, stage, state)
            except SampleLimit as exc:
                raise stage_error(
                    ctx,
                    stage,
                    f"would produce {exc}, more than the limit of {ctx.output.max_samples:,} a stage; give a longer "
                    "output.max_interval (or output.max_strain_interval), or raise limits.samples",
                ) from None
        except InputError as exc:
            if not runs:
                raise  # nothing computed yet: an input error, nothing is written
            # Found only once the earlier stages ran: stop here and keep what was computed.
            out = StageOutput(np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0), f"unreachable: {exc}", status="unreachable")
        runs.append(StageRun(i, stage.kind, stage.label, state.t, out, stage.name))
        if out.t.size:
            t_end, gamma, q, rate = out.end
            confining = float(out.confining[-1]) if out.confining is not None else state.confining
            state = State(state.t + t_end, gamma, q, rate, confining)
        if out.status != "ok":
            break
    if progress:
        progress(n, n, "done")
    return runs, ctx


def stitch(runs: list[StageRun], initial_pressure: float, confining: float) -> dict[str, np.ndarray]:
    """One time axis for the whole run, starting at the isotropic state at initial_pressure.

    A stage's first sample repeats the previous stage's last time; it is kept only
    where some quantity jumps there (a rate jump, a load step, a relaxation drop, a
    consolidation's change of pressure). Each sample carries its confining pressure:
    the path's, except in consolidate stages.
    """
    t = [np.zeros(1)]
    gamma = [np.zeros(1)]
    q = [np.zeros(1)]
    rate = [np.zeros(1)]
    stage = [np.zeros(1, dtype=np.int32)]
    press = [np.full(1, initial_pressure)]
    last = (0.0, 0.0, 0.0, initial_pressure)
    for run in runs:
        out = run.output
        if not out.t.size:
            continue
        c = out.confining if out.confining is not None else np.full(out.t.size, confining)
        first = (out.gamma[0], out.q[0], out.rate[0], c[0])
        keep = 0 if first != last else 1
        sl = slice(keep, None)
        t.append(run.t_start + out.t[sl])
        gamma.append(out.gamma[sl])
        q.append(out.q[sl])
        rate.append(out.rate[sl])
        press.append(c[sl])
        stage.append(np.full(out.t[sl].size, run.index, dtype=np.int32))
        last = (float(out.gamma[-1]), float(out.q[-1]), float(out.rate[-1]), float(c[-1]))
    return {
        "time": np.concatenate(t),
        "shear_strain": np.concatenate(gamma),
        "deviatoric_stress": np.concatenate(q),
        "shear_strain_rate": np.concatenate(rate),
        "stage": np.concatenate(stage),
        "confining": np.concatenate(press),
    }
