"""Output sample times within a stage: logarithmic after the stage starts, then uniform.

Fast transients after a load step are resolved by the logarithmic part, long holds by
the uniform part, whose spacing is the stage's largest allowed interval.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from .arrays import ragged_arange


#: samples one stage may produce unless the protocol raises it (limits: {samples: N}); 2 million samples are 200 MB of result
DEFAULT_MAX_SAMPLES = 2_000_000


class SampleLimit(ValueError):
    """More samples asked for than the protocol's limit allows."""


def _about(n: float) -> str:
    """An estimated sample count as a person reads it: 'about 82 samples', 'about 5e+27 samples'."""
    return f"about {math.ceil(n):,} samples" if n < 1e9 else f"about {n:.2g} samples"


@dataclass(frozen=True)
class SampleClock:
    first: float  # first sample after the stage start, s
    per_decade: int  # logarithmic samples per decade of time
    max_dt: float = math.inf  # largest spacing, s
    max_samples: int = DEFAULT_MAX_SAMPLES

    def check(self, ta: float, tb: float) -> None:
        """Refuse, before any work, a span that would need more samples than the limit."""
        if math.isfinite(tb) and self.estimate(ta, tb) > self.max_samples:
            raise SampleLimit(_about(self.estimate(ta, tb)))

    def estimate(self, ta: float, tb: float) -> float:
        """How many samples between() would return for (ta, tb], without making them."""
        if tb <= ta:
            return 0.0
        _, t_switch = self._switch
        log_part = self.per_decade * max(0.0, math.log10(max(min(tb, t_switch), self.first) / self.first)) + 1
        uniform = (tb - max(ta, t_switch)) / self.max_dt if math.isfinite(t_switch) and tb > t_switch else 0.0
        return log_part + uniform

    @functools.cached_property  # (a frozen dataclass's own __dict__: asked for by every estimate and every sequence)
    def _switch(self) -> tuple[int, float]:
        """Index and time of the last logarithmic sample before the spacing would exceed max_dt."""
        ratio = 10.0 ** (1.0 / self.per_decade)
        if not math.isfinite(self.max_dt):
            return math.inf, math.inf
        t_x = self.max_dt / (ratio - 1.0)
        if self.first >= t_x:
            return 0, self.first
        k = math.ceil(self.per_decade * math.log10(t_x / self.first))
        return k, self.first * 10.0 ** (k / self.per_decade)

    def next_after(self, t: float) -> float:
        """The first sample time after t (t itself where rounding hides it: the caller then asks again)."""
        upcoming = self.times(t, self.reach(t, 1))
        return float(upcoming[0]) if upcoming.size else t

    def reach(self, t: float, k: int) -> float:
        """A time by which at least k samples follow t: each sample is at most a factor of the
        logarithmic ratio after the one before, and past the switch at most max_dt."""
        ratio = 10.0 ** (1.0 / self.per_decade)
        decades = k / self.per_decade
        log_bound = max(t, self.first) * 10.0**decades if decades < 300 else math.inf
        uniform_bound = max(self._switch[1], t) + k * self.max_dt if math.isfinite(self.max_dt) else math.inf
        return min(log_bound * ratio, uniform_bound + self.max_dt)

    def between(self, ta: float, tb: float) -> list[float]:
        """Sample times in (ta, tb], measured from the stage start."""
        return self.times(ta, tb).tolist()

    def to_end(self, t_end: float) -> np.ndarray:
        """A stage's sample times from its start to t_end: 0, the clock's samples before t_end, and t_end
        (for many clocks at once, `times_to_ends`)."""
        inner = self.times(0.0, t_end)
        return np.concatenate([[0.0], inner[: np.searchsorted(inner, t_end)], [t_end]])

    def times(self, ta: float, tb: float) -> np.ndarray:
        """between(), as an array: a slice of the clock's whole sequence, made once per clock."""
        if tb <= ta:
            return np.zeros(0)
        known = _SEQUENCES.get(self)
        if known is not None and known[0] >= tb:
            full = known[1]  # made already, within the limit
        else:
            n = self.estimate(ta, tb)
            if n > self.max_samples:
                raise SampleLimit(_about(n))
            full = _sequence(self, tb, known)
        return full[np.searchsorted(full, ta, side="right") : np.searchsorted(full, tb, side="right")]


#: each clock's sequence so far (its times up to a horizon): many cases and steps share a clock
_SEQUENCES: dict[SampleClock, tuple[float, np.ndarray]] = {}


