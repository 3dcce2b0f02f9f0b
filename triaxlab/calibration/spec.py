"""The fit file (`triaxlab_fit: 1`): the starting material, the parameters to fit, and the tests with their data."""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from .. import units
from ..errors import InputError
from .datacheck import DEFAULT_TOLERANCE, check_data_against_protocol
from ..labdata import LabData, parse_columns, read_lab_data
from ..laws import own_parameters
from ..suggest import did_you_mean
from ..materials import FIELDS, Material, derive_material, resolve_material
from ..protocol import ACCURACY_PRESETS, Protocol, SolverSettings, missing_law_parameters, protocol_from_document
from ..schema import check_keys
from ..yamlsource import Document, load_file

SCHEMA_VERSION = 1
#: the most multistart candidates a fit screens (options.starts and --starts alike)
MAX_STARTS = 4096
#: the options that are whole numbers, with their ranges
WHOLE_NUMBER_OPTIONS = (
    ("starts", 1, MAX_STARTS), ("polish", 1, 64), ("seed", 0, 2**31), ("max_evaluations", 10, 10**6),
    ("walkers", 4, 10**4), ("steps", 10, 10**7),
)
TOP_KEYS = ("triaxlab_fit", "name", "description", "material", "parameters", "tests", "options", "source")
TEST_KEYS = ("name", "protocol", "data", "material", "columns", "window", "weight", "compare", "time_offset")
PARAMETER_KEYS = ("bounds", "start", "scale")
OPTION_KEYS = ("loss", "outlier_scale", "starts", "polish", "tolerance", "accuracy", "search_accuracy", "seed", "max_evaluations", "cross_validate", "data_tolerance", "noise", "walkers", "steps")
LOSSES = ("linear", "soft_l1", "huber", "cauchy")
#: what each test compares; `auto` picks per stage from its kind
COMPARE = ("auto", "q_vs_axial_strain", "axial_strain_vs_time", "q_vs_time")
#: material fields that can be fitted (numbers; the density is fixed per specimen), besides the laws' own
FITTABLE = tuple(k for k, (dim, _, _) in FIELDS.items() if dim is not None and k not in ("e_min", "e_max", "relative_density"))


def fittable_fields() -> dict[str, Any]:
    """Every field a fit can vary, with its dimension: the paper's, and every registered law's own."""
    return {k: FIELDS[k][0] for k in FITTABLE} | {name: q.dimension for name, q in own_parameters().items()}


def si_unit_of(name: str) -> str:
    """The SI unit a fitted field's values are given in ("1" for a ratio)."""
    return units.SI_UNIT.get(fittable_fields()[name], "1")
#: fields that act only through the viscous part: unconstrained when no test loads the sand viscously
VISCOUS_FIELDS = ("I0", "mu1", "d50", "particle_density")
#: lets a test's protocol omit its material: the fit's material replaces it in any case
PLACEHOLDER_MATERIAL = "miho"


@dataclass(frozen=True)
class ParameterSpec:
    """One fitted field: its bounds (SI) and how it is scaled inside the optimiser."""

    name: str
    low: float
    high: float
    log: bool = False
    start: float | None = None

    def to_unit(self, value: float) -> float:
        """SI value -> position in [0, 1] between the bounds (in log where scaled so)."""
        if self.log:
            return (math.log(value) - math.log(self.low)) / (math.log(self.high) - math.log(self.low))
        return (value - self.low) / (self.high - self.low)

    def from_unit(self, z: float) -> float:
        z = min(max(float(z), 0.0), 1.0)
        if self.log:
            return math.exp(math.log(self.low) + z * (math.log(self.high) - math.log(self.low)))
        return self.low + z * (self.high - self.low)

    @property
    def span(self) -> float:
        """Width of the bounds in the coordinate the statistics use (ln for log-scaled)."""
        return math.log(self.high) - math.log(self.low) if self.log else self.high - self.low


@dataclass(frozen=True)
class TestSpec:
    """One laboratory test: the protocol as run, its specimen's material, and the readings."""

    name: str
    protocol: Protocol
    data: LabData
    compare: str = "auto"
    weight: float = 1.0
    time_offset: float = 0.0
    window: tuple[tuple[str, float, float], ...] = ()
    rows_outside_window: int = 0
    own_material: tuple[tuple[str, Any], ...] = ()
    data_sha256: str = ""
    all_data: LabData | None = None  # every row, the window's outside too (for pictures)


