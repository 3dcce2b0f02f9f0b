"""Stress control: q(t) is prescribed, the strain follows from the rate inverse of Eq. (15).

dgamma/dt = f(gamma, t) is one stiff scalar ODE, integrated by the Rosenbrock
method with error control. A load step is carried by q^v at t = 0+ (the strain
cannot jump). With `viscous: false` the stage is solved algebraically instead
(instant quasi-static equilibrium).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..laws import RUNAWAY_R, RUNAWAY_REASON
from ..kinematics import GAMMA_PER_AXIAL, on_one_side
from ..parameters import parameters_at
from ..arrays import one_value
from ..stages import Creep, Stage, StressRate, solves, stress_reached
from ..sampling import SampleClock, times_to_ends
from .common import (
    creep_ends,
    AXIAL_STRAIN_LIMIT,
    Cases,
    Context,
    StageStatus,
    StageOutput,
    State,
    axial,
    condition,
    fmt_strain,
    fmt_stress,
    gamma_of_axial,
    chunks,
    each,
    ragged,
    stage_error,
    time_limit,
    time_reason,
)
from .equilibrium import GAMMA_LIMIT, equilibrium_strains, strain_at_stress
from .quadrature import creep_reference
from .rosenbrock import Event, Rosenbrock4
from .roots import illinois


def _state_conditions(stage: Stage) -> list:
    """The stage's conditions on its solved state (strain, strain rate): q, p and time follow the
    prescribed path and are met in closed form."""
    return [c for c in stage.until if c.termination.watches in ("shear_strain", "strain_rate")]


def _watched(c, gamma, rate):
    return gamma if c.termination.watches == "shear_strain" else rate


def _events(ctx: Context, stage: Stage, q_of_t, p_of_t, compiled=None) -> list[Event]:
    par = ctx.par
    events = [Event(c.reason, lambda t, y, f, c=c: c.event(_watched(c, y, f)), direction=c.direction) for c in _state_conditions(stage)]

    law = ctx.law.scalar(par)
    fraction = compiled.fraction if compiled is not None else (lambda t, y: law.fraction(y, q_of_t(t), p_of_t(t)))

    def runaway(t, y, f):
        return abs(fraction(t, y)) - RUNAWAY_R

    events.append(Event(RUNAWAY_REASON, runaway, direction=+1))
    events.append(Event("strain limit", lambda t, y, f: abs(y) - GAMMA_LIMIT, direction=+1))
    return events


def _met_at_start(stage: Stage, gamma0: float, rate0: float) -> str | None:
    return next((c.reason for c in _state_conditions(stage) if c.met_at(_watched(c, gamma0, rate0))), None)


def _single_sample(state_gamma: float, q: float, rate: float, reason: str, status: StageStatus = StageStatus.OK) -> StageOutput:
    return StageOutput(np.zeros(1), np.array([state_gamma]), np.array([q]), np.array([rate]), reason, status)


def _empty(reason: str, status: StageStatus) -> StageOutput:
    z = np.zeros(0)
    return StageOutput(z, z, z, z, reason, status)


@solves(Creep)
def solve_creep_many(cases: Cases, stages: list[Stage], states: list[State]) -> list[StageOutput | Exception]:
    """Creep stages of many cases: the checks per case, the equilibrium strains and the quadrature together."""
    results: list[StageOutput | Exception | None] = [None] * len(cases)
    pending = []
    for k, (ctx, stage, state) in enumerate(zip(cases.ctxs, stages, states)):
        try:
            q = stage.q if stage.q is not None else state.q + stage.dq
            p = float(ctx.path.p(q))
            if p <= 0:
                raise stage_error(ctx, stage, f"q = {fmt_stress(q)} makes p' = {fmt_stress(p)} non-positive; the cell pressure cannot carry it", ("q" if stage.q is not None else "dq",))
            t_cap = time_limit(stage)
            if not ctx.law.rate_dependent:
                results[k] = _creep_quasi_static(ctx, stage, state, q, p, t_cap)
                continue
            pending.append((k, q, p, t_cap))
        except Exception as exc:  # this case's own error; the others go on
            results[k] = exc
    if not pending:
        return results
    ks = np.array([k for k, *_ in pending])
    g0 = np.array([states[k].gamma for k in ks])
    qv, pv = np.array([x[1] for x in pending]), np.array([x[2] for x in pending])
    # The law's limits, for all cases at once; the reason only where one is reached.
    near = cases.law.limited(parameters_at(cases.par, ks), g0, qv, pv)
    keep = []
    for j, ((k, q, p, _), flagged) in enumerate(zip(pending, near)):
        invalid = cases.ctxs[k].law.limit_at(cases.ctxs[k].par, states[k].gamma, q, p) if flagged else None
        if invalid:
            results[k] = _empty(invalid[1], invalid[0])
        else:
            keep.append(j)
    if not keep:
        return results
    pending = [pending[j] for j in keep]
    g_eq = equilibrium_strains(parameters_at(cases.par, ks[keep]), g0[keep], qv[keep], pv[keep], cases.law)
    by_quadrature = []
    for (k, q, p, t_cap), geq in zip(pending, g_eq):
        ctx, stage, state = cases.ctxs[k], stages[k], states[k]
        gamma_eq = None if math.isnan(geq) else float(geq)
        try:
            # The starting rate matters to a condition on the rate alone (or to a stage met at once).
            watches_rate = any(c.termination.watches == "strain_rate" for c in stage.until)
            rate0 = float(ctx.law.rate_at_stress(ctx.par, state.gamma, q, p)) if watches_rate else math.nan
            started = _met_at_start(stage, state.gamma, rate0)
            if started:
                if not watches_rate:
                    rate0 = float(ctx.law.rate_at_stress(ctx.par, state.gamma, q, p))
                results[k] = _single_sample(state.gamma, q, rate0, started)
                continue
            _check_reachable(ctx, stage, state, gamma_eq, rate0, t_cap)
        except Exception as exc:
            results[k] = exc
            continue
        item = (k, q, p, t_cap, gamma_eq)
        if ctx.solver.creep == "quadrature" and _quadrature_applies(stage, state, gamma_eq):
            by_quadrature.append(item)
        else:
            results[k] = each(_creep_stepping, ctx, stage, state, q, p, gamma_eq, t_cap)
    for item, out in zip(by_quadrature, _creep_by_quadrature(cases, stages, states, by_quadrature)):
        k, q, p, t_cap, gamma_eq = item
        results[k] = out if out is not None else each(_creep_stepping, cases.ctxs[k], stages[k], states[k], q, p, gamma_eq, t_cap)
    return results


def _creep_stepping(ctx: Context, stage: Stage, state: State, q: float, p: float, gamma_eq: float | None, t_cap: float) -> StageOutput:
    """Creep by the Rosenbrock method (or the exact quadrature): for every creep the quadrature does not cover."""
    law = ctx.law.scalar(ctx.par)
    fun = lambda t, y: law.rate(y, q, p)  # noqa: E731
    jac = lambda t, y: law.jacobian(y, q, p)  # noqa: E731
    out = _integrate(ctx, stage, state, fun, jac, t_cap, lambda t: q, lambda t: p, autonomous=True, q_fixed=q, compiled=law.stepping(q, 0.0, ctx.path, p=p))
    if gamma_eq is None:
        qs_end = float(ctx.law.quasi_static_stress(ctx.par, out.gamma[-1], p))
        out.notes.append(
            f"steady flow: q = {fmt_stress(q)} exceeds every quasi-static state (q^s <= {fmt_stress(qs_end)}); "
            f"the strain rate tends to {abs(out.rate[-1]):.3g} 1/s"
        )
        if out.status == StageStatus.LIMIT:
            out.reason = f"steady flow: no quasi-static state at q = {fmt_stress(q)}; axial strain reached {AXIAL_STRAIN_LIMIT * 100:.0f} %"
    return out


def _quadrature_applies(stage: Stage, state: State, gamma_eq: float | None) -> bool:
    """Creep that settles on the side of gamma = 0 it starts from, without strain_rate_above (which a
    settling creep never meets). Through gamma = 0 the law turns on |gamma|, and the panels, which know
    nothing of where, lost up to 1e-4 of the early strain there: such a creep is stepped."""
    return (
        gamma_eq is not None
        and abs(gamma_eq) < GAMMA_LIMIT
        and gamma_eq != state.gamma
        and on_one_side(state.gamma, gamma_eq)
        and condition(stage, "strain_rate_above") is None
    )


class _CreepPlan(NamedTuple):
    """One case's creep by quadrature before its samples: where it ends, and why."""

    case: int  # its place among the quadrature's cases
    clock: SampleClock
    end: float
    reason: str
    times: np.ndarray | None  # its samples where made for it alone (else with the others', by times_to_ends)