#: 10^(k/n) for k = 0, 1, ..., by per_decade n, each as Python computes it (numpy's power differs
#: from it in the last bit now and then, and sample times must not depend on how they were made)
_POWERS: dict[int, np.ndarray] = {}


def _powers(n: int, count: int) -> np.ndarray:
    table = _POWERS.get(n)
    if table is None or table.size < count:
        size = max(count, 2 * table.size if table is not None else 64)
        table = _POWERS[n] = np.array([_power(k / n) for k in range(size)])
    return table[:count]


def _power(x: float) -> float:
    try:
        return 10.0**x
    except OverflowError:
        return math.inf


def _sequence(clock: SampleClock, tb: float, known: tuple[float, np.ndarray] | None) -> np.ndarray:
    """Every sample time of the clock up to at least tb (the logarithmic part, then the uniform one),
    beyond the horizon of what is `known` of it already."""
    horizon = max(tb, 2.0 * known[0]) if known is not None else tb
    if clock.estimate(0.0, horizon) > clock.max_samples:
        horizon = tb
    k_end, t_switch, count = _extent(clock, horizon)
    full = clock.first * _powers(clock.per_decade, k_end + 1)
    full = full[: np.searchsorted(full, horizon, side="right")]
    if count:
        uniform = t_switch + np.arange(1, count + 1, dtype=float) * clock.max_dt
        full = np.concatenate([full, uniform[uniform <= horizon]])
    if len(_SEQUENCES) >= 256:
        _SEQUENCES.clear()
    _SEQUENCES[clock] = (horizon, full)
    return full


def _extent(clock: SampleClock, horizon: float) -> tuple[int, float, int]:
    """How far a clock's sequence runs to cover a horizon: its logarithmic part first * 10^(k/n) for
    k = 0 ... k_end (up to the switch and the horizon), the switch's time, and the count of uniform
    samples t_switch + i max_dt (i = 1 ... count) after it, of which those up to the horizon are its."""
    k_switch, t_switch = clock._switch
    k_end = k_switch
    if horizon < clock.first:
        k_end = 0
    elif math.isfinite(horizon):
        k_end = min(k_end, math.ceil(clock.per_decade * math.log10(horizon / clock.first)) + 1)
    count = int(math.floor((horizon - t_switch) / clock.max_dt)) + 1 if horizon > t_switch and math.isfinite(t_switch) else 0
    return int(k_end), t_switch, count


def times_to_ends(clocks: list[SampleClock], ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`SampleClock.to_end` for many clocks at once (the same bits): one flat array, and the offsets of
    each clock's part. Each end is finite, each first sample positive, and each clock within its sample
    limit (`check`)."""
    ends = np.asarray(ends, dtype=float)
    extents = [_extent(clock, float(end)) for clock, end in zip(clocks, ends)]
    first = np.array([clock.first for clock in clocks])
    k_count = np.array([e[0] + 1 for e in extents], dtype=np.int64)
    t_switch = np.array([e[1] for e in extents])
    u_count = np.array([e[2] for e in extents], dtype=np.int64)
    max_dt = np.array([clock.max_dt for clock in clocks])
    # Every candidate of every clock, logarithmic then uniform, flat; those before their clock's end are kept.
    log_k = ragged_arange(k_count)
    log_owner = np.repeat(np.arange(len(clocks)), k_count)
    powers = np.empty(log_k.size)
    for n in {clock.per_decade for clock in clocks}:  # 10^(k/n) from each per_decade's own table
        mine = np.array([clock.per_decade == n for clock in clocks])[log_owner]
        powers[mine] = _powers(n, int(k_count.max()))[log_k[mine]]
    log_t = first[log_owner] * powers
    u_owner = np.repeat(np.arange(len(clocks)), u_count)
    uniform_t = t_switch[u_owner] + (ragged_arange(u_count) + 1).astype(float) * max_dt[u_owner]
    owner = np.concatenate([log_owner, u_owner])
    t = np.concatenate([log_t, uniform_t])
    keep = t < ends[owner]
    owner, t = owner[keep], t[keep]
    # Stable by clock: within a clock, the logarithmic part precedes the uniform one, each ascending.
    order = np.argsort(owner, kind="stable")
    owner, t = owner[order], t[order]
    inner = np.bincount(owner, minlength=len(clocks))
    offsets = np.concatenate([[0], np.cumsum(inner + 2)])
    out = np.empty(offsets[-1])
    out[offsets[:-1]] = 0.0
    out[offsets[1:] - 1] = ends
    out[np.arange(t.size) + 1 + 2 * owner] = t  # after each earlier clock's two ends and its own start
    return out, offsets

