"""The protocol schema (version 1): typed stages, until-conditions, units, and validation errors."""

from __future__ import annotations

import difflib
import hashlib
import json
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

from . import units
from .errors import InputError
from .materials import Material, resolve_material
from .overrides import apply_overrides
from .yamlsource import Document, load_file, parse_text

SCHEMA_VERSION = 1
STAGE_KINDS = ("consolidate", "strain_rate", "creep", "stress_rate", "relaxation")

CONDITION_DIMENSIONS = {
    "axial_strain": units.DIMENSIONLESS,
    "q": units.PRESSURE,
    "p": units.PRESSURE,
    "time": units.TIME,
    "strain_rate_below": units.RATE,
    "strain_rate_above": units.RATE,
}
#: the conditions that can end each kind of stage; the rest never change during it
STAGE_CONDITIONS = {
    "consolidate": (),
    "strain_rate": ("axial_strain", "q", "p", "time"),
    "creep": ("axial_strain", "time", "strain_rate_below", "strain_rate_above"),
    "stress_rate": ("axial_strain", "q", "p", "time", "strain_rate_below", "strain_rate_above"),
    "relaxation": ("time",),
}
#: the physical range of values, checked before any work: outside, a run means nothing or never ends
RANGES = {
    "strain_rate_below": (1e-20, 1e3, "1/s"),
    "strain_rate_above": (1e-20, 1e3, "1/s"),
    "time": (1e-9, 1e15, "s"),
    "duration": (1e-9, 1e15, "s"),
    "q": (0.0, 1e10, "Pa"),
    "p": (0.0, 1e10, "Pa"),
    "dq": (0.0, 1e10, "Pa"),
    "confining": (1e-6, 1e10, "Pa"),
    "strain_rate": (1e-20, 1e3, "1/s"),
    "stress_rate": (1e-20, 1e12, "Pa/s"),
}
WHY_NEVER = {
    "strain_rate": "the strain rate is held constant in a strain_rate stage",
    "creep": "q (and so p') is held constant in a creep stage",
    "relaxation": "q and the strain rate do not change after the instant drop of a relaxation stage",
}

#: how creep at constant q can be solved (solver.creep)
CREEP_METHODS = ("quadrature", "stepping", "exact")
ACCURACY_PRESETS: dict[str, dict[str, float]] = {
    "fast": {"rtol": 1e-5, "atol": 1e-11},
    "default": {"rtol": 1e-8, "atol": 1e-14},
    "high": {"rtol": 1e-10, "atol": 1e-16},
    "reference": {"rtol": 1e-12, "atol": 1e-18},
}


@dataclass(frozen=True)
class Condition:
    kind: str
    value: float  # SI


@dataclass(frozen=True)
class Stage:
    kind: str
    label: str  # where it came from, e.g. "stages[3]" or "stages[4].repeat.stages[0] (2/3)"
    name: str = ""  # the user's own label for the stage, if given
    rate: float | None = None  # axial strain rate (1/s) or stress rate (Pa/s)
    q: float | None = None  # creep: absolute target
    dq: float | None = None  # creep: step from the current q
    duration: float | None = None
    until: tuple[Condition, ...] = ()
    line: int | None = None
    #: fields of this stage set from the command line: (path inside the stage, the option)
    origins: tuple[tuple[tuple, str], ...] = ()
    cycle: int = 0  # the cycle of a cyclic stage this stage is a leg of (1, 2, ...); 0 outside cycles

    def origin_of(self, key: tuple) -> str | None:
        for path, origin in self.origins:
            if key[: len(path)] == path:
                return origin
        return None


@dataclass(frozen=True)
class SolverSettings:
    accuracy: str = "default"
    rtol: float = ACCURACY_PRESETS["default"]["rtol"]
    atol: float = ACCURACY_PRESETS["default"]["atol"]
    #: how creep at constant q is solved: "quadrature" (vectorised Gauss-Legendre, the default),
    #: "stepping" (the Rosenbrock method, as every other stress-controlled stage) or "exact"
    #: (adaptive scalar quadrature, the reference route)
    creep: str = "quadrature"

    @classmethod
    def preset(cls, name: str) -> "SolverSettings":
        return cls(name, **ACCURACY_PRESETS[name], creep="exact" if name == "reference" else "quadrature")

    @property
    def exact_creep(self) -> bool:
        return self.creep == "exact"


