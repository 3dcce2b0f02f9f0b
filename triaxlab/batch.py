"""Many parameter sets of one protocol at once: `run_batch(protocol, table) -> BatchResult`.

The table maps `--set` paths to one value per case. The cases are validated one
by one, exactly as `triaxlab run --set` would validate them, and solved together:
stage by stage, each stage kind that allows it (strain control, relaxation, creep
at constant q) in one model evaluation for all cases. A case's results are those
of running it alone.
"""

from __future__ import annotations

from dataclasses import replace
from functools import cached_property
from pathlib import Path
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from . import units
from .errors import InputError
from .gcpause import collector_paused
from .model import GAMMA_PER_AXIAL, StressPath, parameters_at, stack_parameters
from .overrides import parse_path, with_values
from .protocol import Protocol, protocol_from_document
from .result import SPECIMEN_DATASETS, Result
from .sequencer import RAW_FIELDS, StageRun, StitchPlan, run_stages_many
from .solve.common import Context, chunks
from .yamlsource import Document

#: the fields of the per-stage table of a batch, (cases, stages) arrays
STAGE_TABLE = ("start_time", "end_time", "axial_strain_end", "q_end")


class BatchResult:
    """The results of many cases of one protocol, as arrays indexed by case.

    `data[name]` holds every case's samples end to end: case i's are
    `data[name][offsets[i]:offsets[i + 1]]` (`samples(name, i)`), and `case` says
    whose each sample is. `status[i]` is a run's status ("complete", "runaway",
    "model_limit", "limit", "unreachable") or "failed" for a case whose inputs were
    refused, with `message[i]` saying why. `batch[i]` is case i's full Result, the
    same as `triaxlab.run` gives for it; `solution(i)` is its stages as solved.
    The datasets and the stage table are built when first read: a caller that
    reads only the stages (a fit's forward model) pays nothing for them.
    """

    def __init__(self, table: dict[str, np.ndarray], status: np.ndarray, message: list[str], cases: list[Any], errors: list[Exception | None]):
        self.table = table
        self.status = status
        self.message = message
        self._cases = cases  # per case: (protocol, runs, ctx), or None where it failed
        self._errors = errors  # per case: why it failed (validation or solve), or None

    @cached_property
    def data(self) -> "BatchData":
        """A read-only mapping of dataset name to every case's samples, end to end."""
        return BatchData(self._cases)

    @property
    def offsets(self) -> np.ndarray:
        return self.data.offsets

    @cached_property
    def stage_table(self) -> dict[str, np.ndarray]:
        """STAGE_TABLE field -> (cases, stages), NaN where a stage did not run."""
        n = len(self._cases)
        n_stages = max((len(c[0].stages) for c in self._cases if c is not None), default=0)
        table = {name: np.full((n, n_stages), np.nan) for name in STAGE_TABLE}
        for i, c in enumerate(self._cases):
            if c is None:
                continue
            for r in c[1]:
                table["start_time"][i, r.index] = r.t_start
                if r.output.t.size:
                    t_end, gamma, q, _ = r.output.end
                    table["end_time"][i, r.index] = r.t_start + t_end
                    table["axial_strain_end"][i, r.index] = gamma / GAMMA_PER_AXIAL
                    table["q_end"][i, r.index] = q
        return table

    def solution(self, i: int) -> "tuple[list[StageRun], Context]":
        """Case i's stages as solved and the context they were solved in; raises why the case failed.

        An InputError is a case that was refused or cannot run (the message `triaxlab run`
        would give); any other exception is a fault, raised as it was.
        """
        if self._cases[i] is None:
            raise self._errors[i]
        _, runs, ctx = self._cases[i]
        return runs, ctx

    def __len__(self) -> int:
        return self.status.size

    @property
    def case(self) -> np.ndarray:
        """The case of each sample of `data`."""
        return np.repeat(np.arange(len(self)), np.diff(self.offsets))

    @property
    def ok(self) -> np.ndarray:
        """True for the cases that ran to their last stage."""
        return self.status == "complete"

    def samples(self, name: str, i: int) -> np.ndarray:
        """Case i's samples of dataset `name`."""
        return self.data[name][self.offsets[i] : self.offsets[i + 1]]

    def final(self, name: str) -> np.ndarray:
        """Each case's last sample of dataset `name` (NaN for a failed case)."""
        return self.data.last(name)

    def __getitem__(self, i: int) -> Result:
        """Case i's Result, with its stage table and provenance (built on demand)."""
        return self.result(i)

    def result(self, i: int, *, provenance: bool = True) -> Result:
        """Case i's Result; without provenance (the protocol, versions) where only its data and stages matter."""
        from .api import result_of

        if not -len(self) <= i < len(self):
            raise IndexError(f"case {i} of a batch of {len(self)}")
        i %= len(self)
        if self._cases[i] is None:
            raise InputError(self.message[i], file=f"case {i}")
        protocol, runs, ctx = self._cases[i]
        data = self.data.case(i)
        if protocol.specimen is None:
            data = {k: v for k, v in data.items() if k not in _SPECIMEN}
        return result_of(protocol, runs, ctx, data, provenance=provenance)


