"""The Result of a run: the datasets of the contract, the stage table, and HDF5 input/output."""

from __future__ import annotations

import datetime as _dt
import functools
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .version import VERSION as __version__
from .atomic import atomic_hdf5
from .errors import EXIT_MODEL_LIMIT, EXIT_OK, InputError
from .model import GAMMA_PER_AXIAL
from .portable import portable_attributes

#: dataset -> (units, long_name), in the order they are written
DATASETS: dict[str, tuple[str, str]] = {
    "time": ("s", "time since the start of the protocol"),
    "stage": ("1", "index of the stage each sample belongs to"),
    "axial_strain": ("1", "axial strain (compression positive)"),
    "shear_strain": ("1", "shear strain gamma = sqrt(3)/2 * axial strain"),
    "shear_strain_rate": ("1/s", "shear strain rate"),
    "deviatoric_stress": ("Pa", "deviatoric stress q"),
    "mean_effective_stress": ("Pa", "mean effective stress p'"),
    "quasi_static_stress": ("Pa", "quasi-static deviatoric stress q^s (reference curve)"),
    "viscous_stress": ("Pa", "viscous deviatoric stress q^v"),
    "friction": ("1", "friction coefficient mu = q/(sqrt(3) p')"),
    "mobilized_friction": ("1", "mobilized friction coefficient mu_m"),
}
#: datasets written when the protocol gives the specimen's size
SPECIMEN_DATASETS: dict[str, tuple[str, str]] = {
    "axial_displacement": ("m", "axial displacement of the top cap (axial strain times the initial height)"),
    "axial_force": ("N", "axial force on the specimen, (q + sigma3) times its current area"),
    "deviator_force": ("N", "deviator force q times the current area, as an internal load cell reads it"),
}
#: written when the protocol has cyclic stages
CYCLE_DATASETS: dict[str, tuple[str, str]] = {
    "cycle": ("1", "cycle of the cyclic stage each sample belongs to (1, 2, ...; 0 outside cycles)"),
}
#: the datasets a result has only when its protocol asks for them
OPTIONAL_DATASETS = {**SPECIMEN_DATASETS, **CYCLE_DATASETS}
STAGE_COLUMNS = (
    "kind", "origin", "start_time", "end_time", "reason", "status",
    "axial_strain_end", "q_end", "max_inertial_ratio", "max_viscous_share", "notes", "label", "cycle",
)
#: the separators and time units an export may use
CSV_SEPARATORS = (",", ";", "\t")
TIME_UNITS = {"s": 1.0, "min": 60.0, "h": 3600.0, "d": 86400.0}
#: the stages table's columns as files before the rename held them (`label` was the location, `name` the user's text)
_OLD_STAGE_COLUMNS = {"origin": "label", "label": "name"}


@dataclass
class StageRecord:
    index: int
    kind: str
    origin: str  # where in the protocol the stage came from, e.g. "stages[3]" or "stages[4].repeat.stages[0] (2/3)"
    start_time: float
    end_time: float
    reason: str
    status: str
    axial_strain_end: float
    q_end: float
    max_inertial_ratio: float  # largest I / I0 in the stage
    max_viscous_share: float  # largest |q^v| over the largest |q| of the stage (its starting state included)
    notes: str = ""
    label: str = ""  # the user's own label of the stage (label: in the protocol)
    cycle: int = 0  # the cycle of a cyclic stage this stage is a leg of; 0 outside cycles

    def as_dict(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in ("index",) + STAGE_COLUMNS}