#: the longest name or description: it is stored with every result
MAX_TEXT = 100_000
#: stages a protocol may expand to unless it raises the limit (limits: {stages: N})
DEFAULT_MAX_STAGES = 100_000


@dataclass(frozen=True)
class OutputSettings:
    max_interval: float | None = None  # s
    max_strain_interval: float = 2e-4  # axial strain between samples under strain control
    points_per_decade: int = 20
    max_samples: int = 2_000_000  # per stage (limits.samples)


@dataclass(frozen=True)
class Protocol:
    name: str
    description: str
    material: Material
    path: str  # drained | constant_p
    confining: float  # sigma3 (drained) or p' (constant_p), Pa
    stages: tuple[Stage, ...]
    solver: SolverSettings = SolverSettings()
    viscous: bool = True
    cap_quasi_static: bool = True
    output: OutputSettings = OutputSettings()
    source_file: str | None = None
    source_text: str = ""
    document: Any = None  # the protocol as given, overrides applied
    notes: tuple[str, ...] = ()  # warnings about the protocol's own values
    overrides: tuple[str, ...] = ()  # the --set assignments, as given
    specimen: tuple[float, float] | None = None  # (height, diameter) at the start of shear, m
    initial_confining: float | None = None  # before any consolidation stage; `confining` is what shear starts from

    @property
    def warnings(self) -> tuple[str, ...]:
        """Legal but implausible inputs (usually a unit slip), the material's first."""
        return tuple(self.material.warnings) + self.notes

    @property
    def cyclic(self) -> bool:
        """True where the protocol has cyclic stages (its results carry a cycle dataset)."""
        return any(s.cycle for s in self.stages)

    @property
    def initial_pressure(self) -> float:
        """sigma3 (or p') at the isotropic start, before any consolidation stage."""
        return self.initial_confining if self.initial_confining is not None else self.confining

    @property
    def sha256(self) -> str:
        return hashlib.sha256(self.source_text.encode("utf-8")).hexdigest()

    def resolved(self) -> dict[str, Any]:
        """The protocol with materials and overrides merged, all values SI."""
        return {
            "triaxlab": SCHEMA_VERSION,
            "name": self.name,
            "description": self.description,
            "material": self.material.as_si_dict(),
            "path": self.path,
            "initial": {"cell_pressure" if self.path == "drained" else "p": self.initial_pressure},
            "solver": asdict(self.solver),
            "model": {"viscous": self.viscous, "cap_quasi_static": self.cap_quasi_static},
            "output": asdict(self.output),
            "stages": [
                # (cycle 0, outside cycles, is left out: a protocol's identity does not change with the feature)
                {k: v for k, v in asdict(s).items() if v not in (None, ()) and not (k == "cycle" and v == 0)} | {"until": [asdict(c) for c in s.until]}
                for s in self.stages
            ],
        }

    def resolved_json(self) -> str:
        return json.dumps(self.resolved(), sort_keys=True, default=str)

    def with_solver(self, solver: SolverSettings) -> "Protocol":
        from dataclasses import replace

        return replace(self, solver=solver)


# --- validation helpers ----------------------------------------------------------


def check_keys(doc: Document, mapping: dict, allowed, path: tuple, required=()) -> None:
    """Unknown keys refused with the nearest allowed one suggested; required keys present."""
    for key in mapping:
        if key not in allowed:
            hint = difflib.get_close_matches(str(key), list(allowed), n=1)
            tail = f"; did you mean '{hint[0]}'?" if hint else f"; allowed: {', '.join(allowed)}"
            raise doc.error(f"unknown key '{key}'{tail}", path + (key,))
    for key in required:
        if key not in mapping:
            raise doc.error(f"missing required key '{key}'", path)