_SPECIMEN = tuple(SPECIMEN_DATASETS)


def run_batch(
    protocol: Protocol | str | Path | Mapping[str, Any],
    table: Mapping[str, Sequence[Any]],
    *,
    accuracy: str | None = None,
) -> BatchResult:
    """Run one protocol for many parameter sets together.

    Parameters
    ----------
    protocol: as for `triaxlab.run` (a Protocol, a file path, YAML text or a mapping).
    table: `--set` paths to one value per case, all of one length, e.g.
        {"material.M": [1.2, 1.3], "initial.cell_pressure": ["50 kPa", "100 kPa"]}.
        Numbers are SI (as a study's values); strings may carry their unit ("50 kPa").
    accuracy: a solver preset for every case, overriding the protocol's.

    A case whose inputs are refused is "failed" with the message `triaxlab run`
    would give; the other cases run.
    """
    from .api import document_from_any

    columns, n = _columns(table)
    doc, base_dir = document_from_any(protocol)
    with collector_paused():
        protocols = _protocols(doc, base_dir, columns, n, accuracy)
        if isinstance(protocol, Protocol) and accuracy is None:
            # A Protocol's solver may differ from its document's (an accuracy given when it was loaded).
            protocols = [replace(p, solver=protocol.solver) if isinstance(p, Protocol) else p for p in protocols]
        return solve_protocols(protocols, columns)


def solve_protocols(protocols: list[Protocol | Exception], columns: dict[str, np.ndarray] | None = None) -> BatchResult:
    """Solve validated protocols together (an Exception in the list is a case that failed validation)."""
    valid = [i for i, p in enumerate(protocols) if isinstance(p, Protocol)]
    outcomes = run_stages_many([protocols[i] for i in valid])
    n = len(protocols)
    cases: list[Any] = [None] * n
    errors: list[Exception | None] = [p if isinstance(p, Exception) else None for p in protocols]
    message = [str(p) if isinstance(p, Exception) else "" for p in protocols]
    status = np.array(["failed"] * n, dtype=object)
    for i, outcome in zip(valid, outcomes):
        if isinstance(outcome, Exception):
            errors[i] = outcome
            message[i] = str(outcome) if isinstance(outcome, InputError) else f"{type(outcome).__name__}: {outcome}"
            continue
        runs, _ = outcome
        cases[i] = (protocols[i],) + tuple(outcome)
        stopped = next((r for r in runs if r.output.status != "ok"), None)
        status[i] = "complete" if stopped is None else str(stopped.output.status)
        if stopped is not None:
            message[i] = f"stage {stopped.index} ({stopped.label}): {stopped.output.reason}"
    return BatchResult(dict(columns or {}), status.astype(str), message, cases, errors)