def _creep_by_quadrature(cases: Cases, stages: list[Stage], states: list[State], items: list) -> list[StageOutput | None]:
    """The default route for creep that settles: vectorised quadrature (see gauss_creep), all cases together.
    None for a case where it does not apply."""
    from .gauss_creep import GaussCreep

    if not items:
        return []
    ks = np.array([it[0] for it in items])
    q = np.array([it[1] for it in items])
    p = np.array([it[2] for it in items])
    g0 = np.array([states[k].gamma for k in ks])
    g_eq = np.array([it[4] for it in items])
    par = parameters_at(cases.par, ks)
    quad = GaussCreep(par, q, p, g0, g_eq, np.array([cases.ctxs[k].solver.rtol for k in ks]), law=cases.law)
    if len(items) == 1:  # the scalar form: the same equations, without numpy's cost per call
        J0 = np.array([abs(one_value(cases.law.rate_jacobian(par, float(g0[0]), float(q[0]), float(p[0]))))])  # (par: one case's, or one of many)
    else:
        J0 = np.abs(np.asarray(cases.law.rate_jacobian(par, g0, q, p), dtype=float))
    outputs: list[StageOutput | None] = [None] * len(items)
    plans: list[_CreepPlan] = []
    for j, (k, qj, pj, t_cap, gamma_eq) in enumerate(items):
        if not quad.ok[j]:
            continue
        ctx, stage = cases.ctxs[k], stages[k]
        ends = creep_ends(stage, t_cap, g0[j], gamma_eq, lambda g, j=j: quad.time(g, j), lambda below, j=j: _time_rate_falls_to(quad, j, below))
        if not ends:
            continue
        t_end, reason = min(ends)
        first = (1.0 / J0[j] if J0[j] > 0 else 1.0) * 1e-2
        if math.isfinite(t_cap):
            first = min(first, t_cap * 1e-3)
        clock = SampleClock(first=first, per_decade=ctx.output.points_per_decade, max_dt=ctx.output.max_interval or math.inf, max_samples=ctx.output.max_samples)
        try:
            clock.check(0.0, t_end)
            # One case's clock makes its sequence once for every run; many clocks make theirs together
            # (times_to_ends), where their ends and first samples are plain numbers.
            alone = quad.single or not (math.isfinite(t_end) and math.isfinite(first) and first > 0)
            times = clock.to_end(t_end) if alone else None
        except Exception as exc:
            outputs[j] = exc
            continue
        plans.append(_CreepPlan(j, clock, t_end, reason, times))
    if not plans:
        return outputs
    if quad.single:  # one case looks up no owners
        times, owner, offsets = plans[0].times, None, np.array([0, plans[0].times.size])
    elif any(plan.times is not None for plan in plans):
        parts = [plan.times if plan.times is not None else plan.clock.to_end(plan.end) for plan in plans]
        times, owner, offsets = ragged(parts, [plan.case for plan in plans])
    else:
        times, offsets = times_to_ends([plan.clock for plan in plans], np.array([plan.end for plan in plans]))
        owner = np.repeat(np.array([plan.case for plan in plans]), np.diff(offsets))
    gamma, distance = quad.strain_and_distance_at(times, owner)
    cases_of = np.array([plan.case for plan in plans])
    direction = np.where(g_eq[cases_of] >= g0[cases_of], 1.0, -1.0)
    for i in _reversed_somewhere(gamma, distance, offsets, direction):
        sl = slice(offsets[i], offsets[i + 1])
        # A held q gives a monotone strain; rounding next to the quasi-static state must not reverse it.
        gamma[sl] = direction[i] * np.maximum.accumulate(direction[i] * gamma[sl])
        distance[sl] = np.minimum.accumulate(distance[sl])
    # The rate from the distance to rest: exact to the last sample, where q - q^s at the rounded strain is noise.
    rate = np.empty(gamma.size)
    for sl in chunks(gamma.size):
        rate[sl] = quad.rate_at(distance[sl], None if owner is None else owner[sl])
    rate = np.where(np.isfinite(rate), rate, 0.0)
    held = np.repeat(q[cases_of], np.diff(offsets))
    for i, plan in enumerate(plans):
        sl = slice(offsets[i], offsets[i + 1])
        out = StageOutput(times[sl], gamma[sl], held[sl], rate[sl], plan.reason)
        out.stats = {"nfev": quad.evaluations, "njev": 1, "nsteps": 0, "nrejected": 0}
        outputs[plan.case] = out
    return outputs