@dataclass
class Result:
    """One run's datasets, its stages and its provenance.

    `result["deviatoric_stress"]` is a dataset (SI, one value a sample; the names are
    in docs/protocol.md), `result.stages` the per-stage records (status, reason, end
    values), `result.attrs` the provenance written with the file (protocol, material,
    versions, the law that ran). `result.stage_samples(i)` gives stage i's samples.
    `attrs` may be given as a function of no arguments that returns them: it is
    called when they are first read (a run kept in memory never pays for its JSON).
    """

    data: dict[str, np.ndarray]
    stages: list[StageRecord]
    attrs: dict[str, Any] = field(default_factory=dict)  # a property below: built when first read
    warnings: list[str] = field(default_factory=list)
    #: the error estimate of run(..., verify=True): a verify.Verification
    verification: Any = None
    #: name -> (unit, meaning) of the datasets the law that ran adds (its internal state's included)
    law_datasets: dict[str, tuple[str, str]] = field(default_factory=dict)
    #: the law that ran (None where a file names a law not registered here)
    law: Any = None
    #: the Protocol that ran, for a run kept in memory (a result read from a file has only its attrs)
    protocol: Any = None

    @property
    def status(self) -> str:
        for s in self.stages:
            if s.status != "ok":
                return s.status
        return "complete"

    @property
    def complete(self) -> bool:
        return self.status == "complete"

    @property
    def exit_code(self) -> int:
        return EXIT_OK if self.complete else EXIT_MODEL_LIMIT

    @property
    def stopped_reason(self) -> str | None:
        for s in self.stages:
            if s.status != "ok":
                return f"stage {s.index} ({s.origin}): {s.reason}"
        return None

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[name]

    def _described(self) -> dict[str, tuple[str, str]]:
        """name -> (unit, description) of every dataset this result has."""
        return DATASETS | {k: v for k, v in self.law_datasets.items() if k in self.data} | {k: v for k, v in OPTIONAL_DATASETS.items() if k in self.data}

    def stage_samples(self, index: int, *, from_start: bool = False) -> np.ndarray:
        """The indices of stage `index`'s samples, in order.

        A stage's own samples are those recorded with its index. A stage that starts
        without a jump shares its first state with the previous stage's last sample,
        which is not repeated; stage 0 also holds the isotropic start. With
        from_start, the samples run from the state at the stage's start after any
        jump: the shared sample is included, and stage 0's isotropic start is left
        out where stage 0 jumps from it at once.
        """
        own = np.nonzero(self.data["stage"] == index)[0]
        if not from_start or not own.size:
            return own
        t = self.data["time"]
        if index == 0:
            return own[1:] if own.size > 1 and t[own[0]] == t[own[1]] else own
        start = self.stages[index].start_time if index < len(self.stages) else t[own[0]]
        return np.concatenate([[own[0] - 1], own]) if t[own[0]] > start and own[0] > 0 else own

    # --- summaries -----------------------------------------------------------

    # --- views and exports ------------------------------------------------------

    def columns(self, units: str = "si") -> dict[str, tuple[str, np.ndarray]]:
        """name -> (unit, values) of every dataset, in SI or in lab units (%, kPa, %/min)."""
        if units not in ("si", "lab"):
            raise InputError(f"units is 'si' or 'lab', got {units!r}", file="units=")
        out = {}
        present = self._described()
        for name, (unit, _) in present.items():
            values = self.data[name]
            if units == "lab" and name in LAB_UNITS:
                unit, k = LAB_UNITS[name]
                values = values * k
            out[name] = (unit, values)
        return out

    def to_xarray(self):
        """An xarray Dataset: dimension `sample`, coordinates `time` and `stage`, units in the attributes."""
        try:
            import xarray as xr
        except ImportError:
            raise InputError("to_xarray needs xarray: pip install 'triaxlab[xarray]'", file="to_xarray()") from None
        coords = {"time": ("sample", self.data["time"], {"units": "s"}), "stage": ("sample", self.data["stage"])}
        variables = {
            name: ("sample", self.data[name], {"units": unit, "long_name": long_name})
            for name, (unit, long_name) in self._described().items()
            if name not in ("time", "stage")
        }
        return xr.Dataset(variables, coords=coords, attrs={k: v for k, v in self.attrs.items() if isinstance(v, (str, int, float))})

    def to_dataframe(self, units: str = "si"):
        """A pandas DataFrame, one row a sample, with the stage's label; column names carry their units."""
        try:
            import pandas as pd
        except ImportError:
            raise InputError("to_dataframe needs pandas: pip install pandas", file="to_dataframe()") from None
        cols = self.columns(units)
        frame = pd.DataFrame({f"{name} [{unit}]": values for name, (unit, values) in cols.items()})
        names = {s.index: s.label for s in self.stages}
        frame.insert(1, "stage label", [names.get(int(i), "") for i in self.data["stage"]])
        return frame

    def write_csv(
        self,
        path: str | Path,
        *,
        units: str = "si",
        overwrite: bool = False,
        sep: str = ",",
        decimal: str = ".",
        time_unit: str = "s",
        comments: bool = False,
        sidecar: bool = True,
    ) -> Path:
        """One CSV a spreadsheet opens as it is: the header row first (a column per dataset with its unit, the
        stage, its kind and label), one row a sample. The provenance goes to a sidecar, <file>.json (or, with
        comments, to '#' lines above the header). sep and decimal for the spreadsheets that want ';' and ',';
        time_unit: s, min, h or d. Returns the CSV's path (the sidecar is beside it, its name + .json).

        The header is what `triaxlab fit` and `--data` read, so an export reads back as lab data.
        """
        import csv

        from .atomic import atomic_output

        if sep not in CSV_SEPARATORS:
            raise InputError(f"the separator is one of {', '.join(repr(x) for x in CSV_SEPARATORS)}, got {sep!r}", file="--sep")
        if decimal not in (".", ","):
            raise InputError(f"the decimal mark is '.' or ',', got {decimal!r}", file="--decimal")
        if decimal == sep:
            raise InputError(f"the decimal mark {decimal!r} cannot also separate the columns; give --sep ';'", file="--decimal")
        if time_unit not in TIME_UNITS:
            raise InputError(f"the time unit is one of {', '.join(TIME_UNITS)}, got {time_unit!r}", file="--time-unit")
        dest = Path(path)
        side = dest.with_name(dest.name + ".json")
        check_destination(dest, overwrite)
        if sidecar and not comments:
            check_destination(side, overwrite)
        cols = self.columns(units)
        unit, k = cols["time"][0], 1.0
        if time_unit != "s":
            unit, k = time_unit, 1.0 / TIME_UNITS[time_unit]
        cols["time"] = (unit, self.data["time"] * k)
        names = {s.index: s.label for s in self.stages}
        kinds = {s.index: s.kind for s in self.stages}
        described = self._described()
        about = {"name": self.attrs.get("name", ""), "exported_by": f"triaxlab {__version__}", "units": units, "time_unit": time_unit,
                 "law": self.attrs.get("law", ""), "protocol_sha256": self.attrs.get("protocol_sha256", ""),
                 "material": self.attrs.get("material", ""), "created": self.attrs.get("created", ""), "columns": {f"{n} [{u}]": described.get(n, ("", ""))[1] for n, (u, _) in cols.items()}}
        with atomic_output(dest, overwrite=overwrite) as tmp, open(tmp, "w", newline="", encoding="utf-8") as fh:
            if comments:
                for key in ("name", "exported_by", "units", "law", "protocol_sha256", "created"):
                    fh.write(f"# {key}: {about[key]}\n")
            writer = csv.writer(fh, delimiter=sep)
            order = ["stage"] + [n for n in cols if n != "stage"]
            writer.writerow(["stage", "stage kind", "stage label"] + [f"{n} [{cols[n][0]}]" for n in order[1:]])
            stage = self.data["stage"]
            columns = [cols[n][1] for n in order[1:]]
            for i in range(stage.size):
                k_ = int(stage[i])
                cells = [repr(float(c[i])) for c in columns]
                if decimal == ",":
                    cells = [c.replace(".", ",") for c in cells]
                writer.writerow([k_, kinds.get(k_, ""), names.get(k_, "")] + cells)
        if sidecar and not comments:
            from .jsonout import dumps

            with atomic_output(side, overwrite=overwrite) as tmp:
                Path(tmp).write_text(dumps(about, indent=1) + "\n", encoding="utf-8")
        return dest

    def write_sheet_csv(self, path: str | Path, *, overwrite: bool = False, secant_strain: float | None = None) -> Path:
        """The test sheet as a CSV: the run's figures, then one row a stage; each column with its unit."""
        import csv

        from .atomic import atomic_output
        from .sheet import SHEET_RUN, SHEET_STAGE

        dest = Path(path)
        check_destination(dest, overwrite)
        sheet = self.sheet(secant_strain)
        with atomic_output(dest, overwrite=overwrite) as tmp, open(tmp, "w", newline="", encoding="utf-8") as fh:
            writer = csv.writer(fh)
            writer.writerow(["figure", "value", "unit", "meaning"])
            for name, (unit, meaning) in SHEET_RUN.items():
                writer.writerow([name, repr(float(sheet["run"].get(name, float("nan")))), unit, meaning])
            writer.writerow([])
            writer.writerow(["stage", "kind", "label"] + [f"{n} [{u}]" for n, (u, _) in SHEET_STAGE.items()])
            for row in sheet["stages"]:
                writer.writerow([row["index"], row["kind"], row["label"]] + [repr(float(row[n])) for n in SHEET_STAGE])
        return dest

    def stage_figures(self) -> list[dict[str, float]]:
        """Per stage, the figures a creep or rate study reports (SI): see STAGE_FIGURES."""
        return [stage_figures(self, s) for s in self.stages]

    def resolved_protocol(self) -> dict[str, Any]:
        """The protocol as resolved (SI): from the Protocol that ran, where the run is in memory (no provenance
        is built for it), else from the file's attributes; {} where neither is there."""
        if self.protocol is not None:
            return self.protocol.resolved()
        text = self.attrs.get("protocol_resolved") if self.attrs else None
        return json.loads(text) if text else {}

    def sheet(self, secant_strain: float | None = None) -> dict[str, Any]:
        """The test sheet (sheet.py): the figures a report quotes per run and per stage, SI (angles in degrees)."""
        from .sheet import SECANT_STRAIN, sheet_of

        return sheet_of(self, secant_strain=SECANT_STRAIN if secant_strain is None else secant_strain)

    def summary_dict(self) -> dict[str, Any]:
        figures = self.stage_figures()
        return {
            "name": self.attrs.get("name"),
            "status": self.status,
            "exit_code": self.exit_code,
            "stopped": self.stopped_reason,
            "samples": int(self.data["time"].size),
            "end_time_s": float(self.data["time"][-1]),
            "axial_strain_end": float(self.data["axial_strain"][-1]),
            "q_end_Pa": float(self.data["deviatoric_stress"][-1]),
            "stages": [s.as_dict() | f for s, f in zip(self.stages, figures)],
            "warnings": list(self.warnings),
            "verify": self.verification_summary(),
            "sheet": self.sheet(),
        }

    def verification_summary(self) -> dict | None:
        """The error estimate of a verified run (from this run, or from the file it was read from)."""
        if self.verification is not None:
            return self.verification.as_dict()
        return json.loads(self.attrs["verify"]) if self.attrs.get("verify") else None

    def summary_lines(self) -> list[str]:
        lines = []
        for s in self.stages:
            lines.append(
                f"{s.index:3d} {s.kind:<12} t = {_fmt_time(s.end_time):>10}  eps_a = {s.axial_strain_end * 100:8.4f} %  "
                f"q = {_kpa(s.q_end):>9} kPa  {s.reason}"
            )
            if s.label or s.cycle:
                lines.append("      " + ", ".join(([f"label: {s.label}"] if s.label else []) + ([f"cycle {s.cycle}"] if s.cycle else [])))
            lines.append(f"      regime: {regime(s, self.law or _unknown_law())}")
            if s.notes:
                lines.extend(f"      note: {n}" for n in s.notes.split("\n"))
        from .sheet import sheet_lines

        lines.extend(sheet_lines(self.sheet()))
        v = self.verification_summary()
        if v:
            lines.append(
                f"verify: largest difference against rtol = {v['against']['rtol']:.0e}: "
                f"eps_a {v['max_axial_strain_difference'] * 100:.2e} %{_relative(v.get('max_axial_strain_relative_difference'))}, "
                f"q {v['max_q_difference_Pa'] / 1e3:.2e} kPa{_relative(v['max_q_relative_difference'])}"
            )
        return lines

    # --- HDF5 ------------------------------------------------------------------

    def write_hdf5(self, path: str | Path, *, overwrite: bool = False) -> Path:
        """Write atomically: built in memory, written to a temporary file beside the destination, then renamed.

        An existing file is replaced only with overwrite=True.
        """
        dest = Path(path)
        check_destination(dest, overwrite)
        with atomic_hdf5(dest, overwrite=overwrite) as f:
            self._write(f, dest.resolve().parent)
        return dest

    def _write(self, f, folder: Path | None = None) -> None:
        import h5py

        # One sample dimension: time repeats where a quantity jumps (the start of a rate jump, a load
        # step), so time cannot index the samples; it is a coordinate along them, as is the stage.
        n_samples = self.data["time"].size
        sample = f.create_dataset("sample", data=np.arange(n_samples, dtype=np.int64))
        sample.make_scale("sample")
        sample.attrs["long_name"] = "sample number"
        packing = _packing(n_samples)
        for name, (unit, long_name) in self._described().items():
            ds = f.create_dataset(name, data=self.data[name], **packing)
            ds.attrs["units"] = unit
            ds.attrs["long_name"] = long_name
            ds.dims[0].attach_scale(sample)
            if name not in ("time", "stage"):
                ds.attrs["coordinates"] = "time stage"
        g = f.create_group("stages")
        n = len(self.stages)
        idx = g.create_dataset("index", data=np.arange(n, dtype=np.int32))
        idx.make_scale("index")
        text = h5py.string_dtype("utf-8")
        units = {"start_time": "s", "end_time": "s", "axial_strain_end": "1", "q_end": "Pa",
                 "max_inertial_ratio": "1", "max_viscous_share": "1"}
        for col in STAGE_COLUMNS:
            values = [getattr(s, col) for s in self.stages]
            if col in units:
                ds = g.create_dataset(col, data=np.array(values, dtype=float))
                ds.attrs["units"] = units[col]
            elif col == "cycle":
                ds = g.create_dataset(col, data=np.array(values, dtype=np.int32))
            else:
                ds = g.create_dataset(col, data=np.array(values, dtype=object), dtype=text)
            ds.dims[0].attach_scale(idx)
        # The user's files by paths relative to the result (with their sha256): a shared file neither breaks nor
        # shows a home folder.
        attrs = portable_attributes(self.attrs, folder) if folder is not None else self.attrs
        for key, value in attrs.items():
            f.attrs[key] = value
        if self.verification is not None:
            f.attrs["verify"] = json.dumps(self.verification.as_dict())
        f.attrs["status"] = self.status
        f.attrs["complete"] = np.int8(self.complete)
        if self.stopped_reason:
            f.attrs["stopped"] = self.stopped_reason

    @classmethod
    def read_hdf5(cls, path: str | Path) -> "Result":
        """A Result back from a file written by write_hdf5 (or by `triaxlab run`).

        Parameters
        ----------
        path: the result file. `read_result(path)` checks first that it is one, with a clear error.
        """
        import h5py

        with h5py.File(path, "r") as f:
            data = {name: f[name][()] for name in DATASETS}
            data.update({name: f[name][()] for name in OPTIONAL_DATASETS if name in f})
            # The law's own datasets: every other dataset along the samples, with its unit and meaning.
            law_datasets = {}
            for name, ds in f.items():
                if name not in data and name != "sample" and getattr(ds, "ndim", 0) == 1 and "units" in ds.attrs:
                    data[name] = ds[()]
                    law_datasets[name] = (_text(ds.attrs["units"]), _text(ds.attrs.get("long_name", "")))
            g = f["stages"]
            old = "name" in g  # a file from before the rename: its `label` is the origin, its `name` the label
            cols = {c: g[_OLD_STAGE_COLUMNS.get(c, c) if old else c][()] for c in STAGE_COLUMNS if (_OLD_STAGE_COLUMNS.get(c, c) if old else c) in g}
            stages = []
            for i in range(g["index"].shape[0]):
                row = {c: (cols[c][i].decode() if isinstance(cols[c][i], bytes) else cols[c][i]) for c in cols}
                for c in ("start_time", "end_time", "axial_strain_end", "q_end", "max_inertial_ratio", "max_viscous_share"):
                    row[c] = float(row[c])
                if "cycle" in row:
                    row["cycle"] = int(row["cycle"])
                stages.append(StageRecord(index=i, **row))
            attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
        for k in ("status", "complete", "stopped"):
            attrs.pop(k, None)
        from .laws import LAWS

        return cls(data, stages, attrs, law_datasets=law_datasets, law=LAWS.get(attrs.get("law", "unified")))