class BatchData(Mapping):
    """Every case's datasets end to end (case i's at offsets[i]:offsets[i + 1]), as a read-only mapping.

    The raw solution (time, strains, q, rates, stages) is joined end to end when
    first read, and the datasets derived from it (p', q^s, q^v, I, ...) are evaluated
    when first read, for all cases of one model in one vectorised pass; a batch read
    for its final values (`last`) or one case at a time (`case`) copies and
    evaluates only those rows.
    """

    def __init__(self, cases: list):
        valid = [i for i, c in enumerate(cases) if c is not None]
        self._plan = StitchPlan([(cases[i][1], cases[i][0].initial_pressure, cases[i][0].confining, cases[i][2].law.initial_state(cases[i][2].par)) for i in valid])
        self._raw_names = RAW_FIELDS + self._plan.state_names
        self._run_of = np.full(len(cases), -1, dtype=np.int64)  # each case's place among the runs joined
        self._run_of[valid] = np.arange(len(valid))
        sizes = np.zeros(len(cases), dtype=np.int64)
        sizes[valid] = self._plan.sizes
        self.offsets = np.concatenate([[0], np.cumsum(sizes)])
        self._cases = cases
        self._cache: dict[str, np.ndarray] = {}
        # Cases of one model (law, switches and path) are derived together: (kind, law, members, stacked parameters).
        groups: dict[tuple, list[int]] = {}
        for i, c in enumerate(cases):
            if c is not None:
                groups.setdefault((c[2].path.kind, c[2].law, c[2].par.cap_quasi_static), []).append(i)
        self._groups = [(key[0], key[1], members, stack_parameters([cases[i][2].par for i in members])) for key, members in groups.items()]
        self._group_of = np.full(len(cases), -1, dtype=np.int64)
        self._index_in_group = np.zeros(len(cases), dtype=np.int64)
        for g, (_, _, members, _) in enumerate(self._groups):
            self._group_of[members] = g
            self._index_in_group[members] = np.arange(len(members))
        # Per group, the datasets of the other groups' laws that its own law does not have.
        own = [{d.name for d in law.datasets + law.state} for _, law, _, _ in self._groups]
        every = set().union(*own) if own else set()
        self._foreign = [every - mine for mine in own]
        self._specimen = [i for i, c in enumerate(cases) if c is not None and c[0].specimen is not None]
        probe = self._derive(np.zeros(0, dtype=np.int64), self._plan.join([])) if self._groups else {}
        # The cycle dataset exists for protocols with cycles, as in a single run's result.
        cyclic = any(c is not None and c[0].cyclic for c in cases)
        names = [name for name in probe if cyclic or name != "cycle"]
        self._names = tuple(dict.fromkeys(names + (list(_SPECIMEN) if self._specimen else [])))

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self._cache:
            if name not in self._names:
                raise KeyError(name)
            self._join_all()
            if name not in self._cache:
                self._cache.update(self._derive_all())
        return self._cache[name]

    def _join_all(self) -> None:
        """The raw solution of every case, end to end (joined when first needed)."""
        if "time" not in self._cache:
            self._cache.update(self._plan.join())

    def __iter__(self):
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)

    def case(self, i: int) -> dict[str, np.ndarray]:
        """Case i's datasets (only its own rows evaluated, unless everything was already)."""
        sl = slice(int(self.offsets[i]), int(self.offsets[i + 1]))
        # A batch that mixes laws holds every law's datasets; a case has its own law's only.
        names = [name for name in self._names if name not in self._foreign[self._group_of[i]]]
        if all(name in self._cache for name in names):
            return {name: self._cache[name][sl] for name in names}
        rows = np.arange(sl.start, sl.stop)
        raw = {k: self._cache[k][sl] for k in self._raw_names} if "time" in self._cache else self._plan.join([self._run_of[i]])
        return {name: values for name, values in self._derive(rows, raw).items() if name not in self._foreign[self._group_of[i]]}

    def last(self, name: str) -> np.ndarray:
        """Each case's last sample of `name`, NaN for a case without samples."""
        out = np.full(len(self._cases), np.nan)
        has = np.diff(self.offsets) > 0
        if name in self._cache:
            out[has] = self._cache[name][self.offsets[1:][has] - 1]
        elif name in self._names:
            raw = self._plan.last_samples(self._run_of[has])
            out[has] = raw[name] if name in raw else self._derive(self.offsets[1:][has] - 1, raw)[name]
        else:
            raise KeyError(name)
        return out

    def _case_of(self, rows: np.ndarray) -> np.ndarray:
        return np.searchsorted(self.offsets, rows, side="right") - 1

    def _derive(self, rows: np.ndarray, raw: dict[str, np.ndarray] | None = None) -> dict[str, np.ndarray]:
        """Every dataset at the given rows (samples of any cases), in one evaluation per model; `raw`,
        where given, is the raw solution at those rows (else it is read from the joined solution)."""
        from .api import derive_fields, specimen_fields

        rows = np.asarray(rows, dtype=np.int64)
        if raw is None:
            self._join_all()
            raw = {k: self._cache[k][rows] for k in self._raw_names}
        case = self._case_of(rows)
        out: dict[str, np.ndarray] = {}
        groups = self._group_of[case] if rows.size else np.zeros(0, dtype=np.int64)
        for g, (kind, law, _, stacked) in enumerate(self._groups):
            mine = np.nonzero(groups == g)[0] if len(self._groups) > 1 else slice(None)
            owner = self._index_in_group[case[mine]]
            part = derive_fields(law, parameters_at(stacked, owner), StressPath(kind, 0.0), {k: v[mine] for k, v in raw.items()})
            for name, values in part.items():
                if name not in out:
                    out[name] = np.full(rows.size, np.nan) if values.dtype.kind == "f" else np.zeros(rows.size, dtype=values.dtype)
                out[name][mine] = values
        if self._specimen:
            for name in _SPECIMEN:
                out[name] = np.full(rows.size, np.nan)
            for i in self._specimen:
                mine = np.nonzero(case == i)[0]
                if mine.size:
                    for name, values in specimen_fields(self._cases[i][0].specimen, {k: v[mine] for k, v in out.items()}).items():
                        out[name][mine] = values
        return out

    def _derive_all(self) -> dict[str, np.ndarray]:
        """Every dataset for every sample, a piece at a time (large temporaries cost more than the arithmetic)."""
        total = int(self.offsets[-1])
        out: dict[str, np.ndarray] = {}
        for sl in chunks(total):
            part = self._derive(np.arange(sl.start, sl.stop), {k: self._cache[k][sl] for k in self._raw_names})
            for name, values in part.items():
                if name in self._raw_names:
                    continue
                if name not in out:
                    out[name] = np.empty(total, dtype=values.dtype)
                out[name][sl] = values
        return out