def _reversed_somewhere(gamma: np.ndarray, distance: np.ndarray, offsets: np.ndarray, direction: np.ndarray) -> list[int]:
    """The parts (between offsets) whose strain steps back against its direction, or whose distance from
    rest grows, somewhere, or that hold a NaN (which the running extremes carry on): found for all parts
    at once. Elsewhere the running extremes change nothing. (One part is named as it is: its running
    extremes cost less than looking.)"""
    if offsets.size <= 2:
        return list(range(offsets.size - 1))
    part = np.repeat(direction, np.diff(offsets))
    back = np.isnan(gamma) | np.isnan(distance)
    steps = (part[1:] * (gamma[1:] - gamma[:-1]) < 0) | (distance[1:] > distance[:-1])
    steps[offsets[1:-1] - 1] = False  # between two parts
    back[1:] |= steps
    return np.unique(np.searchsorted(offsets, np.nonzero(back)[0], side="right") - 1).tolist()


def _time_rate_falls_to(quad, case: int, threshold: float) -> float:
    """When |γ̇| falls to the threshold: in the tail |γ̇| = k |γ_eq - γ| exactly, before it by a bracketed root."""
    k, u_tail, u0 = float(quad.k[case]), float(quad.u_tail[case]), float(quad.u0[case])
    owner = np.array([case])
    u_cross = math.log(threshold / k)
    if u_cross <= u_tail:
        return float(quad.time_at_u(np.array([u_cross]), owner)[0])

    def excess(u: float) -> float:
        return abs(float(quad.rate_at(np.array([math.exp(u)]), owner)[0])) - threshold

    u = illinois(excess, u_tail, u0, excess(u_tail), excess(u0), xtol=1e-15)
    return float(quad.time_at_u(np.array([u]), owner)[0])