class _Checker:
    def __init__(self, doc: Document):
        self.doc = doc
        self.specimen_height: float | None = None

    def error(self, message: str, path: tuple) -> InputError:
        return self.doc.error(message, path)

    def mapping(self, value: Any, path: tuple, what: str) -> dict:
        if not isinstance(value, dict):
            raise self.error(f"expected a mapping ({what}), got {_kind(value)}", path)
        return value

    def keys(self, mapping: dict, allowed, path: tuple, required=()) -> None:
        check_keys(self.doc, mapping, allowed, path, required)

    def quantity(self, value: Any, dim: units.Dimension, path: tuple, *, positive=False, nonzero=False) -> float:
        try:
            number = units.to_si(value, dim)
        except units.UnitError as exc:
            raise self.error(str(exc), path) from None
        if positive and not number > 0:
            raise self.error(f"must be positive, got {value!r}; give {units.describe(dim)}", path)
        if nonzero and number == 0:
            raise self.error(f"must not be zero; give {units.describe(dim)}", path)
        return number


def _kind(value: Any) -> str:
    if value is None:
        return "nothing"
    return {dict: "a mapping", list: "a list", str: f"the text {value!r}", bool: "a boolean"}.get(
        type(value), f"{type(value).__name__} {value!r}"
    )


# --- the schema --------------------------------------------------------------------

TOP_KEYS = ("triaxlab", "name", "description", "material", "path", "initial", "specimen", "solver", "model", "output", "limits", "stages")


def load_protocol(source: str | Path, overrides: list[str] | None = None, accuracy: str | None = None) -> Protocol:
    """Load, merge overrides into and validate a protocol file."""
    doc = load_file(source)
    return protocol_from_document(doc, overrides, accuracy, base_dir=Path(source).resolve().parent)


def protocol_from_text(text: str, overrides: list[str] | None = None, accuracy: str | None = None, file: str = "<protocol>") -> Protocol:
    return protocol_from_document(parse_text(text, file), overrides, accuracy, base_dir=Path.cwd())


def protocol_from_document(
    doc: Document, overrides: list[str] | None = None, accuracy: str | None = None, base_dir: Path | None = None
) -> Protocol:
    text = _document_text(doc)
    if overrides:
        doc = apply_overrides(doc, overrides)
    check = _Checker(doc)
    data = check.mapping(doc.data, (), "a protocol")
    if "triaxlab" not in data:
        raise check.error(f"missing 'triaxlab: {SCHEMA_VERSION}' (the schema version) at the top", ())
    if data["triaxlab"] != SCHEMA_VERSION or isinstance(data["triaxlab"], bool):
        raise check.error(
            f"unsupported schema version {data['triaxlab']!r}; this triaxlab reads version {SCHEMA_VERSION}",
            ("triaxlab",),
        )
    check.keys(data, TOP_KEYS, (), required=("material", "initial", "stages"))

    material = resolve_material(data["material"], doc, ("material",), base_dir)
    path_kind = data.get("path", "drained")
    if path_kind not in ("drained", "constant_p"):
        raise check.error(f"expected 'drained' or 'constant_p', got {path_kind!r}", ("path",))

    initial = check.mapping(data["initial"], ("initial",), "the isotropic start")
    key = "cell_pressure" if path_kind == "drained" else "p"
    other = "p" if key == "cell_pressure" else "cell_pressure"
    if other in initial and key not in initial:
        raise check.error(f"a {path_kind} path starts from '{key}', not '{other}'", ("initial", other))
    check.keys(initial, (key,), ("initial",), required=(key,))
    confining = check.quantity(initial[key], units.PRESSURE, ("initial", key), positive=True)
    _in_range(check, "confining", confining, initial[key], ("initial", key))

    specimen = _specimen(check, data.get("specimen"))
    check.specimen_height = specimen[0] if specimen else None
    solver = _solver(check, data.get("solver"), accuracy)
    viscous, cap = _model_options(check, data.get("model"))
    max_stages, max_samples = _limits(check, data.get("limits"))
    output = replace(_output(check, data.get("output")), max_samples=max_samples)
    count = _count_stages(data["stages"])
    if count > max_stages:
        raise check.error(
            f"expands to {count:,} stages, more than the limit of {max_stages:,}; fewer repeats, or raise limits.stages", ("stages",)
        )
    stages = tuple(_stages(check, data["stages"], ("stages",)))
    if not stages:
        raise check.error("the protocol has no stages; add at least one", ("stages",))
    shear_from = _consolidated(check, stages, confining)
    notes = _implausible(confining, stages)
    for key in ("name", "description"):
        if len(str(data.get(key, ""))) > MAX_TEXT:
            raise check.error(f"is longer than {MAX_TEXT:,} characters; it is stored with every result, keep it short", (key,))
    return Protocol(
        name=str(data.get("name") or (Path(doc.file).stem if doc.file else "protocol")),
        description=str(data.get("description", "")).strip(),
        material=material,
        path=path_kind,
        confining=shear_from,
        stages=stages,
        solver=solver,
        viscous=viscous,
        cap_quasi_static=cap,
        output=output,
        source_file=doc.file,
        source_text=text,
        document=doc.data,
        notes=notes,
        overrides=tuple(overrides or ()),
        specimen=specimen,
        initial_confining=confining,
    )