@dataclass(frozen=True)
class FitOptions:
    loss: str = "linear"
    outlier_scale: float = 0.02  # residual, as a fraction of the test's scale, where a robust loss discounts a point
    starts: int = 16
    polish: int = 2
    tolerance: float = 1e-6
    accuracy: str | None = None
    search_accuracy: str | None = "fast"  # solver preset while searching; the optimum is refined at full accuracy
    seed: int = 0
    max_evaluations: int = 2000
    cross_validate: bool = False
    data_tolerance: float = DEFAULT_TOLERANCE  # relative disagreement allowed between a test's data and its protocol
    noise: tuple[tuple[str, float], ...] = ()  # the --sample route's given noise per quantity (SI); estimated where absent
    walkers: int | None = None  # the --sample route's walkers (default: 8 per parameter, at least 32)
    steps: int = 400  # the --sample route's steps per walker (the first half is burn-in)


@dataclass(frozen=True)
class FitSpec:
    name: str
    description: str
    file: str
    material: Material
    parameters: tuple[ParameterSpec, ...]
    tests: tuple[TestSpec, ...]
    options: FitOptions
    source: Any = None

    def with_options(self, **changes: Any) -> "FitSpec":
        return replace(self, options=replace(self.options, **changes))

    def with_tests(self, tests: tuple[TestSpec, ...]) -> "FitSpec":
        return replace(self, tests=tests)


def load_fit(path: str | Path, *, starts: int | None = None) -> FitSpec:
    """Load and check a fit file, its protocols and its data files.

    Parameters
    ----------
    path: the fit file (YAML); its protocols and data files are found relative to it.
    starts: the number of multistart candidates, overriding `options.starts`.
    """
    doc = load_file(path)
    base_dir = Path(path).resolve().parent
    spec = fit_from_document(doc, base_dir)
    if starts is not None:
        if not 1 <= starts <= MAX_STARTS:
            raise InputError(f"--starts must lie from 1 to {MAX_STARTS} (as options.starts), got {starts}", file="--starts")
        spec = spec.with_options(starts=starts, polish=min(spec.options.polish, starts))
    return spec


def fit_from_document(doc: Document, base_dir: Path) -> FitSpec:
    data = doc.data
    if not isinstance(data, dict):
        raise doc.error("a fit file is a mapping that starts with 'triaxlab_fit: 1'", ())
    if "triaxlab_fit" not in data:
        hint = " (this looks like a protocol: fit files start with 'triaxlab_fit: 1')" if "triaxlab" in data else ""
        raise doc.error(f"missing 'triaxlab_fit: {SCHEMA_VERSION}' (the fit file's schema version) at the top{hint}", ())
    if data["triaxlab_fit"] != SCHEMA_VERSION or isinstance(data["triaxlab_fit"], bool):
        raise doc.error(f"unsupported fit schema version {data['triaxlab_fit']!r}; this triaxlab reads version {SCHEMA_VERSION}", ("triaxlab_fit",))
    _keys(doc, data, TOP_KEYS, (), required=("material", "parameters", "tests"))
    material = _start_material(resolve_material(data["material"], doc, ("material",), base_dir))
    parameters = _parameters(doc, data["parameters"], material)
    options = _options(doc, data.get("options"))
    raw_tests = data["tests"]
    if not isinstance(raw_tests, list) or not raw_tests:
        raise doc.error("expected a list of one or more tests", ("tests",))
    tests = tuple(_test(doc, raw, ("tests", i), base_dir, material, options) for i, raw in enumerate(raw_tests))
    names = [t.name for t in tests]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise doc.error(f"test names must differ; '{dupes[0]}' is used twice (give each test a 'name')", ("tests",))
    _check_parameters_reach(doc, parameters, tests)
    for t in tests:
        check_data_against_protocol(t.data, t.protocol, options.data_tolerance, t.name)
    return FitSpec(
        name=str(data.get("name") or Path(doc.file or "fit").stem),
        description=str(data.get("description", "")).strip(),
        file=doc.file or "<fit>",
        material=material,
        parameters=parameters,
        tests=tests,
        options=options,
        source=data.get("source"),
    )


def _start_material(material: Material) -> Material:
    # The fit works on I0 read with p' in Pa, so that fitted values and bounds are SI.
    if material.I0_pressure_unit != "Pa":
        material = material.with_values(I0=material.I0_si, I0_pressure_unit="Pa")
    return material


def _keys(doc: Document, mapping: dict, allowed, path: tuple, required=()) -> None:
    check_keys(doc, mapping, allowed, path, required)


