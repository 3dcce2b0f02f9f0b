"""What every stage solver receives and returns."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..units import pressure_text
from ..laws import ConstitutiveLaw, StageStatus, law_of
from ..kinematics import GAMMA_PER_AXIAL, StressPath
from ..parameters import ModelParameters, parameters_at, stack_parameters
from ..settings import OutputSettings, SolverSettings
from ..stages import Stage, each, stage_error  # noqa: F401  (solvers take them from here)

#: Axial strain beyond which a stage stops: far outside what a triaxial specimen can take.
AXIAL_STRAIN_LIMIT = 1.0


@dataclass(frozen=True)
class Context:
    par: ModelParameters
    path: StressPath
    solver: SolverSettings
    output: OutputSettings
    file: str | None = None
    law: ConstitutiveLaw = None  # type: ignore[assignment]  # the protocol's; the viscous switch's where not given

    def __post_init__(self):
        if self.law is None:
            object.__setattr__(self, "law", law_of(self.par.viscous))


class Cases:
    """Cases solved together, one stage at a time: their contexts, and their parameters stacked
    so that one call evaluates the model at every case's samples (`owner` says whose each is)."""

    def __init__(self, ctxs: list[Context]):
        self.ctxs = list(ctxs)
        self.par = stack_parameters([c.par for c in self.ctxs])
        self.kind = self.ctxs[0].path.kind
        self.law = self.ctxs[0].law  # cases solved together share their law
        self.confining = np.array([c.path.confining for c in self.ctxs], dtype=float)

    def __len__(self) -> int:
        return len(self.ctxs)

    def par_at(self, owner: np.ndarray) -> ModelParameters:
        return parameters_at(self.par, owner)

    def path_at(self, owner: np.ndarray) -> StressPath:
        return StressPath(self.kind, self.confining[owner])

    def q_at(self, owner: np.ndarray, gamma: np.ndarray, rate, q_guess=None) -> np.ndarray:
        """q under strain control at each sample (its case's parameters)."""
        gamma = np.asarray(gamma, dtype=float)
        if gamma.size <= CHUNK:
            return self.law.stress_at_rate(self.par_at(owner), self.path_at(owner), gamma, rate, q_guess=q_guess)
        rate = np.broadcast_to(np.asarray(rate, dtype=float), gamma.shape)
        out = np.empty(gamma.shape)
        for sl in chunks(gamma.size):
            guess = None if q_guess is None else q_guess[sl]
            out[sl] = self.law.stress_at_rate(self.par_at(owner[sl]), self.path_at(owner[sl]), gamma[sl], rate[sl], q_guess=guess)
        return out


#: samples evaluated at once: small enough for the temporaries to stay in the cache, large enough to amortise each call
CHUNK = 32768


def chunks(n: int, size: int = CHUNK) -> list[slice]:
    """Slices covering range(n) in pieces of `size`."""
    return [slice(k, min(k + size, n)) for k in range(0, n, size)]


def ragged(parts: list[np.ndarray], labels=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-case arrays as one flat array, the label of each element's part (its index, or labels[index])
    and the offsets of each part. One part costs no label array (a broadcast view)."""
    sizes = np.array([p.size for p in parts], dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(sizes)])
    labels = np.arange(len(parts)) if labels is None else np.asarray(labels)
    if len(parts) == 1:
        return parts[0], np.broadcast_to(labels[:1], parts[0].shape), offsets
    flat = np.concatenate(parts) if parts else np.zeros(0)
    return flat, np.repeat(labels, sizes), offsets


def spread(values, sizes) -> np.ndarray:
    """values[i] repeated sizes[i] times, end to end (a per-part value over a ragged array's elements)."""
    return np.repeat(np.asarray(values, dtype=float), np.asarray(sizes, dtype=np.int64))


@dataclass(frozen=True)
class State:
    """What carries over from stage to stage."""

    t: float = 0.0
    gamma: float = 0.0
    q: float = 0.0
    rate: float = 0.0  # shear strain rate at the end of the last stage
    confining: float | None = None  # sigma3 (or p'), where a consolidation has not yet brought it to the path's
    law_state: tuple[float, ...] = ()  # the law's internal state (law.state), where it has one


@dataclass
class StageOutput:
    t: np.ndarray  # since the stage start; t[0] = 0 is the stage's first sample
    gamma: np.ndarray
    q: np.ndarray
    rate: np.ndarray
    reason: str
    status: StageStatus = StageStatus.OK
    notes: list[str] = field(default_factory=list)
    stats: dict[str, float] = field(default_factory=dict)
    confining: np.ndarray | None = None  # the confining pressure per sample, where it changes (consolidation)
    #: the law's internal state per sample, by name, where the stage changes it (else it carries over)
    law_state: dict[str, np.ndarray] | None = None

    @property
    def end(self) -> tuple[float, float, float, float]:
        return float(self.t[-1]), float(self.gamma[-1]), float(self.q[-1]), float(self.rate[-1])


def condition(stage: Stage, kind: str) -> float | None:
    """The value of the stage's `kind` condition, or None."""
    c = stage.condition(kind)
    return None if c is None else c.value


def time_limit(stage: Stage) -> float:
    """The stage's hard cap: the shorter of duration and until.time."""
    limits = [v for v in (stage.duration, condition(stage, "time")) if v is not None]
    return min(limits) if limits else math.inf


def time_reason(stage: Stage, t_end: float) -> str:
    if stage.duration is not None and t_end >= stage.duration:
        return "duration"
    return "until: time"


def axial(gamma):
    return gamma / GAMMA_PER_AXIAL


def gamma_of_axial(eps):
    return eps * GAMMA_PER_AXIAL


def fmt_strain(gamma: float) -> str:
    return f"{axial(gamma) * 100:.4g} %"


fmt_stress = pressure_text


def creep_ends(stage: Stage, t_cap: float, gamma0: float, gamma_eq: float, time_of_strain, time_rate_falls_to) -> list[tuple[float, str]]:
    """The ways a creep stage solved by quadrature can end, as (time, reason): its time cap, a strain it
    reaches before settling, and the time its rate falls to strain_rate_below."""
    ends = []
    if math.isfinite(t_cap):
        ends.append((t_cap, time_reason(stage, t_cap)))
    eps_target = condition(stage, "axial_strain")
    if eps_target is not None:
        g_t = gamma_of_axial(eps_target)
        if (g_t - gamma0) * (gamma_eq - g_t) > 0:
            ends.append((time_of_strain(g_t), "until: axial_strain"))
    below = condition(stage, "strain_rate_below")
    if below is not None:
        ends.append((time_rate_falls_to(below), "until: strain_rate_below"))
    return ends