#: beyond these, a value is legal but most likely a unit slip: a warning, not an error
PRESSURE_PLAUSIBLE = (1.0, 100e6)  # Pa
STRAIN_TARGET_PLAUSIBLE = 0.5
STRAIN_RATE_PLAUSIBLE = 1.0  # 1/s


def _implausible(confining: float, stages: tuple[Stage, ...]) -> tuple[str, ...]:
    out = []
    lo, hi = PRESSURE_PLAUSIBLE
    if not lo <= confining <= hi:
        out.append(f"initial: the confining pressure {confining:g} Pa lies outside 1 Pa to 100 MPa; check its unit")
    for stage in stages:
        for c in stage.until:
            if c.kind == "axial_strain" and abs(c.value) > STRAIN_TARGET_PLAUSIBLE:
                out.append(f"{stage.label}: an axial strain target of {c.value * 100:.4g} % is beyond what a specimen takes (50 %); check its unit")
            if c.kind in ("q", "p") and c.value != 0 and not lo <= abs(c.value) <= hi:
                out.append(f"{stage.label}: the {c.kind} target {c.value:g} Pa lies outside 1 Pa to 100 MPa; check its unit")
        if stage.kind == "strain_rate" and stage.rate is not None and abs(stage.rate) > STRAIN_RATE_PLAUSIBLE:
            out.append(f"{stage.label}: a strain rate of {stage.rate:g} 1/s is faster than any triaxial test (1 1/s); check its unit")
        for value, what in ((stage.q, "q"), (stage.dq, "dq")):
            if value is not None and value != 0 and not lo <= abs(value) <= hi:
                out.append(f"{stage.label}: {what} = {value:g} Pa lies outside 1 Pa to 100 MPa; check its unit")
    # One line per kind of slip is enough for a protocol of many repeated stages.
    return tuple(dict.fromkeys(out))


def _document_text(doc: Document) -> str:
    if doc.file and Path(doc.file).is_file():
        return Path(doc.file).read_text(encoding="utf-8")
    return json.dumps(doc.data, sort_keys=True, default=str)


def _solver(check: _Checker, raw: Any, accuracy: str | None) -> SolverSettings:
    raw = {} if raw is None else check.mapping(raw, ("solver",), "solver settings")
    check.keys(raw, ("accuracy", "rtol", "atol", "creep"), ("solver",))
    name = accuracy or raw.get("accuracy", "default")
    where = ("solver", "accuracy")
    if name not in ACCURACY_PRESETS:
        hint = difflib.get_close_matches(str(name), list(ACCURACY_PRESETS), n=1)
        tail = f"; did you mean '{hint[0]}'?" if hint else ""
        raise check.error(f"unknown accuracy {name!r}: expected one of {', '.join(ACCURACY_PRESETS)}{tail}", where)
    settings = dict(ACCURACY_PRESETS[name])
    custom = False
    for tol in ("rtol", "atol"):
        if tol in raw and accuracy is None:
            value = check.quantity(raw[tol], units.DIMENSIONLESS, ("solver", tol), positive=True)
            if tol == "rtol" and not 1e-14 <= value <= 0.1:
                raise check.error(f"must lie between 1e-14 and 0.1, got {value:g}", ("solver", tol))
            settings[tol] = value
            custom = True
    creep = raw.get("creep", "exact" if name == "reference" else "quadrature")
    if creep not in CREEP_METHODS:
        raise check.error(f"creep is one of {', '.join(CREEP_METHODS)}, got {creep!r}", ("solver", "creep"))
    return SolverSettings(name if not custom else f"{name}+custom", settings["rtol"], settings["atol"], creep=creep)


#: the constitutive laws a protocol can name (model.law): the paper's unified law, and its quasi-static part alone
LAWS = {"unified": True, "rate_independent": False}


