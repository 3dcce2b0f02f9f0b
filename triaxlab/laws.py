"""Constitutive laws: what the solvers ask of a law, the registry of laws, and the paper's two.

A solver never reads a law's equations or parameters directly: it asks the law
for the stress at a strain and rate, the rate at a stress, their derivatives,
and the law's own limits with their reasons. `model: {law: NAME}` picks a law
registered here (`viscous: false` is another spelling of rate_independent), and
results record which one ran, with its version.

A law describes itself: the material parameters it reads (`parameters`, and the
ones of its own with their units, ranges and defaults, `own_parameters`), the
datasets it adds to a result (`datasets`), the internal state it carries from
stage to stage (`state`), and its physics notes (`regime_note`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum
from typing import Any, ClassVar

import numpy as np

from . import kernels, model, units
from .arrays import constant_rows, one_value
from .model import SQRT3, ModelParameters, ScalarRateLaw, StressPath
from .units import pressure_text


@dataclass(frozen=True)
class Parameter:
    """A material parameter a law reads beyond the paper's: its name (the material field), its dimension
    (a strain is dimensionless and given as `0.1 %`), what it means, the open range it must lie in, and
    the value it takes where a material does not give it (None: the material must)."""

    name: str
    dimension: units.Dimension
    meaning: str
    low: float = 0.0
    high: float = math.inf
    default: float | None = None
    #: how it is shown: "%" for a strain, else the SI unit of its dimension
    shown: str = ""

    def check(self, value: float) -> str | None:
        """Why a value is out of range (a message naming the range), or None where it lies in it."""
        if not (self.low < value < self.high):
            high = "" if math.isinf(self.high) else f" and below {self.text(self.high)}"
            return f"must be above {self.text(self.low)}{high} ({self.meaning}), got {self.text(value)}"
        return None

    def text(self, value: float) -> str:
        if self.shown == "%":
            return f"{value * 100:.4g} %"
        unit = units.SI_UNIT.get(self.dimension, "")
        return f"{value:.6g}" + (f" {unit}" if unit else "")


@dataclass(frozen=True)
class Dataset:
    """A dataset a law adds to a result: its name, unit and meaning."""

    name: str
    unit: str
    meaning: str

#: the stress fraction |r| = I/(I0 + I) at which a stress-controlled state counts as running away
RUNAWAY_R = model.RUNAWAY_R
RUNAWAY_REASON = "runaway: mu reached mu1"
#: below this share of q carried by q^v, a stage is said to be quasi-static (the rate-independent law gives it)
VISCOUS_SHARE_THRESHOLD = 0.01


class StageStatus(StrEnum):
    """How a stage ended. Anything but OK stops the run after the stage (its results are kept)."""

    OK = "ok"  # its own end: a duration or an until condition
    RUNAWAY = "runaway"  # the flow became collisional (mu reached mu1), or flowed backwards
    MODEL_LIMIT = "model_limit"  # the law has no state there (mu_m at mu1, q above M p', a solver failure)
    LIMIT = "limit"  # a bound of the run: the axial strain limit, or a horizon without the stage's condition
    UNREACHABLE = "unreachable"  # its condition cannot be met from where the earlier stages left it


class ConstitutiveLaw:
    """The questions every solver may ask of a law. Arrays broadcast; `par` may be stacked over cases."""

    name: ClassVar[str]
    #: changes whenever the law's results change: it is part of every case id
    version: ClassVar[str] = "1"
    #: one line on what the law is
    summary: ClassVar[str] = ""
    #: whether the strain rate matters: a rate-independent law reaches each state at once
    rate_dependent: ClassVar[bool]
    #: the material parameters the law reads (ModelParameters fields, and the names of its own_parameters)
    parameters: ClassVar[tuple[str, ...]]
    #: the parameters of its own, beyond the paper's (material fields it alone reads)
    own_parameters: ClassVar[tuple[Parameter, ...]] = ()
    #: the datasets it adds to a result, beyond strain, stress, q^s and q^v
    datasets: ClassVar[tuple[Dataset, ...]] = ()
    #: its internal state, carried from stage to stage and stored in the result (a dataset each)
    state: ClassVar[tuple[Dataset, ...]] = ()
    #: q follows from the strain and the rate alone (stress_at_rate), so a strain-controlled stage's q is
    #: known exactly between its samples; False for a law whose stress depends on its history
    memoryless: ClassVar[bool] = True

    def initial_state(self, par: ModelParameters) -> tuple[float, ...]:
        """The internal state at the isotropic start, before any shear."""
        return tuple(0.0 for _ in self.state)

    def stage_solver(self, kind: type) -> Any:
        """The solver of a stage kind under this law: None for the kind's own (solver(cases, stages, states)
        where the kind is batched, solver(ctx, stage, state) where not)."""
        return None

    def derived(self, par: ModelParameters, gamma, rate, p, q, state: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """The result's law datasets at each sample: quasi_static_stress, viscous_stress and `datasets`."""
        qs = self.quasi_static_stress(par, gamma, p)
        return {"quasi_static_stress": qs, "viscous_stress": self.viscous_stress(par, gamma, rate, p, qs)}

    def regime_note(self, max_inertial_ratio: float, max_viscous_share: float) -> str:
        """A stage's physics note, from the largest I/I0 and the largest share of q carried by q^v."""
        return f"q^v up to {max_viscous_share * 100:.3g} % of the stage's largest q"

    def quasi_static_stress(self, par: ModelParameters, gamma, p):
        """q^s: the rate-independent part of q at strain gamma and p'."""
        return model.quasi_static_stress(par, gamma, p)

    def quasi_static_turns(self, par: ModelParameters, p) -> np.ndarray | tuple[float, ...] | None:
        """Where |q^s| turns at p': the |gamma| > 0 at which it changes from rising to falling or back,
        (..., 2) ascending and NaN-padded (a tuple of floats for one float p'); None where the law does
        not know (the first crossing of a q is then looked for on a fine grid)."""
        if type(self).quasi_static_stress is ConstitutiveLaw.quasi_static_stress:  # the model's q^s
            return model.quasi_static_turns(par, p)
        return None

    def quasi_static_stress_and_slope(self, par: ModelParameters, gamma, p):
        """(q^s, d q^s / d gamma at fixed p'), for Newton's method wherever quasi_static_turns is known: the
        model's in closed form; a law with a q^s of its own that gives its turns gets a central difference."""
        if type(self).quasi_static_stress is ConstitutiveLaw.quasi_static_stress:
            return model.quasi_static_stress_and_slope(par, gamma, p)
        h = 1e-7 * (np.abs(gamma) + 1e-9)
        qs = self.quasi_static_stress(par, gamma, p)
        return qs, (self.quasi_static_stress(par, gamma + h, p) - self.quasi_static_stress(par, gamma - h, p)) / (2.0 * h)

    def quasi_static_kernel_constants(self, par: ModelParameters, n: int = 1) -> np.ndarray | None:
        """The constants of the model's q^s a row per case (model.quasi_static_constants), for the compiled Newton
        that finds where creep settles; None where the compiled kernels do not run or the law's q^s is its own."""
        if not kernels.compiled() or type(self).quasi_static_stress is not ConstitutiveLaw.quasi_static_stress:
            return None
        return constant_rows(model.quasi_static_constants(par), (n,))

    def viscous_stress(self, par: ModelParameters, gamma, rate, p, qs=None):
        """q^v: the part of q carried by the strain rate."""
        raise NotImplementedError

    def stress_at_rate(self, par: ModelParameters, path: StressPath, gamma, rate, q_guess=None):
        """q at a strain and strain rate on the path (strain control; p' may follow q)."""
        return model.stress_at_rate(par, path, gamma, rate, q_guess=q_guess)

    def rate_at_stress(self, par: ModelParameters, gamma, q, p):
        """The strain rate at which q is carried at strain gamma (stress control); NaN where none exists."""
        raise NotImplementedError

    def rate_jacobian(self, par: ModelParameters, gamma, q, p):
        """d rate / d gamma at fixed q and p'."""
        raise NotImplementedError

    def scalar(self, par: ModelParameters) -> ScalarRateLaw:
        """rate_at_stress and rate_jacobian for one float state, for the step-by-step integrator."""
        raise NotImplementedError

    def rate_near_rest(self, par: ModelParameters, q, p, gamma0, gamma_eq, direction):
        """Creep's rate at held q and p' against the distance d > 0 from rest, gamma = gamma_eq -
        direction * d: a callable (d, owner) -> rate, per case (owner picks each d's case). A callable
        that keeps full precision next to rest may say so, per case, as its `exact` attribute (the
        quadrature's panels grow wider there); this one, a difference at gamma, does not."""
        if np.size(q) == 1:
            return lambda d, owner: self.rate_at_stress(par, gamma_eq - direction * d, q, p)
        gamma_eq, direction, q, p = (np.asarray(x) for x in (gamma_eq, direction, q, p))
        return lambda d, owner: self.rate_at_stress(model.parameters_at(par, owner), gamma_eq[owner] - direction[owner] * d, q[owner], p[owner])

    def limit_at(self, par: ModelParameters, gamma: float, q: float, p: float) -> tuple[StageStatus, str] | None:
        """Why the law has no state (or no steady one) at this stress, as (status, reason); None where it has."""
        raise NotImplementedError

    def stress_ratio_limit(self, par: ModelParameters) -> float:
        """The largest q/p' the law carries at all (beyond it, no state exists)."""
        raise NotImplementedError

    def limited(self, par: ModelParameters, gamma: np.ndarray, q: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Where limit_at may find a limit, for many states at once (limit_at then says which, and why)."""
        raise NotImplementedError

    def failure_at(self, par: ModelParameters, gamma: float, q: float, p: float) -> tuple[StageStatus, str] | None:
        """Why an integration that stopped here failed, where the law knows (its limits near this state)."""
        return None


class UnifiedLaw(ConstitutiveLaw):
    """The paper's law: q = q^s (Oztoprak-Bolton) + q^v (mu(I) rheology through the inertial number)."""

    name = "unified"
    summary = "the paper's law: q = q^s (Oztoprak-Bolton) + q^v (mu(I) rheology through the inertial number)"
    rate_dependent = True
    parameters = ("void_ratio", "d50", "particle_density", "M", "A0", "gamma_r1", "gamma_r2", "m0", "m1", "p_ref", "mu1", "I0")
    datasets = (Dataset("inertial_number", "1", "inertial number I"),)

    def derived(self, par, gamma, rate, p, q, state):
        return super().derived(par, gamma, rate, p, q, state) | {"inertial_number": model.inertial_number(par, rate, p)}

    def regime_note(self, max_inertial_ratio, max_viscous_share):
        text = f"I/I0 up to {max_inertial_ratio:.3g}, q^v up to {max_viscous_share * 100:.3g} % of the stage's largest q"
        if max_viscous_share < VISCOUS_SHARE_THRESHOLD:
            text += (
                f"; the viscous part stays under {VISCOUS_SHARE_THRESHOLD * 100:g} % of q, so the rate-independent model "
                "(model: {law: rate_independent}) gives this stage to within that"
            )
        elif max_inertial_ratio > 1:
            text += "; viscous (I > I0)"
        return text

    def viscous_stress(self, par, gamma, rate, p, qs=None):
        return model.viscous_stress(par, gamma, rate, p, qs)

    def rate_at_stress(self, par, gamma, q, p):
        return model.rate_from_stress(par, gamma, q, p)

    def rate_jacobian(self, par, gamma, q, p):
        return model.rate_jacobian(par, gamma, q, p)

    def scalar(self, par):
        return ScalarRateLaw(par)

    def rate_near_rest(self, par, q, p, gamma0, gamma_eq, direction):
        return model.RestDistanceRate(par, q, p, gamma0, gamma_eq, direction)

    def limit_at(self, par, gamma, q, p):
        r, qs = model.stress_fraction(par, gamma, q, p)
        if SQRT3 * par.mu1 * p <= abs(qs) and q != qs:
            return (
                StageStatus.MODEL_LIMIT,
                f"model limit: mu_m = {abs(qs) / (SQRT3 * p):.4g} is at or above mu1 = {par.mu1:.4g}; "
                "the rate inverse has no physical solution under stress control",
            )
        if abs(r) >= RUNAWAY_R:
            return StageStatus.RUNAWAY, self.runaway_reason(par, q, qs, p)
        return None

    def stress_ratio_limit(self, par):
        return SQRT3 * par.mu1  # mu = mu1: the collisional limit

    def limited(self, par, gamma, q, p):
        if np.size(q) == 1 and not par.varying:  # one state, in floats (numpy's cost per call is most of it)
            g, qf, pf = (one_value(x) for x in (gamma, q, p))
            qs = float(model.quasi_static_stress(par, g, pf))
            capacity = SQRT3 * par.mu1 * pf - abs(qs)
            if capacity == 0.0:  # as for arrays: r is infinite (flagged) unless q = q^s (r is NaN)
                return np.array([qf != qs])
            r = (qf - qs) / capacity
            return np.array([(SQRT3 * par.mu1 * pf <= abs(qs) * (1 + 1e-12) and qf != qs) or abs(r) >= RUNAWAY_R * (1 - 1e-12)])
        with np.errstate(divide="ignore", invalid="ignore"):  # no capacity left: r is inf, and flagged
            r, qs = model.stress_fraction(par, gamma, q, p)
        # A margin of rounding either way: limit_at decides each flagged state alone.
        return ((SQRT3 * par.mu1 * p <= np.abs(qs) * (1 + 1e-12)) & (q != qs)) | (np.abs(r) >= RUNAWAY_R * (1 - 1e-12))

    def failure_at(self, par, gamma, q, p):
        # Steps fail where trial stages leave the law's domain: next to mu1 that is the runaway,
        # next to mu_m = mu1 (mu1 < mu_s) it is the end of the law's validity.
        r, qs = model.stress_fraction(par, gamma, q, p)
        mu_m = abs(qs) / (SQRT3 * p)
        if abs(r) > 0.99 and SQRT3 * par.mu1 * p > abs(qs):
            return StageStatus.RUNAWAY, self.runaway_reason(par, q, qs, p)
        if mu_m > par.mu1 * (1 - 1e-3):
            return (
                StageStatus.MODEL_LIMIT,
                f"model limit: mu_m = {mu_m:.4g} is at or above mu1 = {par.mu1:.4g} (below mu_s = {par.mu_s:.4g}) "
                f"at q = {pressure_text(q)}; the rate inverse has no physical solution under stress control",
            )
        return None

    def runaway_reason(self, par: ModelParameters, q: float, qs: float, p: float) -> str:
        """Why a stress-controlled state ran away: forward flow at mu1, or backward flow on unloading."""
        if abs(q) < abs(qs) and (q - qs) * qs < 0 and SQRT3 * par.mu1 * p > abs(qs):
            # Unloading: the viscous part would have to carry q^s - q backwards. (With mu_m past mu1 the viscous
            # stress opposes the rate, so q below q^s is forward flow: that is not a backward runaway.)
            return (
                f"runaway: backward flow at q = {pressure_text(q)}: q^s - q = {pressure_text(qs - q)} reaches the viscous "
                f"capacity sqrt(3) p' (mu1 - mu_m) = {pressure_text(SQRT3 * par.mu1 * p - abs(qs))}"
            )
        mu = q / (SQRT3 * p)
        return f"{RUNAWAY_REASON} at q = {pressure_text(q)} (mu = {abs(mu):.4g}, mu1 = {par.mu1:.4g})"


class RateIndependentLaw(ConstitutiveLaw):
    """The quasi-static part alone: q = q^s, reached at once whatever the rate (the law of `viscous: false`)."""

    name = "rate_independent"
    summary = "the quasi-static part alone: q = q^s, reached at once whatever the rate"
    rate_dependent = False

    def regime_note(self, max_inertial_ratio, max_viscous_share):
        return "rate-independent law: q = q^s at every rate"
    parameters = ("void_ratio", "M", "A0", "gamma_r1", "gamma_r2", "m0", "m1", "p_ref")

    def viscous_stress(self, par, gamma, rate, p, qs=None):
        return 0.0 * rate

    def limit_at(self, par, gamma, q, p):
        if par.cap_quasi_static and abs(q) > par.M * p:
            return StageStatus.MODEL_LIMIT, f"model limit: q = {pressure_text(q)} exceeds the quasi-static capacity M p' = {pressure_text(par.M * p)}"
        return None

    def stress_ratio_limit(self, par):
        return par.M if par.cap_quasi_static else math.inf

    def limited(self, par, gamma, q, p):
        return (np.abs(q) > par.M * p * (1 - 1e-12)) if par.cap_quasi_static else np.zeros(np.shape(q), dtype=bool)

    def _no_rate(self):
        raise TypeError("the rate-independent law reaches each state at once: it has no strain rate at a stress")

    def rate_at_stress(self, par, gamma, q, p):
        self._no_rate()

    def rate_jacobian(self, par, gamma, q, p):
        self._no_rate()

    def scalar(self, par):
        self._no_rate()


#: the laws a protocol can name (model.law), by name
LAWS: dict[str, ConstitutiveLaw] = {}


def register_law(law):
    """Registers a law (a ConstitutiveLaw subclass, or an instance of one) under its name; usable as a
    class decorator. A name already taken by another law is refused: two laws must never share a case id."""
    instance = law() if isinstance(law, type) else law
    if not isinstance(instance, ConstitutiveLaw):
        raise TypeError(f"a law is a ConstitutiveLaw, got {type(instance).__name__}")
    name = getattr(type(instance), "name", None)
    if not isinstance(name, str) or not name.isidentifier():
        raise TypeError(f"{type(instance).__name__} needs a name (an identifier) to be registered")
    known = LAWS.get(name)
    if known is not None and type(known) is not type(instance) and type(known).__qualname__ != type(instance).__qualname__:
        raise ValueError(f"a law named {name!r} is registered already ({type(known).__qualname__})")
    for p in instance.own_parameters:
        _check_own_parameter(instance, p)
    LAWS[name] = instance
    return law


def _check_own_parameter(law: ConstitutiveLaw, parameter: Parameter) -> None:
    # (A name the paper's material fields already take is refused where materials are read: materials.py.)
    for other in LAWS.values():
        for q in other.own_parameters:
            if q.name == parameter.name and q != parameter and other.name != law.name:
                raise ValueError(f"law {law.name}: parameter {parameter.name!r} is law {other.name}'s, with another meaning")


def own_parameters() -> dict[str, Parameter]:
    """Every registered law's own parameters, by name (the material fields beyond the paper's)."""
    return {p.name: p for law in LAWS.values() for p in law.own_parameters}


def law_of(viscous: bool) -> ConstitutiveLaw:
    """The law the `viscous` switch stands for (its older spelling)."""
    return LAWS["unified"] if viscous else LAWS["rate_independent"]


register_law(UnifiedLaw)
register_law(RateIndependentLaw)
