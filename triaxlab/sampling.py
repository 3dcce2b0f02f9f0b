"""Output sample times within a stage: logarithmic after the stage starts, then uniform.

Fast transients after a load step are resolved by the logarithmic part, long holds by
the uniform part, whose spacing is the stage's largest allowed interval.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class SampleClock:
    first: float  # first sample after the stage start, s
    per_decade: int  # logarithmic samples per decade of time
    max_dt: float = math.inf  # largest spacing, s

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