def law_name(viscous: bool) -> str:
    """The name of the law a protocol runs (model.law)."""
    return next(name for name, v in LAWS.items() if v == viscous)


def _model_options(check: _Checker, raw: Any) -> tuple[bool, bool]:
    raw = {} if raw is None else check.mapping(raw, ("model",), "model options")
    check.keys(raw, ("law", "viscous", "cap_quasi_static"), ("model",))
    out = []
    for key in ("viscous", "cap_quasi_static"):
        value = raw.get(key, True)
        if not isinstance(value, bool):
            raise check.error(f"expected true or false, got {_kind(value)}", ("model", key))
        out.append(value)
    if "law" in raw:
        law = raw["law"]
        if law not in LAWS:
            hint = difflib.get_close_matches(str(law), list(LAWS), n=1)
            tail = f"; did you mean '{hint[0]}'?" if hint else ""
            raise check.error(f"unknown law {law!r}{tail}; the laws are {', '.join(LAWS)}", ("model", "law"))
        if "viscous" in raw and raw["viscous"] != LAWS[law]:
            raise check.error(f"law {law} and viscous: {str(raw['viscous']).lower()} contradict each other; give one of them", ("model", "viscous"))
        out[0] = LAWS[law]
    return out[0], out[1]


def _consolidated(check: _Checker, stages: tuple[Stage, ...], confining: float) -> float:
    """The pressure the shearing stages start from: the last consolidation's, which must all come first."""
    current = confining
    sheared = False
    for stage in stages:
        if stage.kind == "consolidate":
            if sheared:
                raise check.error(
                    "a consolidate stage comes before any shearing: this model has no volumetric strain, so a "
                    "consolidation changes only the pressure the shear starts from",
                    (stage.label,),
                )
            current = stage.q
        else:
            sheared = True
    return current


def _specimen(check: _Checker, raw: Any) -> tuple[float, float] | None:
    if raw is None:
        return None
    raw = check.mapping(raw, ("specimen",), "the specimen's size, e.g. {height: 100 mm, diameter: 50 mm}")
    check.keys(raw, ("height", "diameter"), ("specimen",), required=("height", "diameter"))
    h = check.quantity(raw["height"], units.LENGTH, ("specimen", "height"), positive=True)
    d = check.quantity(raw["diameter"], units.LENGTH, ("specimen", "diameter"), positive=True)
    for value, key in ((h, "height"), (d, "diameter")):
        if not 1e-3 <= value <= 2.0:
            raise check.error(f"a triaxial specimen's {key} lies between 1 mm and 2 m, got {raw[key]!r}", ("specimen", key))
    return h, d


def _limits(check: _Checker, raw: Any) -> tuple[int, int]:
    from .sampling import DEFAULT_MAX_SAMPLES

    raw = {} if raw is None else check.mapping(raw, ("limits",), "limits: stages and samples")
    check.keys(raw, ("stages", "samples"), ("limits",))
    out = []
    for key, default in (("stages", DEFAULT_MAX_STAGES), ("samples", DEFAULT_MAX_SAMPLES)):
        value = raw.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= 10**10:
            raise check.error(f"expected a whole number from 1 to 1e10, got {_kind(value)}", ("limits", key))
        out.append(value)
    return out[0], out[1]


def _count_stages(raw: Any) -> int:
    """Stages a list expands to, counted before anything is expanded (repeats of repeats multiply)."""
    if not isinstance(raw, list):
        return 0
    total = 0
    for entry in raw:
        if isinstance(entry, dict) and len(entry) == 1 and "repeat" in entry and isinstance(entry["repeat"], dict):
            body = entry["repeat"]
            times = body.get("times")
            times = times if isinstance(times, int) and not isinstance(times, bool) and times > 0 else 1
            total += times * _count_stages(body.get("stages"))
        elif isinstance(entry, dict) and len(entry) == 1 and "cyclic" in entry and isinstance(entry["cyclic"], dict):
            cycles = entry["cyclic"].get("cycles")
            total += 2 * (cycles if isinstance(cycles, int) and not isinstance(cycles, bool) and cycles > 0 else 1)
        else:
            total += 1
        if total > 10**12:
            break
    return total