def _check_reachable(ctx: Context, stage: Stage, state: State, gamma_eq: float | None, rate0: float, t_cap: float) -> None:
    """A creep stage without a time cap needs a condition that its approach to equilibrium meets."""
    if math.isfinite(t_cap) or gamma_eq is None:
        return
    if condition(stage, "strain_rate_below") is not None:
        return  # the rate falls towards zero: always met
    eps_target = condition(stage, "axial_strain")
    if eps_target is not None:
        g_t = gamma_of_axial(eps_target)
        lo, hi = sorted((state.gamma, gamma_eq))
        if lo <= g_t < hi or g_t == state.gamma:
            return
        raise stage_error(
            ctx,
            stage,
            f"axial strain {eps_target * 100:.4g} % is never reached: the creep settles at "
            f"{fmt_strain(gamma_eq)}; add a duration or change the target",
            ("until", "axial_strain"),
        )
    raise stage_error(
        ctx,
        stage,
        f"the strain rate only falls during this creep (it starts at {abs(rate0):.3g} 1/s), so "
        "strain_rate_above is never met; add a duration",
        ("until", "strain_rate_above"),
    )


@solves(StressRate)
def solve_stress_rate(ctx: Context, stage: Stage, state: State) -> StageOutput:
    q0, rate_q = state.q, stage.rate
    t_cap = time_limit(stage)
    reason_cap = time_reason(stage, t_cap) if math.isfinite(t_cap) else ""
    for kind in ("q", "p"):
        target = condition(stage, kind)
        if target is None:
            continue
        if kind == "p":
            if ctx.path.kind != "drained":
                raise stage_error(ctx, stage, "p' is constant on a constant_p path, so 'p' can never end this stage", ("until", "p"))
            target = 3.0 * (target - ctx.path.confining)
        # On the target already (the stage before ended there, to within the rounding of locating it): met at once.
        t_hit = 0.0 if stress_reached(q0, target, ctx.path.confining) else (target - q0) / rate_q
        if t_hit < 0:
            raise stage_error(
                ctx,
                stage,
                f"{kind} target is behind the current q = {fmt_stress(q0)} for a rate of {rate_q / 1e3 * 60:.4g} kPa/min; "
                "change the target or the sign of the rate",
                ("until", kind),
            )
        if t_hit <= t_cap:
            t_cap, reason_cap = t_hit, f"until: {kind}"
    q_of_t = lambda t: q0 + rate_q * t  # noqa: E731
    p_of_t = ctx.path.p_along_ramp(q0, rate_q)
    # Past the point where mu would reach mu1 (before p' vanishes) the ramp has no state: the runaway
    # event stops it there at the latest.
    if not ctx.law.rate_dependent:
        # mu1 is the viscous law's limit: the rate-independent ramp ends only at its own capacity M p'.
        return _ramp_quasi_static(ctx, stage, state, q_of_t, p_of_t, t_cap, reason_cap)
    horizon = ramp_horizon(ctx, q0, rate_q)
    if horizon < t_cap:
        t_cap, reason_cap = horizon, ""
    invalid = ctx.law.limit_at(ctx.par, state.gamma, q0, p_of_t(0.0))
    if invalid:
        return _empty(invalid[1], invalid[0])
    rate0 = float(ctx.law.rate_at_stress(ctx.par, state.gamma, q0, p_of_t(0.0)))
    started = _met_at_start(stage, state.gamma, rate0)
    if started:
        return _single_sample(state.gamma, q0, rate0, started)
    if t_cap == 0.0:  # its q or p' target is where it starts
        return _single_sample(state.gamma, q0, rate0, reason_cap)

    law = ctx.law.scalar(ctx.par)
    fun = lambda t, y: law.rate(y, q_of_t(t), p_of_t(t))  # noqa: E731
    jac = lambda t, y: law.jacobian(y, q_of_t(t), p_of_t(t))  # noqa: E731
    # The rate's change with time as q and p' ramp, where the law gives it (else a forward difference).
    slopes = getattr(law, "jacobian_and_time_slope", None)
    dp_dt = ctx.path.dp_dq * rate_q
    jac_t = None if slopes is None else (lambda t, y: slopes(y, q_of_t(t), p_of_t(t), rate_q, dp_dt))  # noqa: E731
    compiled = law.stepping(q0, rate_q, ctx.path) if slopes is not None else None
    return _integrate(ctx, stage, state, fun, jac, t_cap, q_of_t, p_of_t, autonomous=False, cap_reason=reason_cap or "end of ramp", jac_and_time_slope=jac_t,
                      compiled=compiled)


