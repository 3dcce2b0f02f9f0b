"""One test's forward model: run its protocol with trial parameters and read the model at the measured points.

Each measured point is compared on the quantity its stage does not prescribe:
q against axial strain in strain-controlled loading, axial strain against time in
creep and stress ramps, q against time in relaxation. In strain-controlled stages
q is algebraic in the strain, so the model is evaluated exactly at each measured
strain; elsewhere the stage's samples are interpolated (cubic Hermite in time,
with the solver's own strain rates as slopes).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import InputError
from ..materials import Material
from ..model import GAMMA_PER_AXIAL
from ..batch import solve_protocols
from ..sequencer import StageRun
from .spec import TestSpec
from ..interpolate import hermite, hermite_many

#: compared quantity codes
Q, STRAIN = 0, 1
QUANTITY_NAMES = {Q: "q", STRAIN: "axial_strain"}
QUANTITY_UNITS = {Q: ("kPa", 1e-3), STRAIN: ("%", 100.0)}
#: a measured point this close (relative) to a stage change is not compared: the model is two-valued there
BOUNDARY_TOLERANCE = 1e-9


@dataclass
class Prediction:
    """The model at every measured point of one test."""

    value: np.ndarray  # SI, the model's value of the compared quantity
    quantity: np.ndarray  # Q or STRAIN per point
    compared: np.ndarray  # bool: False where a point cannot be compared (at a stage change)
    stage: np.ndarray  # stage index per point
    failure: str = ""  # why the run stopped early or could not run, if it did
    max_viscous_share: float = 0.0  # largest |q^v|/|q| over the run
    at_discontinuity: int = 0  # readings left out: at an instant where the model has two values


class TestModel:
    """A test ready for thousands of runs: the protocol parsed once, only the material changes."""

    def __init__(self, spec: TestSpec):
        # Strain-controlled stages are evaluated exactly at the measured strains, so their own samples
        # are needed only to carry the state: no sampling by strain.
        protocol = spec.protocol
        spec = replace(spec, protocol=replace(protocol, output=replace(protocol.output, max_strain_interval=1.0)))
        self.spec = spec
        data = spec.data
        self.strain = data["axial_strain"] if data.has("axial_strain") else None
        self.q = data["q"] if data.has("q") else None
        self.time = data["time"] - spec.time_offset if data.has("time") else None
        self.n = data.size
        self.runs = 0

    def measured(self, quantity: np.ndarray) -> np.ndarray:
        """The measured value of each point's compared quantity (SI)."""
        return np.where(quantity == Q, _or_nan(self.q, self.n), _or_nan(self.strain, self.n))

    def predict(self, material: Material, viscous_share: bool = False) -> Prediction:
        """The model at every measured point; with viscous_share, also how large the viscous part got (for the report)."""
        return self.predict_many([material], viscous_share)[0]

    def predict_many(self, materials: list[Material], viscous_share: bool = False) -> list[Prediction]:
        """predict for several materials, their protocols solved together (one evaluation per stage for all), and
        q under strain control at the measured points of every case in one evaluation too."""
        self.runs += len(materials)
        batch = solve_protocols([replace(self.spec.protocol, material=m) for m in materials])
        pending: list[_Pending] = []
        preds: list[Prediction | None] = [None] * len(materials)
        alike: dict[tuple, list[tuple[int, list[StageRun], object, str]]] = {}
        for i in range(len(materials)):
            try:
                runs, ctx = batch.solution(i)
            except InputError as exc:
                # A trial parameter set for which the protocol cannot run (a q target out of reach).
                preds[i] = self._failed(exc.message)
                continue
            runs = [r for r in runs if r.output.t.size]
            failure = next((r.output.reason for r in runs if r.output.status != "ok"), "")
            if not runs:
                preds[i] = self._failed(failure or "no stage ran")
            elif viscous_share or self.time is None:
                preds[i] = self._prediction([(runs, ctx, failure)], viscous_share, pending)[0]
            else:
                # Readings by the clock: cases whose stages start at the same instants share which reading
                # belongs to which stage, and are read together.
                alike.setdefault(tuple((r.index, r.kind, r.t_start) for r in runs), []).append((i, runs, ctx, failure))
        for members in alike.values():
            for (i, *_), pred in zip(members, self._prediction([m[1:] for m in members], False, pending)):
                preds[i] = pred
        if pending:
            _solve_pending(pending)
        for pred in preds:
            pred.compared &= np.isfinite(pred.value)
        return preds

    def _failed(self, why: str) -> Prediction:
        n = self.n
        return Prediction(np.full(n, np.nan), np.full(n, Q), np.zeros(n, bool), np.zeros(n, int), failure=why)

    def _prediction(self, cases: list[tuple[list[StageRun], object, str]], viscous_share: bool, pending: list["_Pending"]) -> list[Prediction]:
        """The predictions of cases whose readings fall into the same stages (a single case, or cases alike)."""
        runs = cases[0][0]
        stage = self._stage_of_points(runs)
        values = np.empty((len(cases), self.n))
        quantity = np.empty(self.n, dtype=int)
        for k in np.unique(stage):
            sel = np.nonzero(stage == k)[0]
            kind, what = self._comparison(runs[k])
            quantity[sel] = what
            if kind == "time" and runs[k].kind != "strain_rate" and len(cases) > 1:
                values[:, sel] = self._sampled_stage_values([c[0][k] for c in cases], what, sel)
                continue
            for value, (case_runs, ctx, _) in zip(values, cases):
                self._stage_values(ctx, case_runs[k], kind, what, sel, value, pending)
        jumps = self._at_stage_change(runs)
        stages = np.array([r.index for r in runs])[stage]
        preds = []
        for value, (case_runs, ctx, failure) in zip(values, cases):
            share = _viscous_share(ctx, case_runs) if viscous_share else 0.0
            preds.append(Prediction(value, quantity.copy(), ~jumps, stages.copy(), failure, share, int(np.count_nonzero(jumps))))
        return preds

    def _sampled_stage_values(self, runs: list[StageRun], what: int, sel: np.ndarray) -> np.ndarray:
        """A stage read from its samples by the clock (creep, stress ramps, relaxation), for several cases at
        once: the values of stage_at_times case by case."""
        outs = [r.output for r in runs]
        t = self.time[sel][None, :] - np.array([r.t_start for r in runs])[:, None]
        t = np.clip(t, np.array([o.t[0] for o in outs])[:, None], np.array([o.t[-1] for o in outs])[:, None])
        if what == Q:
            return np.array([np.interp(tc, o.t, o.q) for tc, o in zip(t, outs)])
        return hermite_many([o.t for o in outs], [o.gamma for o in outs], [o.rate for o in outs], t) / GAMMA_PER_AXIAL

    # --- which stage, and what to compare ---------------------------------------

    def _stage_of_points(self, runs: list[StageRun]) -> np.ndarray:
        if self.time is not None:
            starts = np.array([r.t_start for r in runs])
            return np.clip(np.searchsorted(starts, self.time, side="right") - 1, 0, len(runs) - 1)
        # No clock: loading at positive rates only (checked at load), so strain orders the stages.
        ends = np.array([float(r.output.gamma[-1]) / GAMMA_PER_AXIAL for r in runs])
        return np.clip(np.searchsorted(ends, self.strain, side="left"), 0, len(runs) - 1)

    def _at_stage_change(self, runs: list[StageRun]) -> np.ndarray:
        """Readings at an instant where the model has two values: every stage's start, the first one's included
        (loading from rest jumps to the instant viscous response; a logger's reading at t = 0 is taken before it)."""
        if self.time is not None:
            changes = np.array([r.t_start for r in runs])
            idx = np.clip(np.searchsorted(changes, self.time), 0, changes.size - 1)
            near = np.minimum(np.abs(self.time - changes[idx]), np.abs(self.time - changes[np.maximum(idx - 1, 0)]))
            return near <= BOUNDARY_TOLERANCE * np.maximum(np.abs(self.time), 1.0)
        # No clock: loading only, a jump at the strain where each strain-rate stage starts.
        starts = np.array([float(r.output.gamma[0]) / GAMMA_PER_AXIAL for r in runs if r.kind == "strain_rate"])
        if not starts.size:
            return np.zeros(self.n, dtype=bool)
        near = np.min(np.abs(self.strain[:, None] - starts[None, :]), axis=1)
        return near <= BOUNDARY_TOLERANCE * np.maximum(np.abs(self.strain), 1e-6)

    def _comparison(self, run: StageRun) -> tuple[str, int]:
        """(the x of the comparison, the compared quantity) for a stage."""
        mode = self.spec.compare
        if mode == "q_vs_axial_strain":
            return "strain", Q
        if mode == "axial_strain_vs_time":
            return "time", STRAIN
        if mode == "q_vs_time":
            return "time", Q
        if run.kind == "strain_rate":
            return "strain", Q
        if run.kind == "relaxation":
            return "time", Q
        return "time", STRAIN

    # --- the model at the points -------------------------------------------------

    def _stage_values(self, ctx, run: StageRun, x: str, what: int, sel: np.ndarray, value: np.ndarray, pending: list["_Pending"]) -> None:
        """The model at the points `sel` of one stage, into value[sel]; q under strain control is left to
        `_solve_pending`, which evaluates every case's at once."""
        out = run.output
        stage = self.spec.protocol.stages[run.index]
        if run.kind == "strain_rate" and not ctx.law.memoryless:
            # A law with memory: its state between the samples, and q from it.
            rate = GAMMA_PER_AXIAL * stage.rate
            t = (GAMMA_PER_AXIAL * self.strain[sel] - out.gamma[0]) / rate if x == "strain" else self.time[sel] - run.t_start
            gamma, q = stage_at_times(ctx, run, stage, t)
            value[sel] = q if what == Q else gamma / GAMMA_PER_AXIAL
            return
        # q between the samples of a strain-controlled stage is exact where the law has no memory
        rate = GAMMA_PER_AXIAL * stage.rate if run.kind == "strain_rate" else None
        if x == "strain":
            gamma = GAMMA_PER_AXIAL * self.strain[sel]
            if rate is not None:
                pending.append(_Pending(value, sel, ctx, gamma, rate, _q_guess(out, gamma)))
                return
            order = np.argsort(out.gamma, kind="stable")
            value[sel] = np.interp(gamma, out.gamma[order], out.q[order])
            return
        t = self.time[sel] - run.t_start
        if rate is not None:
            gamma = out.gamma[0] + rate * t
            if what == Q:
                pending.append(_Pending(value, sel, ctx, gamma, rate, _q_guess(out, gamma)))
            else:
                value[sel] = gamma / GAMMA_PER_AXIAL
            return
        gamma, q = stage_at_times(ctx, run, stage, t)
        value[sel] = q if what == Q else gamma / GAMMA_PER_AXIAL