def _output(check: _Checker, raw: Any) -> OutputSettings:
    raw = {} if raw is None else check.mapping(raw, ("output",), "output settings")
    check.keys(raw, ("max_interval", "max_strain_interval", "points_per_decade"), ("output",))
    defaults = OutputSettings()
    max_interval = None
    if raw.get("max_interval") is not None:
        max_interval = check.quantity(raw["max_interval"], units.TIME, ("output", "max_interval"), positive=True)
    strain = defaults.max_strain_interval
    if "max_strain_interval" in raw:
        strain = check.quantity(raw["max_strain_interval"], units.DIMENSIONLESS, ("output", "max_strain_interval"), positive=True)
    per_decade = raw.get("points_per_decade", defaults.points_per_decade)
    if isinstance(per_decade, bool) or not isinstance(per_decade, int) or not 1 <= per_decade <= 1000:
        raise check.error(f"expected a whole number from 1 to 1000, got {_kind(per_decade)}", ("output", "points_per_decade"))
    return OutputSettings(max_interval, strain, per_decade)


def _stages(check: _Checker, raw: Any, path: tuple, repeat_tag: str = ""):
    if not isinstance(raw, list):
        raise check.error(f"expected a list of stages, got {_kind(raw)}", path)
    for i, entry in enumerate(raw):
        where = path + (i,)
        if not isinstance(entry, dict) or len(entry) != 1:
            raise check.error(
                f"a stage is a mapping with one key, the stage kind ({', '.join(STAGE_KINDS + ('repeat', 'cyclic'))})", where
            )
        (kind, body), = entry.items()
        if kind == "repeat":
            yield from _repeat(check, body, where + ("repeat",), repeat_tag)
            continue
        if kind == "cyclic":
            yield from _cyclic(check, body, where + ("cyclic",), repeat_tag)
            continue
        if kind not in STAGE_KINDS:
            hint = difflib.get_close_matches(str(kind), list(STAGE_KINDS) + ["repeat", "cyclic"], n=1)
            tail = f"; did you mean '{hint[0]}'?" if hint else ""
            raise check.error(f"unknown stage kind '{kind}': expected one of {', '.join(STAGE_KINDS)}, repeat, cyclic{tail}", where)
        yield _stage(check, kind, body, where + (kind,), repeat_tag)


def _repeat(check: _Checker, body: Any, where: tuple, tag: str):
    body = check.mapping(body, where, "times and stages")
    check.keys(body, ("times", "stages"), where, required=("times", "stages"))
    times = body["times"]
    if isinstance(times, bool) or not isinstance(times, int) or times < 1:
        raise check.error(f"'times' must be a whole number of at least 1, got {_kind(times)}", where + ("times",))
    inner = list(_stages(check, body["stages"], where + ("stages",), tag))  # validate once
    if not inner:
        raise check.error("a repeat needs at least one stage", where + ("stages",))
    for n in range(times):
        suffix = f"{tag} ({n + 1}/{times})"
        for stage in _stages(check, body["stages"], where + ("stages",), suffix):
            yield stage


#: how a cyclic stage is driven: the key that gives it, and the stage kind of its legs
CYCLIC_DRIVES = {"rate": "strain_rate", "stress_rate": "stress_rate", "hold": "creep"}
#: the limits a cyclic stage turns at, for each drive
CYCLIC_LIMITS = {"strain_rate": ("axial_strain", "q"), "stress_rate": ("q",), "creep": ("q",)}