def ramp_horizon(ctx: Context, q0: float, rate_q: float) -> float:
    """Time at which the ramp would reach the law's largest stress ratio (mu = mu1, or p' = 0): the ODE
    stops before it by the runaway event."""
    k = ctx.law.stress_ratio_limit(ctx.par)
    if ctx.path.kind == "drained":
        s3 = ctx.path.confining
        # q = k (s3 + q/3)  ->  q (1 - k / 3) = k s3
        q_lim = k * s3 / (1.0 - k / 3.0) if k < 3.0 else math.inf
        q_lim_neg = -k * s3 / (1.0 + k / 3.0)
    else:
        q_lim = k * ctx.path.confining
        q_lim_neg = -q_lim
    end = q_lim if rate_q > 0 else q_lim_neg
    return abs((end - q0) / rate_q) * 1.0000001 if math.isfinite(end) else 1e15


def _integrate(ctx, stage, state, fun, jac, t_cap, q_of_t, p_of_t, *, autonomous: bool, q_fixed: float | None = None, cap_reason: str | None = None, jac_and_time_slope=None,
               compiled=None) -> StageOutput:
    """The stage step by step (Rosenbrock4); `compiled` is the same right-hand side and step compiled
    (ScalarRateLaw.stepping), where the compiled kernels run."""
    par = ctx.par
    if q_fixed is not None and ctx.solver.exact_creep:
        ref = creep_reference(ctx, stage, state, q_fixed, p_of_t(0.0), t_cap)
        if ref is not None:
            return ref
    solver = Rosenbrock4(fun, jac, rtol=ctx.solver.rtol, atol=ctx.solver.atol, autonomous=autonomous, jac_and_time_slope=jac_and_time_slope, compiled=compiled)
    J0 = abs(jac(0.0, state.gamma))
    tau = 1.0 / J0 if J0 > 0 else 1.0
    first = tau * 1e-2
    if math.isfinite(t_cap):
        first = min(first, t_cap * 1e-3)
    clock = SampleClock(first=first, per_decade=ctx.output.points_per_decade, max_dt=ctx.output.max_interval or math.inf, max_samples=ctx.output.max_samples)
    events = _events(ctx, stage, q_of_t, p_of_t, compiled)
    horizon = t_cap if math.isfinite(t_cap) else 1e15
    clock.check(0.0, t_cap)
    sol = solver.solve(0.0, state.gamma, horizon, clock.between, events, next_sample=clock.next_after)
    t = np.array([0.0] + sol.t + [sol.t_end])
    gamma = np.array([state.gamma] + sol.y + [sol.y_end])
    if t.size >= 2 and t[-1] == t[-2]:
        t, gamma = t[:-1], gamma[:-1]
    if sol.status == "event":
        # A strain target is located in time: at a high rate the strain there is off it by the rate times
        # the time's rounding. The stage's last sample sits on the target itself.
        on = next((c for c in _state_conditions(stage) if c.reason == sol.event and c.termination.watches == "shear_strain"), None)
        if on is not None:
            gamma[-1] = on.termination.target(on.value)
    q = np.array([q_of_t(x) for x in t]) if q_fixed is None else np.full(t.size, q_fixed)
    if q_fixed is not None:
        # A held q gives a monotone strain; rounding next to the quasi-static state must not reverse it.
        direction = 1.0 if gamma[-1] >= gamma[0] else -1.0
        gamma = direction * np.maximum.accumulate(direction * gamma)
    p = ctx.path.p(q)
    rate = ctx.law.rate_at_stress(par, gamma, q, p)
    if sol.status == "event" and sol.event == RUNAWAY_REASON:
        # The last sample sits on the threshold; its rate is the collisional limit's edge.
        rate[-1] = sol.ydot_end
    if sol.status == "event":
        reason = sol.event
    else:
        reason = cap_reason or (time_reason(stage, t_cap) if math.isfinite(t_cap) else "")
    no_reason = not reason and sol.status != "failed"
    if sol.status == "failed":
        # Only the samples with a physical rate: nothing past the model's domain is written.
        finite = np.isfinite(rate)
        if not finite.all():
            keep = int(np.argmax(~finite))
            t, gamma, q, p, rate = t[:keep], gamma[:keep], q[:keep], p[:keep], rate[:keep]
    out = StageOutput(t, gamma, q, rate, reason or "")
    if sol.status == "failed":
        # Steps fail where trial stages leave the model's domain: next to mu1 that is the runaway,
        # next to mu_m = mu1 (mu1 < mu_s) it is the end of the model's validity.
        q_end, p_end = q_of_t(sol.t_end), p_of_t(sol.t_end)
        out.status, out.reason = ctx.law.failure_at(par, sol.y_end, q_end, p_end) or _solver_failure(ctx, sol)
    elif sol.event == RUNAWAY_REASON:
        out.status = StageStatus.RUNAWAY
        out.reason = ctx.law.runaway_reason(par, q[-1], float(ctx.law.quasi_static_stress(par, gamma[-1], p[-1])), p[-1])
    elif sol.event == "strain limit":
        out.status = StageStatus.LIMIT
        out.reason = f"limit: axial strain reached {AXIAL_STRAIN_LIMIT * 100:.0f} %"
    if no_reason and out.status == StageStatus.OK:
        # No condition met before the integration horizon: a stop, never a stage without a reason.
        out.status = StageStatus.LIMIT
        out.reason = f"limit: {horizon:.0e} s passed without meeting the stage's condition; give it a duration"
    out.stats = {"nfev": sol.nfev, "njev": sol.njev, "nsteps": sol.nsteps, "nrejected": sol.nrejected}
    return out