def _columns(table: Mapping[str, Sequence[Any]]) -> tuple[dict[str, np.ndarray], int]:
    if not isinstance(table, Mapping) or not table:
        raise InputError("the table must map --set paths to lists of values, e.g. {'material.M': [1.2, 1.3]}", file="table=")
    columns: dict[str, np.ndarray] = {}
    n = None
    for key, values in table.items():
        try:
            parse_path(str(key))
        except ValueError as exc:
            raise InputError(f"bad key: {exc}", file=f"table[{key!r}]") from None
        if isinstance(values, (str, bytes)) or not hasattr(values, "__len__"):
            raise InputError("expected a list of values, one per case", file=f"table[{key!r}]")
        arr = np.asarray(values)
        if arr.ndim != 1:
            raise InputError(f"expected one value per case (a flat list), got an array of shape {arr.shape}", file=f"table[{key!r}]")
        if n is not None and arr.size != n:
            raise InputError(f"has {arr.size} values where the other columns have {n}; give one value per case in every column", file=f"table[{key!r}]")
        n = arr.size
        columns[str(key)] = arr
    if not n:
        raise InputError("the table has no cases (its columns are empty)", file="table=")
    return columns, n


def _cell(value: Any) -> Any:
    """A table value as a protocol value: numbers are SI, strings carry their own unit."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, float, np.integer, np.floating)):
        return units.SI(float(value))
    if isinstance(value, (str, np.str_)):
        return str(value)
    return value


def _protocols(doc: Document, base_dir: Path, columns: dict[str, np.ndarray], n: int, accuracy: str | None) -> list[Protocol | Exception]:
    paths = {key: parse_path(key) for key in columns}
    # The base protocol must be valid by itself: a broken base is one error, not n.
    base = protocol_from_document(doc, None, accuracy, base_dir=base_dir)
    material_only = all(p[0] == "material" and len(p) > 1 for p in paths.values())
    from .materials import resolve_material

    loaded: dict = {}  # the named materials (a base most cases share), each found once
    out: list[Protocol | Exception] = []
    for i in range(n):
        values = [(paths[key], _cell(col[i]), f"table {key}[{i}]") for key, col in columns.items()]
        case_doc = with_values(doc, values)
        overrides = tuple(f"{key}={columns[key][i]}" for key in columns)
        try:
            if material_only:
                # Only the material differs from the base: the rest of the protocol is validated once.
                material = resolve_material(case_doc.data["material"], case_doc, ("material",), base_dir, loaded)
                out.append(replace(base, material=material, document=case_doc.data, overrides=overrides))
            else:
                out.append(replace(protocol_from_document(case_doc, None, accuracy, base_dir=base_dir), overrides=overrides))
        except InputError as exc:
            out.append(exc)
    return out