def _parameters(doc: Document, raw: Any, material: Material) -> tuple[ParameterSpec, ...]:
    where = ("parameters",)
    if not isinstance(raw, dict) or not raw:
        raise doc.error("expected a mapping of material field to {bounds: [low, high]}, e.g. M: {bounds: [1.2, 2.8]}", where)
    out = []
    for name, body in raw.items():
        path = where + (name,)
        fittable = fittable_fields()
        if name not in fittable:
            tail = did_you_mean(str(name), fittable) or f"; fittable fields: {', '.join(fittable)}"
            if name in ("e_min", "e_max", "relative_density"):
                tail = "; the density is fixed per specimen: give each test its own void_ratio under 'material'"
            raise doc.error(f"'{name}' cannot be fitted{tail}", path)
        if not isinstance(body, dict):
            raise doc.error("expected {bounds: [low, high]} with optional start and scale: log", path)
        _keys(doc, body, PARAMETER_KEYS, path, required=("bounds",))
        dim = fittable[name]
        bounds = body["bounds"]
        if not isinstance(bounds, list) or len(bounds) != 2:
            raise doc.error(f"bounds are a list of two values, e.g. [{units.describe(dim)}, ...]", path + ("bounds",))
        low, high = (_quantity(doc, b, dim, path + ("bounds", i)) for i, b in enumerate(bounds))
        if not low < high:
            raise doc.error(f"the lower bound must be below the upper one, got [{low:g}, {high:g}] (SI)", path + ("bounds",))
        scale = body.get("scale", "linear")
        if scale not in ("linear", "log"):
            raise doc.error(f"scale is 'linear' or 'log', got {scale!r}", path + ("scale",))
        if scale == "log" and not low > 0:
            raise doc.error("a log-scaled parameter needs a positive lower bound", path + ("bounds", 0))
        start = None
        if "start" in body:
            start = _quantity(doc, body["start"], dim, path + ("start",))
            if not low <= start <= high:
                raise doc.error(f"the start {start:g} lies outside the bounds [{low:g}, {high:g}] (SI)", path + ("start",))
        for i, value in enumerate((low, high)):
            # Each bound must make a valid material, so that no trial point fails the physical checks.
            try:
                derive_material(material, {name: units.SI(value)}, Document({}, doc.file), ())
            except InputError as exc:
                raise doc.error(f"the bound {value:g} (SI) makes an invalid material: {exc.message}", path + ("bounds", i)) from None
        out.append(ParameterSpec(name, low, high, scale == "log", start))
    return tuple(out)


def _quantity(doc: Document, value: Any, dim, path: tuple) -> float:
    try:
        number = units.to_si(value, dim)
    except units.UnitError as exc:
        raise doc.error(str(exc), path) from None
    return number