def _unknown_law():
    from .laws import ConstitutiveLaw

    return ConstitutiveLaw()  # a law not registered here: its notes are the generic ones


def _text(value) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def read_result(path: str | Path) -> Result:
    """Result.read_hdf5 with a clear error for a file that is not a triaxlab result."""
    import h5py

    try:
        with h5py.File(path, "r") as f:
            is_result = "stages" in f and all(name in f for name in DATASETS)
    except OSError:
        raise InputError("is not an HDF5 file (damaged, or another format); give a result file written by triaxlab run", file=str(path)) from None
    if not is_result:
        raise InputError("is an HDF5 file but not a triaxlab result (no stages table or datasets); give a file written by triaxlab run", file=str(path))
    return Result.read_hdf5(path)


def regime(s: StageRecord, law=None) -> str:
    """A stage's regime, as the law that ran puts it (the paper's, where not given): how far the viscous part
    matters in it."""
    from .laws import LAWS

    return (law or LAWS["unified"]).regime_note(s.max_inertial_ratio, s.max_viscous_share)


def check_destination(dest: Path, overwrite: bool) -> None:
    """Before any work: dest can be written (a file, not a folder) and is free or may be replaced."""
    dest = Path(dest)
    if dest.is_dir():
        raise InputError("is a folder; give a file name for the output, e.g. -o result.h5", file=str(dest))
    if dest.exists() and not overwrite:
        raise InputError("exists already; pass --overwrite (overwrite=True from Python) to replace it, or choose another -o", file=str(dest))
    parent = dest.parent if str(dest.parent) else Path(".")
    if not parent.is_dir():
        raise InputError("the output folder does not exist; create it or choose another -o", file=str(dest))
    if not os.access(parent, os.W_OK):
        raise InputError("the output folder is not writable; choose another -o", file=str(dest))