@dataclass
class _Pending:
    """q under strain control wanted at some points of one case: solved with every other case's at once."""

    into: np.ndarray
    sel: np.ndarray
    ctx: object
    gamma: np.ndarray
    rate: float
    guess: np.ndarray


def _solve_pending(pending: list[_Pending]) -> None:
    """One Newton iteration for every case's points: each point's q depends only on its own case, so the
    values are those of solving each case alone."""
    from ..solve.common import Cases

    ctxs: list = []
    index: dict[int, int] = {}
    for p in pending:
        if id(p.ctx) not in index:
            index[id(p.ctx)] = len(ctxs)
            ctxs.append(p.ctx)
    cases = Cases(ctxs)
    owner = np.concatenate([np.full(p.gamma.size, index[id(p.ctx)]) for p in pending])
    gamma = np.concatenate([p.gamma for p in pending])
    rate = np.concatenate([np.full(p.gamma.size, p.rate) for p in pending])
    guess = np.concatenate([p.guess for p in pending])
    q = cases.q_at(owner, gamma, rate, q_guess=guess)
    at = 0
    for p in pending:
        p.into[p.sel] = q[at : at + p.gamma.size]
        at += p.gamma.size


def _q_guess(out, gamma: np.ndarray) -> np.ndarray:
    """Newton's start: the stage's own samples, interpolated (a couple of iterations instead of a dozen)."""
    order = np.argsort(out.gamma, kind="stable")
    return np.interp(gamma, out.gamma[order], out.q[order])


