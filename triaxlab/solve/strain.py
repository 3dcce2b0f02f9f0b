"""Strain control: the strain is prescribed, so q is algebraic at every sample (no ODE).

Covers `strain_rate` stages (monotonic loading, rate jumps, unloading) and
`relaxation` stages (strain held: the viscous part vanishes at once).
"""

from __future__ import annotations

import math

import numpy as np

from ..model import GAMMA_PER_AXIAL, mobilized_friction, stress_at_rate
from ..protocol import Stage
from ..sampling import SampleClock
from .common import (
    AXIAL_STRAIN_LIMIT,
    Context,
    StageOutput,
    State,
    axial,
    condition,
    fmt_strain,
    fmt_stress,
    stage_error,
    time_limit,
    time_reason,
)
from .roots import illinois


def _q_at(ctx: Context, gamma, rate):
    return stress_at_rate(ctx.par, ctx.path, gamma, rate)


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


def solve_strain_rate(ctx: Context, stage: Stage, state: State) -> StageOutput:
    eps_rate = stage.rate
    rate = GAMMA_PER_AXIAL * eps_rate
    eps0 = axial(state.gamma)
    t_cap = time_limit(stage)
    reason = time_reason(stage, t_cap) if math.isfinite(t_cap) else ""
    notes: list[str] = []

    eps_target = condition(stage, "axial_strain")
    if eps_target is not None:
        t_eps = (eps_target - eps0) / eps_rate
        if t_eps < 0 or (t_eps == 0 and eps_target != eps0):
            direction = "increases" if eps_rate > 0 else "decreases"
            raise stage_error(
                ctx,
                stage,
                f"axial strain target {eps_target * 100:.4g} % is behind the current {eps0 * 100:.4g} %: "
                f"the strain {direction} at this rate; change the target or the sign of the rate",
                ("until", "axial_strain"),
            )
        if t_eps <= t_cap:
            t_cap, reason = t_eps, "until: axial_strain"

    # Strain control cannot run away, but it must stop somewhere when only q is asked for.
    t_strain_limit = (math.copysign(AXIAL_STRAIN_LIMIT, eps_rate) - eps0) / eps_rate
    target = _stress_target(ctx, stage)
    clock = SampleClock(
        first=min(1e-6 / abs(eps_rate), t_cap / 100 if math.isfinite(t_cap) else math.inf),
        per_decade=ctx.output.points_per_decade,
        max_dt=min(ctx.output.max_interval or math.inf, ctx.output.max_strain_interval / abs(eps_rate)),
        max_samples=ctx.output.max_samples,
    )
    q_start = float(_q_at(ctx, np.array([state.gamma]), rate)[0])
    horizon = min(t_cap, t_strain_limit)
    clock.check(0.0, horizon)

    hit = False
    if target is None:
        times = np.array([0.0] + clock.between(0.0, horizon))
        if times[-1] < horizon:
            times = np.append(times, horizon)
    else:
        q_target, target_reason = target
        jumped = (state.q - q_target) * (q_start - q_target) <= 0 and state.q != q_target
        if jumped:
            # The change of rate itself carried q to or past the target: met at the stage's start.
            times, hit = np.array([0.0]), True
            notes.append(
                f"{target_reason} met at the start: the change of rate carried q from {fmt_stress(state.q)} "
                f"to {fmt_stress(q_start)}, past the target {fmt_stress(q_target)}"
            )
        else:
            times, hit = _march_to_stress(ctx, stage, state, rate, clock, horizon, q_target, q_start)
        if hit:
            reason = target_reason
    if not hit and horizon == t_strain_limit and t_strain_limit < t_cap:
        # The specimen's strain limit comes before the stage's own end: a stop, never "target reached".
        reason = f"limit: axial strain reached {AXIAL_STRAIN_LIMIT * 100:.0f} %"
        if target is not None:
            q_end = float(_q_at(ctx, np.array([state.gamma + rate * horizon]), rate)[0])
            reason += f" before q reached {fmt_stress(target[0])} (q went from {fmt_stress(q_start)} to {fmt_stress(q_end)})"
    gamma = state.gamma + rate * times
    q = _q_at(ctx, gamma, rate)
    out = StageOutput(times, gamma, q, np.full_like(times, rate), reason, notes=notes)
    if reason.startswith("limit:"):
        out.status = "limit"
    if ctx.par.viscous and ctx.par.mu1 < ctx.par.mu_s:
        mu_m = mobilized_friction(ctx.par, gamma, ctx.path.p(q))
        if np.any(mu_m > ctx.par.mu1) and rate > 0:
            out.notes.append(
                f"negative rate sensitivity: mu_m exceeds mu1 = {ctx.par.mu1:.4g} from "
                f"{fmt_strain(float(gamma[np.argmax(mu_m > ctx.par.mu1)]))}, so a faster rate gives a lower q (P&N type)"
            )
    return out


def _march_to_stress(ctx, stage, state, rate, clock, horizon, q_target, q_start):
    """Samples up to the first crossing of q = q_target (located exactly), or to the horizon."""
    side = math.copysign(1.0, q_start - q_target) if q_start != q_target else 0.0
    if side == 0.0:
        return np.array([0.0]), True
    chunks = [np.array([0.0])]
    t_a = 0.0
    span = max(clock.first * 100, 1e-300)
    while t_a < horizon:
        t_b = min(horizon, t_a + span)
        t = np.array(clock.between(t_a, t_b) or [t_b])
        if t[-1] < t_b:
            t = np.append(t, t_b)
        q = _q_at(ctx, state.gamma + rate * t, rate)
        crossed = np.nonzero(np.sign(q - q_target) != side)[0]
        if crossed.size:
            k = int(crossed[0])
            lo = t[k - 1] if k > 0 else t_a
            q_lo = float(q[k - 1]) if k > 0 else float(_q_at(ctx, np.array([state.gamma + rate * t_a]), rate)[0])

            guess = [float(q[k])]

            def residual(tt: float) -> float:
                # Each trial starts Newton from the last one's q: a few iterations instead of a dozen.
                value = float(stress_at_rate(ctx.par, ctx.path, np.array([state.gamma + rate * tt]), rate, q_guess=guess)[0])
                guess[0] = value
                return value - q_target

            t_hit = illinois(residual, lo, float(t[k]), q_lo - q_target, float(q[k]) - q_target, xtol=1e-15)
            chunks.append(np.append(t[:k], t_hit))
            return np.concatenate(chunks), True
        chunks.append(t)
        t_a = t_b
        span *= 4.0
    return np.concatenate(chunks), False


def solve_relaxation(ctx: Context, stage: Stage, state: State) -> StageOutput:
    """Strain held: the viscous stress vanishes at t = 0+, q drops to q^s and stays."""
    t_end = time_limit(stage)
    q_rest = float(_q_at(ctx, np.array([state.gamma]), 0.0)[0])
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