def _read_attrs(result: Result) -> dict[str, Any]:
    attrs = result.__dict__["_attrs"]
    if callable(attrs):
        attrs = result.__dict__["_attrs"] = attrs()
    return attrs


def _write_attrs(result: Result, attrs: "dict[str, Any] | Callable[[], dict[str, Any]]") -> None:
    result.__dict__["_attrs"] = attrs


Result.attrs = property(_read_attrs, _write_attrs, doc="The provenance written with the file (built when first read).")


def run_time() -> str:
    """The time a run is made, as its provenance records it."""
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def provenance(protocol, extra: dict[str, Any] | None = None, *, created: str | None = None) -> dict[str, Any]:
    """A run's provenance; `created` is the time of the run (now, where not given)."""
    attrs = {
        "triaxlab_version": __version__,
        "name": protocol.name,
        "description": protocol.description,
        "protocol_file": protocol.source_file or "",
        "protocol": protocol.source_text,
        "protocol_document": json.dumps(protocol.document, sort_keys=True, default=str),
        "protocol_resolved": protocol.resolved_json(),
        "protocol_sha256": protocol.sha256,
        "material": protocol.material.name,
        "material_file": protocol.material.file,
        "material_sha256": protocol.material.file_sha256,
        "stress_path": protocol.path,
        "solver": json.dumps({"accuracy": protocol.solver.accuracy, "rtol": protocol.solver.rtol, "atol": protocol.solver.atol, "method": "Rosenbrock 4(3), scalar", "creep": protocol.solver.creep} | _kernels_in_use()),
        "model": json.dumps({"law": protocol.law.name, "viscous": protocol.viscous, "cap_quasi_static": protocol.cap_quasi_static}),
        "law": protocol.law.name,
        "law_version": protocol.law.version,
        "created": created or run_time(),
        "overrides": json.dumps(list(protocol.overrides)),
        "versions": _versions_json(),
    }
    attrs.update(extra or {})
    return attrs


