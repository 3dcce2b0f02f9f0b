"""Output sample times within a stage: logarithmic after the stage starts, then uniform.

Fast transients after a load step are resolved by the logarithmic part, long holds by
the uniform part, whose spacing is the stage's largest allowed interval.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


#: samples one stage may produce unless the protocol raises it (limits: {samples: N}); 2 million samples are 200 MB of result
DEFAULT_MAX_SAMPLES = 2_000_000


class SampleLimit(ValueError):
    """More samples asked for than the protocol's limit allows."""


@dataclass(frozen=True)
class SampleClock:
    first: float  # first sample after the stage start, s
    per_decade: int  # logarithmic samples per decade of time
    max_dt: float = math.inf  # largest spacing, s
    max_samples: int = DEFAULT_MAX_SAMPLES

    def check(self, ta: float, tb: float) -> None:
        """Refuse, before any work, a span that would need more samples than the limit."""
        if math.isfinite(tb) and self.estimate(ta, tb) > self.max_samples:
            raise SampleLimit(f"{self.estimate(ta, tb):.3g} samples")

    def estimate(self, ta: float, tb: float) -> float:
        """How many samples between() would return for (ta, tb], without making them."""
        if tb <= ta:
            return 0.0
        _, t_switch = self._switch
        log_part = self.per_decade * max(0.0, math.log10(max(min(tb, t_switch), self.first) / self.first)) + 1
        uniform = (tb - max(ta, t_switch)) / self.max_dt if math.isfinite(t_switch) and tb > t_switch else 0.0
        return log_part + uniform

    @property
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

    def between(self, ta: float, tb: float) -> list[float]:
        """Sample times in (ta, tb], measured from the stage start."""
        if tb <= ta:
            return []
        n = self.estimate(ta, tb)
        if n > self.max_samples:
            raise SampleLimit(f"{n:.3g} samples")
        k_switch, t_switch = self._switch
        out: list[float] = []
        n = self.per_decade
        if ta < t_switch:
            lo = ta if ta > 0 else self.first * 0.5
            k0 = max(0, math.floor(n * math.log10(lo / self.first)))
            k = k0
            while k <= k_switch:
                t = self.first * 10.0 ** (k / n)
                if t > tb:
                    break
                if t > ta:
                    out.append(t)
                k += 1
        if tb > t_switch and math.isfinite(t_switch):
            j0 = max(1, math.floor((ta - t_switch) / self.max_dt))
            j = j0
            while True:
                t = t_switch + j * self.max_dt
                if t > tb:
                    break
                if t > ta:
                    out.append(t)
                j += 1
        return out
