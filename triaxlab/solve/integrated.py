"""Stages of a law with an internal state: one ODE in time for the strain and the state, for every kind.

A law whose stress depends on its history (an internal state carried from stage to
stage) cannot give q from the strain and the rate alone, so none of the closed-form
or quadrature solvers applies. Such a law derives from IntegratedLaw and answers
four questions: q at a strain, rate and state (strain control), the rate at a
strain, q and state (stress control), how fast its state changes, and how far a
state is from its limit. This module then solves strain_rate, relaxation, creep
and stress_rate stages with scipy's integrators, to the protocol's tolerance, with
events for the stage's conditions and the law's limit.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from ..laws import RUNAWAY_REASON, ConstitutiveLaw, StageStatus
from ..kinematics import GAMMA_PER_AXIAL, StressPath
from ..parameters import ModelParameters
from ..interpolate import hermite
from ..sampling import SampleClock
from ..stages import Stage
from .common import AXIAL_STRAIN_LIMIT, Context, StageOutput, State, condition, fmt_stress, stage_error, time_limit, time_reason

#: the integration horizon of a stage with no time limit: its condition must come first
HORIZON = 1e15


class IntegratedLaw(ConstitutiveLaw):
    """A law solved by integration in time: its stress may depend on an internal state (`state`)."""

    memoryless = False

    def stress_with_state(self, par: ModelParameters, path: StressPath, gamma, rate: float, state: np.ndarray):
        """q at a strain and shear strain rate, with the internal state (strain control): floats, or arrays
        of samples (gamma of shape (n,), state of shape (len(self.state), n))."""
        raise NotImplementedError

    def rate_with_state(self, par: ModelParameters, gamma, q, p, state: np.ndarray):
        """The shear strain rate at which q is carried (stress control); NaN where none exists. Floats, or
        arrays of samples as stress_with_state."""
        raise NotImplementedError

    def state_rate(self, par: ModelParameters, gamma, rate, q, p, state: np.ndarray) -> np.ndarray:
        """d state / dt (floats, or arrays of samples as stress_with_state)."""
        return np.zeros(len(self.state))

    def stress_between_samples(self, ctx: Context, out: StageOutput, gamma: np.ndarray, rate: float, t: np.ndarray) -> np.ndarray:
        """q of a strain-controlled stage at times t since its start (strains gamma), from its samples: the
        internal state by cubic Hermite with its rates, and q exactly at it."""
        if not self.state:
            return self.stress_with_state(ctx.par, ctx.path, gamma, rate, np.zeros((0, np.size(gamma))))
        states = np.array([out.law_state[d.name] for d in self.state])
        slopes = self.state_rate(ctx.par, out.gamma, out.rate, out.q, ctx.path.p(out.q), states)
        t = np.clip(t, out.t[0], out.t[-1])
        between = np.array([hermite(out.t, states[k], slopes[k], t) for k in range(len(self.state))])
        return self.stress_with_state(ctx.par, ctx.path, gamma, rate, between)

    def stress_carried(self, par: ModelParameters, state: np.ndarray) -> float:
        """The part of q the internal state carries by itself (it shifts where the law's limits lie)."""
        return 0.0

    def limit_margin(self, par: ModelParameters, gamma: float, q: float, p: float, state: np.ndarray) -> float:
        """Below zero where the law carries q under stress control; zero at its limit (a runaway)."""
        return -1.0

    def limit_with_state(self, par: ModelParameters, gamma: float, q: float, p: float, state: np.ndarray) -> tuple[StageStatus, str] | None:
        """Why the law has no state at this stress, as (status, reason); None where it has."""
        return None

    def stage_solver(self, kind: type) -> Callable | None:
        if kind.name == "consolidate":
            return None  # a change of pressure at rest: the kind's own (the state carries over)
        solver = SOLVERS.get(kind.name)
        if solver is None:
            raise TypeError(f"law {self.name} does not solve {kind.name} stages")
        return solver


def _state0(ctx: Context, state: State) -> np.ndarray:
    values = state.law_state if state.law_state else ctx.law.initial_state(ctx.par)
    return np.asarray(values, dtype=float)


def _path(ctx: Context, state: State) -> StressPath:
    return StressPath(ctx.path.kind, state.confining if state.confining is not None else ctx.path.confining)


def _tolerances(ctx: Context, path: StressPath, n_state: int, with_strain: bool) -> tuple[float, np.ndarray]:
    rtol = max(ctx.solver.rtol, 1e-13)
    stress_atol = rtol * 1e-3 * max(abs(path.confining), 1.0)
    atol = [max(ctx.solver.atol, 1e-18)] if with_strain else []
    return rtol, np.array(atol + [stress_atol] * max(n_state, 1 if not with_strain else 0))


def _q_target(ctx: Context, stage: Stage, path: StressPath, c) -> float:
    """The q a q- or p-condition asks for (p' maps to q on a drained path; it never moves on a constant_p one)."""
    if c.kind == "q":
        return c.value
    if path.kind != "drained":
        raise stage_error(ctx, stage, "p' is constant on a constant_p path, so 'p' can never end this stage", ("until", "p"))
    return 3.0 * (c.value - path.confining)


def _clock(ctx: Context, first: float, max_dt: float) -> SampleClock:
    return SampleClock(first=first, per_decade=ctx.output.points_per_decade, max_dt=max_dt, max_samples=ctx.output.max_samples)


def _output(t, gamma, q, rate, states, law: ConstitutiveLaw, reason: str, status: StageStatus = StageStatus.OK, notes=None) -> StageOutput:
    law_state = {d.name: np.asarray(states[i], dtype=float) for i, d in enumerate(law.state)} if law.state else None
    return StageOutput(np.asarray(t, float), np.asarray(gamma, float), np.asarray(q, float), np.asarray(rate, float), reason, status, notes=list(notes or ()), law_state=law_state)


def solve_strain_controlled(ctx: Context, stage: Stage, state: State) -> StageOutput:
    """A strain_rate stage (the stage's rate) or a relaxation (the strain held): the strain is known in time,
    the state integrates along it, and q follows from both."""
    from scipy.integrate import solve_ivp

    law, par = ctx.law, ctx.par
    path = _path(ctx, state)
    axial_rate = stage.rate if stage.kind == "strain_rate" else 0.0
    rate = axial_rate * GAMMA_PER_AXIAL
    gamma0, eps0 = state.gamma, state.gamma / GAMMA_PER_AXIAL
    y0 = _state0(ctx, state)
    n = y0.size
    t_cap = time_limit(stage)
    reason = time_reason(stage, t_cap) if math.isfinite(t_cap) else ""
    status = StageStatus.OK
    eps_target = condition(stage, "axial_strain")
    if eps_target is not None and axial_rate != 0.0:
        t_eps = (eps_target - eps0) / axial_rate
        if t_eps < 0 and abs(eps_target - eps0) > 1e-10 * max(abs(eps_target), 1e-12):
            direction = "increases" if axial_rate > 0 else "decreases"
            raise stage_error(ctx, stage, f"axial strain target {eps_target * 100:.4g} % is behind the current {eps0 * 100:.4g} %: the strain {direction} at this rate; change the target or the sign of the rate", ("until", "axial_strain"))
        if max(t_eps, 0.0) <= t_cap:
            t_cap, reason = max(t_eps, 0.0), "until: axial_strain"
    if axial_rate != 0.0:
        t_limit = (math.copysign(AXIAL_STRAIN_LIMIT, axial_rate) - eps0) / axial_rate
        if t_limit < t_cap:
            t_cap, reason, status = t_limit, f"limit: axial strain reached {AXIAL_STRAIN_LIMIT * 100:.0f} %", StageStatus.LIMIT
    if not math.isfinite(t_cap):
        t_cap, reason, status = HORIZON, f"limit: {HORIZON:.0e} s passed without meeting the stage's condition; give it a duration", StageStatus.LIMIT

    def gamma_at(t):
        return gamma0 + rate * t

    def q_at(t, y):
        return law.stress_with_state(par, path, gamma_at(t), rate, y[:n])

    def rhs(t, y):
        g = gamma_at(t)
        q = law.stress_with_state(par, path, g, rate, y[:n])
        return law.state_rate(par, g, rate, q, float(path.p(q)), y[:n]) if n else np.zeros(1)

    events = []
    for kind in ("q", "p"):
        c = stage.condition(kind)
        if c is None:
            continue
        target = _q_target(ctx, stage, path, c)
        q_start = q_at(0.0, y0)
        if abs(q_start - target) <= 1e-10 * max(abs(target), path.confining):
            t_cap, reason, status = 0.0, c.reason, StageStatus.OK
            continue

        def event(t, y, target=target):
            return q_at(t, y) - target

        event.terminal = True
        event.reason = c.reason
        events.append(event)
    first = min(1e-6 / abs(axial_rate) if axial_rate else t_cap / 1e3, t_cap / 100 if t_cap > 0 else math.inf)
    max_dt = min(ctx.output.max_interval or math.inf, ctx.output.max_strain_interval / abs(axial_rate) if axial_rate else math.inf)
    rtol, atol = _tolerances(ctx, path, n, with_strain=False)
    y_init = y0 if n else np.zeros(1)
    t_end = t_cap
    sol = None
    if t_cap > 0 and (n or events):
        sol = solve_ivp(rhs, (0.0, t_cap), y_init, method="DOP853", rtol=rtol, atol=atol, dense_output=True, events=events or None)
        if sol.status == -1:
            return _output([0.0], [gamma0], [q_at(0.0, y0)], [rate], [[v] for v in y0], law, f"failed: {sol.message}", StageStatus.MODEL_LIMIT)
        if sol.status == 1:
            hit = next(i for i, te in enumerate(sol.t_events) if te.size)
            t_end, reason, status = float(sol.t_events[hit][0]), events[hit].reason, StageStatus.OK
    times = _clock(ctx, first, max_dt).to_end(t_end) if t_end > 0 else np.zeros(1)
    ys = sol.sol(times) if sol is not None else np.repeat(y_init[:, None], times.size, axis=1)
    if sol is not None:
        ys[:, 0] = y_init  # the stage starts from the state it was given, bit for bit
    gamma = gamma_at(times)
    if reason == "until: axial_strain":
        gamma[-1] = eps_target * GAMMA_PER_AXIAL
    q = law.stress_with_state(par, path, gamma, rate, ys[:n])
    return _output(times, gamma, q, np.full(times.size, rate), ys[:n], law, reason, status)


def _q_along(stage: Stage, q0: float) -> Callable[[float], float]:
    """q(t) of a stress-controlled stage: held (creep) or ramped (stress_rate)."""
    if stage.kind == "creep":
        q = stage.q if stage.q is not None else q0 + (stage.dq or 0.0)
        return lambda t: q
    rate = stage.rate
    return lambda t: q0 + rate * t


def solve_stress_controlled(ctx: Context, stage: Stage, state: State) -> StageOutput:
    """A creep (q held) or a stress_rate ramp: q is known in time, and the strain and the state integrate."""
    from scipy.integrate import solve_ivp

    law, par = ctx.law, ctx.par
    path = _path(ctx, state)
    y_state = _state0(ctx, state)
    n = y_state.size
    q_of_t = _q_along(stage, state.q)
    t_cap = time_limit(stage)
    reason = time_reason(stage, t_cap) if math.isfinite(t_cap) else ""
    if stage.kind == "stress_rate":
        for kind in ("q", "p"):
            c = stage.condition(kind)
            if c is None:
                continue
            target = _q_target(ctx, stage, path, c)
            t_hit = (target - state.q) / stage.rate
            if t_hit < 0:
                raise stage_error(ctx, stage, f"the {kind} target is behind the current state at this stress rate; change the target or the sign of the rate", ("until", kind))
            if t_hit <= t_cap:
                t_cap, reason = t_hit, c.reason
    status = StageStatus.OK
    if stage.kind == "stress_rate":
        # The ramp cannot pass the law's largest stress ratio (with the stress its memory carries): the
        # runaway event ends it before that time.
        from .stress import ramp_horizon

        horizon = ramp_horizon(ctx, state.q - law.stress_carried(par, y_state), stage.rate)
        if horizon < t_cap:
            t_cap, reason, status = horizon, RUNAWAY_REASON, StageStatus.RUNAWAY
    if not math.isfinite(t_cap):
        t_cap = HORIZON
        reason = f"limit: {HORIZON:.0e} s passed without meeting the stage's condition; give it a duration"
        status = StageStatus.LIMIT

    def p_of(q):
        return float(path.p(q))

    def rate_at(t, y):
        q = q_of_t(t)
        return law.rate_with_state(par, y[0], q, p_of(q), y[1:])

    def rhs(t, y):
        q = q_of_t(t)
        p = p_of(q)
        r = law.rate_with_state(par, y[0], q, p, y[1:])
        return np.concatenate([[r], law.state_rate(par, y[0], r, q, p, y[1:])])

    q0 = q_of_t(0.0)
    limit = law.limit_with_state(par, state.gamma, q0, p_of(q0), y_state)
    if limit is not None:
        z = np.zeros(0)
        return StageOutput(z, z, z, z, limit[1], limit[0])
    y0 = np.concatenate([[state.gamma], y_state])
    rate0 = rate_at(0.0, y0)
    events = []
    for c in stage.until:
        watches = c.termination.watches
        if watches not in ("shear_strain", "strain_rate"):
            continue
        watched0 = state.gamma if watches == "shear_strain" else rate0
        if c.met_at(watched0):
            return _output([0.0], [state.gamma], [q0], [rate0], [[v] for v in y_state], law, c.reason)

        def event(t, y, c=c, watches=watches):
            return c.event(y[0] if watches == "shear_strain" else rate_at(t, y))

        event.terminal, event.direction, event.reason = True, c.direction, c.reason
        events.append(event)

    def runaway(t, y):
        q = q_of_t(t)
        return law.limit_margin(par, y[0], q, p_of(q), y[1:])

    runaway.terminal, runaway.direction, runaway.reason = True, 1, "runaway"
    events.append(runaway)

    def strain_limit(t, y):
        return abs(y[0]) - AXIAL_STRAIN_LIMIT * GAMMA_PER_AXIAL

    strain_limit.terminal, strain_limit.direction, strain_limit.reason = True, 1, "strain limit"
    events.append(strain_limit)
    rtol, atol = _tolerances(ctx, path, n, with_strain=True)
    try:
        sol = solve_ivp(rhs, (0.0, t_cap), y0, method="LSODA", rtol=rtol, atol=atol[: n + 1], dense_output=True, events=events)
    except ValueError:
        # The limit's event could not be located (a step ended past the law's domain, where the margin has no
        # value): solved again without it; the samples past the domain are then cut below, with the law's reason.
        events = [e for e in events if e is not runaway]
        sol = solve_ivp(rhs, (0.0, t_cap), y0, method="LSODA", rtol=rtol, atol=atol[: n + 1], dense_output=True, events=events)
    t_end = float(sol.t[-1])
    notes: list[str] = []
    if sol.status == 1:
        hit = next(i for i, te in enumerate(sol.t_events) if te.size)
        t_end = float(sol.t_events[hit][0])
        reason = events[hit].reason
        if reason == "runaway":
            q_end = q_of_t(t_end)
            y_end = sol.sol(t_end)
            status, reason = law.limit_with_state(par, float(y_end[0]), q_end, p_of(q_end), y_end[1:]) or (StageStatus.RUNAWAY, f"{RUNAWAY_REASON} at q = {fmt_stress(q_end)}")
        elif reason == "strain limit":
            status, reason = StageStatus.LIMIT, f"limit: axial strain reached {AXIAL_STRAIN_LIMIT * 100:.0f} %"
        else:
            status = StageStatus.OK
    elif sol.status == -1:
        status, reason = StageStatus.MODEL_LIMIT, f"model limit: the integration stopped ({sol.message})"
    # The first sample: a small part of the time the starting rate takes to double the strain.
    tau = abs(state.gamma / rate0) if rate0 else 1.0
    first = min(max(tau * 1e-4, t_end * 1e-9), t_end / 100) if t_end > 0 else 1.0
    times = _clock(ctx, first, ctx.output.max_interval or math.inf).to_end(t_end) if t_end > 0 else np.zeros(1)
    ys = sol.sol(times)
    ys[:, 0] = y0
    if reason == "until: axial_strain":
        ys[0, -1] = condition(stage, "axial_strain") * GAMMA_PER_AXIAL
    q = np.array([q_of_t(t) for t in times])
    rate = law.rate_with_state(par, ys[0], q, path.p(q), ys[1:])
    finite = np.isfinite(rate) & np.all(np.isfinite(ys), axis=0)
    if not finite.all():
        # The integration stepped past the law's domain (no rate carries q there): only the samples with a
        # physical state are kept, and the stage ends at the last of them with the law's reason.
        keep = max(int(np.argmax(~finite)), 1)
        times, ys, q, rate = times[:keep], ys[:, :keep], q[:keep], rate[:keep]
        last = law.limit_with_state(par, float(ys[0, -1]), float(q[-1]), p_of(float(q[-1])), ys[1:, -1])
        status, reason = last or (StageStatus.MODEL_LIMIT, f"model limit: the law has no strain rate that carries q = {fmt_stress(float(q[-1]))} past t = {times[-1]:.4g} s")
    return _output(times, ys[0], q, rate, ys[1:], law, reason, status, notes)


#: the solver of each stage kind under an IntegratedLaw (consolidation keeps its own)
SOLVERS: dict[str, Callable] = {
    "strain_rate": solve_strain_controlled,
    "relaxation": solve_strain_controlled,
    "creep": solve_stress_controlled,
    "stress_rate": solve_stress_controlled,
}