#: per-stage figures, one name in the run's --json stages and (with _<stage>) in a study's index
STAGE_FIGURES = (
    "axial_strain_start", "axial_strain_end", "delta_axial_strain", "q_start", "q_end",
    "axial_strain_rate_end", "shear_strain_rate_end", "t50", "t90",
)


def stage_figures(result: "Result", s: StageRecord) -> dict[str, float]:
    """εa at the start and end, Δεa, q at the start and end, the axial and shear strain rates at the end,
    and for creep stages t50 and t90: the times after the step at which half and nine tenths of
    the stage's creep strain had happened."""
    import math

    d = result.data
    sel = result.stage_samples(s.index)
    out = dict.fromkeys(STAGE_FIGURES, math.nan)
    if not sel.size:
        return out
    first, last = sel[0], sel[-1]
    eps, q = d["axial_strain"], d["deviatoric_stress"]
    out.update(
        axial_strain_start=float(eps[first]),
        axial_strain_end=float(eps[last]),
        delta_axial_strain=float(eps[last] - eps[first]),
        q_start=float(q[first]),
        q_end=float(q[last]),
        # Two rates, each named by what it is: the until-conditions strain_rate_below/above act on the shear rate.
        axial_strain_rate_end=float(d["shear_strain_rate"][last]) / GAMMA_PER_AXIAL,
        shear_strain_rate_end=float(d["shear_strain_rate"][last]),
    )
    if s.kind == "creep" and sel.size > 1:
        de = np.abs(eps[sel] - eps[first])
        t = d["time"][sel] - s.start_time
        if de[-1] > 0:
            out["t50"] = float(np.interp(0.5 * de[-1], de, t))
            out["t90"] = float(np.interp(0.9 * de[-1], de, t))
    return out


