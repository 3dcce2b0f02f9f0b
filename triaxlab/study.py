"""Study files: a base protocol and the parameters to vary, expanded lazily into cases.

```yaml
triaxlab_study: 1
name: creep-vs-pressure
protocol: ../quickstart.yaml           # relative to the study file
vary:                                  # a full product over the entries
  initial.cell_pressure: {log: [0.1 kPa, 1 MPa], num: 9}
  material.I0: [1e-8, 1e-7]            # a list (units allowed)
  zip:                                 # entries varied together, equal lengths
    material: [miho, toyoura]
    stages[0].strain_rate.rate: [0.0625 %/min, 0.005 %/min]
sample: {method: sobol, n: 64, seed: 1}   # optional: every entry a {linear|log: [lo, hi]} range
                                          # (method: saltelli: n (D + 2) cases and sensitivity.csv)
```
"""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

from . import units
from .errors import InputError
from .overrides import parse_path
from .yamlsource import Document, load_file
from .suggest import did_you_mean

STUDY_VERSION = 1
TOP_KEYS = ("triaxlab_study", "name", "description", "protocol", "vary", "sample", "outputs")
#: sobol and latin_hypercube fill the ranges; saltelli is Saltelli's design for Sobol' indices (sensitivity.py)
SAMPLERS = ("sobol", "latin_hypercube", "saltelli")
#: the most cases one axis (or a sampled study) may have, and a whole study
MAX_CASES = 10_000_000


@dataclass(frozen=True)
class Case:
    number: int
    values: tuple[tuple[str, Any], ...]  # (dotted path, value) in a stable order; numbers SI
    dimensions: tuple[Any, ...] = ()  # the unit dimension of each value (None for names)

    def assignments(self) -> list[str]:
        """--set assignments; a dimensional value carries its SI unit, as protocols require units."""
        out = []
        for i, (path, value) in enumerate(self.values):
            dim = self.dimensions[i] if i < len(self.dimensions) else None
            if dim is not None and isinstance(value, (int, float)) and not isinstance(value, bool):
                value = units.with_si_unit(float(value), dim)
            out.append(f"{path}={json.dumps(value)}")
        return out


@dataclass(frozen=True)
class Study:
    name: str
    description: str
    file: str
    protocol: Path
    parameters: tuple[str, ...]
    axes: tuple  # product entries: each a tuple of (paths, list of value tuples)
    sample: dict | None
    ranges: tuple  # for sampled studies: (path, lo, hi, log)
    quasi_static_rate: float = 1e-8
    dimensions: tuple = ()  # (path, unit dimension of its values or None)
    plot_output: str = "axial_strain_end"  # the output `sweep --plot` draws (outputs.plot)

    def _dims(self, paths) -> tuple:
        table = dict(self.dimensions)
        return tuple(table.get(p) for p in paths)

    @property
    def size(self) -> int:
        if self.sample:
            return _sample_size(self.sample, len(self.ranges))
        return math.prod(len(values) for _, values in self.axes)

    @property
    def sensitivity(self) -> bool:
        """Whether the study is Saltelli's design: its sweep ends with Sobol' indices of every output."""
        return bool(self.sample) and self.sample["method"] == "saltelli"

    def cases(self) -> Iterator[Case]:
        """The cases, one at a time: a study of 100,000 cases is never held in memory."""
        if self.sample:
            yield from self._sampled()
            return
        for n, combo in enumerate(itertools.product(*(values for _, values in self.axes))):
            pairs: list[tuple[str, Any]] = []
            for (paths, _), chosen in zip(self.axes, combo):
                pairs.extend(zip(paths, chosen))
            yield Case(n, tuple(pairs), self._dims(p for p, _ in pairs))

    def _sampled(self) -> Iterator[Case]:
        from scipy.stats import qmc

        d = len(self.ranges)
        seed = self.sample.get("seed", 0)
        if self.sample["method"] == "saltelli":
            from .sensitivity import saltelli_points

            points = saltelli_points([path for path, *_ in self.ranges], int(self.sample["n"]), seed)
        else:
            engine = qmc.Sobol(d, scramble=True, seed=seed) if self.sample["method"] == "sobol" else qmc.LatinHypercube(d, seed=seed)
            points = engine.random(int(self.sample["n"]))
        for n, row in enumerate(points):
            pairs = []
            for (path, lo, hi, log), u in zip(self.ranges, row):
                value = 10 ** (math.log10(lo) + u * (math.log10(hi) - math.log10(lo))) if log else lo + u * (hi - lo)
                pairs.append((path, float(value)))
            yield Case(n, tuple(pairs), self._dims(p for p, _ in pairs))


