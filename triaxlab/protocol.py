"""The protocol schema (version 1): the whole document validated into a Protocol (its stages by stages.py)."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, fields, is_dataclass, replace
from pathlib import Path
from typing import Any

from . import units
from . import builtin_laws  # noqa: F401  (registers the shipped laws of their own files)
from .laws import LAWS, ConstitutiveLaw, law_of
from .suggest import did_you_mean
from .materials import Material, resolve_material
from .overrides import apply_overrides
from .schema import Checker, describe_value
from .settings import ACCURACY_PRESETS, CREEP_METHODS, OutputSettings, SolverSettings
from .stages import PRESSURE_PLAUSIBLE, Stage, count_stages, expand_stages
from .yamlsource import Document, load_file, parse_text

SCHEMA_VERSION = 1

#: the longest name or description: it is stored with every result
MAX_TEXT = 100_000
#: stages a protocol may expand to unless it raises the limit (limits: {stages: N})
DEFAULT_MAX_STAGES = 100_000


@dataclass(frozen=True)
class Protocol:
    name: str
    description: str
    material: Material
    path: str  # drained | constant_p
    confining: float  # sigma3 (drained) or p' (constant_p), Pa
    stages: tuple[Stage, ...]
    solver: SolverSettings = SolverSettings()
    law: ConstitutiveLaw = LAWS["unified"]  # model.law: the registered law the protocol runs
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
    def viscous(self) -> bool:
        """Whether the law that runs depends on the rate (the older spelling of model.law)."""
        return self.law.rate_dependent

    def model_parameters(self):
        """The numbers the law's equations need (SI), its own parameters included (the material's, or
        their defaults)."""
        own = self.material.law_values_for(self.law)
        return self.material.model(viscous=self.law.rate_dependent, cap_quasi_static=self.cap_quasi_static, own=own)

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
            "solver": _plain(self.solver),
            "model": {"law": self.law.name, "law_version": self.law.version, "viscous": self.viscous, "cap_quasi_static": self.cap_quasi_static},
            "output": _plain(self.output),
            **({"specimen": {"height": self.specimen[0], "diameter": self.specimen[1]}} if self.specimen else {}),
            "stages": [
                # (cycle 0, outside cycles, is left out: a protocol's identity does not change with the feature)
                {k: v for k, v in _plain(s).items() if v not in (None, ()) and not (k == "cycle" and v == 0)} | {"until": [_plain(c) for c in s.until]}
                for s in self.stages
            ],
        }

    def resolved_json(self) -> str:
        return json.dumps(self.resolved(), sort_keys=True, default=str)

    def identity(self) -> dict[str, Any]:
        """What the results depend on, in SI, and nothing else: no names, labels, descriptions, file lines,
        comments, key order or spelling of a unit (`50 kPa` and `50000 Pa` are one value). Numbers are
        kept to 12 significant digits, so that two spellings of one value that round apart are one too."""
        par = self.model_parameters()
        kept = ("kind", "rate", "q", "dq", "duration", "cycle")
        own = dict(par.own)
        return _rounded({
            "law": f"{self.law.name} {self.law.version}",
            "model": {"viscous": self.viscous, "cap_quasi_static": self.cap_quasi_static},
            "material": {k: v for k, v in _plain(par).items() if k not in ("viscous", "cap_quasi_static", "own")} | own,
            "path": self.path,
            "confining": self.confining,
            "initial": self.initial_pressure,
            "specimen": list(self.specimen) if self.specimen else None,
            "solver": {"rtol": self.solver.rtol, "atol": self.solver.atol, "creep": self.solver.creep},
            "output": _plain(self.output),
            "stages": [
                {k: getattr(st, k) for k in kept if getattr(st, k) is not None} | {"until": sorted((c.kind, c.value) for c in st.until)}
                for st in self.stages
            ],
        })

    def with_solver(self, solver: SolverSettings) -> "Protocol":
        from dataclasses import replace

        return replace(self, solver=solver)


def _rounded(value: Any) -> Any:
    if isinstance(value, float):
        return float(f"{value:.12g}")
    if isinstance(value, dict):
        return {k: _rounded(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_rounded(v) for v in value]
    return value


def _plain(value: Any) -> Any:
    """dataclasses.asdict for JSON: dataclasses as dicts of their fields, lists and tuples kept as such,
    without asdict's deep copy of every value (which made a run's provenance cost more than some runs)."""
    if value is None or isinstance(value, (str, int, float)):  # most values: first, and cheap
        return value
    if is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in fields(value)}
    if isinstance(value, (list, tuple)):
        return type(value)(_plain(v) for v in value)
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


# --- the schema --------------------------------------------------------------------

TOP_KEYS = ("triaxlab", "name", "description", "material", "path", "initial", "specimen", "solver", "model", "output", "limits", "stages")


def load_protocol(source: str | Path, overrides: list[str] | None = None, accuracy: str | None = None) -> Protocol:
    """Load, merge overrides into and validate a protocol file.

    Parameters
    ----------
    source: the protocol file (YAML); materials and data it names are found relative to it.
    overrides: `--set`-style assignments, e.g. ["initial.cell_pressure=80 kPa"], applied before validation.
    accuracy: a solver preset (fast, default, high, reference), overriding the protocol's.

    Raises InputError naming the file, the line and the field of the first problem.
    """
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
    check = Checker(doc)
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
    check.in_range("confining", confining, initial[key], ("initial", key))

    specimen = _specimen(check, data.get("specimen"))
    check.specimen_height = specimen[0] if specimen else None
    solver = _solver(check, data.get("solver"), accuracy)
    law, cap = _model_options(check, data.get("model"))
    missing = missing_law_parameters(law, material)
    if missing:
        raise check.error(missing, ("material",))
    max_stages, max_samples = _limits(check, data.get("limits"))
    output = replace(_output(check, data.get("output")), max_samples=max_samples)
    count = count_stages(data["stages"])
    if count > max_stages:
        raise check.error(
            f"expands to {count:,} stages, more than the limit of {max_stages:,}; fewer repeats, or raise limits.stages", ("stages",)
        )
    stages = tuple(expand_stages(check, data["stages"], ("stages",)))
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
        law=law,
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


def missing_law_parameters(law: ConstitutiveLaw, material: Material) -> str | None:
    """What the material lacks of the law's own parameters (those without a default), as a message; None if nothing."""
    missing = [q for q in law.own_parameters if q.default is None and q.name not in dict(material.law_values)]
    needs = material.missing_for(law) + [f"{q.name} ({q.meaning}, e.g. {q.name}: {q.text(0.001)})" for q in missing]
    if not needs:
        return None
    which = "parameter" if len(needs) == 1 else "parameters"
    return f"law {law.name} needs the material {which} {', '.join(needs)}; add {'it' if len(needs) == 1 else 'them'} to the material"