def _solver_failure(ctx: Context, sol) -> tuple[StageStatus, str]:
    """Why the steps stopped where the law knows no reason: the step budget (a limit of the solver at this
    tolerance, which a looser one lifts), or a failure."""
    if sol.out_of_steps:
        return StageStatus.LIMIT, f"limit: {sol.message} at rtol = {ctx.solver.rtol:g}; a looser solver accuracy takes far fewer"
    return StageStatus.MODEL_LIMIT, f"solver failure: {sol.message}"


def _creep_quasi_static(ctx: Context, stage: Stage, state: State, q: float, p: float, t_cap: float) -> StageOutput:
    """Rate-independent model: the strain jumps to the quasi-static state at once."""
    limit = ctx.law.limit_at(ctx.par, state.gamma, q, p)
    if limit:
        return _empty(limit[1], limit[0])
    gamma = float(strain_at_stress(ctx, np.array([q]), np.array([p]))[0])
    if abs(gamma) >= GAMMA_LIMIT:
        # No state carries q short of the strain limit: with no time scale, the strain would pass it at once.
        qs_limit = float(ctx.law.quasi_static_stress(ctx.par, math.copysign(GAMMA_LIMIT, q), p))
        return _empty(
            f"model limit: no quasi-static state carries q = {fmt_stress(q)} short of {AXIAL_STRAIN_LIMIT * 100:.0f} % axial strain "
            f"(q^s is {fmt_stress(qs_limit)} there); the rate-independent model would pass that limit at once",
            StageStatus.MODEL_LIMIT,
        )
    target = condition(stage, "axial_strain")
    if target is not None:
        g_target = GAMMA_PER_AXIAL * target
        if min(state.gamma, gamma) < g_target < max(state.gamma, gamma):
            # The instant step passes the strain target: the stage ends on it at once, where q^s carries it on the path
            # (as the rate-dependent law ends a creep on its target), not at the equilibrium far past it.
            q_at = float(ctx.law.stress_at_rate(ctx.par, ctx.path, np.array([g_target]), 0.0)[0])
            return _single_sample(g_target, q_at, 0.0, "until: axial_strain")
    if not math.isfinite(t_cap):
        return _single_sample(gamma, q, 0.0, "until: strain_rate_below" if condition(stage, "strain_rate_below") else "quasi-static")
    times = np.array([0.0, t_cap])
    return StageOutput(times, np.full(2, gamma), np.full(2, q), np.zeros(2), time_reason(stage, t_cap))