def _dimension(doc: Document, spec: Any, where: tuple):
    """The one unit dimension of a list's or range's values (None for names)."""
    if isinstance(spec, dict):
        items = [e for k in ("linear", "log") for e in (spec.get(k) or []) if isinstance(spec.get(k), list)]
    elif isinstance(spec, list):
        items = spec
    else:
        return None
    dims = set()
    for item in items:
        try:
            dims.add(units.parse_quantity(item).dimension)
        except units.UnitError:
            dims.add(None)
    if len(dims) > 1:
        raise doc.error("the values mix units of different dimensions (or numbers with and without units); give them all in one kind of unit", where)
    return next(iter(dims), None)


def _values(doc: Document, spec: Any, where: tuple, sampled: bool):
    """A list of values, or for sampled studies a (lo, hi, log) range."""
    if isinstance(spec, list):
        if sampled:
            raise doc.error("a sampled study varies ranges: write {linear: [lo, hi]} or {log: [lo, hi]}", where)
        if not spec:
            raise doc.error("the list of values is empty", where)
        return [_plain(doc, v, where + (i,)) for i, v in enumerate(spec)]
    if isinstance(spec, dict):
        kinds = [k for k in ("linear", "log") if k in spec]
        unknown = set(spec) - {"linear", "log", "num"}
        if unknown or len(kinds) != 1:
            raise doc.error("expected a list of values, or {linear: [lo, hi], num: N} or {log: [lo, hi], num: N}", where)
        kind = kinds[0]
        ends = spec[kind]
        if not isinstance(ends, list) or len(ends) != 2:
            raise doc.error(f"'{kind}' takes two end points, e.g. {kind}: [0.1 kPa, 1 MPa]", where + (kind,))
        lo, hi = (_number(doc, e, where + (kind, i)) for i, e in enumerate(ends))
        if kind == "log" and not (lo > 0 and hi > 0):
            raise doc.error("a log range needs positive end points", where + (kind,))
        if sampled:
            if "num" in spec:
                raise doc.error("a sampled study draws its own points: remove 'num'", where + ("num",))
            return (lo, hi, kind == "log")
        num = spec.get("num")
        if isinstance(num, bool) or not isinstance(num, int) or not 1 <= num <= MAX_CASES:
            raise doc.error(f"'num' must be a whole number from 1 to {MAX_CASES:,}", where + ("num",))
        if num == 1:
            return [lo]
        if kind == "linear":
            return [lo + (hi - lo) * i / (num - 1) for i in range(num)]
        return [10 ** (math.log10(lo) + (math.log10(hi) - math.log10(lo)) * i / (num - 1)) for i in range(num)]
    raise doc.error("expected a list of values or a range", where)


def _number(doc: Document, value: Any, where: tuple) -> float:
    try:
        return units.parse_quantity(value).value
    except units.UnitError as exc:
        raise doc.error(str(exc), where) from None


def _plain(doc: Document, value: Any, where: tuple):
    """Values go into the protocol as SI numbers, or as names (materials, path kinds)."""
    if isinstance(value, str):
        try:
            return units.parse_quantity(value).value
        except units.UnitError:
            return value
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return value
    raise doc.error(f"expected a number, a value with a unit or a name, got {value!r}", where)


def _check_path(doc: Document, key: str, where: tuple) -> None:
    try:
        parse_path(key)
    except ValueError as exc:
        raise doc.error(f"'{key}' is not a protocol field path: {exc}", where) from None


