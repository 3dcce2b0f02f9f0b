"""Runs a protocol's stages in order, carrying the state from one to the next."""

from __future__ import annotations

from contextlib import nullcontext
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .errors import InputError
from .gcpause import collector_paused
from .model import StressPath
from .protocol import Protocol
from .sampling import SampleLimit
from .solve import kinds as _kinds  # noqa: F401  (registers the package's stage solvers)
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
    return Context(protocol.model_parameters(), StressPath(protocol.path, protocol.confining), protocol.solver, protocol.output, protocol.source_file, protocol.law)


def run_stages(protocol: Protocol, progress: Progress | None = None, start: State | None = None) -> tuple[list[StageRun], Context]:
    """A protocol's stages in order, each from the state the last one left (the first from `start`, where
    given: the end of an earlier run, its law's internal state included)."""
    (outcome,) = run_stages_many([protocol], progress, start)
    if isinstance(outcome, BaseException):
        raise outcome
    return outcome


def run_stages_many(protocols: list[Protocol], progress: Progress | None = None, start: State | None = None) -> list[tuple[list[StageRun], Context] | Exception]:
    """run_stages for many protocols, each outcome its runs or the error that stopped it before any stage.

    Protocols whose stages are of the same kinds advance together, stage by stage,
    so that every batched stage kind (StageKind.batched) costs one model evaluation
    for all of them; each case's results are those of running it alone.
    """
    outcomes: list = [None] * len(protocols)
    groups: dict[tuple, list[int]] = {}
    for i, protocol in enumerate(protocols):
        key = (protocol.path, protocol.law, protocol.cap_quasi_static, tuple(s.kind for s in protocol.stages))
        groups.setdefault(key, []).append(i)
    with collector_paused() if len(protocols) > 1 else nullcontext():
        for members in groups.values():
            for i, outcome in zip(members, _advance([protocols[i] for i in members], progress, start)):
                outcomes[i] = outcome
    return outcomes


def _advance(protocols: list[Protocol], progress: Progress | None, start: State | None = None) -> list:
    ctxs = [context(p) for p in protocols]
    if start is not None:
        states = [start for _ in protocols]
    else:
        states = [State(confining=p.initial_pressure, law_state=c.law.initial_state(c.par)) for p, c in zip(protocols, ctxs)]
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
                law_state = tuple(float(out.law_state[d.name][-1]) for d in ctxs[k].law.state) if out.law_state else state.law_state
                states[k] = State(state.t + t_end, gamma, q, rate, confining, law_state)
            if out.status == StageStatus.OK:
                still.append(k)
        active = still
    if progress:
        progress(n, n, "done")
    return [errors[k] if errors[k] is not None else (runs[k], ctxs[k]) for k in range(len(protocols))]


#: the raw datasets of a run, in the order stitch gives them
RAW_FIELDS = ("time", "shear_strain", "deviatoric_stress", "shear_strain_rate", "stage", "cycle", "confining")


def stitch(runs: list[StageRun], initial_pressure: float, confining: float, initial_state: tuple[float, ...] = (), start: State | None = None) -> dict[str, np.ndarray]:
    """One time axis for the whole run, starting at the isotropic state at initial_pressure.

    A stage's first sample repeats the previous stage's last time; it is kept only
    where some quantity jumps there (a rate jump, a load step, a relaxation drop, a
    consolidation's change of pressure), not where two evaluations of one state differ
    in their last bits. Each sample carries its confining pressure:
    the path's, except in consolidate stages.
    """
    data, _ = stitch_many([(runs, initial_pressure, confining, start.law_state if start is not None else initial_state, start)])
    return data


def stitch_many(cases: list[tuple[list[StageRun], float, float]]) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """stitch for many runs at once, end to end: (every raw dataset, each run's sample count).

    `cases` holds (runs, initial pressure, confining[, the law's initial internal state[, the State the run
    started from, where not the isotropic start]]) per run. The samples of every
    stage of every run are joined in one pass, and the repeated first samples found
    for all of them together.
    """
    plan = StitchPlan(cases)
    return plan.join(), plan.sizes