def _implausible(confining: float, stages: tuple[Stage, ...]) -> tuple[str, ...]:
    out = []
    if not PRESSURE_PLAUSIBLE[0] <= confining <= PRESSURE_PLAUSIBLE[1]:
        out.append(f"initial: the confining pressure {confining:g} Pa lies outside 1 Pa to 100 MPa; check its unit")
    for stage in stages:
        out.extend(stage.spec.implausible(stage))
    levels = [confining] + [s.q for s in stages if s.kind == "consolidate"]
    if len(levels) > 2 and max(levels) > levels[-1]:
        # 20 -> 200 -> 100 kPa: the model keeps no memory of the largest pressure (no volume change, no
        # over-consolidation), so the detour changes nothing the shear sees.
        path = " -> ".join(f"{p / 1e3:g} kPa" for p in levels)
        out.append(
            f"consolidation {path}: the model keeps no memory of the largest pressure (no volumetric strain, no "
            f"over-consolidation), so the shear starts as from {levels[-1] / 1e3:g} kPa alone"
        )
    # One line per kind of slip is enough for a protocol of many repeated stages.
    return tuple(dict.fromkeys(out))


def _document_text(doc: Document) -> str:
    if doc.file and Path(doc.file).is_file():
        return Path(doc.file).read_text(encoding="utf-8")
    return json.dumps(doc.data, sort_keys=True, default=str)


def _solver(check: Checker, raw: Any, accuracy: str | None) -> SolverSettings:
    raw = {} if raw is None else check.mapping(raw, ("solver",), "solver settings")
    check.keys(raw, ("accuracy", "rtol", "atol", "creep"), ("solver",))
    name = accuracy or raw.get("accuracy", "default")
    where = ("solver", "accuracy")
    if name not in ACCURACY_PRESETS:
        tail = did_you_mean(str(name), ACCURACY_PRESETS)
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


def _model_options(check: Checker, raw: Any) -> tuple[ConstitutiveLaw, bool]:
    """The law the protocol names (model.law, or the older viscous switch) and the cap of q^s."""
    raw = {} if raw is None else check.mapping(raw, ("model",), "model options")
    check.keys(raw, ("law", "viscous", "cap_quasi_static"), ("model",))
    out = []
    for key in ("viscous", "cap_quasi_static"):
        value = raw.get(key, True)
        if not isinstance(value, bool):
            raise check.error(f"expected true or false, got {describe_value(value)}", ("model", key))
        out.append(value)
    law = law_of(out[0])
    if "law" in raw:
        name = raw["law"]
        if name not in LAWS:
            raise check.error(f"unknown law {name!r}{did_you_mean(str(name), LAWS)}; the laws are {', '.join(LAWS)}", ("model", "law"))
        law = LAWS[name]
        if "viscous" in raw and raw["viscous"] != law.rate_dependent:
            raise check.error(f"law {name} and viscous: {str(raw['viscous']).lower()} contradict each other; give one of them", ("model", "viscous"))
    return law, out[1]


def _consolidated(check: Checker, stages: tuple[Stage, ...], confining: float) -> float:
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


def _specimen(check: Checker, raw: Any) -> tuple[float, float] | None:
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


def _limits(check: Checker, raw: Any) -> tuple[int, int]:
    from .sampling import DEFAULT_MAX_SAMPLES

    raw = {} if raw is None else check.mapping(raw, ("limits",), "limits: stages and samples")
    check.keys(raw, ("stages", "samples"), ("limits",))
    out = []
    for key, default in (("stages", DEFAULT_MAX_STAGES), ("samples", DEFAULT_MAX_SAMPLES)):
        value = raw.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= 10**10:
            raise check.error(f"expected a whole number from 1 to 1e10, got {describe_value(value)}", ("limits", key))
        out.append(value)
    return out[0], out[1]


def _output(check: Checker, raw: Any) -> OutputSettings:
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
        raise check.error(f"expected a whole number from 1 to 1000, got {describe_value(per_decade)}", ("output", "points_per_decade"))
    return OutputSettings(max_interval, strain, per_decade)