def _options(doc: Document, raw: Any) -> FitOptions:
    where = ("options",)
    if raw is None:
        return FitOptions()
    if not isinstance(raw, dict):
        raise doc.error("expected a mapping of options (loss, starts, polish, tolerance, accuracy, seed)", where)
    _keys(doc, raw, OPTION_KEYS, where)
    out = FitOptions()
    changes: dict[str, Any] = {}
    if "loss" in raw:
        if raw["loss"] not in LOSSES:
            raise doc.error(f"loss is one of {', '.join(LOSSES)}, got {raw['loss']!r}", where + ("loss",))
        changes["loss"] = raw["loss"]
    for key, lo, hi in WHOLE_NUMBER_OPTIONS:
        if key in raw:
            value = raw[key]
            if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
                raise doc.error(f"expected a whole number from {lo} to {hi}, got {value!r}", where + (key,))
            changes[key] = value
    if "outlier_scale" in raw:
        frac = _quantity(doc, raw["outlier_scale"], units.DIMENSIONLESS, where + ("outlier_scale",))
        if not 0 < frac <= 1:
            raise doc.error(f"outlier_scale is a fraction of the test's scale in (0, 1], e.g. 2 %, got {frac:g}", where + ("outlier_scale",))
        changes["outlier_scale"] = frac
    if "noise" in raw:
        noise = raw["noise"]
        dims = {"q": units.PRESSURE, "axial_strain": units.DIMENSIONLESS}
        if not isinstance(noise, dict):
            raise doc.error("expected the noise's standard deviation per quantity, e.g. {q: 2 kPa, axial_strain: 0.01 %}", where + ("noise",))
        _keys(doc, noise, tuple(dims), where + ("noise",))
        given = []
        for key, value in noise.items():
            sd = _quantity(doc, value, dims[key], where + ("noise", key))
            if not sd > 0:
                raise doc.error(f"the noise's standard deviation must be positive, got {sd:g}", where + ("noise", key))
            given.append((key, sd))
        changes["noise"] = tuple(given)
    if "data_tolerance" in raw:
        frac = _quantity(doc, raw["data_tolerance"], units.DIMENSIONLESS, where + ("data_tolerance",))
        if not 0 < frac <= 10:
            raise doc.error(f"data_tolerance is a relative difference, e.g. 10 % (at most 1000 %), got {frac:g}", where + ("data_tolerance",))
        changes["data_tolerance"] = frac
    if "tolerance" in raw:
        tol = _quantity(doc, raw["tolerance"], units.DIMENSIONLESS, where + ("tolerance",))
        if not 1e-15 <= tol <= 1e-2:
            raise doc.error(f"tolerance must lie between 1e-15 and 1e-2, got {tol:g}", where + ("tolerance",))
        changes["tolerance"] = tol
    if "accuracy" in raw:
        if raw["accuracy"] not in ACCURACY_PRESETS:
            raise doc.error(f"accuracy is one of {', '.join(ACCURACY_PRESETS)}, got {raw['accuracy']!r}", where + ("accuracy",))
        changes["accuracy"] = raw["accuracy"]
    if "search_accuracy" in raw:
        value = raw["search_accuracy"]
        if value not in ACCURACY_PRESETS and value != "same":
            raise doc.error(
                f"search_accuracy is one of {', '.join(ACCURACY_PRESETS)}, or 'same' (the protocols' own), got {value!r}",
                where + ("search_accuracy",),
            )
        changes["search_accuracy"] = None if value == "same" else value
    if "cross_validate" in raw:
        if not isinstance(raw["cross_validate"], bool):
            raise doc.error("expected true or false", where + ("cross_validate",))
        changes["cross_validate"] = raw["cross_validate"]
    out = replace(out, **changes)
    if out.polish > out.starts:
        out = replace(out, polish=out.starts)
    return out


def _sub_document(doc: Document, prefix: tuple) -> Document:
    """The part of doc under prefix as a document of its own, keeping the lines of the fit file."""
    node = doc.data
    for key in prefix:
        node = node[key]
    n = len(prefix)
    lines = {path[n:]: line for path, line in doc.lines.items() if path[:n] == prefix}
    return Document(node, doc.file, lines)