def _cyclic(check: _Checker, body: Any, where: tuple, tag: str):
    """N cycles between two limits, as two legs a cycle (each an ordinary stage, numbered by its cycle).

    Strain-controlled (`rate`) between two axial strains or two q values, stress-controlled
    (`stress_rate`) between two q values, or held steps (`hold`: creep at each q for that long).
    Each cycle goes to the upper limit first, then back to the lower one.
    """
    body = check.mapping(body, where, "the cyclic stage's settings")
    check.keys(body, ("cycles", "between", "label") + tuple(CYCLIC_DRIVES), where, required=("cycles", "between"))
    cycles = body["cycles"]
    if isinstance(cycles, bool) or not isinstance(cycles, int) or cycles < 1:
        raise check.error(f"'cycles' must be a whole number of at least 1, got {_kind(cycles)}", where + ("cycles",))
    drives = [k for k in CYCLIC_DRIVES if k in body]
    if len(drives) != 1:
        raise check.error(
            "a cyclic stage is driven by one of 'rate' (strain control, e.g. rate: 0.1 %/min), 'stress_rate' "
            f"(e.g. stress_rate: 5 kPa/min) or 'hold' (held steps, e.g. hold: 10 min); got {' and '.join(drives) or 'none'}",
            where,
        )
    drive = drives[0]
    leg = CYCLIC_DRIVES[drive]
    between = check.mapping(body["between"], where + ("between",), "the two limits, e.g. {axial_strain: [0.5 %, 1 %]}")
    allowed = CYCLIC_LIMITS[leg]
    check.keys(between, allowed, where + ("between",))
    if len(between) != 1:
        raise check.error(f"give one pair of limits, on {' or '.join(allowed)}, e.g. {{{allowed[0]}: [lower, upper]}}", where + ("between",))
    (on, pair), = between.items()
    if not isinstance(pair, list) or len(pair) != 2:
        raise check.error(f"expected two limits [lower, upper], got {_kind(pair)}", where + ("between", on))
    dim = CONDITION_DIMENSIONS[on]
    low, high = (check.quantity(v, dim, where + ("between", on, i)) for i, v in enumerate(pair))
    if not low < high:
        raise check.error(f"the lower limit must be below the upper one, got [{pair[0]}, {pair[1]}]", where + ("between", on))
    name = ""
    if "label" in body:
        if not isinstance(body["label"], str) or not body["label"].strip() or len(body["label"]) > 200:
            raise check.error("a stage's label is a short text (up to 200 characters)", where + ("label",))
        name = body["label"].strip()
    if drive == "hold":
        duration = check.quantity(body["hold"], units.TIME, where + ("hold",), positive=True)
        _in_range(check, "duration", duration, body["hold"], where + ("hold",))
        legs = [dict(kind="creep", q=high, duration=duration), dict(kind="creep", q=low, duration=duration)]
    else:
        dim = units.RATE if leg == "strain_rate" else units.PRESSURE_RATE
        rate = abs(check.quantity(body[drive], dim, where + (drive,), nonzero=True))
        _in_range(check, leg, rate, body[drive], where + (drive,))
        legs = [dict(kind=leg, rate=rate, until=(Condition(on, high),)), dict(kind=leg, rate=-rate, until=(Condition(on, low),))]
    origins = tuple((path[len(where):], origin) for path, origin in check.doc.origins.items() if path[: len(where)] == where)
    from .errors import format_path

    label = format_path(where[:-1])
    for n in range(1, cycles + 1):
        for fields, direction in zip(legs, ("up", "down")):
            yield Stage(label=f"{label}{tag} (cycle {n}/{cycles}, {direction})", name=name, line=check.doc.line_of(where), origins=origins, cycle=n, **fields)