#: results longer than this are written compressed, in chunks of this many samples (a stage reads few chunks)
COMPRESS_ABOVE = 8192
CHUNK = 8192


def _packing(n: int) -> dict[str, Any]:
    """gzip (level 1) with byte shuffling for long results: a third of the size or less for a few per cent of the time."""
    if n <= COMPRESS_ABOVE:
        return {}
    return {"chunks": (CHUNK,), "compression": "gzip", "compression_opts": 1, "shuffle": True}


#: the units of an export "in lab units": (unit, factor from SI)
LAB_UNITS: dict[str, tuple[str, float]] = {
    "axial_strain": ("%", 100.0),
    "shear_strain": ("%", 100.0),
    "shear_strain_rate": ("%/min", 100.0 * 60.0),
    "deviatoric_stress": ("kPa", 1e-3),
    "mean_effective_stress": ("kPa", 1e-3),
    "quasi_static_stress": ("kPa", 1e-3),
    "viscous_stress": ("kPa", 1e-3),
    "axial_displacement": ("mm", 1e3),
    "axial_force": ("kN", 1e-3),
    "deviator_force": ("kN", 1e-3),
}


def _kernels_in_use() -> dict[str, str]:
    """Which arithmetic ran the inner loops (and numba's version where it was compiled)."""
    from . import kernels

    if kernels.in_use() == "numpy":
        return {"kernels": "numpy"}
    import numba

    return {"kernels": "compiled", "numba": numba.__version__}


@functools.lru_cache(maxsize=1)
def _versions_json() -> str:
    """The versions that made a result (as JSON; they do not change while the process runs)."""
    return json.dumps(_versions())


def _versions() -> dict[str, str]:
    """The versions that made a result: enough to rerun it the same way."""
    import platform

    import h5py
    import scipy

    return {"triaxlab": __version__, "python": platform.python_version(), "numpy": np.__version__, "scipy": scipy.__version__, "h5py": h5py.__version__}


def _relative(share: float | None) -> str:
    """ " (4.1e-07 relative)": a difference as a share of the largest value it was compared with."""
    return "" if share is None else f" ({share:.1e} relative)"


def _kpa(q: float) -> str:
    """q in kPa to 3 decimals, without a '-0.000' for a q that is zero to that precision."""
    text = f"{q / 1e3:.3f}"
    return "0.000" if text == "-0.000" else text


def _fmt_time(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.4g} s"
    if seconds < 7200:
        return f"{seconds / 60:.4g} min"
    if seconds < 2 * 86400:
        return f"{seconds / 3600:.4g} h"
    return f"{seconds / 86400:.4g} d"
