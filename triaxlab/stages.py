"""The stage kinds of a protocol, one class each, and the conditions that end them.

A stage kind owns its schema (the keys it takes and what each means), the
conditions that can end it (and why the others never can), what it prescribes
(a strain path, a stress path, a hold, a pressure), which solver runs it, and the
warnings its values deserve. Compositions (`repeat`, `cyclic`) expand to
ordinary stages. A new kind is one class registered here, plus its solver.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, ClassVar, Iterator

from . import units
from .errors import InputError, format_path
from .model import GAMMA_PER_AXIAL
from .schema import RANGES, Checker, describe_value
from .suggest import did_you_mean


# --- terminations ------------------------------------------------------------------


@dataclass(frozen=True)
class Termination:
    """One way a stage can end (`until: {name: value}`): the quantity it watches and how.

    `watches` is the quantity the event is a function of: shear_strain, q, p, time or
    strain_rate (its magnitude). `direction` is the sign the event crosses zero with:
    +1 rising, -1 falling, 0 either (a target approached from either side).
    """

    name: str
    dimension: units.Dimension
    watches: str
    direction: int = 0
    positive: bool = False  # the value given must be positive

    def target(self, value: float) -> float:
        """The condition's value in the watched quantity's own terms (SI; an axial strain as shear strain)."""
        return value * GAMMA_PER_AXIAL if self.name == "axial_strain" else value

    def event(self, value: float, watched):
        """Signed distance of the watched quantity from the condition: zero where it is met."""
        if self.watches == "strain_rate":
            return abs(watched) - value
        return watched - self.target(value)


TERMINATIONS: dict[str, Termination] = {
    t.name: t
    for t in (
        Termination("axial_strain", units.DIMENSIONLESS, "shear_strain"),
        Termination("q", units.PRESSURE, "q"),
        Termination("p", units.PRESSURE, "p"),
        Termination("time", units.TIME, "time", +1, positive=True),
        Termination("strain_rate_below", units.RATE, "strain_rate", -1, positive=True),
        Termination("strain_rate_above", units.RATE, "strain_rate", +1, positive=True),
    )
}


@dataclass(frozen=True)
class Condition:
    """An until-condition of one stage: a termination and its value (SI)."""

    kind: str
    value: float  # SI

    @property
    def termination(self) -> Termination:
        return TERMINATIONS[self.kind]

    @property
    def reason(self) -> str:
        """How a stage ended by this condition is reported."""
        return f"until: {self.kind}"

    @property
    def direction(self) -> int:
        return self.termination.direction

    def event(self, watched):
        """The event function: zero where the watched quantity meets the condition."""
        return self.termination.event(self.value, watched)

    def met_at(self, watched: float) -> bool:
        """True where the condition already holds (a rate threshold passed, a strain target reached)."""
        e = self.event(watched)
        direction = self.termination.direction
        if direction == 0:
            return reached(watched, self.termination.target(self.value))
        return direction * e >= 0


#: a value this close to its target, relative to it, has reached it: a stage that ended on the target
#: leaves it there to within the rounding of locating the end, on either side
REACHED_RTOL = 1e-10


def reached(value, target, scale=None):
    """Where a value sits on its target: within REACHED_RTOL of it, relative to the target or to `scale`
    where given (a stress's scale where its target may be 0); floats or arrays."""
    return abs(value - target) <= REACHED_RTOL * (abs(target) if scale is None else scale)


def stress_reached(q, target: float, confining: float):
    """Where q (or p', as q) sits on its target: relative to the larger of the target and the confining
    pressure, as a target of q = 0 needs a scale of its own."""
    return reached(q, target, max(abs(target), confining))


# --- the stage record --------------------------------------------------------------


@dataclass(frozen=True)
class Stage:
    """One stage, validated and in SI, as every solver receives it."""

    kind: str
    label: str  # where it came from, e.g. "stages[3]" or "stages[4].repeat.stages[0] (2/3)"
    name: str = ""  # the user's own label for the stage, if given
    rate: float | None = None  # axial strain rate (1/s) or stress rate (Pa/s)
    q: float | None = None  # creep: absolute target; consolidate: the pressure reached
    dq: float | None = None  # creep: step from the current q
    duration: float | None = None
    until: tuple[Condition, ...] = ()
    line: int | None = None
    #: fields of this stage set from the command line: (path inside the stage, the option)
    origins: tuple[tuple[tuple, str], ...] = ()
    cycle: int = 0  # the cycle of a cyclic stage this stage is a leg of (1, 2, ...); 0 outside cycles

    @property
    def spec(self) -> "type[StageKind]":
        """The stage kind's class."""
        return KINDS[self.kind]

    def origin_of(self, key: tuple) -> str | None:
        for path, origin in self.origins:
            if key[: len(path)] == path:
                return origin
        return None

    def condition(self, kind: str) -> Condition | None:
        for c in self.until:  # a loop, not next() over a generator: every solver asks this of every case
            if c.kind == kind:
                return c
        return None


def each(solve, *args):
    """One case's part of a solver of many: its error is its own result, and the other cases go on."""
    try:
        return solve(*args)
    except Exception as exc:
        return exc


def stage_error(ctx, stage: Stage, message: str, key: tuple = ()) -> InputError:
    """An input error found once the stage's starting state is known (a condition that can never be met);
    `ctx` is the case's solve.common.Context (its file)."""
    label = stage.label + (("." + format_path(key)) if key else "")
    origin = stage.origin_of(key)
    if origin is not None:
        return InputError(message, file=origin, path=(label,))
    return InputError(message, file=ctx.file, line=stage.line, path=(label,))


# --- stage kinds ----------------------------------------------------------------


class StageKind:
    """A kind of stage: its schema, its conditions, what it prescribes and its solver."""

    name: ClassVar[str]
    #: the keys its body takes, besides label
    keys: ClassVar[tuple[str, ...]] = ()
    #: the conditions that can end it; the others never change during it (why_never says why)
    conditions: ClassVar[tuple[str, ...]] = ()
    why_never: ClassVar[str] = ""
    #: what it prescribes: "strain path", "stress path", "hold" or "pressure"
    prescribes: ClassVar[str] = ""
    #: the strain is prescribed (q follows), or q is (the strain follows)
    strain_controlled: ClassVar[bool] = False
    stress_controlled: ClassVar[bool] = False
    #: it needs `until` or `duration` to end (a consolidation ends by itself)
    needs_end: ClassVar[bool] = True
    #: its solver takes many cases at once (solver(cases, stages, states)); else one (solver(ctx, stage, state))
    batched: ClassVar[bool] = False
    example: ClassVar[str] = ""  # a label's example, for the error message

    #: the function that solves it, registered by its module with @solves(kind) (the sequencer imports
    #: solve/kinds.py, which imports the package's solver modules: `triaxlab --help` imports no numpy)
    solved_by: ClassVar[Callable | None] = None

    @classmethod
    def solver(cls) -> Callable:
        """The function that solves this kind."""
        if issubclass(cls, Composition):
            raise TypeError(f"{cls.name} expands to other stages and is never solved itself")
        if cls.__dict__.get("solved_by") is None:
            raise TypeError(f"no solver is registered for {cls.name} stages; register one with @solves({cls.__name__})")
        return cls.solved_by

    @classmethod
    def solve(cls, cases, stages: list[Stage], states: list) -> list:
        """This stage for many cases (solve.common.Cases), each from its state: one output or error per case.

        A batched kind's solver takes them all at once; any other is called case by case,
        each case's error its own result.
        """
        try:
            own = cases.law.stage_solver(cls)  # a law may solve a kind its own way (one case at a time)
        except TypeError as exc:
            return [stage_error(ctx, stage, f"{exc}; use another law for this protocol") for ctx, stage in zip(cases.ctxs, stages)]
        if own is not None:
            return [each(own, ctx, stage, state) for ctx, stage, state in zip(cases.ctxs, stages, states)]
        solve = cls.solver()
        if cls.batched:
            return solve(cases, stages, states)
        return [each(solve, ctx, stage, state) for ctx, stage, state in zip(cases.ctxs, stages, states)]

    @classmethod
    def count(cls, body: Any) -> int:
        """Stages this entry expands to, before anything is validated."""
        return 1

    @classmethod
    def expand(cls, check: Checker, body: Any, where: tuple, tag: str) -> Iterator[Stage]:
        """The validated stages of one protocol entry `{name: body}` found at `where`."""
        body = check.mapping(body, where, f"the {cls.name} stage's settings")
        check.keys(body, cls.keys + ("label",), where)
        fields = cls.fields(check, body, where)
        name = check.label(body, where, cls.example)
        if name:
            fields["name"] = name
        if "duration" in body:
            fields["duration"] = check.quantity(body["duration"], units.TIME, where + ("duration",), positive=True)
            check.in_range("duration", fields["duration"], body["duration"], where + ("duration",))
        until = _until(check, cls, body["until"], where + ("until",)) if "until" in body else ()
        if not until and "duration" not in body and cls.needs_end:
            raise check.error("a stage needs 'until' or 'duration' (or both) to know when it ends", where)
        yield Stage(
            kind=cls.name, label=format_path(where[:-1]) + tag, until=until, line=check.doc.line_of(where), origins=check.origins(where), **fields
        )

    @classmethod
    def fields(cls, check: Checker, body: dict, where: tuple) -> dict[str, Any]:
        """The kind's own fields of Stage, from its body."""
        return {}

    @classmethod
    def implausible(cls, stage: Stage) -> list[str]:
        """Warnings for legal values that are most likely a unit slip."""
        out = []
        for c in stage.until:
            if c.kind == "axial_strain" and abs(c.value) > STRAIN_TARGET_PLAUSIBLE:
                out.append(f"{stage.label}: an axial strain target of {c.value * 100:.4g} % is beyond what a specimen takes (50 %); check its unit")
            if c.kind in ("q", "p") and c.value != 0 and not _plausible_pressure(c.value):
                out.append(f"{stage.label}: the {c.kind} target {c.value:g} Pa lies outside 1 Pa to 100 MPa; check its unit")
        for value, what in ((stage.q, "q"), (stage.dq, "dq")):
            if value is not None and value != 0 and not _plausible_pressure(value):
                out.append(f"{stage.label}: {what} = {value:g} Pa lies outside 1 Pa to 100 MPa; check its unit")
        return out


#: every stage kind, by the key that names it in a protocol
KINDS: dict[str, type[StageKind]] = {}


def stage_kind(cls: type[StageKind]) -> type[StageKind]:
    """Registers a stage kind under its name."""
    KINDS[cls.name] = cls
    return cls


def solves(kind: type[StageKind]) -> Callable[[Callable], Callable]:
    """Registers the decorated function as the solver of a stage kind (solver(cases, stages, states) where the
    kind is batched, else solver(ctx, stage, state))."""

    def register(function: Callable) -> Callable:
        kind.solved_by = staticmethod(function)
        return function

    return register


#: beyond these, a value is legal but most likely a unit slip: a warning, not an error
PRESSURE_PLAUSIBLE = (1.0, 100e6)  # Pa
STRAIN_TARGET_PLAUSIBLE = 0.5
STRAIN_RATE_PLAUSIBLE = 1.0  # 1/s


def _plausible_pressure(value: float) -> bool:
    return PRESSURE_PLAUSIBLE[0] <= abs(value) <= PRESSURE_PLAUSIBLE[1]


def axial_strain_rate(check: Checker, kind: str, value: Any, where: tuple) -> float:
    """An axial strain rate (1/s) from a strain rate (%/min) or a displacement rate (mm/min, as a load frame is
    set: the axial strain rate is v / H0, which needs the specimen's height)."""
    if _is_velocity(value):
        if check.specimen_height is None:
            raise check.error("a rate in mm/min needs the specimen's height: add specimen: {height: 100 mm, diameter: 50 mm}", where)
        rate = check.quantity(value, units.VELOCITY, where, nonzero=True) / check.specimen_height
    else:
        rate = check.quantity(value, units.RATE, where, nonzero=True)
    check.in_range(kind, rate, value, where)
    return rate


def _rate(check: Checker, kind: str, body: dict, where: tuple, dim: units.Dimension, example: str) -> float:
    if "rate" not in body:
        raise check.error(f"missing required key 'rate' (for example rate: {example})", where)
    if dim == units.RATE:
        return axial_strain_rate(check, kind, body["rate"], where + ("rate",))  # %/min, or mm/min with a specimen
    rate = check.quantity(body["rate"], dim, where + ("rate",), nonzero=True)
    check.in_range(kind, rate, body["rate"], where + ("rate",))
    return rate


@stage_kind
class Consolidate(StageKind):
    """Isotropic consolidation to a new pressure before shear (instant unless given a duration)."""

    name = "consolidate"
    keys = ("to", "duration")
    prescribes = "pressure"
    needs_end = False

    @classmethod
    def fields(cls, check, body, where):
        if "to" not in body:
            raise check.error("missing required key 'to' (the pressure to consolidate to, e.g. to: 100 kPa)", where)
        q = check.quantity(body["to"], units.PRESSURE, where + ("to",), positive=True)
        check.in_range("confining", q, body["to"], where + ("to",))
        return {"q": q, "duration": 0.0}


@stage_kind
class StrainRate(StageKind):
    """Shear at a constant axial strain rate (or a displacement rate, with the specimen's height)."""

    name = "strain_rate"
    keys = ("rate", "until", "duration")
    conditions = ("axial_strain", "q", "p", "time")
    why_never = "the strain rate is held constant in a strain_rate stage"
    prescribes = "strain path"
    strain_controlled = True
    batched = True

    @classmethod
    def fields(cls, check, body, where):
        return {"rate": _rate(check, cls.name, body, where, units.RATE, "0.0625 %/min")}

    @classmethod
    def implausible(cls, stage):
        out = super().implausible(stage)
        if stage.rate is not None and abs(stage.rate) > STRAIN_RATE_PLAUSIBLE:
            out.append(f"{stage.label}: a strain rate of {stage.rate:g} 1/s is faster than any triaxial test (1 1/s); check its unit")
        return out


@stage_kind
class Creep(StageKind):
    """A held q (absolute, a step from the current q, or the current one) for a while."""

    name = "creep"
    keys = ("q", "dq", "hold", "until", "duration")
    conditions = ("axial_strain", "time", "strain_rate_below", "strain_rate_above")
    why_never = "q (and so p') is held constant in a creep stage"
    prescribes = "hold"
    stress_controlled = True
    batched = True
    example = "creep at 80 %"

    @classmethod
    def fields(cls, check, body, where):
        given = [k for k in ("q", "dq", "hold") if k in body]
        if len(given) > 1:
            raise check.error(
                f"a creep stage takes one of 'q' (the held stress), 'dq' (a step from the current q) or 'hold: current'; "
                f"got {' and '.join(given)}",
                where,
            )
        if "hold" in body and body["hold"] != "current":
            raise check.error(f"hold takes one value, 'current' (hold the q the stage starts at), got {body['hold']!r}", where + ("hold",))
        if "q" in body:
            q = check.quantity(body["q"], units.PRESSURE, where + ("q",))
            check.in_range("q", q, body["q"], where + ("q",))
            return {"q": q}
        if "dq" in body:
            dq = check.quantity(body["dq"], units.PRESSURE, where + ("dq",))
            check.in_range("dq", dq, body["dq"], where + ("dq",))
            return {"dq": dq}
        return {"dq": 0.0}  # hold: current, or a bare creep: the current q


@stage_kind
class StressRate(StageKind):
    """q ramped at a constant rate (load control)."""

    name = "stress_rate"
    keys = ("rate", "until", "duration")
    conditions = ("axial_strain", "q", "p", "time", "strain_rate_below", "strain_rate_above")
    prescribes = "stress path"
    stress_controlled = True

    @classmethod
    def fields(cls, check, body, where):
        return {"rate": _rate(check, cls.name, body, where, units.PRESSURE_RATE, "2 kPa/min")}


@stage_kind
class Relaxation(StageKind):
    """The strain held: q relaxes after an instant drop of its viscous part."""

    name = "relaxation"
    keys = ("until", "duration")
    conditions = ("time",)
    why_never = "q and the strain rate do not change after the instant drop of a relaxation stage"
    prescribes = "strain path"
    strain_controlled = True
    batched = True


class Composition(StageKind):
    """An entry that expands to ordinary stages (it has no solver of its own)."""


@stage_kind
class Repeat(Composition):
    """`times` copies of a list of stages."""

    name = "repeat"

    @classmethod
    def count(cls, body):
        if not isinstance(body, dict):
            return 1
        times = body.get("times")
        times = times if isinstance(times, int) and not isinstance(times, bool) and times > 0 else 1
        return times * count_stages(body.get("stages"))

    @classmethod
    def expand(cls, check, body, where, tag):
        body = check.mapping(body, where, "times and stages")
        check.keys(body, ("times", "stages"), where, required=("times", "stages"))
        times = check.whole(body["times"], where + ("times",), "times")
        inner = list(expand_stages(check, body["stages"], where + ("stages",), tag))  # validate once
        if not inner:
            raise check.error("a repeat needs at least one stage", where + ("stages",))
        for n in range(times):
            yield from expand_stages(check, body["stages"], where + ("stages",), f"{tag} ({n + 1}/{times})")


@stage_kind
class Cyclic(Composition):
    """N cycles between two limits, as two legs a cycle (each an ordinary stage, numbered by its cycle).

    Strain-controlled (`rate`) between two axial strains or two q values, stress-controlled
    (`stress_rate`) between two q values, or held steps (`hold`: creep at each q for that long).
    Each cycle goes to the upper limit first, then back to the lower one.
    """

    name = "cyclic"
    #: how a cyclic stage is driven: the key that gives it, and the stage kind of its legs
    DRIVES: ClassVar[dict[str, str]] = {"rate": "strain_rate", "stress_rate": "stress_rate", "hold": "creep"}
    #: the limits it turns at, for each kind of leg
    LIMITS: ClassVar[dict[str, tuple[str, ...]]] = {"strain_rate": ("axial_strain", "q"), "stress_rate": ("q",), "creep": ("q",)}

    @classmethod
    def count(cls, body):
        cycles = body.get("cycles") if isinstance(body, dict) else None
        return 2 * (cycles if isinstance(cycles, int) and not isinstance(cycles, bool) and cycles > 0 else 1)

    @classmethod
    def expand(cls, check, body, where, tag):
        body = check.mapping(body, where, "the cyclic stage's settings")
        check.keys(body, ("cycles", "between", "label") + tuple(cls.DRIVES), where, required=("cycles", "between"))
        cycles = check.whole(body["cycles"], where + ("cycles",), "cycles")
        drives = [k for k in cls.DRIVES if k in body]
        if len(drives) != 1:
            raise check.error(
                "a cyclic stage is driven by one of 'rate' (strain control, e.g. rate: 0.1 %/min), 'stress_rate' "
                f"(e.g. stress_rate: 5 kPa/min) or 'hold' (held steps, e.g. hold: 10 min); got {' and '.join(drives) or 'none'}",
                where,
            )
        drive = drives[0]
        leg = cls.DRIVES[drive]
        between = check.mapping(body["between"], where + ("between",), "the two limits, e.g. {axial_strain: [0.5 %, 1 %]}")
        allowed = cls.LIMITS[leg]
        check.keys(between, allowed, where + ("between",))
        if len(between) != 1:
            raise check.error(f"give one pair of limits, on {' or '.join(allowed)}, e.g. {{{allowed[0]}: [lower, upper]}}", where + ("between",))
        (on, pair), = between.items()
        if not isinstance(pair, list) or len(pair) != 2:
            raise check.error(f"expected two limits [lower, upper], got {describe_value(pair)}", where + ("between", on))
        dim = TERMINATIONS[on].dimension
        low, high = (check.quantity(v, dim, where + ("between", on, i)) for i, v in enumerate(pair))
        if not low < high:
            raise check.error(f"the lower limit must be below the upper one, got [{pair[0]}, {pair[1]}]", where + ("between", on))
        name = check.label(body, where)
        if drive == "hold":
            duration = check.quantity(body["hold"], units.TIME, where + ("hold",), positive=True)
            check.in_range("duration", duration, body["hold"], where + ("hold",))
            legs = [dict(kind="creep", q=high, duration=duration), dict(kind="creep", q=low, duration=duration)]
        else:
            if leg == "strain_rate":
                rate = abs(axial_strain_rate(check, leg, body[drive], where + (drive,)))  # %/min, or mm/min with a specimen
            else:
                rate = abs(check.quantity(body[drive], units.PRESSURE_RATE, where + (drive,), nonzero=True))
                check.in_range(leg, rate, body[drive], where + (drive,))
            legs = [dict(kind=leg, rate=rate, until=(Condition(on, high),)), dict(kind=leg, rate=-rate, until=(Condition(on, low),))]
        origins = check.origins(where)
        label = format_path(where[:-1])
        for n in range(1, cycles + 1):
            for fields, direction in zip(legs, ("up", "down")):
                yield Stage(label=f"{label}{tag} (cycle {n}/{cycles}, {direction})", name=name, line=check.doc.line_of(where), origins=origins, cycle=n, **fields)


# --- lists of stages -------------------------------------------------------------


def expand_stages(check: Checker, raw: Any, path: tuple, tag: str = "") -> Iterator[Stage]:
    """A list of protocol entries as validated stages, compositions expanded."""
    if not isinstance(raw, list):
        raise check.error(f"expected a list of stages, got {describe_value(raw)}", path)
    for i, entry in enumerate(raw):
        where = path + (i,)
        if not isinstance(entry, dict) or len(entry) != 1:
            raise check.error(f"a stage is a mapping with one key, the stage kind ({', '.join(KINDS)})", where)
        (kind, body), = entry.items()
        if kind not in KINDS:
            raise check.error(f"unknown stage kind '{kind}': expected one of {', '.join(KINDS)}{did_you_mean(str(kind), KINDS)}", where)
        yield from KINDS[kind].expand(check, body, where + (kind,), tag)


def count_stages(raw: Any) -> int:
    """Stages a list expands to, counted before anything is expanded (repeats of repeats multiply)."""
    if not isinstance(raw, list):
        return 0
    total = 0
    for entry in raw:
        if isinstance(entry, dict) and len(entry) == 1:
            (kind, body), = entry.items()
            total += KINDS[kind].count(body) if kind in KINDS else 1
        else:
            total += 1
        if total > 10**12:
            break
    return total


def _is_velocity(value: Any) -> bool:
    try:
        return units.parse_quantity(value).dimension == units.VELOCITY
    except units.UnitError:
        return False


#: an until key that is another spelling of an axial strain target, where the specimen's height is given
DISPLACEMENT = "axial_displacement"


def _until(check: Checker, kind: type[StageKind], raw: Any, where: tuple) -> tuple[Condition, ...]:
    raw = check.mapping(raw, where, "one or more conditions")
    if not raw:
        raise check.error("'until' is empty; give at least one condition", where)
    check.keys(raw, tuple(TERMINATIONS) + (DISPLACEMENT,), where)
    conditions = []
    for name, value in raw.items():
        if name == DISPLACEMENT:
            # A displacement target is the axial strain target displacement / height (the stage reports it so).
            if "axial_strain" not in kind.conditions:
                raise check.error(f"'{name}' can never end a {kind.name} stage: {kind.why_never}; use one of {', '.join(kind.conditions)}", where + (name,))
            if "axial_strain" in raw:
                raise check.error("give the target as axial_strain or as axial_displacement, not both", where + (name,))
            if check.specimen_height is None:
                raise check.error("a displacement target needs the specimen's height: add specimen: {height: 76 mm, diameter: 38 mm}", where + (name,))
            displacement = check.quantity(value, units.LENGTH, where + (name,), nonzero=True)
            conditions.append(Condition("axial_strain", displacement / check.specimen_height))
            continue
        if name not in kind.conditions:
            raise check.error(
                f"'{name}' can never end a {kind.name} stage: {kind.why_never}; use one of {', '.join(kind.conditions)}",
                where + (name,),
            )
        term = TERMINATIONS[name]
        if term.dimension == units.DIMENSIONLESS and isinstance(value, (int, float)) and not isinstance(value, bool) and abs(value) > 1:
            # A bare strain is a fraction: 2 would be 200 %, past the strain limit. It was meant as 2 %.
            raise check.error(f"a bare strain is a fraction, so {value!r} would be {value * 100:g} %; write '{value:g} %'", where + (name,))
        number = check.quantity(value, term.dimension, where + (name,), positive=term.positive)
        if name in RANGES and not RANGES[name][0] <= abs(number) <= RANGES[name][1]:
            lo, hi, what = RANGES[name]
            raise check.error(f"must lie between {lo:g} and {hi:g} {what}, got {value!r}", where + (name,))
        if name == "p" and not number > 0:
            raise check.error(f"p' must be positive, got {value!r}", where + (name,))
        conditions.append(Condition(name, number))
    return tuple(conditions)
