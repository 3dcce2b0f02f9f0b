"""Runs a protocol's stages in order, carrying the state from one to the next."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .errors import InputError
from .model import StressPath
from .protocol import Protocol
from .sampling import SampleLimit
from .solve.common import Cases, Context, StageOutput, StageStatus, State, stage_error

Progress = Callable[[int, int, str], None]


@dataclass
class StageRun:
    index: int
    kind: str
    label: str
    t_start: float
    output: StageOutput
    name: str = ""  # the user's label
    cycle: int = 0  # the cycle of a cyclic stage this stage is a leg of


def context(protocol: Protocol) -> Context:
    par = protocol.material.model(viscous=protocol.viscous, cap_quasi_static=protocol.cap_quasi_static)
    return Context(par, StressPath(protocol.path, protocol.confining), protocol.solver, protocol.output, protocol.source_file)


def run_stages(protocol: Protocol, progress: Progress | None = None) -> tuple[list[StageRun], Context]:
    """A protocol's stages in order, each from the state the last one left."""
    (outcome,) = run_stages_many([protocol], progress)
    if isinstance(outcome, BaseException):
        raise outcome
    return outcome


def run_stages_many(protocols: list[Protocol], progress: Progress | None = None) -> list[tuple[list[StageRun], Context] | Exception]:
    """run_stages for many protocols, each outcome its runs or the error that stopped it before any stage.

    Protocols whose stages are of the same kinds advance together, stage by stage,
    so that every batched stage kind (StageKind.batched) costs one model evaluation
    for all of them; each case's results are those of running it alone.
    """
    outcomes: list = [None] * len(protocols)
    groups: dict[tuple, list[int]] = {}
    for i, protocol in enumerate(protocols):
        key = (protocol.path, protocol.viscous, protocol.cap_quasi_static, tuple(s.kind for s in protocol.stages))
        groups.setdefault(key, []).append(i)
    for members in groups.values():
        for i, outcome in zip(members, _advance([protocols[i] for i in members], progress)):
            outcomes[i] = outcome
    return outcomes


def _advance(protocols: list[Protocol], progress: Progress | None) -> list:
    ctxs = [context(p) for p in protocols]
    states = [State(confining=p.initial_pressure) for p in protocols]
    runs: list[list[StageRun]] = [[] for _ in protocols]
    errors: list[Exception | None] = [None] * len(protocols)
    active = list(range(len(protocols)))
    cases = Cases(ctxs)
    n = len(protocols[0].stages)
    for i in range(n):
        if not active:
            break
        kind = protocols[0].stages[i].spec
        if progress:
            progress(i, n, kind.name)
        if len(active) != len(cases):
            cases = Cases([ctxs[k] for k in active])
        stages = [protocols[k].stages[i] for k in active]
        here = [states[k] for k in active]
        outputs = kind.solve(cases, stages, here)
        still = []
        for k, stage, state, out in zip(active, stages, here, outputs):
            if isinstance(out, SampleLimit):
                out = stage_error(
                    ctxs[k],
                    stage,
                    f"would produce {out}, more than the limit of {ctxs[k].output.max_samples:,} a stage; give a longer "
                    "output.max_interval (or output.max_strain_interval), or raise limits.samples",
                )
            if isinstance(out, Exception):
                if not isinstance(out, InputError) or not runs[k]:
                    errors[k] = out  # nothing computed yet (an input error, nothing is written), or a fault
                    continue
                # Found only once the earlier stages ran: stop here and keep what was computed.
                out = StageOutput(np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0), f"unreachable: {out}", status=StageStatus.UNREACHABLE)
            runs[k].append(StageRun(i, stage.kind, stage.label, state.t, out, stage.name, stage.cycle))
            if out.t.size:
                t_end, gamma, q, rate = out.end
                confining = float(out.confining[-1]) if out.confining is not None else state.confining
                states[k] = State(state.t + t_end, gamma, q, rate, confining)
            if out.status == StageStatus.OK:
                still.append(k)
        active = still
    if progress:
        progress(n, n, "done")
    return [errors[k] if errors[k] is not None else (runs[k], ctxs[k]) for k in range(len(protocols))]


#: the raw datasets of a run, in the order stitch_parts gives them
RAW_FIELDS = ("time", "shear_strain", "deviatoric_stress", "shear_strain_rate", "stage", "cycle", "confining")


def stitch(runs: list[StageRun], initial_pressure: float, confining: float) -> dict[str, np.ndarray]:
    """One time axis for the whole run, starting at the isotropic state at initial_pressure.

    A stage's first sample repeats the previous stage's last time; it is kept only
    where some quantity jumps there (a rate jump, a load step, a relaxation drop, a
    consolidation's change of pressure), not where two evaluations of one state differ
    in their last bits. Each sample carries its confining pressure:
    the path's, except in consolidate stages.
    """
    return {name: join_parts(parts, name) for name, parts in stitch_parts(runs, initial_pressure, confining).items()}


#: the integer raw datasets
_INTEGER = ("stage", "cycle")


def stitch_parts(runs: list[StageRun], initial_pressure: float, confining: float) -> dict[str, list]:
    """stitch's pieces before they are joined (join_parts): arrays, or (value, count) for a value held over
    a stage's samples. A batch joins every case's pieces at once."""
    parts: dict[str, list] = {
        "time": [np.zeros(1)],
        "shear_strain": [np.zeros(1)],
        "deviatoric_stress": [np.zeros(1)],
        "shear_strain_rate": [np.zeros(1)],
        "stage": [(0, 1)],
        "cycle": [(0, 1)],
        "confining": [(initial_pressure, 1)],
    }
    last = (0.0, 0.0, 0.0, initial_pressure)
    for run in runs:
        out = run.output
        if not out.t.size:
            continue
        c_first = out.confining[0] if out.confining is not None else confining
        first = (out.gamma[0], out.q[0], out.rate[0], c_first)
        sl = slice(1 if _same_state(first, last) else 0, None)
        n = out.t[sl].size
        parts["time"].append(run.t_start + out.t[sl])
        parts["shear_strain"].append(out.gamma[sl])
        parts["deviatoric_stress"].append(out.q[sl])
        parts["shear_strain_rate"].append(out.rate[sl])
        parts["confining"].append(out.confining[sl] if out.confining is not None else (confining, n))
        parts["stage"].append((run.index, n))
        parts["cycle"].append((run.cycle, n))
        c_last = out.confining[-1] if out.confining is not None else confining
        last = (float(out.gamma[-1]), float(out.q[-1]), float(out.rate[-1]), float(c_last))
    return parts


def join_parts(parts: list, name: str) -> np.ndarray:
    """One array from stitch_parts' pieces of dataset `name` (of one run, or of many end to end)."""
    dtype = np.int32 if name in _INTEGER else float
    if all(isinstance(p, tuple) for p in parts):
        values, counts = zip(*parts) if parts else ((), ())
        return np.repeat(np.array(values, dtype=dtype), np.array(counts, dtype=np.int64))
    return np.concatenate([np.full(p[1], p[0], dtype=dtype) if isinstance(p, tuple) else np.asarray(p, dtype=dtype) for p in parts])


def _same_state(a: tuple, b: tuple) -> bool:
    """Two states equal to rounding (1e-12 relative in each quantity)."""
    return all(abs(x - y) <= 1e-12 * max(abs(x), abs(y)) for x, y in zip(a, b))