class StitchPlan:
    """How many runs join end to end (which first samples are repeats, each run's sample count),
    found from the stages' end states alone; `join` then copies the samples, of all runs or of some."""

    def __init__(self, cases: list[tuple]):
        # Segments: each run's isotropic start, then each of its stages with samples.
        outs: list = []
        header, owner, t_start, stage_of, cycle_of, held = [], [], [], [], [], []
        # The law's internal state, by name: each segment's own per sample, or the value it carries over.
        self.state_names = tuple(dict.fromkeys(n for case in cases for run in case[0] for n in (run.output.law_state or ())))
        carried: list[dict[str, float]] = []
        for k, case in enumerate(cases):
            runs, initial_pressure, confining = case[:3]
            initial = dict(zip(self.state_names, case[3])) if len(case) > 3 and case[3] else {}
            start = case[4] if len(case) > 4 else None
            last = {n: initial.get(n, np.nan) for n in self.state_names}
            carried.append(dict(last))
            # The run's first sample: the isotropic start, or the state an earlier run left (a sample of its own).
            outs.append(None if start is None else _start_sample(start))
            header.append(True)
            owner.append(k)
            t_start.append(0.0 if start is None else start.t)
            stage_of.append(0)
            cycle_of.append(0)
            held.append(float(initial_pressure))
            for run in runs:
                if run.output.t.size:
                    outs.append(run.output)
                    header.append(False)
                    owner.append(k)
                    t_start.append(run.t_start)
                    stage_of.append(run.index)
                    cycle_of.append(run.cycle)
                    held.append(float(confining))  # unless the stage gives its own per sample
                    carried.append(dict(last))
                    if run.output.law_state:
                        last = {n: float(run.output.law_state[n][-1]) if n in run.output.law_state else last[n] for n in self.state_names}
        # Each segment's first and last state; a stage's first sample is dropped where it equals the
        # last one of the segment before to rounding (compared for all segments at once).
        firsts, lasts = [], []
        for out, c_held in zip(outs, held):
            if out is None:
                firsts.append((0.0, 0.0, 0.0, c_held))
                lasts.append((0.0, 0.0, 0.0, c_held))
                continue
            c = out.confining
            firsts.append((out.gamma[0], out.q[0], out.rate[0], c[0] if c is not None else c_held))
            lasts.append((out.gamma[-1], out.q[-1], out.rate[-1], c[-1] if c is not None else c_held))
        first, last = np.array(firsts).reshape(-1, 4), np.array(lasts).reshape(-1, 4)
        x, y = first[1:], last[:-1]
        scale = np.maximum(np.abs(x), np.abs(y))
        # A rate is compared with the rates the earlier segment ran at: a creep that ends at rest (its rate
        # far below rounding of where it started) meets a stage that starts at rest without a jump.
        scale[:, 2] = np.maximum(scale[:, 2], np.abs(first[:-1, 2]))
        close = np.abs(x - y) <= 1e-12 * scale
        # A stage of one sample (one that starts on its target) keeps it: every stage has its end state in the data.
        single = np.array([out is not None and out.t.size == 1 for out in outs[1:]], dtype=bool)
        same = close[:, 0] & close[:, 1] & close[:, 2] & close[:, 3] & ~np.asarray(header[1:], dtype=bool) & ~single
        skip = np.concatenate([[False], same]).astype(np.int64)
        # Per segment, as join reads them one at a time (a list) or all at once (arrays).
        self.outs, self.t_start, self.skip, self.carried = outs, t_start, skip.tolist(), carried
        self.held = np.asarray(held, dtype=float)
        self.stage_of, self.cycle_of = np.asarray(stage_of, dtype=np.int32), np.asarray(cycle_of, dtype=np.int32)
        self.counts = np.array([1 if out is None else out.t.size for out in outs], dtype=np.int64) - skip
        owner_arr = np.asarray(owner, dtype=np.int64)
        #: each run's sample count, and where its segments start
        self.sizes = np.bincount(owner_arr, weights=self.counts, minlength=len(cases)).astype(np.int64)
        self.segment_offsets = np.searchsorted(owner_arr, np.arange(len(cases) + 1))

    def last_samples(self, runs: np.ndarray) -> dict[str, np.ndarray]:
        """Every raw dataset at the last sample of each of the given runs."""
        out = {name: np.empty(len(runs), dtype=np.int32 if name in ("stage", "cycle") else float) for name in RAW_FIELDS + self.state_names}
        for i, k in enumerate(runs):
            j = int(self.segment_offsets[k + 1]) - 1
            o = self.outs[j]
            out["time"][i] = 0.0 if o is None else o.t[-1] + self.t_start[j]
            out["shear_strain"][i] = 0.0 if o is None else o.gamma[-1]
            out["deviatoric_stress"][i] = 0.0 if o is None else o.q[-1]
            out["shear_strain_rate"][i] = 0.0 if o is None else o.rate[-1]
            out["stage"][i], out["cycle"][i] = self.stage_of[j], self.cycle_of[j]
            out["confining"][i] = o.confining[-1] if o is not None and o.confining is not None else self.held[j]
            for name in self.state_names:
                own = o.law_state if o is not None else None
                out[name][i] = own[name][-1] if own and name in own else self.carried[j][name]
        return out

    def join(self, runs: "np.ndarray | None" = None) -> dict[str, np.ndarray]:
        """Every raw dataset of the given runs (all by default), end to end."""
        if runs is None:
            segs = range(len(self.outs))
        else:
            segs = [j for k in runs for j in range(self.segment_offsets[k], self.segment_offsets[k + 1])]
        outs, skip, t_start = self.outs, self.skip, self.t_start
        if not len(segs):
            return {name: np.zeros(0, dtype=np.int32 if name in ("stage", "cycle") else float) for name in RAW_FIELDS + self.state_names}
        index = np.asarray(segs, dtype=np.int64)
        counts = self.counts[index]
        data = {"time": np.concatenate([_ZERO if outs[j] is None else outs[j].t[skip[j] :] + t_start[j] for j in segs])}
        for name, attr in (("shear_strain", "gamma"), ("deviatoric_stress", "q"), ("shear_strain_rate", "rate")):
            data[name] = np.concatenate([_ZERO if outs[j] is None else getattr(outs[j], attr)[skip[j] :] for j in segs])
        data["stage"] = np.repeat(self.stage_of[index], counts)
        data["cycle"] = np.repeat(self.cycle_of[index], counts)
        confining = np.repeat(self.held[index], counts)
        offsets = np.concatenate([[0], np.cumsum(counts)])
        for i, j in enumerate(segs):
            if outs[j] is not None and outs[j].confining is not None:
                confining[offsets[i] : offsets[i + 1]] = outs[j].confining[skip[j] :]
        data["confining"] = confining
        for name in self.state_names:
            parts = []
            for i, j in enumerate(segs):
                own = outs[j].law_state if outs[j] is not None else None
                parts.append(own[name][skip[j] :] if own and name in own else np.full(int(counts[i]), self.carried[j][name]))
            data[name] = np.concatenate(parts)
        return data


_ZERO = np.zeros(1)


def _start_sample(start: State) -> StageOutput:
    """The state a run starts from, as a segment of one sample."""
    return StageOutput(np.zeros(1), np.array([start.gamma]), np.array([start.q]), np.array([start.rate]), "start")