def stage_at_times(ctx, run: StageRun, stage, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(γ, q) of a stage at times since its start: exact under strain control (the strain is prescribed and
    q algebraic in it, or from the law's internal state between the samples), else from the stage's samples
    (cubic Hermite in γ with the solver's rates)."""
    out = run.output
    if run.kind == "strain_rate":
        rate = GAMMA_PER_AXIAL * stage.rate
        gamma = out.gamma[0] + rate * t
        if not ctx.law.memoryless:
            return gamma, ctx.law.stress_between_samples(ctx, out, gamma, rate, t)
        return gamma, q_at_strain(ctx, out, gamma, rate)
    t = np.clip(t, out.t[0], out.t[-1])
    return hermite(out.t, out.gamma, out.rate, t), np.interp(t, out.t, out.q)


def q_at_strain(ctx, out, gamma: np.ndarray, rate: float) -> np.ndarray:
    """q of a strain-controlled stage at given strains, exactly: Newton starts from the stage's own samples."""
    return ctx.law.stress_at_rate(ctx.par, ctx.path, gamma, rate, q_guess=_q_guess(out, gamma))


def _or_nan(values: np.ndarray | None, n: int) -> np.ndarray:
    return values if values is not None else np.full(n, np.nan)


def _viscous_share(ctx, runs: list[StageRun]) -> float:
    """max |q^v| / max |q| over the run: how large the viscous part gets against the stress level of the test."""
    gamma = np.concatenate([r.output.gamma for r in runs])
    q = np.concatenate([r.output.q for r in runs])
    rate = np.concatenate([r.output.rate for r in runs])
    if not ctx.law.rate_dependent or not q.size:
        return 0.0
    p = ctx.path.p(q)
    qs = ctx.law.quasi_static_stress(ctx.par, gamma, p)
    qv = ctx.law.viscous_stress(ctx.par, gamma, rate, p, qs)
    top = float(np.max(np.abs(q)))
    return float(np.max(np.abs(qv)) / top) if top > 0 else 0.0
