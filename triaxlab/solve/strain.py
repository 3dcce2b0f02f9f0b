"""Strain control: the strain is prescribed, so q is algebraic at every sample (no ODE).

Covers `strain_rate` stages (monotonic loading, rate jumps, unloading) and
`relaxation` stages (strain held: the viscous part vanishes at once).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..laws import UnifiedLaw
from ..kinematics import GAMMA_PER_AXIAL, SQRT3
from ..stages import Relaxation, Stage, StrainRate, reached, solves, stress_reached
from ..sampling import SampleClock
from .common import (
    AXIAL_STRAIN_LIMIT,
    Cases,
    Context,
    StageOutput,
    StageStatus,
    chunks,
    State,
    condition,
    fmt_strain,
    fmt_stress,
    each,
    ragged,
    spread,
    stage_error,
    time_limit,
    time_reason,
)
from .roots import illinois_many


def _stress_target(ctx: Context, stage: Stage) -> tuple[float, str] | None:
    """The q a q- or p-condition asks for (p' maps to q on a drained path)."""
    q_target = condition(stage, "q")
    if q_target is not None:
        return q_target, "until: q"
    p_target = condition(stage, "p")
    if p_target is not None:
        if ctx.path.kind != "drained":
            raise stage_error(ctx, stage, "p' is constant on a constant_p path, so 'p' can never end this stage", ("until", "p"))
        return 3.0 * (p_target - ctx.path.confining), "until: p"
    return None


@dataclass
class _Plan:
    """One case's strain-rate stage before any evaluation: its clock, horizon and stopping rules."""

    k: int
    rate: float
    t_cap: float
    t_strain_limit: float
    horizon: float
    reason: str
    clock: SampleClock
    target: tuple[float, str] | None
    times: np.ndarray | None = None
    hit: bool = False
    notes: list[str] = field(default_factory=list)
    #: q at the first samples of `times`, where the march to a stress target evaluated it already
    #: (the same evaluation as the stage's own: same strains, no starting guess)
    q_known: np.ndarray | None = None


def _behind(ctx: Context, stage: Stage, eps0: float) -> InputError:
    """The error of an axial strain target behind the strain the stage starts from."""
    direction = "increases" if stage.rate > 0 else "decreases"
    return stage_error(
        ctx,
        stage,
        f"axial strain target {condition(stage, 'axial_strain') * 100:.4g} % is behind the current {eps0 * 100:.4g} %: "
        f"the strain {direction} at this rate; change the target or the sign of the rate",
        ("until", "axial_strain"),
    )


def _plans(cases: Cases, stages: list[Stage], states: list[State], members: list[int], results: list) -> list[_Plan]:
    """The plans of cases that share one stage, computed in arrays.

    A case whose stage cannot start (its target behind it, too many samples) gets its
    error in results instead of a plan.
    """
    stage, ctx = stages[members[0]], cases.ctxs[members[0]]
    ks = np.array(members)
    eps_rate = stage.rate
    eps0 = np.array([states[k].gamma for k in members]) / GAMMA_PER_AXIAL
    cap = time_limit(stage)
    t_cap = np.full(ks.size, cap)
    cap_reason = time_reason(stage, cap) if math.isfinite(cap) else ""
    by_strain = np.zeros(ks.size, bool)
    fine = np.ones(ks.size, bool)
    eps_target = condition(stage, "axial_strain")
    if eps_target is not None:
        # A target the strain sits on (the stage before ended there) is met at the start, whichever side
        # of it the rounding of that end left the strain.
        on_target = reached(eps0, eps_target)
        t_eps = np.where(on_target, 0.0, (eps_target - eps0) / eps_rate)
        fine = on_target | ~((t_eps < 0) | ((t_eps == 0) & (eps_target != eps0)))
        by_strain = t_eps <= t_cap
        t_cap = np.where(by_strain, t_eps, t_cap)
    t_limit = (math.copysign(AXIAL_STRAIN_LIMIT, eps_rate) - eps0) / eps_rate
    first = np.minimum(1e-6 / abs(eps_rate), np.where(np.isfinite(t_cap), t_cap / 100, np.inf))
    horizon = np.minimum(t_cap, t_limit)
    out = ctx.output
    max_dt = min(out.max_interval or math.inf, out.max_strain_interval / abs(eps_rate))
    clocks: dict[float, SampleClock] = {}
    plans = []
    stress_targets = {}
    for i, k in enumerate(members):
        if not fine[i]:
            results[k] = _behind(cases.ctxs[k], stage, float(eps0[i]))
            continue
        clock = clocks.get(first[i])
        if clock is None:
            clock = clocks[first[i]] = SampleClock(first=float(first[i]), per_decade=out.points_per_decade, max_dt=max_dt, max_samples=out.max_samples)
        if clock.estimate(0.0, float(horizon[i])) > clock.max_samples:
            results[k] = each(clock.check, 0.0, float(horizon[i]))  # the SampleLimit it raises
            continue
        confining = cases.ctxs[k].path.confining
        if confining not in stress_targets:
            try:
                stress_targets[confining] = _stress_target(cases.ctxs[k], stage)
            except Exception as exc:
                stress_targets[confining] = exc
        target = stress_targets[confining]
        if isinstance(target, Exception):
            results[k] = target
            continue
        reason = "until: axial_strain" if by_strain[i] else cap_reason
        plans.append(_Plan(k, GAMMA_PER_AXIAL * eps_rate, float(t_cap[i]), float(t_limit[i]), float(horizon[i]), reason, clock, target))
    # The samples of the cases without a stress target: slices of each clock's sequence.
    for clock in clocks.values():
        mine = [pl for pl in plans if pl.clock is clock and pl.target is None]
        if not mine:
            continue
        ends = np.array([pl.horizon for pl in mine])
        full = clock.times(0.0, float(ends.max()))
        counts = np.searchsorted(full, ends, side="right")
        for pl, n, end in zip(mine, counts, ends):
            times = np.empty(n + 2)
            times[0] = 0.0
            times[1 : n + 1] = full[:n]
            if (full[n - 1] if n else 0.0) >= end:
                pl.times = times[: n + 1]
            else:
                times[n + 1] = end
                pl.times = times
    return plans


@solves(StrainRate)
def solve_strain_rate_many(cases: Cases, stages: list[Stage], states: list[State]) -> list[StageOutput | Exception]:
    """Strain-rate stages of many cases at once: one model evaluation for every case's samples.

    Each case's samples and end are those of solving it alone; only the evaluations are shared.
    """
    results: list[StageOutput | Exception | None] = [None] * len(cases)
    plans: list[_Plan] = []
    # Cases given the same stage (and output settings) are planned together; the rest one by one.
    shared: dict[tuple, list[int]] = {}
    for k, (ctx, stage) in enumerate(zip(cases.ctxs, stages)):
        shared.setdefault((id(stage), ctx.output, ctx.path.kind), []).append(k)
    for members in shared.values():
        plans.extend(_plans(cases, stages, states, members, results))
    if not plans:
        return results
    plans.sort(key=lambda pl: pl.k)
    owners = np.array([pl.k for pl in plans])
    # q at the start of the plans with a stress target (the others evaluate it as their first sample).
    aiming = [pl for pl in plans if pl.target is not None]
    q_start = cases.q_at(np.array([pl.k for pl in aiming]), np.array([states[pl.k].gamma for pl in aiming]), np.array([pl.rate for pl in aiming])) if aiming else []
    marching = []
    for pl, qs0 in zip(aiming, q_start):
        state = states[pl.k]
        q_target, target_reason = pl.target
        confining = cases.ctxs[pl.k].path.confining
        starts_on = stress_reached(state.q, q_target, confining)
        if stress_reached(qs0, q_target, confining):
            pl.times, pl.hit = np.array([0.0]), True
        elif starts_on or (state.q - q_target) * (qs0 - q_target) <= 0:
            # The stage starts on its target (the stage before ended there, to within the rounding of
            # locating it), or the change of rate itself carried q to or past it: met at the start.
            pl.times, pl.hit = np.array([0.0]), True
            passed = "away from" if starts_on else "past"
            pl.notes.append(
                f"{target_reason} met at the start: the change of rate carried q from {fmt_stress(state.q)} "
                f"to {fmt_stress(float(qs0))}, {passed} the target {fmt_stress(q_target)}"
            )
        else:
            marching.append((pl, float(qs0)))
    _march_to_stress(cases, states, marching)

    gamma_parts = [states[pl.k].gamma + pl.rate * pl.times for pl in plans]
    gamma, owner, offsets = ragged(gamma_parts, owners)
    rate = spread([pl.rate for pl in plans], np.diff(offsets))
    q = _stress_at_samples(cases, plans, offsets, owner, gamma, rate)
    above_mu1 = _above_mu1(cases, owner, gamma, q)
    for i, pl in enumerate(plans):
        sl = slice(offsets[i], offsets[i + 1])
        results[pl.k] = _output(cases.ctxs[pl.k], states[pl.k], pl, gamma[sl], q[sl], rate[sl], above_mu1[sl])
    return results


def _stress_at_samples(cases: Cases, plans: list[_Plan], offsets: np.ndarray, owner: np.ndarray, gamma: np.ndarray, rate: np.ndarray) -> np.ndarray:
    """q at every plan's samples, evaluated where the march to a stress target has not already."""
    known = [(offsets[i], pl.q_known) for i, pl in enumerate(plans) if pl.q_known is not None and pl.q_known.size]
    if not known:
        return cases.q_at(owner, gamma, rate)
    q = np.empty(gamma.size)
    todo = np.ones(gamma.size, dtype=bool)
    for start, values in known:
        q[start : start + values.size] = values
        todo[start : start + values.size] = False
    rows = np.nonzero(todo)[0]
    if rows.size:
        q[rows] = cases.q_at(owner[rows], gamma[rows], rate[rows])
    return q


def _above_mu1(cases: Cases, owner: np.ndarray, gamma: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Where the mobilised friction exceeds mu1 (for a material with mu1 < mu_s, where the law turns over)."""
    par = cases.par
    out = np.zeros(gamma.shape, bool)
    if not cases.law.rate_dependent or not np.any(np.asarray(par.mu1) < np.asarray(par.mu_s)):
        return out
    # Under the paper's law, mu_m > mu1 makes q^v = sqrt(3) (mu1 - mu_m) p' r negative, r < 1, so that
    # q = q^s + q^v stays above sqrt(3) mu1 p': where q does not, mu_m does not exceed mu1 (no q^s needed).
    bounded = type(cases.law) is UnifiedLaw
    for sl in chunks(gamma.size):
        at = cases.par_at(owner[sl])
        p = cases.path_at(owner[sl]).p(q[sl])
        if bounded and not np.any(q[sl] > SQRT3 * at.mu1 * p):
            continue
        out[sl] = cases.law.quasi_static_stress(at, gamma[sl], p) / (SQRT3 * p) > at.mu1  # mu_m above mu1
    return out


def _output(ctx: Context, state: State, pl: _Plan, gamma: np.ndarray, q: np.ndarray, rate: np.ndarray, above_mu1: np.ndarray) -> StageOutput:
    reason, status = pl.reason, StageStatus.OK
    if pl.hit:
        reason = pl.target[1]
    elif pl.horizon == pl.t_strain_limit and pl.t_strain_limit < pl.t_cap:
        # The specimen's strain limit comes before the stage's own end: a stop, never "target reached".
        reason, status = f"limit: axial strain reached {AXIAL_STRAIN_LIMIT * 100:.0f} %", StageStatus.LIMIT
        if pl.target is not None:
            q_first = float(ctx.law.stress_at_rate(ctx.par, ctx.path, np.array([state.gamma]), pl.rate)[0])
            reason += f" before q reached {fmt_stress(pl.target[0])} (q went from {fmt_stress(q_first)} to {fmt_stress(float(q[-1]))})"
    out = StageOutput(pl.times, gamma, q, rate, reason, status=status, notes=pl.notes)
    if ctx.law.rate_dependent and ctx.par.mu1 < ctx.par.mu_s and pl.rate > 0 and np.any(above_mu1):
        out.notes.append(
            f"negative rate sensitivity: mu_m exceeds mu1 = {ctx.par.mu1:.4g} from "
            f"{fmt_strain(float(gamma[np.argmax(above_mu1)]))}, so a faster rate gives a lower q (P&N type)"
        )
    return out


def _march_to_stress(cases: Cases, states: list[State], marching: list[tuple[_Plan, float]]) -> None:
    """Each case's samples up to its first crossing of q = q_target (located exactly), or to its horizon.

    The cases march together through chunks of growing length, so that a target met early
    costs little even when the horizon (the strain limit) is far. Cases that share a clock
    and have marched as far share each chunk's times (one slice of the clock for all of them),
    and their crossings are found in one array.
    """
    plans = [pl for pl, _ in marching]
    n = len(plans)
    if not n:
        return
    target = np.array([pl.target[0] for pl in plans])
    q0 = np.array([qs0 for _, qs0 in marching])
    side = np.where(q0 - target >= 0, 1.0, -1.0)  # math.copysign(1, q0 - target); q0 never equals the target here
    horizon = np.array([pl.horizon for pl in plans])
    g0 = np.array([states[pl.k].gamma for pl in plans])
    rate = np.array([pl.rate for pl in plans])
    case_of = np.array([pl.k for pl in plans])
    t_a, q_a = np.zeros(n), q0.copy()
    span = np.array([max(pl.clock.first * 100, 1e-300) for pl in plans])
    t_parts: list[list[np.ndarray]] = [[_ZERO] for _ in range(n)]
    q_parts: list[list[np.ndarray]] = [[q0[i : i + 1]] for i in range(n)]
    brackets: list[tuple[int, float, float, float, float]] = []  # case, t and q on both sides of its crossing
    p_target = cases.path_at(case_of).p(target)

    def at_target_pressure(gamma, i):
        """q^s + q^v - q_target at the target's p', for the strains gamma of the marching cases i."""
        par, p = cases.par_at(case_of[i]), p_target[i]
        qs = cases.law.quasi_static_stress(par, gamma, p)
        return qs + cases.law.viscous_stress(par, gamma, rate[i], p, qs) - target[i]

    live = list(range(n))
    while live:
        # The chunk (t_a, t_a + span] of each case, cut at its horizon: one slice for each clock, start and
        # end. Few cases marching take at least MARCH_AT_ONCE samples a round between them: evaluating
        # those costs less than the rounds it saves. (A case's samples and crossing are the same either way.)
        at_least = MARCH_AT_ONCE // len(live)
        ends = {}  # each case's chunk end, t_b
        looking = []  # the cases that look at_least samples ahead, with those samples
        for i in live:
            t_b = min(horizon[i], t_a[i] + span[i])
            if at_least >= 16 and t_b < horizon[i]:
                clock = plans[i].clock
                # Only the samples up to the at_least-th are made, however far the horizon.
                ahead = clock.times(t_a[i], min(horizon[i], clock.reach(t_a[i], at_least)))
                if ahead.size >= at_least:
                    if p_target[i] > 0:  # (q never reaches a target whose p' is not positive: nothing to foresee)
                        looking.append((i, ahead[:at_least], t_b))
                        continue
                    t_b = max(t_b, ahead[at_least - 1])
                else:
                    t_b = horizon[i]
            ends[i] = t_b
        if looking:
            # Where q is foreseen to cross, from the explicit stress at the target's p' (its sign is that of
            # q - q_target where the drained state is stable): the chunk ends just past it, not at_least on.
            # (No number foresees nothing.)
            rows = np.array([i for i, _, _ in looking])
            t_ahead = np.stack([t for _, t, _ in looking])
            with np.errstate(all="ignore"):
                foreseen = at_target_pressure(g0[rows, None] + rate[rows, None] * t_ahead, rows[:, None])
            beyond = (np.sign(foreseen) != side[rows, None]) & np.isfinite(foreseen)
            first = np.argmax(beyond, axis=1)
            last = np.where(beyond[np.arange(rows.size), first], np.minimum(first + FORESIGHT, at_least - 1), at_least - 1)
            for (i, _, t_b), t, j in zip(looking, t_ahead, last.tolist()):
                ends[i] = max(t_b, t[j])
        shared: dict[tuple, list[int]] = {}
        for i in live:  # (in the order of live, as the rounds have always grouped them)
            t_b = ends[i]
            shared.setdefault((id(plans[i].clock), t_a[i], t_b, t_b >= horizon[i]), []).append(i)
        groups = []  # (cases, their chunk's times): the clock's samples only, and the horizon where it ends the chunk
        for (_, ta, t_b, at_horizon), members in shared.items():
            clock = plans[members[0]].clock
            t = clock.times(ta, t_b)
            if at_horizon:
                groups.append((members, _ending_on(t, t_b)))
            elif t.size:
                groups.append((members, t))
            else:  # no sample within the span: each case's next one (or the rest, to its horizon)
                upcoming = clock.next_after(ta)
                for i in members:
                    ahead = np.array([upcoming]) if ta < upcoming < horizon[i] else _ending_on(clock.times(ta, horizon[i]), horizon[i])
                    groups.append(([i], ahead))
        sizes = np.array([len(members) * t.size for members, t in groups])
        offsets = np.concatenate([[0], np.cumsum(sizes)])
        who = np.concatenate([np.repeat(members, t.size) for members, t in groups])
        t_flat = np.concatenate([np.tile(t, len(members)) for members, t in groups])
        q_flat = cases.q_at(case_of[who], g0[who] + rate[who] * t_flat, rate[who])
        still = []
        for (members, t), at in zip(groups, offsets[:-1]):
            m = len(members)
            q = q_flat[at : at + m * t.size].reshape(m, t.size)
            rows = np.array(members)
            crossed = np.sign(q - target[rows, None]) != side[rows, None]
            first = np.argmax(crossed, axis=1)
            hit = crossed[np.arange(m), first]
            for r, i in enumerate(members):
                if hit[r]:
                    j = int(first[r])
                    lo, q_lo = (float(t[j - 1]), float(q[r, j - 1])) if j > 0 else (float(t_a[i]), float(q_a[i]))
                    t_parts[i].append(t[:j])
                    q_parts[i].append(q[r, :j])
                    brackets.append((i, lo, float(t[j]), q_lo, float(q[r, j])))
                    continue
                t_parts[i].append(t)
                q_parts[i].append(q[r])
                t_a[i], q_a[i] = t[-1], q[r, -1]
                span[i] *= 4.0
                if t_a[i] < horizon[i]:
                    still.append(i)
                else:
                    plans[i].times = np.concatenate(t_parts[i])
                    plans[i].q_known = np.concatenate(q_parts[i])
        live = still
    if not brackets:
        return
    which = np.array([b[0] for b in brackets])
    guess = np.array([b[4] for b in brackets])

    def residual(tt: np.ndarray, idx: np.ndarray) -> np.ndarray:
        # Each trial starts Newton from the last one's q: a few iterations instead of a dozen.
        i = which[idx]
        value = cases.q_at(case_of[i], g0[i] + rate[i] * tt, rate[i], q_guess=guess[idx])
        guess[idx] = value
        return value - target[i]

    # Where q meets its target, p' is the target's own (p'(q) on the path): there q is the law's stress
    # at a known p', so the crossing is the root of q^s + q^v at that p', with no iteration for p' inside.
    # That stress rises with the strain where the law hardens, and the bracket's ends then straddle the
    # root; elsewhere the crossing is found on the path's own q.
    def at_crossing(tt, idx):
        i = which[idx]
        return at_target_pressure(g0[i] + rate[i] * tt, i)

    lo = np.array([b[1] for b in brackets])
    hi = np.array([b[2] for b in brackets])
    everyone = np.arange(len(brackets))
    f_lo, f_hi = np.split(at_crossing(np.concatenate([lo, hi]), np.concatenate([everyone, everyone])), 2)  # in one call
    straddle = np.sign(f_lo) * np.sign(f_hi) <= 0
    t_hit = np.empty(len(brackets))
    if straddle.any():
        on = np.nonzero(straddle)[0]
        t_hit[on] = illinois_many(lambda tt, idx: at_crossing(tt, on[idx]), lo[on], hi[on], f_lo[on], f_hi[on], xtol=1e-15)
    if not straddle.all():
        rest = np.nonzero(~straddle)[0]
        q_lo, q_hi = np.array([b[3] for b in brackets])[rest], np.array([b[4] for b in brackets])[rest]
        t_hit[rest] = illinois_many(lambda tt, idx: residual(tt, rest[idx]), lo[rest], hi[rest], q_lo - target[which[rest]], q_hi - target[which[rest]], xtol=1e-15)
    for i, th in zip(which, t_hit):
        plans[i].times = np.append(np.concatenate(t_parts[i]), th)
        plans[i].q_known = np.concatenate(q_parts[i])  # all but the crossing's own sample
        plans[i].hit = True


_ZERO = np.zeros(1)
#: samples (over all the cases marching) that cost about as much to evaluate as a round of the march costs in itself
MARCH_AT_ONCE = 1000
#: samples a chunk takes past the crossing foreseen in it
FORESIGHT = 2


def _ending_on(t: np.ndarray, end: float) -> np.ndarray:
    """Sample times that end on `end` (the stage's horizon): appended unless it is the last already."""
    return t if t.size and t[-1] >= end else np.append(t, end)


@solves(Relaxation)
def solve_relaxation_many(cases: Cases, stages: list[Stage], states: list[State]) -> list[StageOutput | Exception]:
    """Strain held: the viscous stress vanishes at t = 0+, q drops to q^s and stays."""
    q_rest = cases.q_at(np.arange(len(cases)), np.array([s.gamma for s in states]), 0.0)
    return [each(_relaxation, ctx, stage, state, float(qr)) for ctx, stage, state, qr in zip(cases.ctxs, stages, states, q_rest)]


def _relaxation(ctx: Context, stage: Stage, state: State, q_rest: float) -> StageOutput:
    t_end = time_limit(stage)
    clock = SampleClock(first=t_end * 1e-3, per_decade=ctx.output.points_per_decade, max_dt=ctx.output.max_interval or t_end / 10, max_samples=ctx.output.max_samples)
    times = np.array([0.0] + clock.between(0.0, t_end))
    if times[-1] < t_end:
        times = np.append(times, t_end)
    n = times.size
    out = StageOutput(times, np.full(n, state.gamma), np.full(n, q_rest), np.zeros(n), time_reason(stage, t_end))
    drop = state.q - q_rest
    if abs(drop) <= 1e-6 * max(abs(state.q), 1.0):
        out.notes.append(f"q stayed at q^s = {fmt_stress(q_rest)}: the stage started at rest")
    else:
        out.notes.append(
            f"q dropped at once by {fmt_stress(abs(drop))} ({abs(drop) / max(abs(state.q), 1e-300) * 100:.3g} %), "
            f"from {fmt_stress(state.q)} to q^s = {fmt_stress(q_rest)}"
        )
    return out