def _stage(check: _Checker, kind: str, body: Any, where: tuple, tag: str) -> Stage:
    from .errors import format_path

    body = check.mapping(body, where, f"the {kind} stage's settings")
    allowed = {
        "consolidate": ("to", "duration", "label"),
        "strain_rate": ("rate", "until", "duration", "label"),
        "creep": ("q", "dq", "hold", "until", "duration", "label"),
        "stress_rate": ("rate", "until", "duration", "label"),
        "relaxation": ("until", "duration", "label"),
    }[kind]
    check.keys(body, allowed, where)
    fields: dict[str, Any] = {}
    if kind in ("strain_rate", "stress_rate"):
        if "rate" not in body:
            example = "0.0625 %/min" if kind == "strain_rate" else "2 kPa/min"
            raise check.error(f"missing required key 'rate' (for example rate: {example})", where)
        dim = units.RATE if kind == "strain_rate" else units.PRESSURE_RATE
        if kind == "strain_rate" and _is_velocity(body["rate"]):
            # A displacement rate (mm/min), as a load frame is set: axial strain rate = v / H0.
            height = getattr(check, "specimen_height", None)
            if height is None:
                raise check.error("a rate in mm/min needs the specimen's height: add specimen: {height: 100 mm, diameter: 50 mm}", where + ("rate",))
            fields["rate"] = check.quantity(body["rate"], units.VELOCITY, where + ("rate",), nonzero=True) / height
        else:
            fields["rate"] = check.quantity(body["rate"], dim, where + ("rate",), nonzero=True)
        _in_range(check, kind, fields["rate"], body["rate"], where + ("rate",))
    if "label" in body:
        if not isinstance(body["label"], str) or not body["label"].strip() or len(body["label"]) > 200:
            raise check.error("a stage's label is a short text (up to 200 characters), e.g. label: creep at 80 %", where + ("label",))
        fields["name"] = body["label"].strip()
    if kind == "creep":
        given = [k for k in ("q", "dq", "hold") if k in body]
        if len(given) > 1:
            raise check.error(
                f"a creep stage takes one of 'q' (the held stress), 'dq' (a step from the current q) or 'hold: current'; "
                f"got {' and '.join(given)}",
                where,
            )
        if "hold" in body:
            if body["hold"] != "current":
                raise check.error(f"hold takes one value, 'current' (hold the q the stage starts at), got {body['hold']!r}", where + ("hold",))
            fields["dq"] = 0.0
        elif not given:
            fields["dq"] = 0.0  # a bare creep holds the current q
        elif "q" in body:
            fields["q"] = check.quantity(body["q"], units.PRESSURE, where + ("q",))
            _in_range(check, "q", fields["q"], body["q"], where + ("q",))
        else:
            fields["dq"] = check.quantity(body["dq"], units.PRESSURE, where + ("dq",))
            _in_range(check, "dq", fields["dq"], body["dq"], where + ("dq",))
    if kind == "consolidate":
        if "to" not in body:
            raise check.error("missing required key 'to' (the pressure to consolidate to, e.g. to: 100 kPa)", where)
        fields["q"] = check.quantity(body["to"], units.PRESSURE, where + ("to",), positive=True)
        _in_range(check, "confining", fields["q"], body["to"], where + ("to",))
        fields["duration"] = 0.0
    if "duration" in body:
        fields["duration"] = check.quantity(body["duration"], units.TIME, where + ("duration",), positive=True)
        _in_range(check, "duration", fields["duration"], body["duration"], where + ("duration",))
    until = ()
    if "until" in body:
        until = _until(check, kind, body["until"], where + ("until",))
    if not until and "duration" not in body and kind != "consolidate":
        raise check.error("a stage needs 'until' or 'duration' (or both) to know when it ends", where)
    origins = tuple((path[len(where):], origin) for path, origin in check.doc.origins.items() if path[: len(where)] == where)
    return Stage(
        kind=kind, label=format_path(where[:-1]) + tag, until=until, line=check.doc.line_of(where), origins=origins, **fields
    )


def _is_velocity(value: Any) -> bool:
    try:
        return units.parse_quantity(value).dimension == units.VELOCITY
    except units.UnitError:
        return False


def _in_range(check: _Checker, name: str, number: float, given: Any, where: tuple) -> None:
    lo, hi, unit = RANGES[name]
    if not lo <= abs(number) <= hi:
        raise check.error(f"must lie between {lo:g} and {hi:g} {unit} in size, got {given!r}", where)


def _until(check: _Checker, kind: str, raw: Any, where: tuple) -> tuple[Condition, ...]:
    raw = check.mapping(raw, where, "one or more conditions")
    if not raw:
        raise check.error("'until' is empty; give at least one condition", where)
    check.keys(raw, tuple(CONDITION_DIMENSIONS), where)
    conditions = []
    for name, value in raw.items():
        if name not in STAGE_CONDITIONS[kind]:
            raise check.error(
                f"'{name}' can never end a {kind} stage: {WHY_NEVER.get(kind, '')}; "
                f"use one of {', '.join(STAGE_CONDITIONS[kind])}",
                where + (name,),
            )
        positive = name in ("time", "strain_rate_below", "strain_rate_above")
        number = check.quantity(value, CONDITION_DIMENSIONS[name], where + (name,), positive=positive)
        if name in RANGES and not RANGES[name][0] <= abs(number) <= RANGES[name][1]:
            lo, hi, what = RANGES[name]
            raise check.error(f"must lie between {lo:g} and {hi:g} {what}, got {value!r}", where + (name,))
        if name == "p" and not number > 0:
            raise check.error(f"p' must be positive, got {value!r}", where + (name,))
        conditions.append(Condition(name, number))
    return tuple(conditions)