def _ramp_quasi_static(ctx, stage, state, q_of_t, p_of_t, t_cap, reason) -> StageOutput:
    """Rate-independent ramp: the strain follows q along the quasi-static curve.

    Every condition is located exactly, as under the other methods: strain and
    strain-rate targets by a bracketed root on the exact curve, q and p targets
    (linear in time) and the quasi-static capacity M p' in closed form.
    """
    rate_q = q_of_t(1.0) - q_of_t(0.0)
    q0 = q_of_t(0.0)
    status = StageStatus.OK
    horizon = t_cap
    if ctx.par.cap_quasi_static:
        t_full = _capacity_time(ctx, q0, rate_q)
        if t_full < horizon:
            horizon = t_full * (1.0 - 1e-12)
            status, reason = StageStatus.MODEL_LIMIT, f"model limit: q reaches the quasi-static capacity M p' at t = {t_full:.4g} s"

    if not math.isfinite(horizon):
        # No cap and no time limit: the ramp ends where the quasi-static strain reaches the strain limit (q^s
        # is bounded as gamma grows), found as q = q^s(gamma_limit, p'(q)) by fixed point (a contraction).
        q_lim = q0
        for _ in range(100):
            q_lim = float(ctx.law.quasi_static_stress(ctx.par, math.copysign(GAMMA_LIMIT, rate_q), float(ctx.path.p(q_lim))))
        horizon = max((q_lim - q0) / rate_q, 0.0)
    # The strain on the grid where the conditions are looked for, solved once; elsewhere next to its strains.
    grid = np.linspace(0.0, horizon, 401)
    grid_q = q0 + rate_q * grid
    grid_gamma = strain_at_stress(ctx, grid_q, ctx.path.p(grid_q))

    def gamma_at(t):
        if t is grid:
            return grid_gamma
        t = np.atleast_1d(np.asarray(t, dtype=float))
        q = q0 + rate_q * t
        return strain_at_stress(ctx, q, ctx.path.p(q), near=np.interp(t, grid, grid_gamma))

    def rate_at(t, gamma=None):
        # d gamma / dt = dq/dt * d gamma / dq along the path, by a central difference in q (its two
        # roots sought next to gamma, the root at q, where it is known)
        t = np.atleast_1d(np.asarray(t, dtype=float))
        q = q0 + rate_q * t
        dq = 1e-6 * np.maximum(np.abs(q), ctx.path.confining)
        near = gamma_at(t) if gamma is None else gamma
        up = strain_at_stress(ctx, q + dq, ctx.path.p(q + dq), near=near)
        down = strain_at_stress(ctx, q - dq, ctx.path.p(q - dq), near=near)
        return rate_q * (up - down) / (2.0 * dq)

    # Each condition as g(t) >= 0 once it is met, by the same event functions as under the other methods.
    conditions = []
    for c in _state_conditions(stage):
        if c.termination.watches == "shear_strain":
            start = c.event(state.gamma)
            direction = -math.copysign(1.0, start) if start != 0 else 1.0  # towards the target
            conditions.append((c.reason, StageStatus.OK, lambda t, c=c, d=direction: d * c.event(gamma_at(t))))
        else:
            conditions.append((c.reason, StageStatus.OK, lambda t, c=c: c.direction * c.event(rate_at(t))))
    # Approaching M p' the quasi-static strain grows without bound: no stage goes past the strain limit.
    conditions.append(
        (f"limit: axial strain reached {AXIAL_STRAIN_LIMIT * 100:.0f} %", StageStatus.LIMIT, lambda t: np.abs(axial(gamma_at(t))) - AXIAL_STRAIN_LIMIT)
    )
    t_end, end_reason = horizon, reason or "end of ramp"
    for name, ends_as, fn in conditions:
        values = fn(grid)
        met = np.nonzero(values >= 0)[0]
        if not met.size:
            continue
        k = int(met[0])
        t_hit = 0.0 if k == 0 else illinois(lambda x: float(fn(x)[0]), float(grid[k - 1]), float(grid[k]), float(values[k - 1]), float(values[k]), xtol=1e-15)
        if t_hit < t_end:
            t_end, end_reason, status = t_hit, name, ends_as
    t = np.unique(np.concatenate([np.linspace(0.0, t_end, 201), [t_end]]))
    q = q0 + rate_q * t
    gamma = gamma_at(t)
    return StageOutput(t, gamma, q, rate_at(t, gamma), end_reason, status)


def _capacity_time(ctx, q0: float, rate_q: float) -> float:
    """When the ramp's q reaches the law's capacity M p' (drained: q = M (sigma3 + q/3)); infinite if it never does."""
    M = ctx.law.stress_ratio_limit(ctx.par)
    if ctx.path.kind == "drained":
        s3 = ctx.path.confining
        limit = M * s3 / (1.0 - M / 3.0) if rate_q > 0 else -M * s3 / (1.0 + M / 3.0)
    else:
        limit = math.copysign(M * ctx.path.confining, rate_q)
    t = (limit - q0) / rate_q
    return t if t > 0 else math.inf