def load_study(path: str | Path) -> Study:
    doc = load_file(path)
    data = doc.data
    if not isinstance(data, dict):
        raise doc.error("a study file is a mapping", ())
    if data.get("triaxlab_study") != STUDY_VERSION:
        raise doc.error(f"a study file starts with 'triaxlab_study: {STUDY_VERSION}'", ("triaxlab_study",))
    for key in data:
        if key not in TOP_KEYS:
            raise doc.error(f"unknown key '{key}'{did_you_mean(key, TOP_KEYS)}", (key,))
    for key in ("protocol", "vary"):
        if key not in data:
            raise doc.error(f"missing required key '{key}'", ())
    base = Path(path).resolve().parent / str(data["protocol"])
    if not base.is_file():
        raise doc.error(f"protocol file '{base}' not found", ("protocol",))
    sample = data.get("sample")
    if sample is not None:
        if not isinstance(sample, dict) or sample.get("method") not in SAMPLERS:
            raise doc.error("expected {method: sobol, latin_hypercube or saltelli, n: N, seed: S}", ("sample",))
        n = sample.get("n")
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_CASES:
            raise doc.error(f"'n' must be a whole number from 1 to {MAX_CASES:,}", ("sample", "n"))
        seed = sample.get("seed", 0)
        if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**32:
            raise doc.error(f"'seed' must be a whole number from 0 to 2^32 - 1, got {seed!r}", ("sample", "seed"))
        unknown = set(sample) - {"method", "n", "seed"}
        if unknown:
            raise doc.error(f"unknown key '{sorted(unknown)[0]}' in sample", ("sample",))
    vary = data["vary"]
    if not isinstance(vary, dict) or not vary:
        raise doc.error("'vary' maps protocol fields to the values they take", ("vary",))
    axes, ranges, params, dims = [], [], [], []
    for key, spec in vary.items():
        where = ("vary", key)
        if key == "zip":
            if sample is not None:
                raise doc.error("a sampled study has no zip groups", where)
            if not isinstance(spec, dict) or not spec:
                raise doc.error("'zip' maps fields to lists of equal length", where)
            lists = []
            for sub, values in spec.items():
                _check_path(doc, sub, where + (sub,))
                lists.append(_values(doc, values, where + (sub,), False))
                params.append(sub)
                dims.append((sub, _dimension(doc, values, where + (sub,))))
            if len({len(v) for v in lists}) != 1:
                raise doc.error("the lists of a zip group must have equal lengths: " + ", ".join(f"{k}: {len(v)}" for k, v in zip(spec, lists)), where)
            axes.append((tuple(spec), list(zip(*lists))))
            continue
        _check_path(doc, key, where)
        params.append(key)
        dims.append((key, _dimension(doc, spec, where)))
        values = _values(doc, spec, where, sample is not None)
        if sample is not None:
            ranges.append((key, *values))
        else:
            axes.append(((key,), [(v,) for v in values]))
    rate = 1e-8
    outputs = data.get("outputs") or {}
    if not isinstance(outputs, dict):
        raise doc.error("expected a mapping, e.g. {quasi_static_rate: 1e-8 1/s, plot: q_jump_1}", ("outputs",))
    for key in outputs:
        if key not in ("quasi_static_rate", "plot"):
            raise doc.error(f"unknown key '{key}'{did_you_mean(str(key), ('quasi_static_rate', 'plot'), '; allowed: quasi_static_rate, plot')}", ("outputs", key))
    plot_output = outputs.get("plot", "axial_strain_end")
    if not isinstance(plot_output, str):
        raise doc.error("expected the name of an output column, e.g. q_jump_1", ("outputs", "plot"))
    if "quasi_static_rate" in outputs:
        try:
            rate = units.to_si(outputs["quasi_static_rate"], units.RATE)
        except units.UnitError as exc:
            raise doc.error(str(exc), ("outputs", "quasi_static_rate")) from None
    size = _sample_size(sample, len(ranges)) if sample is not None else math.prod(len(v) for _, v in axes)
    if size > MAX_CASES:
        raise doc.error(f"expands to {size:,} cases, more than {MAX_CASES:,}; split the study", ("vary",))
    return Study(
        name=str(data.get("name") or Path(path).stem),
        description=str(data.get("description", "")).strip(),
        file=str(path),
        protocol=base,
        parameters=tuple(params),
        axes=tuple(axes),
        sample=sample,
        ranges=tuple(ranges),
        quasi_static_rate=rate,
        dimensions=tuple(dims),
        plot_output=plot_output,
    )


def _sample_size(sample: dict, d: int) -> int:
    """The cases a sampled study runs: n, or for Saltelli's design n (D + 2)."""
    if sample["method"] == "saltelli":
        from .sensitivity import design_size

        return design_size(int(sample["n"]), d)
    return int(sample["n"])


def check_study(study: Study) -> None:
    """The base protocol must be valid on its own; a case whose values break it is recorded as failed."""
    from .protocol import load_protocol

    try:
        load_protocol(study.protocol)
    except InputError as exc:
        raise InputError(f"the base protocol is invalid: {exc}", file=study.file) from None
    first = next(study.cases(), None)
    if first is not None:
        # A typo in a varied key or a missing material file fails every case: say so before any runs.
        try:
            load_protocol(study.protocol, first.assignments())
        except InputError as exc:
            values = ", ".join(f"{k}={v}" for k, v in first.values)
            raise InputError(f"the first case ({values}) is invalid: {exc}", file=study.file) from None
