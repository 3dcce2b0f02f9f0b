"""A scalar, adaptive, A-stable Rosenbrock integrator of order 4 with an embedded order-3 estimate.

The stress-controlled rate equation is one stiff scalar ODE, so the linear
algebra of a Rosenbrock step reduces to divisions: each step costs three
right-hand-side evaluations and one analytic derivative, all plain float
arithmetic. Coefficients: Shampine's (1982) parameter set, gamma = 1/2 (rosenbrock_method.py, with a
step's arithmetic, which the compiled kernels share).

Output samples are interpolated with cubic Hermite polynomials from the step
ends (values and slopes); terminal events are located on that interpolant and
then re-solved exactly with a step that ends on the event.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

from .roots import illinois
from ..interpolate import hermite_between
from ..rosenbrock_method import A2X, A3X, first_stage, last_stage, second_stage, step_shift

SAFETY = 0.9
GROW_MAX = 5.0
SHRINK_MIN = 0.2

Rhs = Callable[[float, float], float]


@dataclass
class Event:
    """A terminal condition g(t, y, ydot) = 0 crossed in the given direction (+1 up, -1 down, 0 any)."""

    name: str
    g: Callable[[float, float, float], float]
    direction: int = 0


@dataclass
class Solution:
    t: list[float] = field(default_factory=list)
    y: list[float] = field(default_factory=list)
    t_end: float = 0.0
    y_end: float = 0.0
    ydot_end: float = 0.0
    status: str = "end"  # "end" | "event" | "failed"
    out_of_steps: bool = False  # failed for the step budget alone (a tighter tolerance takes more)
    event: str | None = None
    message: str = ""
    nfev: int = 0
    njev: int = 0
    nsteps: int = 0
    nrejected: int = 0


class StepFailure(Exception):
    pass


class Rosenbrock4:
    def __init__(
        self,
        fun: Rhs,
        jac: Rhs,
        *,
        rtol: float,
        atol: float,
        autonomous: bool = True,
        jac_and_time_slope: Callable[[float, float], tuple[float, float]] | None = None,
        compiled=None,
    ) -> None:
        self.fun = fun
        self.jac = jac
        self.rtol = rtol
        self.atol = atol
        self.autonomous = autonomous
        #: (df/dy, df/dt) at once, for a problem that is not autonomous; without it df/dt is a forward difference
        self.jac_and_time_slope = jac_and_time_slope
        #: the same right-hand side and step, compiled (kernels.unified.StressSteps: `rate` and `step`), or None
        self.compiled = compiled
        if compiled is not None:
            self.fun = compiled.rate
        self.nfev = 0
        self.njev = 0

    def _f(self, t: float, y: float) -> float:
        self.nfev += 1
        value = self.fun(t, y)
        if not math.isfinite(value):
            raise StepFailure
        return value

    def step(self, t: float, y: float, f0: float, h: float) -> tuple[float, float]:
        """One step of size h from (t, y) with slope f0: returns (y_new, error estimate)."""
        self.njev += 1
        if self.compiled is not None:
            y_new, err, evaluations, ok = self.compiled.step(t, y, f0, h)
            self.nfev += evaluations
            if not ok:
                raise StepFailure
            return y_new, err
        if self.autonomous:
            J, dfdt = self.jac(t, y), 0.0
        elif self.jac_and_time_slope is not None:
            J, dfdt = self.jac_and_time_slope(t, y)
        else:
            J = self.jac(t, y)
            dt = 1e-7 * (abs(t) + abs(h)) + 1e-300
            dfdt = (self._f(t + dt, y) - f0) / dt
        a = step_shift(h, J)
        if a == 0.0 or not math.isfinite(a):
            raise StepFailure
        g1, y1 = first_stage(y, f0, h, dfdt, a)
        f1 = self._f(t + A2X * h, y1)
        g2, y2 = second_stage(y, h, dfdt, a, g1, f1)
        f2 = self._f(t + A3X * h, y2)
        y_new, err = last_stage(y, h, dfdt, a, g1, g2, f2)
        if not math.isfinite(y_new):
            raise StepFailure
        return y_new, err

    def fixed_steps(self, t0: float, y0: float, t1: float, n: int) -> float:
        """n equal steps from t0 to t1, no error control (for convergence-order checks)."""
        h = (t1 - t0) / n
        t, y = t0, y0
        for _ in range(n):
            f0 = self._f(t, y)
            y, _ = self.step(t, y, f0, h)
            t += h
        return y

    def solve(
        self,
        t0: float,
        y0: float,
        t_max: float,
        sample_times: Callable[[float, float], list[float]],
        events: list[Event] = (),
        h0: float | None = None,
        max_steps: int = 1_000_000,
        next_sample: Callable[[float], float] | None = None,
    ) -> Solution:
        """Integrate from t0 to t_max (or the first event), sampling at sample_times(ta, tb] on the way.

        next_sample(t), where given, is the first sample time after t: steps that end before it
        skip asking for their samples (most steps have none).
        """
        sol = Solution()
        t, y = t0, y0
        try:
            f = self._f(t, y)
        except StepFailure:
            sol.status, sol.message = "failed", "the rate is undefined at the start"
            sol.t_end, sol.y_end = t, y
            return sol
        g_prev = [ev.g(t, y, f) for ev in events]
        h = h0 if h0 else self._initial_step(t, y, f, t_max)
        upcoming = next_sample(t) if next_sample is not None else -math.inf
        steps = 0
        while t < t_max:
            if steps >= max_steps:
                sol.status, sol.message, sol.out_of_steps = "failed", f"more than {max_steps:,} steps", True
                break
            h = min(h, t_max - t)
            last = h >= t_max - t
            ratio = None
            try:
                y_new, err = self.step(t, y, f, h)
                scale = self.atol + self.rtol * max(abs(y), abs(y_new))
                ratio = abs(err) / scale
                if ratio > 1.0:
                    raise StepFailure
                t_new = t_max if last else t + h
                f_new = self._f(t_new, y_new)
                inside = sample_times(t, t_new) if t_new >= upcoming else []
                if inside and inside[0] < t_new:
                    # Samples inside the step are read off its cubic Hermite interpolant, whose error the step's own
                    # estimate does not see: its defect at the midpoint (the interpolant's slope against the rate
                    # there) bounds it, and a step whose samples would miss the tolerance is retried smaller.
                    ratio = max(ratio, self._interpolation_ratio(t, y, f, t_new, y_new, f_new, scale))
                    if ratio > 1.0:
                        raise StepFailure
                # Locating an event takes sub-steps from the step's start: where one of them leaves the
                # model's domain, the step is rejected like any other.
                hit, g_next = self._first_event(events, g_prev, t, y, f, t_new, y_new, f_new)
            except StepFailure:
                sol.nrejected += 1
                h *= 0.25 if ratio is None else max(SHRINK_MIN, min(0.5, SAFETY * _pow(ratio)))
                if h <= 1e-14 * max(abs(t), 1e-300):
                    sol.status, sol.message = "failed", f"step size underflow at t = {t:.6g} s"
                    break
                continue
            steps += 1
            g_prev = g_next
            if hit is not None:
                t_hit, k, y_hit, f_hit = hit
                self._emit(sol, sample_times(t, t_hit), t, y, f, t_hit, y_hit, f_hit, exclude_end=True)
                sol.t_end, sol.y_end, sol.ydot_end = t_hit, y_hit, f_hit
                sol.status, sol.event = "event", events[k].name
                self._finish(sol, steps)
                return sol
            if t_new >= upcoming:
                self._emit(sol, inside, t, y, f, t_new, y_new, f_new, exclude_end=t_new >= t_max)
                if next_sample is not None:
                    upcoming = next_sample(t_new)
            t, y, f = t_new, y_new, f_new
            h *= min(GROW_MAX, max(SHRINK_MIN, SAFETY * _pow(ratio)))
        sol.t_end, sol.y_end, sol.ydot_end = t, y, f
        self._finish(sol, steps)
        return sol

    def _interpolation_ratio(self, t0, y0, f0, t1, y1, f1, scale: float) -> float:
        """The cubic Hermite interpolant's error over the step, estimated from its defect at the midpoint, over
        the tolerance (h times the defect over INTERPOLATION_DEFECT_FACTOR)."""
        h = t1 - t0
        y_mid = 0.5 * (y0 + y1) + 0.125 * h * (f0 - f1)
        slope = 1.5 * (y1 - y0) / h - 0.25 * (f0 + f1)
        defect = abs(slope - self._f(t0 + 0.5 * h, y_mid))
        return h * defect / (INTERPOLATION_DEFECT_FACTOR * scale)

    def _finish(self, sol: Solution, steps: int) -> None:
        sol.nsteps = steps
        sol.nfev = self.nfev
        sol.njev = self.njev

    def _initial_step(self, t: float, y: float, f: float, t_max: float) -> float:
        scale = self.atol + self.rtol * abs(y)
        J = abs(self.jac(t, y))
        h = 0.01 * scale / abs(f) if f != 0.0 else 1.0
        h = max(h, 1e-6 / J if J > 0 else h)
        if J > 0:
            h = min(h, 0.1 / J)
        return min(h, t_max - t)

    def _first_event(self, events: list[Event], g_prev: list[float], t, y, f, t_new, y_new, f_new):
        """The first event crossed in the step (t, t_new], as (time, index, y and f there), or None;
        and every event function at the step's end."""
        hit = None
        g_next = []
        for k, ev in enumerate(events):
            g_new = ev.g(t_new, y_new, f_new)
            if _crossed(g_prev[k], g_new, ev.direction):
                t_hit = self._locate(ev, t, y, f, t_new, y_new, f_new)
                if hit is None or t_hit < hit[0]:
                    hit = (t_hit, k)
            g_next.append(g_new)
        if hit is None:
            return None, g_next
        y_hit, f_hit = self._land(t, y, f, hit[0])
        return (hit[0], hit[1], y_hit, f_hit), g_next

    def _land(self, t: float, y: float, f: float, t_hit: float) -> tuple[float, float]:
        """An exact step from (t, y) to t_hit: the event sample is not an interpolant."""
        if t_hit <= t:
            return y, f
        y_hit, _ = self.step(t, y, f, t_hit - t)
        return y_hit, self._f(t_hit, y_hit)

    def _locate(self, ev: Event, t0, y0, f0, t1, y1, f1) -> float:
        """Root of g along the step, each trial point an exact sub-step from the step start."""

        def g_at(c: float) -> float:
            yc, fc = self._land(t0, y0, f0, c)
            return ev.g(c, yc, fc)

        return illinois(g_at, t0, t1, ev.g(t0, y0, f0), ev.g(t1, y1, f1), xtol=1e-13, ftol=0.0, maxiter=60)

    @staticmethod
    def _emit(sol: Solution, times, t0, y0, f0, t1, y1, f1, exclude_end: bool) -> None:
        h = t1 - t0
        lo, hi = min(y0, y1), max(y0, y1)
        # Where the rate keeps the chord's sign at both ends the solution is monotone over the step, and the
        # interpolant is clipped to its ends; where the rate turns inside it (a ramp's strain reversing), not.
        chord = y1 - y0
        monotone = f0 * chord >= 0.0 and f1 * chord >= 0.0
        for ts in times:
            if exclude_end and ts >= t1:
                continue
            sol.t.append(ts)
            y = hermite_between((ts - t0) / h, h, y0, f0, y1, f1)
            # Clipped to the step's ends where the solution is monotone: the interpolant must not overshoot it.
            sol.y.append(min(hi, max(lo, y)) if monotone else y)


#: the interpolation error taken as h times the midpoint's slope defect over this: 2 keeps every stage kind's
#: samples inside the presets' bounds with a margin (benchmarks/stage_kind_errors.py; 6 left a ramp at 1.4x)
INTERPOLATION_DEFECT_FACTOR = 2.0


def _pow(ratio: float) -> float:
    if ratio == 0.0:
        return GROW_MAX / SAFETY
    return ratio ** -0.25


def _crossed(g0: float, g1: float, direction: int) -> bool:
    if direction > 0:
        return g0 < 0.0 <= g1
    if direction < 0:
        return g0 > 0.0 >= g1
    return (g0 < 0.0 <= g1) or (g0 > 0.0 >= g1)