def _test(doc: Document, raw: Any, where: tuple, base_dir: Path, material: Material, options: FitOptions) -> TestSpec:
    if not isinstance(raw, dict):
        raise doc.error("a test is a mapping with 'protocol' and 'data'", where)
    _keys(doc, raw, TEST_KEYS, where, required=("protocol", "data"))
    name = str(raw.get("name") or f"test{where[-1] + 1}")
    own = raw.get("material") or {}
    if not isinstance(own, dict):
        raise doc.error("a test's material holds its own fixed fields, e.g. {void_ratio: 0.524}", where + ("material",))
    if "base" in own:
        raise doc.error("a test's material only changes fields of the fit's material; remove 'base'", where + ("material", "base"))
    test_material = derive_material(material, own, doc, where + ("material",)) if own else material

    proto_raw = raw["protocol"]
    if isinstance(proto_raw, str):
        proto_file = _resolve(base_dir, proto_raw)
        if not proto_file.is_file():
            raise doc.error(f"protocol file '{proto_raw}' not found (looked in {proto_file.parent})", where + ("protocol",))
        proto_doc = load_file(proto_file)
        proto_base = proto_file.parent
    elif isinstance(proto_raw, dict):
        proto_doc = _sub_document(doc, where + ("protocol",))
        proto_base = base_dir
    else:
        raise doc.error("expected a protocol file name or an inline protocol mapping", where + ("protocol",))
    if isinstance(proto_doc.data, dict):
        # The fit's material replaces the protocol's in any case: whatever it names (a placeholder such as
        # `material: MATERIAL`, or none) stands in for validation only.
        placeholder = {"base": PLACEHOLDER_MATERIAL} | {k: units.SI(v) for k, v in test_material.law_values}
        proto_doc = Document(dict(proto_doc.data, material=placeholder), proto_doc.file, proto_doc.lines)
    protocol = protocol_from_document(proto_doc, base_dir=proto_base)
    protocol = replace(protocol, material=test_material)
    missing = missing_law_parameters(protocol.law, test_material)
    if missing:
        raise doc.error(missing, ("material",))
    if options.accuracy is not None:
        protocol = protocol.with_solver(SolverSettings.preset(options.accuracy))

    columns = parse_columns(raw.get("columns"), doc.file or "<fit>")
    data_raw = raw["data"]
    if not isinstance(data_raw, str):
        raise doc.error("expected the path of a CSV data file", where + ("data",))
    data_file = _resolve(base_dir, data_raw)
    try:
        data = read_lab_data(data_file, columns)
    except InputError as exc:
        if exc.path and exc.path[0] == "columns":
            raise doc.error(exc.message, where + exc.path) from None
        raise
    sha = hashlib.sha256(data_file.read_bytes()).hexdigest()

    compare = raw.get("compare", "auto")
    if compare not in COMPARE:
        raise doc.error(f"compare is one of {', '.join(COMPARE)}, got {compare!r}", where + ("compare",))
    if compare in ("axial_strain_vs_time", "q_vs_time") and not data.has("time"):
        raise doc.error(f"compare: {compare} needs a time column in {data.file}", where + ("compare",))
    if not data.has("time"):
        _check_timeless(doc, protocol, where, data.file)

    weight = raw.get("weight", 1.0)
    if isinstance(weight, bool) or not isinstance(weight, (int, float)) or not weight > 0 or not math.isfinite(weight):
        raise doc.error(f"weight must be a positive number, got {weight!r}", where + ("weight",))
    time_offset = 0.0
    if "time_offset" in raw:
        time_offset = _quantity(doc, raw["time_offset"], units.TIME, where + ("time_offset",))

    window, kept = _window(doc, raw.get("window"), where + ("window",), data)
    selected = data.select(kept)
    if selected.size < 2:
        raise doc.error(f"the window keeps {selected.size} of {data.size} rows of {data.file}; widen it", where + ("window",))
    return TestSpec(
        name=name,
        protocol=protocol,
        data=selected,
        compare=compare,
        weight=float(weight),
        time_offset=time_offset,
        window=window,
        rows_outside_window=int(data.size - selected.size),
        own_material=tuple(own.items()),
        data_sha256=sha,
        all_data=data,
    )


def _resolve(base_dir: Path, name: str) -> Path:
    path = Path(name)
    return path if path.is_absolute() else base_dir / path


def _check_timeless(doc: Document, protocol: Protocol, where: tuple, file: str) -> None:
    for stage in protocol.stages:
        if stage.kind == "consolidate":
            continue
        if stage.kind != "strain_rate" or stage.rate is None or stage.rate <= 0:
            raise doc.error(
                f"{file} has no time column, so only loading at a positive strain rate can be compared (q against "
                f"axial strain); stage {stage.label} is a {stage.kind} stage: add a time column or leave that stage out",
                where + ("protocol",),
            )


def _window(doc: Document, raw: Any, where: tuple, data: LabData):
    import numpy as np

    keep = np.ones(data.size, dtype=bool)
    if raw is None:
        return (), keep
    if not isinstance(raw, dict):
        raise doc.error("expected e.g. {axial_strain: [0, 2.6 %]} or {time: [0, 2 h]}", where)
    dims = {"axial_strain": units.DIMENSIONLESS, "time": units.TIME, "q": units.PRESSURE}
    _keys(doc, raw, tuple(dims), where)
    window = []
    for key, bounds in raw.items():
        if not isinstance(bounds, list) or len(bounds) != 2:
            raise doc.error("a window is [low, high]", where + (key,))
        if not data.has(key):
            raise doc.error(f"{data.file} has no {key} column to window on", where + (key,))
        low, high = (_quantity(doc, b, dims[key], where + (key, i)) for i, b in enumerate(bounds))
        if not low < high:
            raise doc.error("the window's low end must be below its high end", where + (key,))
        keep &= (data[key] >= low) & (data[key] <= high)
        window.append((key, low, high))
    return tuple(window), keep


def _check_parameters_reach(doc: Document, parameters: tuple[ParameterSpec, ...], tests: tuple[TestSpec, ...]) -> None:
    """Every fitted parameter is read by the law of at least one test (the law says which it reads)."""
    for p in parameters:
        laws = {t.protocol.law.name: t.protocol.law for t in tests}
        if not any(p.name in law.parameters for law in laws.values()):
            names = ", ".join(laws)
            raise doc.error(
                f"'{p.name}' is not read by the law every test runs ({names}); remove it from the parameters, or run a test "
                "under a law that reads it",
                ("parameters", p.name),
            )